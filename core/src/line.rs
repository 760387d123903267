//! Stage 4: the navigation line I–J–K–L of the best octagon (the paper's
//! midline), and the two numbers a controller steers by: its angle and its
//! lateral offset at the bottom row.
//!
//! The four points are the chord midpoints at the vertex rows, where the
//! chord runs exactly from the left to the right vertex (no pixel rounding):
//! I = (x1+x2)/2, J = (x8+x3)/2, K = (x7+x4)/2, L = (x6+x5)/2. Vertex rows
//! `k(H−1)/3` are reported rounded half up to whole rows (exact for the
//! paper's H = 208: 0, 69, 138, 207); the fit uses those rounded rows. The
//! polyline is kept; angle and offset come from the least-squares line
//! `x = a·row + b` through the four points, all in exact integer arithmetic
//! (floats only for the one degree value a host wants).

use crate::octagon::{FRAC_BITS, Octagon};

/// The midline: rows and Q6 columns of I, J, K, L (top to bottom).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NavLine {
    pub rows: [u16; 4],
    pub cols_q6: [i32; 4],
}

fn clamp_i32(v: i128) -> i32 {
    v.clamp(i128::from(i32::MIN), i128::from(i32::MAX)) as i32
}

/// `round(p / q)` half up, `q > 0`.
fn div_round(p: i128, q: i128) -> i128 {
    (2 * p + q).div_euclid(2 * q)
}

impl NavLine {
    /// The vertex rows `k(H−1)/3` rounded half up, for an image of `height`
    /// rows (heights above 65,535 are capped: no geometry is that tall).
    pub fn vertex_rows(height: usize) -> [u16; 4] {
        let h1 = height.clamp(1, 65_535) as u64 - 1;
        [0u64, 1, 2, 3].map(|k| ((2 * k * h1 + 3) / 6) as u16)
    }

    /// Whether every vertex lies on a pixel column of an image `width` wide.
    /// A line read from the corridor's edges is extrapolated and can leave
    /// the image; the detector has not seen a centre there.
    pub fn is_inside(&self, width: usize) -> bool {
        let hi = (width.min(1 << 20) as i32 - 1).saturating_mul(1 << FRAC_BITS);
        self.cols_q6.iter().all(|c| (0..=hi).contains(c))
    }

    /// The midline of `oct` in an image of `height` rows.
    pub fn from_octagon(oct: &Octagon, height: usize) -> Self {
        let rows = Self::vertex_rows(height);
        let x = oct.x.map(i64::from);
        let mid = |a: i64, b: i64| ((a + b + 1).div_euclid(2)) as i32;
        NavLine {
            rows,
            cols_q6: [
                mid(x[0], x[1]),
                mid(x[7], x[2]),
                mid(x[6], x[3]),
                mid(x[5], x[4]),
            ],
        }
    }

    /// (n·Σrc − Σr·Σc, n·Σr² − (Σr)², Σc, Σr): the least-squares slope is
    /// the first over the second (Q6 columns per row).
    fn sums(&self) -> (i128, i128, i128, i128) {
        let r = self.rows.map(i128::from);
        let c = self.cols_q6.map(i128::from);
        let (sr, sc): (i128, i128) = (r.iter().sum(), c.iter().sum());
        let srr: i128 = r.iter().map(|v| v * v).sum();
        let src: i128 = r.iter().zip(&c).map(|(a, b)| a * b).sum();
        (4 * src - sr * sc, 4 * srr - sr * sr, sc, sr)
    }

    /// Slope `a` of the least-squares line `x = a·row + b`, in pixels per
    /// row × 65536, rounded half up; 0 if the rows do not vary.
    pub fn slope_q16(&self) -> i32 {
        let (num, den, _, _) = self.sums();
        if den == 0 {
            return 0;
        }
        // a_px = num / (den · 2^FRAC_BITS); × 2^16.
        clamp_i32(div_round(num << (16 - FRAC_BITS), den))
    }

    /// Column (Q6) of the least-squares line at `row`, rounded half up; the
    /// mean column if the rows do not vary.
    pub fn col_at_q6(&self, row: i32) -> i32 {
        let (num, den, sc, sr) = self.sums();
        if den == 0 {
            return clamp_i32(div_round(sc, 4));
        }
        // x(row) = Σc/n + a·(row − Σr/n) = (Σc·den + num·(n·row − Σr)) / (n·den)
        let p = sc * den + num * (4 * i128::from(row) - sr);
        clamp_i32(div_round(p, 4 * den))
    }

    /// Heading of the line in degrees: 0 = straight up the image, positive
    /// when the top leans right (x shrinks as the row grows). Host-side: one
    /// libm `atan`, from the exact slope.
    pub fn angle_deg(&self) -> f32 {
        let (num, den, _, _) = self.sums();
        if den == 0 {
            return 0.0;
        }
        let a = num as f64 / (den as f64 * f64::from(1u32 << FRAC_BITS));
        (libm::atan(-a) * (180.0 / core::f64::consts::PI)) as f32
    }

    /// Least-squares column at the bottom row minus the image centre
    /// `(W−1)/2`, in Q6: positive when the line sits right of centre.
    pub fn offset_q6(&self, width: usize) -> i32 {
        let centre = (width.min(1 << 20) as i64 - 1) << (FRAC_BITS - 1);
        let bottom = i32::from(self.rows[3]);
        clamp_i32(i128::from(self.col_at_q6(bottom)) - i128::from(centre))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octagon::ONE_PX;

    #[test]
    fn paper_example_image_101() {
        // Table 5, image 101: x = (148, 278, 368, 407, 407, 70, 42, 87).
        let o = Octagon::from_px([148, 278, 368, 407, 407, 70, 42, 87]);
        let l = NavLine::from_octagon(&o, 208);
        assert_eq!(l.rows, [0, 69, 138, 207]);
        // I = 213, J = (87+368)/2 = 227.5, K = (42+407)/2 = 224.5, L = 238.5.
        assert_eq!(l.cols_q6, [213 * 64, 14560, 14368, 15264]);
        // Least squares by hand: Σr = 414, Σr² = 66654, n·Σr² − (Σr)² = 95220.
        let r = [0i64, 69, 138, 207];
        let c = l.cols_q6.map(i64::from);
        let num = 4 * r.iter().zip(&c).map(|(a, b)| a * b).sum::<i64>()
            - r.iter().sum::<i64>() * c.iter().sum::<i64>();
        let den = 4 * r.iter().map(|v| v * v).sum::<i64>() - 414 * 414;
        assert_eq!(den, 95_220);
        let a = num as f64 / den as f64 / 64.0;
        assert!((f64::from(l.slope_q16()) / 65536.0 - a).abs() < 1.0 / 65536.0);
        // x grows downward: the top leans left, a negative angle.
        let ang = l.angle_deg();
        assert!(ang < 0.0 && (f64::from(ang) + libm::atan(a).to_degrees()).abs() < 1e-4);
        // Bottom-row LSQ column vs the centre 207.5 px.
        let b = l.col_at_q6(207);
        let expect = (c.iter().sum::<i64>() as f64 / 4.0) + a * 64.0 * (207.0 - 103.5);
        assert!((f64::from(b) - expect).abs() <= 0.5);
        assert_eq!(l.offset_q6(416), b - 207 * 64 - 32);
    }

    #[test]
    fn straight_vertical_line() {
        // A symmetric octagon around column 200: vertical, zero offset at W = 401.
        let o = Octagon::from_px([150, 250, 220, 280, 300, 100, 120, 180]);
        let l = NavLine::from_octagon(&o, 208);
        assert_eq!(l.cols_q6, [200 * ONE_PX; 4]);
        assert_eq!(l.slope_q16(), 0);
        assert_eq!(l.angle_deg(), 0.0);
        assert_eq!(l.col_at_q6(-1000), 200 * ONE_PX);
        assert_eq!(l.offset_q6(401), 0);
        assert_eq!(l.offset_q6(416), -(7 * ONE_PX + ONE_PX / 2));
    }

    #[test]
    fn inside_means_on_a_pixel_column() {
        let mut l = NavLine {
            rows: [0, 69, 138, 207],
            cols_q6: [0, 10 * ONE_PX, 100 * ONE_PX, 415 * ONE_PX],
        };
        assert!(l.is_inside(416));
        assert!(!l.is_inside(415));
        l.cols_q6[0] = -1;
        assert!(!l.is_inside(416));
        assert!(!l.is_inside(0));
        assert!(!NavLine::default().is_inside(0));
        assert!(NavLine::default().is_inside(usize::MAX));
    }

    #[test]
    fn leaning_right_is_positive() {
        // Midpoints 300, 250, 200, 150 px at rows 0, 69, 138, 207: the top is
        // right of the bottom; slope −50/69 px per row, exactly collinear.
        let o = Octagon::from_px([290, 310, 260, 210, 160, 140, 190, 240]);
        let l = NavLine::from_octagon(&o, 208);
        let want = -(50.0f64 / 69.0);
        assert!((f64::from(l.slope_q16()) / 65536.0 - want).abs() <= 0.5 / 65536.0);
        let deg = f64::from(l.angle_deg());
        assert!(
            (deg - libm::atan(50.0 / 69.0).to_degrees()).abs() < 1e-4,
            "{deg}"
        );
        assert_eq!(l.col_at_q6(0), 300 * ONE_PX);
        assert_eq!(l.col_at_q6(207), 150 * ONE_PX);
        assert_eq!(l.col_at_q6(69), 250 * ONE_PX);
    }

    #[test]
    fn other_heights_and_degenerate_input() {
        assert_eq!(
            NavLine::from_octagon(&Octagon::default(), 8).rows,
            [0, 2, 5, 7]
        );
        assert_eq!(
            NavLine::from_octagon(&Octagon::default(), 4).rows,
            [0, 1, 2, 3]
        );
        let flat = NavLine::from_octagon(&Octagon::from_px([1, 3, 3, 3, 3, 1, 1, 1]), 1);
        assert_eq!(flat.rows, [0; 4]);
        assert_eq!(flat.slope_q16(), 0);
        assert_eq!(flat.angle_deg(), 0.0);
        assert_eq!(flat.col_at_q6(5), 2 * ONE_PX);
        let wild = Octagon {
            x: [
                i32::MAX,
                i32::MAX,
                i32::MIN,
                i32::MIN,
                i32::MAX,
                i32::MIN,
                0,
                -1,
            ],
        };
        let l = NavLine::from_octagon(&wild, usize::MAX);
        let _ = (
            l.slope_q16(),
            l.col_at_q6(i32::MIN),
            l.angle_deg(),
            l.offset_q6(usize::MAX),
        );
        assert_eq!(NavLine::default().offset_q6(0), ONE_PX / 2);
    }
}
