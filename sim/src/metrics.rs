//! What a closed-loop run measured: cross-track and heading error against the true row centre,
//! plant contacts, distance, stops, detection rate, per-frame line error; one [`RunSummary`] per
//! run (the `goji sim --json` object) and the accumulator that builds it.

use serde::Serialize;

/// The summary of one run. Field names are the `--json` contract.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Preset name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Cruise speed (m/s).
    pub speed_m_s: f32,
    /// Row length (m).
    pub row_length_m: f32,
    /// Distance driven along the row from the start (m).
    pub distance_m: f32,
    /// Reached the end zone of the row (within `END_ZONE_M` of the last plants) without a stop.
    pub completed: bool,
    /// Rapier collision events between the robot's chassis and plant (leaf, branch) colliders.
    pub contacts: u32,
    /// Distinct plant colliders touched.
    pub colliders_touched: u32,
    /// Times the gating stopped the robot before the row end.
    pub stops: u32,
    /// Why the run ended: "row-end", "stopped", "overran", "timeout".
    pub end: String,
    /// Mean absolute cross-track error of the body origin inside the row (m).
    pub cross_track_mean_m: f32,
    /// RMS cross-track error (m).
    pub cross_track_rms_m: f32,
    /// Largest absolute cross-track error (m).
    pub cross_track_max_m: f32,
    /// RMS heading error against the row's direction (degrees).
    pub heading_rms_deg: f32,
    /// Share of in-row frames with a confident line.
    pub detection_rate: f32,
    /// Camera frames processed.
    pub frames: u32,
    /// Mean |detected − true| column over the visible vertex points of confident frames (px).
    pub line_error_px_mean: f32,
    /// Simulated time (s).
    pub sim_s: f32,
    /// Wall-clock time (s).
    pub wall_s: f32,
    /// Wall time spent rendering (s).
    pub render_s: f32,
    /// Wall time spent detecting (s).
    pub detect_s: f32,
    /// sim_s / wall_s.
    pub real_time_factor: f32,
    /// The camera's yaw on its mount as the controller had learnt and applied it at the run's
    /// end (degrees, + = turned left; 0 = the nominal mount, `mount_yaw_trigger`).
    pub mount_yaw_deg: f32,
    /// Driving (m along the row) during which a learnt mount yaw was applied. Positive with
    /// `mount_yaw_deg` 0 means one was applied and let go: a sound camera's false trigger shows
    /// here, not in the end value.
    pub mount_applied_m: f32,
}

/// The end zone: a run is complete when the body origin gets this close to the row's end (m).
pub const END_ZONE_M: f32 = 0.6;

/// Running sums for a [`RunSummary`].
#[derive(Debug, Clone, Default)]
pub struct Accumulator {
    n: u64,
    sum_abs: f64,
    sum_sq: f64,
    max_abs: f32,
    sum_heading_sq: f64,
    /// In-row frames.
    pub frames_in_row: u32,
    /// In-row confident frames.
    pub confident_in_row: u32,
    line_err_sum: f64,
    line_err_n: u64,
}

impl Accumulator {
    /// Empty sums.
    pub fn new() -> Self {
        Accumulator::default()
    }

    /// One physics-step sample inside the row: signed cross-track (m), heading error (rad).
    pub fn sample(&mut self, cross_track: f32, heading: f32) {
        let e = f64::from(cross_track);
        self.n += 1;
        self.sum_abs += e.abs();
        self.sum_sq += e * e;
        self.max_abs = self.max_abs.max(cross_track.abs());
        self.sum_heading_sq += f64::from(heading) * f64::from(heading);
    }

    /// One frame: confident or not, and its mean line error (px) when known.
    pub fn frame(&mut self, in_row: bool, confident: bool, line_error_px: Option<f32>) {
        if in_row {
            self.frames_in_row += 1;
            self.confident_in_row += u32::from(confident);
        }
        if let Some(e) = line_error_px.filter(|e| e.is_finite()) {
            self.line_err_sum += f64::from(e);
            self.line_err_n += 1;
        }
    }

    /// (mean |e|, RMS e, max |e|, RMS heading in degrees, detection rate, mean line error).
    pub fn finish(&self) -> (f32, f32, f32, f32, f32, f32) {
        let n = self.n.max(1) as f64;
        let rate = if self.frames_in_row == 0 {
            0.0
        } else {
            self.confident_in_row as f32 / self.frames_in_row as f32
        };
        let line = if self.line_err_n == 0 {
            f32::NAN
        } else {
            (self.line_err_sum / self.line_err_n as f64) as f32
        };
        (
            (self.sum_abs / n) as f32,
            (self.sum_sq / n).sqrt() as f32,
            self.max_abs,
            ((self.sum_heading_sq / n).sqrt() as f32).to_degrees(),
            rate,
            line,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_match_a_direct_computation() {
        let xs = [0.01f32, -0.03, 0.02, 0.0, -0.005];
        let mut a = Accumulator::new();
        for &x in &xs {
            a.sample(x, x * 2.0);
        }
        a.frame(true, true, Some(1.0));
        a.frame(true, false, None);
        a.frame(false, false, Some(3.0));
        let (mean, rms, max, hrms, rate, line) = a.finish();
        let n = xs.len() as f32;
        assert!((mean - xs.iter().map(|x| x.abs()).sum::<f32>() / n).abs() < 1e-6);
        assert!((rms - (xs.iter().map(|x| x * x).sum::<f32>() / n).sqrt()).abs() < 1e-6);
        assert_eq!(max, 0.03);
        let h = (xs.iter().map(|x| 4.0 * x * x).sum::<f32>() / n)
            .sqrt()
            .to_degrees();
        assert!((hrms - h).abs() < 1e-4);
        assert_eq!(rate, 0.5);
        assert_eq!(line, 2.0);
    }
}
