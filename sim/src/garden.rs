//! Garden generator: rows of goji shrubs from a [`GardenSpec`] and a seed.
//!
//! The garden is plain data (leaf clusters as balls, branches as capsules, weeds, a terrain grid,
//! the true row-centre curve); [`crate::world::World`] turns it into Rapier colliders. Keeping it
//! plain data lets the renderer look up a hit's material and colour by index, and lets later
//! scenarios (robot, metrics) ask for the true centre line without Rapier.

use crate::camera::Vec3;
use crate::error::{SimError, check_range};
use crate::noise::{Rng, fbm2};

/// Shape of the rows seen from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RowCurve {
    /// Straight rows along +X.
    Straight,
    /// A circular arc of this signed radius (metres, positive bends to the left).
    Arc {
        /// Signed radius; |radius| ≥ 20 m.
        radius: f32,
    },
    /// A sine S-curve: lateral offset `amplitude · sin(2π x / wavelength)`.
    SCurve {
        /// Metres of lateral swing.
        amplitude: f32,
        /// Metres per full S.
        wavelength: f32,
    },
}

/// Leaf colour by growth stage (the paper: green, light green, yellow-green).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Growth {
    /// Mature deep green.
    Green,
    /// Young light green.
    LightGreen,
    /// Yellow-green.
    YellowGreen,
    /// Each plant picks one of the three.
    Mixed,
}

/// Summer (leafy) or winter (leafless grey-brown twigs, close to the soil colour).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Season {
    /// Leaves on.
    Summer,
    /// Leafless.
    Winter,
}

/// Everything that shapes a garden. All lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct GardenSpec {
    /// Number of plant rows (≥ 2); the camera's corridor is the middle one.
    pub rows: usize,
    /// Distance between row centre lines.
    pub row_spacing: f32,
    /// Distance between plants along a row.
    pub plant_spacing: f32,
    /// Length of each row (plants from x = 0 to x = row_length).
    pub row_length: f32,
    /// Canopy height range (min, max).
    pub canopy_height: (f32, f32),
    /// Canopy radius range (min, max).
    pub canopy_radius: (f32, f32),
    /// Row shape.
    pub curve: RowCurve,
    /// Probability that a plant is missing.
    pub gap_probability: f32,
    /// Weeds per square metre of corridor.
    pub weed_density: f32,
    /// Amplitude of the terrain's unevenness.
    pub ground_roughness: f32,
    /// Probability that a plant has a bare patch (missing foliage) through which the background shows.
    pub bare_patch_probability: f32,
    /// Growth stage (leaf colour).
    pub growth: Growth,
    /// Season.
    pub season: Season,
}

impl Default for GardenSpec {
    fn default() -> Self {
        GardenSpec {
            rows: 4,
            row_spacing: 3.0,
            plant_spacing: 1.0,
            row_length: 30.0,
            canopy_height: (1.2, 1.7),
            canopy_radius: (0.8, 1.05),
            curve: RowCurve::Straight,
            gap_probability: 0.04,
            weed_density: 1.5,
            ground_roughness: 0.03,
            bare_patch_probability: 0.3,
            growth: Growth::Mixed,
            season: Season::Summer,
        }
    }
}

impl GardenSpec {
    /// Rejects specs that cannot make a sensible garden, naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.rows < 2 || self.rows > 16 {
            return Err(SimError::spec(
                "rows",
                format!("must be in [2, 16], got {}", self.rows),
            ));
        }
        check_range("row_spacing", self.row_spacing, 1.0, 10.0)?;
        check_range("plant_spacing", self.plant_spacing, 0.3, 10.0)?;
        check_range("row_length", self.row_length, 2.0, 500.0)?;
        check_range("canopy_height.min", self.canopy_height.0, 0.3, 3.0)?;
        check_range(
            "canopy_height.max",
            self.canopy_height.1,
            self.canopy_height.0,
            3.0,
        )?;
        check_range("canopy_radius.min", self.canopy_radius.0, 0.1, 2.0)?;
        check_range(
            "canopy_radius.max",
            self.canopy_radius.1,
            self.canopy_radius.0,
            2.0,
        )?;
        if self.canopy_radius.1 * 2.0 > self.row_spacing * 0.9 {
            return Err(SimError::spec(
                "canopy_radius.max",
                format!(
                    "canopies of radius {} leave no corridor at row spacing {}",
                    self.canopy_radius.1, self.row_spacing
                ),
            ));
        }
        check_range("gap_probability", self.gap_probability, 0.0, 0.9)?;
        check_range("weed_density", self.weed_density, 0.0, 50.0)?;
        check_range("ground_roughness", self.ground_roughness, 0.0, 0.2)?;
        check_range(
            "bare_patch_probability",
            self.bare_patch_probability,
            0.0,
            1.0,
        )?;
        match self.curve {
            RowCurve::Straight => {}
            RowCurve::Arc { radius } => {
                if !radius.is_finite() || radius.abs() < 20.0 || radius.abs() > 1.0e5 {
                    return Err(SimError::spec(
                        "curve.radius",
                        format!("|radius| must be in [20, 1e5] m, got {radius}"),
                    ));
                }
                if self.row_length > radius.abs() * 1.2 {
                    return Err(SimError::spec(
                        "curve.radius",
                        "arc too tight for the row length",
                    ));
                }
            }
            RowCurve::SCurve {
                amplitude,
                wavelength,
            } => {
                check_range("curve.amplitude", amplitude, 0.0, 20.0)?;
                check_range("curve.wavelength", wavelength, 10.0, 1000.0)?;
                // Keep the slope mild so rows stay parallel in Y.
                if amplitude * std::f32::consts::TAU / wavelength > 0.35 {
                    return Err(SimError::spec(
                        "curve",
                        "S-curve too steep (max slope 0.35)",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What a collider is made of; the renderer shades by it, the mask counts all but `Soil`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Material {
    /// The ground.
    Soil = 0,
    /// A leaf cluster of a shrub.
    Leaf = 1,
    /// Trunk, branch or twig.
    Bark = 2,
    /// A weed on the soil.
    Weed = 3,
}

/// A shrub.
#[derive(Debug, Clone)]
pub struct Plant {
    /// Foot of the trunk.
    pub base: Vec3,
    /// Canopy height above the base.
    pub height: f32,
    /// Canopy radius.
    pub radius: f32,
    /// Base leaf colour (linear RGB).
    pub leaf_colour: [f32; 3],
    /// Row index.
    pub row: usize,
}

/// A leaf cluster (or a weed blob): a ball whose surface is perforated by leaf-gap noise.
#[derive(Debug, Clone)]
pub struct Blob {
    /// Centre.
    pub centre: Vec3,
    /// Radius.
    pub radius: f32,
    /// Linear RGB albedo.
    pub colour: [f32; 3],
    /// Fraction of the surface that is gap (see-through).
    pub gap: f32,
    /// Owning plant (index into `plants`), or `usize::MAX` for weeds.
    pub plant: usize,
}

/// A branch segment (capsule).
#[derive(Debug, Clone)]
pub struct Twig {
    /// One end.
    pub a: Vec3,
    /// Other end.
    pub b: Vec3,
    /// Radius.
    pub radius: f32,
    /// Linear RGB albedo.
    pub colour: [f32; 3],
}

/// Terrain as a regular grid of heights, interpolated piecewise-linearly on the same two
/// triangles per cell as the Rapier trimesh built from it, so renderer and collider agree.
#[derive(Debug, Clone)]
pub struct Terrain {
    /// World X of column 0.
    pub x0: f32,
    /// World Y of row 0.
    pub y0: f32,
    /// Cell size.
    pub cell: f32,
    /// Columns (along X).
    pub nx: usize,
    /// Rows (along Y).
    pub ny: usize,
    /// Heights, row-major (`j * nx + i`).
    pub heights: Vec<f32>,
    /// Height gradient (d/dx, d/dy) at each vertex by central differences, row-major like
    /// `heights`: shading normals interpolate these (one lookup instead of four height samples).
    /// Filled by [`Terrain::new`].
    pub gradients: Vec<[f32; 2]>,
}

impl Terrain {
    /// A terrain from its grid, with the vertex gradients computed.
    pub fn new(x0: f32, y0: f32, cell: f32, nx: usize, ny: usize, heights: Vec<f32>) -> Terrain {
        let mut t = Terrain {
            x0,
            y0,
            cell,
            nx,
            ny,
            heights,
            gradients: Vec::new(),
        };
        let mut g = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let (il, ir) = (i.saturating_sub(1), (i + 1).min(nx - 1));
                let (jl, jr) = (j.saturating_sub(1), (j + 1).min(ny - 1));
                let dx = (t.h(ir, j) - t.h(il, j)) / ((ir - il).max(1) as f32 * cell);
                let dy = (t.h(i, jr) - t.h(i, jl)) / ((jr - jl).max(1) as f32 * cell);
                g.push([dx, dy]);
            }
        }
        t.gradients = g;
        t
    }

    fn h(&self, i: usize, j: usize) -> f32 {
        let i = i.min(self.nx - 1);
        let j = j.min(self.ny - 1);
        self.heights.get(j * self.nx + i).copied().unwrap_or(0.0)
    }

    /// Grid cell containing (x, y) (clamped to the grid) and the position inside it.
    #[inline]
    fn locate(&self, x: f32, y: f32) -> (usize, usize, f32, f32) {
        // `f32::clamp` written out (same result, NaN passes through): the library version checks
        // its bounds on every call, and this runs several times per pixel.
        let clamp = |v: f32, hi: f32| {
            let v = if v < 0.0 { 0.0 } else { v };
            if v > hi { hi } else { v }
        };
        const SMALL: usize = 1 << 24;
        if self.nx < SMALL && self.ny < SMALL {
            // Every grid index is an exact f32 and fits i32: the i32 conversions give the same
            // values as the usize ones below, which x86_64 has no single instruction for.
            let gx = clamp(
                (x - self.x0) / self.cell,
                (self.nx - 1) as i32 as f32 - 1e-3,
            );
            let gy = clamp(
                (y - self.y0) / self.cell,
                (self.ny - 1) as i32 as f32 - 1e-3,
            );
            let (i, j) = (gx as i32, gy as i32);
            return (i as usize, j as usize, gx - i as f32, gy - j as f32);
        }
        let gx = clamp((x - self.x0) / self.cell, (self.nx - 1) as f32 - 1e-3);
        let gy = clamp((y - self.y0) / self.cell, (self.ny - 1) as f32 - 1e-3);
        let (i, j) = (gx as usize, gy as usize);
        (i, j, gx - i as f32, gy - j as f32)
    }

    /// The four values of `grid` (row-major like `heights`) at the corners of cell (i, j): one
    /// bounds check where the cell lies inside the grid (always, after `locate`), else the
    /// clamped lookups of [`Terrain::h`].
    #[inline]
    fn corners<T: Copy>(&self, grid: &[T], i: usize, j: usize, zero: T) -> [T; 4] {
        let k = j * self.nx + i;
        if i + 1 < self.nx
            && j + 1 < self.ny
            && let Some(q) = grid.get(k..k + self.nx + 2)
            && let (Some(&a), Some(&b), Some(&c), Some(&d)) =
                (q.first(), q.get(1), q.get(self.nx), q.get(self.nx + 1))
        {
            return [a, b, c, d];
        }
        let g = |i: usize, j: usize| {
            grid.get(j.min(self.ny - 1) * self.nx + i.min(self.nx - 1))
                .copied()
                .unwrap_or(zero)
        };
        [g(i, j), g(i + 1, j), g(i, j + 1), g(i + 1, j + 1)]
    }

    /// Ground height at (x, y); clamped at the grid's border.
    pub fn height(&self, x: f32, y: f32) -> f32 {
        self.height_slope(x, y).0
    }

    /// Height and its exact slope (d/dx, d/dy) on the triangle under (x, y).
    fn height_slope(&self, x: f32, y: f32) -> (f32, f32, f32) {
        let (i, j, fx, fy) = self.locate(x, y);
        let [h00, h10, h01, h11] = self.corners(&self.heights, i, j, 0.0);
        let k = 1.0 / self.cell;
        if fx >= fy {
            let (sx, sy) = (h10 - h00, h11 - h10);
            (h00 + fx * sx + fy * sy, sx * k, sy * k)
        } else {
            let (sx, sy) = (h11 - h01, h01 - h00);
            (h00 + fy * sy + fx * sx, sx * k, sy * k)
        }
    }

    /// Upward surface normal at (x, y): bilinear blend of the vertex gradients, so shading is
    /// smooth across the grid's triangles.
    pub fn normal(&self, x: f32, y: f32) -> Vec3 {
        let (i, j, fx, fy) = self.locate(x, y);
        let [g00, g10, g01, g11] = self.corners(&self.gradients, i, j, [0.0; 2]);
        let bl = |c: usize| {
            let a = g00[c] + (g10[c] - g00[c]) * fx;
            let b = g01[c] + (g11[c] - g01[c]) * fx;
            a + (b - a) * fy
        };
        Vec3::new(-bl(0), -bl(1), 1.0).normalize()
    }

    /// Distance along the ray to the ground, if it meets it within `max_t`.
    /// Newton's method on the piecewise-linear surface (exact slope per triangle), falling back
    /// to a fixed-point step where the ray runs nearly parallel to the slope; a few iterations.
    pub fn intersect(&self, o: Vec3, d: Vec3, max_t: f32) -> Option<f32> {
        if d.z >= -1e-4 {
            return None;
        }
        let mut t = (self.height(o.x, o.y) - o.z) / d.z;
        for _ in 0..8 {
            let p = o + d * t;
            let (h, sx, sy) = self.height_slope(p.x, p.y);
            let f = p.z - h;
            let df = d.z - (sx * d.x + sy * d.y);
            let next = if df < -1e-3 {
                t - f / df
            } else {
                (h - o.z) / d.z
            };
            let step = (next - t).abs();
            t = next;
            if step < 1e-5 * (1.0 + t.abs()) {
                break;
            }
        }
        (t > 0.0 && t <= max_t).then_some(t)
    }
}

/// A generated garden.
#[derive(Debug, Clone)]
pub struct Garden {
    /// The spec it was made from.
    pub spec: GardenSpec,
    /// The seed it was made from.
    pub seed: u64,
    /// Shrubs.
    pub plants: Vec<Plant>,
    /// Leaf clusters and weed blobs.
    pub blobs: Vec<Blob>,
    /// Trunks, branches and twigs.
    pub twigs: Vec<Twig>,
    /// The ground.
    pub terrain: Terrain,
    /// Soil base colour (linear RGB).
    pub soil_colour: [f32; 3],
    /// Seed for the soil texture.
    pub texture_seed: u32,
    /// Distance of the two tyre ruts from each corridor's centre line.
    pub rut_offset: f32,
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn jitter(c: [f32; 3], rng: &mut Rng, amount: f32) -> [f32; 3] {
    let g = 1.0 + rng.range(-amount, amount);
    [
        (c[0] * g * (1.0 + rng.range(-amount, amount) * 0.5)).max(0.0),
        (c[1] * g).max(0.0),
        (c[2] * g * (1.0 + rng.range(-amount, amount) * 0.5)).max(0.0),
    ]
}

impl Garden {
    /// Generates a garden; same spec and seed → the same garden, bit for bit.
    pub fn generate(spec: &GardenSpec, seed: u64) -> Result<Garden, SimError> {
        spec.validate()?;
        let mut rng = Rng::new(seed);
        let texture_seed = rng.next_u64() as u32;
        let soil_colour = {
            let base = [0.46, 0.39, 0.26];
            let yellow = [0.52, 0.43, 0.24];
            let grey = [0.42, 0.39, 0.32];
            let t = rng.f32();
            let c = if t < 0.5 {
                mix(base, yellow, t * 2.0)
            } else {
                mix(base, grey, (t - 0.5) * 2.0)
            };
            jitter(c, &mut rng, 0.12)
        };
        let mut g = Garden {
            spec: spec.clone(),
            seed,
            plants: Vec::new(),
            blobs: Vec::new(),
            twigs: Vec::new(),
            terrain: Terrain::new(0.0, 0.0, 1.0, 2, 2, vec![0.0; 4]),
            soil_colour,
            texture_seed,
            rut_offset: rng.range(0.4, 0.6),
        };
        g.terrain = g.make_terrain(&mut rng.fork(1));
        let mut prng = rng.fork(2);
        for row in 0..spec.rows {
            let n = (spec.row_length / spec.plant_spacing).floor() as usize + 1;
            for k in 0..n {
                let mut r = prng.fork((row * 100_003 + k) as u64);
                if r.chance(spec.gap_probability) {
                    continue;
                }
                let x = k as f32 * spec.plant_spacing + r.range(-0.12, 0.12) * spec.plant_spacing;
                let y = g.row_y(row, x) + r.range(-0.06, 0.06);
                g.add_plant(row, x, y, &mut r);
            }
        }
        g.add_weeds(&mut rng.fork(3));
        Ok(g)
    }

    /// Lateral offset of the reference curve at along-row position x.
    pub fn curve_y(&self, x: f32) -> f32 {
        match self.spec.curve {
            RowCurve::Straight => 0.0,
            RowCurve::Arc { radius } => {
                let r = radius.abs();
                let xx = x.clamp(-r * 0.999, r * 0.999);
                (r - (r * r - xx * xx).sqrt()) * radius.signum()
            }
            RowCurve::SCurve {
                amplitude,
                wavelength,
            } => amplitude * (std::f32::consts::TAU * x / wavelength).sin(),
        }
    }

    /// Lateral offset of row `row`'s centre line at x. Rows sit symmetric about the curve.
    pub fn row_y(&self, row: usize, x: f32) -> f32 {
        let k = row as f32 - (self.spec.rows as f32 - 1.0) * 0.5;
        self.curve_y(x) + k * self.lateral_spacing(x)
    }

    /// Row spacing measured along y at x: the spacing across the rows divided by the cosine of
    /// their heading, so that a curved corridor keeps its width (a plain y shift would narrow it
    /// by cos(heading): 33 % at 48 deg). Exact for straight rows; for curved rows the error is
    /// about spacing^2 x curvature / 2 (3 cm at 1.5 m from an arc of 40 m radius).
    fn lateral_spacing(&self, x: f32) -> f32 {
        match self.spec.curve {
            RowCurve::Straight => self.spec.row_spacing,
            _ => self.spec.row_spacing / self.heading(x).cos().max(0.2),
        }
    }

    /// Index of the left row of the camera's corridor (the middle corridor).
    pub fn corridor_left_row(&self) -> usize {
        self.spec.rows / 2
    }

    /// Where the camera's corridor ends: the along-row position of its last plant on either
    /// side, no further than the planted length (the planted length if it has none). Missing
    /// end plants (`gap_probability`) end the row early, and a robot that stops by the last
    /// plant there has finished it.
    pub fn corridor_end(&self) -> f32 {
        let l = self.corridor_left_row();
        self.plants
            .iter()
            .filter(|p| p.row == l || p.row + 1 == l)
            .map(|p| p.base.x)
            .reduce(f32::max)
            .map_or(self.spec.row_length, |x| x.min(self.spec.row_length))
    }

    /// The true centre of the camera's corridor at along-row position x (world point on the ground).
    pub fn corridor_centre(&self, x: f32) -> Vec3 {
        let l = self.corridor_left_row();
        let y = 0.5 * (self.row_y(l, x) + self.row_y(l - 1, x));
        Vec3::new(x, y, self.terrain.height(x, y))
    }

    /// Heading of the rows (radians about Z) at x.
    pub fn heading(&self, x: f32) -> f32 {
        let e = 0.05;
        (self.curve_y(x + e) - self.curve_y(x - e)).atan2(2.0 * e)
    }

    /// Signed lateral distance from (x, y) to the nearest row centre line, and that row.
    pub fn nearest_row(&self, x: f32, y: f32) -> (f32, usize) {
        // row_y with the curve evaluated once (it is the same for both rows).
        let cy = self.curve_y(x);
        let spacing = self.lateral_spacing(x);
        let row_y = |row: usize| {
            let k = row as f32 - (self.spec.rows as f32 - 1.0) * 0.5;
            cy + k * spacing
        };
        let rel = y - row_y(0);
        let k = crate::noise::round(rel / spacing).clamp(0.0, (self.spec.rows - 1) as f32);
        let row = k as usize;
        (y - row_y(row), row)
    }

    fn make_terrain(&self, rng: &mut Rng) -> Terrain {
        let cell = 0.1;
        let width = self.spec.rows as f32 * self.spec.row_spacing + 8.0;
        let (x0, x1) = (-6.0, self.spec.row_length + 30.0);
        let (ylo, yhi) = self.curve_range();
        let y0 = ylo - width * 0.5;
        let nx = ((x1 - x0) / cell) as usize + 1;
        let ny = ((yhi - ylo + width) / cell) as usize + 1;
        let seed = rng.next_u64() as u32;
        let rough = self.spec.ground_roughness;
        let rut_off = self.rut_offset;
        let rut_depth = rng.range(0.01, 0.035);
        let ridge = rng.range(0.0, 0.08);
        let mut heights = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let x = x0 + i as f32 * cell;
                let y = y0 + j as f32 * cell;
                let mut h = (fbm2(x * 0.25, y * 0.25, 3, seed) - 0.5) * 2.0 * rough
                    + (fbm2(x * 2.5, y * 2.5, 2, seed ^ 0x55) - 0.5) * rough * 0.5;
                // Rows sit on a low ridge; tyre ruts run along every corridor.
                let (dy, _) = self.nearest_row(x, y);
                let half = self.spec.row_spacing * 0.5;
                h += ridge * (1.0 - (dy.abs() / half).min(1.0)).powi(2);
                // Distance from the corridor centre; ruts sit symmetric about it.
                let c = half - dy.abs();
                let w = ((c - rut_off).abs() / 0.13).min(1.0);
                h -= rut_depth * (1.0 - w * w);
                heights.push(h);
            }
        }
        Terrain::new(x0, y0, cell, nx, ny, heights)
    }

    fn curve_range(&self) -> (f32, f32) {
        let mut lo = f32::MAX;
        let mut hi = f32::MIN;
        let mut x = -6.0;
        while x <= self.spec.row_length + 30.0 {
            let y = self.curve_y(x);
            lo = lo.min(y);
            hi = hi.max(y);
            x += 0.5;
        }
        (lo, hi)
    }

    fn leaf_colour(&self, rng: &mut Rng) -> [f32; 3] {
        let stage = match self.spec.growth {
            Growth::Mixed => match rng.below(3) {
                0 => Growth::Green,
                1 => Growth::LightGreen,
                _ => Growth::YellowGreen,
            },
            s => s,
        };
        let c = match stage {
            Growth::Green => [0.075, 0.17, 0.045],
            Growth::LightGreen => [0.13, 0.25, 0.06],
            _ => [0.21, 0.26, 0.05],
        };
        jitter(c, rng, 0.12)
    }

    fn add_plant(&mut self, row: usize, x: f32, y: f32, r: &mut Rng) {
        let spec = &self.spec;
        let plant_spacing = spec.plant_spacing;
        let height = r.range(spec.canopy_height.0, spec.canopy_height.1);
        let radius = r.range(spec.canopy_radius.0, spec.canopy_radius.1);
        let base = Vec3::new(x, y, self.terrain.height(x, y));
        let winter = spec.season == Season::Winter;
        let leaf_colour = self.leaf_colour(r);
        let plant = self.plants.len();
        self.plants.push(Plant {
            base,
            height,
            radius,
            leaf_colour,
            row,
        });
        let bark = if winter {
            // Grey-brown, close to the soil: the paper's unsolved case.
            let s = self.soil_colour;
            jitter([s[0] * 0.85 + 0.02, s[1] * 0.8, s[2] * 0.78], r, 0.1)
        } else {
            jitter([0.16, 0.12, 0.08], r, 0.1)
        };
        let trunk_top = base
            + Vec3::new(
                r.range(-0.05, 0.05),
                r.range(-0.05, 0.05),
                height * r.range(0.18, 0.28),
            );
        self.twigs.push(Twig {
            a: base - Vec3::new(0.0, 0.0, 0.05),
            b: trunk_top,
            radius: r.range(0.025, 0.045),
            colour: bark,
        });
        // Side toward this plant's corridor neighbours: drooping branches reach into the corridor.
        let n_branches = 11 + r.below(6) as usize;
        let bare = r.chance(spec.bare_patch_probability).then(|| {
            let a = r.range(0.0, std::f32::consts::TAU);
            let c = base
                + Vec3::new(
                    a.cos() * radius * 0.6,
                    a.sin() * radius * 0.8,
                    height * r.range(0.35, 0.7),
                );
            (c, r.range(0.2, 0.4))
        });
        let gap = r.range(0.3, 0.45);
        for b in 0..n_branches {
            let az = (b as f32 + r.range(-0.4, 0.4)) / n_branches as f32 * std::f32::consts::TAU;
            let dir = Vec3::new(az.cos() * 1.1, az.sin(), 0.0);
            // Goji shoots arch up and hang down like an umbrella; some reach far into the corridor.
            let long = r.chance(0.25);
            let reach = radius * r.range(0.8, 1.0) * if long { 1.15 } else { 1.0 };
            let peak = height * r.range(0.75, 1.0);
            let tip_z = height
                * if long {
                    r.range(0.02, 0.12)
                } else {
                    r.range(0.04, 0.3)
                };
            let p0 = trunk_top + Vec3::new(0.0, 0.0, r.range(-0.05, 0.1));
            let p1 = base + dir * (reach * 0.4) + Vec3::new(0.0, 0.0, peak * 1.15);
            let p2 = base + dir * reach + Vec3::new(r.range(-0.1, 0.1), r.range(-0.1, 0.1), tip_z);
            let bez =
                |t: f32| p0 * ((1.0 - t) * (1.0 - t)) + p1 * (2.0 * t * (1.0 - t)) + p2 * (t * t);
            // Winter shoots are what the eye sees, so they bend more smoothly (more segments),
            // are thin (a goji shoot is well under a centimetre), and vary in tone.
            let segs = if winter { 8 } else { 6 };
            for s in 0..segs {
                let (t0, t1) = (s as f32 / segs as f32, (s + 1) as f32 / segs as f32);
                let rad = if winter { 0.0095 } else { 0.009 } * (1.0 - t0 * 0.6);
                let colour = if winter { jitter(bark, r, 0.08) } else { bark };
                self.twigs.push(Twig {
                    a: bez(t0),
                    b: bez(t1),
                    radius: rad,
                    colour,
                });
                if winter && s >= 1 {
                    // Side twigs: the leafless shrub is a tangle of thin shoots hanging down.
                    for _ in 0..2 {
                        let a = bez(r.range(t0, t1));
                        let len = r.range(0.1, 0.32);
                        let d =
                            Vec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.4, 0.2))
                                .normalize();
                        self.twigs.push(Twig {
                            a,
                            b: a + d * len,
                            radius: r.range(0.0025, 0.005),
                            colour: jitter(colour, r, 0.06),
                        });
                    }
                }
            }
            if winter {
                continue;
            }
            // Leaf clusters along the shoot, hanging slightly below it.
            let mut t = r.range(0.05, 0.15);
            while t < 1.0 {
                let p = bez(t)
                    + Vec3::new(
                        r.range(-0.07, 0.07),
                        r.range(-0.07, 0.07),
                        r.range(-0.12, 0.03),
                    );
                let rad = r.range(0.04, 0.08) * (1.0 - 0.3 * t);
                self.push_leaf(plant, p, rad, gap, bare, r);
                t += r.range(0.035, 0.06);
            }
        }
        if !winter {
            // The hanging skirt of shoot tips that closes the umbrella toward the ground.
            // A dense, dark core: what the eye sees through the outer leaves.
            let core_r = (radius * 0.62).min(height * 0.4);
            let core = base + Vec3::new(0.0, 0.0, core_r + height * 0.08);
            self.blobs.push(Blob {
                centre: core,
                radius: core_r,
                colour: leaf_colour.map(|c| c * 0.7),
                gap: 0.12,
                plant,
            });
            // Low, wide lobes: the shoots that hang almost to the ground.
            for k in [-1.0f32, 0.0, 1.0] {
                let lobe_r = radius * r.range(0.5, 0.62);
                let c = base
                    + Vec3::new(
                        k * plant_spacing * 0.3,
                        r.range(-0.08, 0.08),
                        lobe_r * r.range(0.55, 0.8),
                    );
                self.blobs.push(Blob {
                    centre: c,
                    radius: lobe_r,
                    colour: leaf_colour.map(|c| c * 0.8),
                    gap: 0.2,
                    plant,
                });
            }
            // The outer skirt: shoot tips hang to the ground at the crown's edge, so from
            // below the canopy the plant column meets the soil at the canopy's footprint.
            for side in [-1.0f32, 1.0] {
                for k in [-1.0f32, 0.0, 1.0] {
                    let lr = radius * r.range(0.36, 0.44);
                    let c = base
                        + Vec3::new(
                            k * plant_spacing * 0.33 + r.range(-0.05, 0.05),
                            side * (radius - lr) * r.range(0.95, 1.0),
                            lr * r.range(0.05, 0.25),
                        );
                    self.blobs.push(Blob {
                        centre: c,
                        radius: lr,
                        colour: leaf_colour.map(|c| c * 0.85),
                        gap: 0.2,
                        plant,
                    });
                }
            }
            let n_skirt = 70 + r.below(30) as usize;
            for _ in 0..n_skirt {
                let a = r.range(0.0, std::f32::consts::TAU);
                let z = height * r.range(0.03, 0.55);
                let rr = radius * r.range(0.7, 0.98) * (0.85 + 0.3 * z / height);
                let p = base + Vec3::new(a.cos() * rr, a.sin() * rr, z);
                let rad = r.range(0.06, 0.11);
                self.push_leaf(plant, p, rad, gap, bare, r);
            }
            // Fill the crown so it reads as a dense, irregular mass with gaps.
            let n_fill = 30 + r.below(20) as usize;
            for _ in 0..n_fill {
                let a = r.range(0.0, std::f32::consts::TAU);
                let rr = radius * r.f32().sqrt() * 0.9;
                let z = height * r.range(0.2, 0.95);
                let shrink = 1.0 - ((z / height - 0.55).abs() * 1.1).min(0.55);
                let p = base + Vec3::new(a.cos() * rr * shrink, a.sin() * rr * shrink * 1.1, z);
                let rad = r.range(0.06, 0.12);
                self.push_leaf(plant, p, rad, gap, bare, r);
            }
        }
    }

    fn push_leaf(
        &mut self,
        plant: usize,
        p: Vec3,
        rad: f32,
        gap: f32,
        bare: Option<(Vec3, f32)>,
        r: &mut Rng,
    ) {
        if let Some((c, br)) = bare
            && (p - c).length() < br
        {
            return;
        }
        let base = self
            .plants
            .get(plant)
            .map_or([0.1, 0.2, 0.05], |pl| pl.leaf_colour);
        let colour = jitter(base, r, 0.15);
        self.blobs.push(Blob {
            centre: p,
            radius: rad,
            colour,
            gap,
            plant,
        });
    }

    fn add_weeds(&mut self, rng: &mut Rng) {
        let spec = self.spec.clone();
        let area = spec.row_length * spec.row_spacing * (spec.rows - 1) as f32;
        let n = (area * spec.weed_density) as usize;
        for _ in 0..n {
            let x = rng.range(-2.0, spec.row_length + 2.0);
            let k = rng.below((spec.rows - 1) as u64) as usize;
            let y = 0.5 * (self.row_y(k, x) + self.row_y(k + 1, x))
                + rng.range(-0.5, 0.5) * spec.row_spacing;
            let (dy, _) = self.nearest_row(x, y);
            if dy.abs() < spec.canopy_radius.0 * 0.5 {
                continue;
            }
            let mut green = jitter(
                [
                    rng.range(0.06, 0.14),
                    rng.range(0.16, 0.26),
                    rng.range(0.03, 0.07),
                ],
                rng,
                0.15,
            );
            if spec.season == Season::Winter {
                // Winter weeds are dry: straw and brown, a little green left in some.
                green = mix(green, [0.28, 0.22, 0.13], 0.9);
            }
            let size = rng.range(0.02, 0.06);
            let blobs = 2 + rng.below(5) as usize;
            for _ in 0..blobs {
                let px = x + rng.range(-1.0, 1.0) * size * 1.5;
                let py = y + rng.range(-1.0, 1.0) * size * 1.5;
                let r = size * rng.range(0.35, 0.7);
                let z = self.terrain.height(px, py) + r * rng.range(0.0, 0.6);
                self.blobs.push(Blob {
                    centre: Vec3::new(px, py, z),
                    radius: r,
                    colour: jitter(green, rng, 0.1),
                    gap: 0.4,
                    plant: usize::MAX,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_garden() {
        let s = GardenSpec::default();
        let a = Garden::generate(&s, 5).unwrap();
        let b = Garden::generate(&s, 5).unwrap();
        assert_eq!(a.blobs.len(), b.blobs.len());
        assert_eq!(a.blobs[100].centre, b.blobs[100].centre);
        let c = Garden::generate(&s, 6).unwrap();
        assert_ne!(a.blobs[100].centre, c.blobs[100].centre);
    }

    #[test]
    fn bad_specs_are_rejected_with_the_field_named() {
        let cases: Vec<(GardenSpec, &str)> = vec![
            (
                GardenSpec {
                    rows: 0,
                    ..GardenSpec::default()
                },
                "rows",
            ),
            (
                GardenSpec {
                    row_spacing: -3.0,
                    ..GardenSpec::default()
                },
                "row_spacing",
            ),
            (
                GardenSpec {
                    plant_spacing: f32::NAN,
                    ..GardenSpec::default()
                },
                "plant_spacing",
            ),
            (
                GardenSpec {
                    row_length: 1e9,
                    ..GardenSpec::default()
                },
                "row_length",
            ),
            (
                GardenSpec {
                    canopy_radius: (0.6, 1.9),
                    ..GardenSpec::default()
                },
                "canopy_radius.max",
            ),
            (
                GardenSpec {
                    curve: RowCurve::Arc { radius: 3.0 },
                    ..GardenSpec::default()
                },
                "curve.radius",
            ),
            (
                GardenSpec {
                    curve: RowCurve::SCurve {
                        amplitude: 5.0,
                        wavelength: 10.0,
                    },
                    ..GardenSpec::default()
                },
                "curve",
            ),
        ];
        for (spec, field) in cases {
            match Garden::generate(&spec, 1) {
                Err(SimError::InvalidSpec { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: expected InvalidSpec, got {other:?}"),
            }
        }
    }

    #[test]
    fn the_corridor_ends_at_its_last_plant() {
        let mut g = Garden::generate(&GardenSpec::default(), 5).unwrap();
        let length = g.spec.row_length;
        let end = g.corridor_end();
        assert!(end <= length && end > length - 0.5, "{end} of {length}");
        // Other rows' plants do not count; the corridor's own last metre gone ends it sooner.
        let l = g.corridor_left_row();
        g.plants
            .retain(|p| !((p.row == l || p.row + 1 == l) && p.base.x > length - 1.5));
        let cut = g.corridor_end();
        assert!(cut <= length - 1.5 && cut > length - 3.0, "{cut}");
        assert!(g.plants.iter().any(|p| p.base.x > length - 1.5));
        g.plants.clear();
        assert_eq!(g.corridor_end(), length);
    }

    #[test]
    fn corridor_centre_is_between_the_middle_rows() {
        let g = Garden::generate(
            &GardenSpec {
                curve: RowCurve::Arc { radius: 60.0 },
                ..GardenSpec::default()
            },
            2,
        )
        .unwrap();
        for x in [0.0f32, 5.0, 12.0] {
            let c = g.corridor_centre(x);
            let l = g.row_y(g.corridor_left_row(), x);
            let r = g.row_y(g.corridor_left_row() - 1, x);
            assert!((c.y - 0.5 * (l + r)).abs() < 1e-5);
            assert!(l > c.y && r < c.y);
        }
    }

    #[test]
    fn curved_corridors_keep_their_width() {
        // The shortest distance from a point of one row to the next row's curve (dense
        // sampling) is the row spacing, also where the rows run at 40+ degrees.
        for curve in [
            RowCurve::Arc { radius: 40.0 },
            RowCurve::SCurve {
                amplitude: 1.5,
                wavelength: 30.0,
            },
        ] {
            let spec = GardenSpec {
                curve,
                row_length: 28.0,
                ..GardenSpec::default()
            };
            let g = Garden::generate(&spec, 4).unwrap();
            let (l, r) = (g.corridor_left_row(), g.corridor_left_row() - 1);
            for x in [2.0f32, 10.0, 20.0, 27.0] {
                let y = g.row_y(l, x);
                let d = (0..=20_000)
                    .map(|i| x - 5.0 + i as f32 * 0.0005)
                    .map(|u| ((u - x).powi(2) + (g.row_y(r, u) - y).powi(2)).sqrt())
                    .fold(f32::MAX, f32::min);
                assert!(
                    (d - spec.row_spacing).abs() < 0.05,
                    "{curve:?} at x = {x}: corridor {d} m across, spacing {}",
                    spec.row_spacing
                );
            }
        }
    }

    #[test]
    fn terrain_intersection_lands_on_the_surface() {
        let g = Garden::generate(
            &GardenSpec {
                ground_roughness: 0.08,
                ..GardenSpec::default()
            },
            3,
        )
        .unwrap();
        let o = Vec3::new(2.0, 0.1, 0.6);
        for k in 0..20 {
            let d = Vec3::new(1.0, 0.05 * k as f32 - 0.5, -0.2 - 0.05 * k as f32).normalize();
            let t = g.terrain.intersect(o, d, 100.0).unwrap();
            let p = o + d * t;
            assert!((p.z - g.terrain.height(p.x, p.y)).abs() < 5e-3, "{k}");
        }
    }
}
