//! The synthetic camera: one ray per pixel through the Rapier query pipeline, shaded by material,
//! procedural world-space texture, sun and sky, cast shadows, then sensor effects.
//!
//! Cost control (the query pipeline does ~2.5 M rays/s on one core here):
//! - the ground is intersected analytically on the terrain grid, so each primary ray through the
//!   pipeline is limited to the ground distance and excludes the ground collider;
//! - shadows come from a lazily filled shadow map in the sun's frame: a texel's occluder depth is
//!   one ray through the pipeline (with the same leaf-gap see-through as primary rays), computed
//!   the first time a pixel needs it, so near ground shares texels and far ground costs little;
//! - every texture is a pure function of world position, so the multi-threaded path (bands of
//!   rows, each with its own shadow cache) gives the same bytes as the single-threaded one.

use crate::camera::{Camera, Vec3};
use crate::error::SimError;
use crate::garden::{Garden, Material};
use crate::lighting::{Category, Lighting};
use crate::noise::{Fbm2Cache, Seed, Value2Cache, floor_i, hash3_s, value3_s, value3x3_s};
use crate::world::{Hit, World};
use std::path::Path;

/// Camera motion during the exposure, for motion blur.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Linear velocity of the camera (m/s, world).
    pub velocity: Vec3,
    /// Yaw rate (rad/s).
    pub yaw_rate: f32,
    /// Exposure time (s).
    pub exposure_s: f32,
}

/// Render settings that are not part of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Worker threads: 1 = single-threaded (default); results are identical for any count.
    pub threads: usize,
    /// Standard deviation of sensor noise in 8-bit levels.
    pub sensor_noise: f32,
    /// Vignetting strength (0 = none; 0.25 darkens the corners by about a quarter).
    pub vignette: f32,
    /// Motion blur from camera motion (None = sharp).
    pub motion: Option<Motion>,
    /// JPEG round trip at this quality (None = lossless).
    pub jpeg_quality: Option<u8>,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
    /// Farthest distance rendered (beyond: sky).
    pub max_distance: f32,
    /// Shadow map texel size near the camera (m).
    pub shadow_texel: f32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            threads: 1,
            sensor_noise: 2.5,
            vignette: 0.22,
            motion: None,
            jpeg_quality: None,
            noise_seed: 0,
            max_distance: 60.0,
            shadow_texel: 0.025,
        }
    }
}

impl RenderOptions {
    /// Rejects nonsense settings.
    pub fn validate(&self) -> Result<(), SimError> {
        use crate::error::check_range;
        if self.threads == 0 || self.threads > 256 {
            return Err(SimError::spec(
                "threads",
                format!("must be in [1, 256], got {}", self.threads),
            ));
        }
        check_range("sensor_noise", self.sensor_noise, 0.0, 64.0)?;
        check_range("vignette", self.vignette, 0.0, 1.0)?;
        check_range("max_distance", self.max_distance, 1.0, 1000.0)?;
        check_range("shadow_texel", self.shadow_texel, 0.005, 1.0)?;
        if let Some(q) = self.jpeg_quality
            && !(1..=100).contains(&q)
        {
            return Err(SimError::spec(
                "jpeg_quality",
                format!("must be in [1, 100], got {q}"),
            ));
        }
        if let Some(m) = self.motion {
            check_range("motion.exposure_s", m.exposure_s, 0.0, 1.0)?;
            check_range("motion.yaw_rate", m.yaw_rate, -10.0, 10.0)?;
            for v in [m.velocity.x, m.velocity.y, m.velocity.z] {
                check_range("motion.velocity", v, -50.0, 50.0)?;
            }
        }
        Ok(())
    }
}

/// A rendered frame with its ground truth.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGB888, row-major.
    pub rgb: Vec<u8>,
    /// Plant mask: 255 where the pixel sees a plant or weed collider (after leaf gaps), else 0.
    pub mask: Vec<u8>,
    /// Distance along each pixel's ray to what it sees (f32::INFINITY for sky).
    pub depth: Vec<f32>,
}

impl Frame {
    /// Fraction of pixels that see a plant.
    pub fn plant_fraction(&self) -> f32 {
        let n = self.mask.iter().filter(|&&m| m != 0).count();
        n as f32 / self.mask.len().max(1) as f32
    }

    /// The plant mask as the detector's bit-packed mask.
    pub fn to_mask(&self) -> Result<goji_core::Mask, SimError> {
        let g = goji_core::Geometry::new(self.width, self.height)
            .map_err(|e| SimError::spec("geometry", format!("{e:?}")))?;
        let mut m = goji_core::Mask::new(g);
        for y in 0..self.height {
            for x in 0..self.width {
                if self.mask.get(y * self.width + x).is_some_and(|&v| v != 0) {
                    m.set(x, y, true);
                }
            }
        }
        Ok(m)
    }

    /// PNG bytes of the RGB image.
    pub fn png_bytes(&self) -> Result<Vec<u8>, SimError> {
        encode_png(
            &self.rgb,
            self.width,
            self.height,
            image::ExtendedColorType::Rgb8,
        )
    }

    /// PNG bytes of the mask (8-bit grey).
    pub fn mask_png_bytes(&self) -> Result<Vec<u8>, SimError> {
        encode_png(
            &self.mask,
            self.width,
            self.height,
            image::ExtendedColorType::L8,
        )
    }

    /// Writes the RGB image as PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), SimError> {
        let bytes = self.png_bytes().map_err(|e| match e {
            SimError::Image { message, .. } => SimError::Image {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })?;
        write_file(path, &bytes)
    }
}

/// Atomic (temporary file + rename): an interrupted export never leaves a half-written image or
/// JSON file in place of a good one.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    crate::tools::write_atomic_io(path, bytes).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

pub(crate) fn encode_png(
    data: &[u8],
    w: usize,
    h: usize,
    ty: image::ExtendedColorType,
) -> Result<Vec<u8>, SimError> {
    use image::ImageEncoder;
    // The encoder panics on a buffer of the wrong length; a frame with public fields can have one.
    let needed = (w as u64 * h as u64)
        .saturating_mul(u64::from(ty.bits_per_pixel()))
        .div_ceil(8);
    if data.len() as u64 != needed || u32::try_from(w).is_err() || u32::try_from(h).is_err() {
        return Err(SimError::Image {
            path: Default::default(),
            message: format!(
                "{w}x{h} image needs {needed} bytes of pixels, got {}",
                data.len()
            ),
        });
    }
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(data, w as u32, h as u32, ty)
        .map_err(|e| SimError::Image {
            path: Default::default(),
            message: e.to_string(),
        })?;
    Ok(out)
}

fn jpeg_round_trip(rgb: &[u8], w: usize, h: usize, q: u8) -> Result<Vec<u8>, SimError> {
    let err = |e: image::ImageError| SimError::Image {
        path: Default::default(),
        message: e.to_string(),
    };
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, q)
        .encode(rgb, w as u32, h as u32, image::ExtendedColorType::Rgb8)
        .map_err(err)?;
    let img = image::load_from_memory_with_format(&buf, image::ImageFormat::Jpeg).map_err(err)?;
    Ok(img.to_rgb8().into_raw())
}

/// Lazily filled orthographic shadow map in the sun's frame.
struct ShadowMap {
    sun: Vec3,
    su: Vec3,
    sv: Vec3,
    /// Origin of the map plane (above all geometry).
    q: Vec3,
    texel: f32,
    a0: f32,
    b0: f32,
    nx: usize,
    ny: usize,
    /// `(nx - 1) as f32` and `(ny - 1) as f32`, the map's far edges in texels.
    a_end: f32,
    b_end: f32,
    /// Occluder depth from the plane along -sun; NaN = not computed yet, INFINITY = open sky.
    depth: Vec<f32>,
}

const SHADOW_BIAS: f32 = 0.05;

/// Side of the shadow-map blocks filled together (parallel rays, one BVH traversal).
const SHADOW_BLOCK: usize = 4;

/// Side of the pixel tiles whose rays share one BVH traversal.
const TILE: usize = 8;

impl ShadowMap {
    fn new(sun: Vec3, camera: &Camera, texel: f32) -> ShadowMap {
        let helper = if sun.z.abs() < 0.9 {
            Vec3::new(0.0, 0.0, 1.0)
        } else {
            Vec3::new(1.0, 0.0, 0.0)
        };
        let su = sun.cross(helper).normalize();
        let sv = sun.cross(su).normalize();
        let p = camera.pose.position;
        let base = Vec3::new(p.x, p.y, 0.0);
        let s0 = 4.0 / sun.z.max(0.05);
        let q = base + sun * s0;
        // The region the camera can see: ahead up to 25 m, ±6 m sideways, up to canopy height.
        let (f, _, _) = camera.pose.axes();
        let fwd = Vec3::new(f.x, f.y, 0.0).normalize();
        let left = Vec3::new(-fwd.y, fwd.x, 0.0);
        let (mut amin, mut amax, mut bmin, mut bmax) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for df in [-1.0f32, 25.0] {
            for dl in [-6.0f32, 6.0] {
                for z in [-0.2f32, 2.4] {
                    let c = base + fwd * df + left * dl + Vec3::new(0.0, 0.0, z) - q;
                    let (a, b) = (c.dot(su), c.dot(sv));
                    amin = amin.min(a);
                    amax = amax.max(a);
                    bmin = bmin.min(b);
                    bmax = bmax.max(b);
                }
            }
        }
        let mut texel = texel;
        while ((amax - amin) / texel) * ((bmax - bmin) / texel) > 4.0e6 {
            texel *= 1.5;
        }
        let nx = ((amax - amin) / texel).ceil() as usize + 1;
        let ny = ((bmax - bmin) / texel).ceil() as usize + 1;
        ShadowMap {
            sun,
            su,
            sv,
            q,
            texel,
            a0: amin,
            b0: bmin,
            nx,
            ny,
            a_end: (nx - 1) as f32,
            b_end: (ny - 1) as f32,
            depth: vec![f32::NAN; nx * ny],
        }
    }

    fn origin(&self, i: usize, j: usize) -> Vec3 {
        let a = self.a0 + (i as f32 + 0.5) * self.texel;
        let b = self.b0 + (j as f32 + 0.5) * self.texel;
        self.q + self.su * a + self.sv * b
    }

    /// Occluder depth of texel (i, j), traced the first time it is asked for.
    #[inline]
    fn occluder(&mut self, world: &World, i: usize, j: usize) -> f32 {
        let k = j * self.nx + i;
        match self.depth.get(k) {
            None => f32::INFINITY,
            Some(&d) if !d.is_nan() => d,
            Some(_) => self.fill(world, i, j),
        }
    }

    #[inline(never)]
    fn fill(&mut self, world: &World, i: usize, j: usize) -> f32 {
        let k = j * self.nx + i;
        // Fill the whole block around the texel with one traversal for its parallel rays.
        let (i0, j0) = (
            i / SHADOW_BLOCK * SHADOW_BLOCK,
            j / SHADOW_BLOCK * SHADOW_BLOCK,
        );
        let (i1, j1) = (
            (i0 + SHADOW_BLOCK).min(self.nx),
            (j0 + SHADOW_BLOCK).min(self.ny),
        );
        let max_t = |o: Vec3| (o.z + 0.3) / self.sun.z.max(0.05);
        let mut rays = Vec::with_capacity(SHADOW_BLOCK * SHADOW_BLOCK);
        for jj in j0..j1 {
            for ii in i0..i1 {
                let o = self.origin(ii, jj);
                rays.push((o, max_t(o)));
            }
        }
        let corners = [
            self.origin(i0, j0),
            self.origin(i1 - 1, j0),
            self.origin(i1 - 1, j1 - 1),
            self.origin(i0, j1 - 1),
        ];
        let mut hits = Vec::with_capacity(rays.len());
        world.trace_parallel(-self.sun, corners, &rays, &mut hits);
        let mut n = 0;
        for jj in j0..j1 {
            for ii in i0..i1 {
                let t = hits
                    .get(n)
                    .copied()
                    .flatten()
                    .map_or(f32::INFINITY, |h| h.t);
                if let Some(slot) = self.depth.get_mut(jj * self.nx + ii) {
                    *slot = t;
                }
                n += 1;
            }
        }
        self.depth.get(k).copied().unwrap_or(f32::INFINITY)
    }

    /// Fraction of sun reaching p, in [0, 1], with 2×2 bilinear percentage-closer filtering.
    fn light(&mut self, world: &World, p: Vec3) -> f32 {
        let rel = p - self.q;
        let a = (rel.dot(self.su) - self.a0) / self.texel - 0.5;
        let b = (rel.dot(self.sv) - self.b0) / self.texel - 0.5;
        if a < 0.0 || b < 0.0 || a >= self.a_end || b >= self.b_end {
            return 1.0;
        }
        let depth_p = -rel.dot(self.sun);
        // The map is a few thousand texels a side at most (see `new`), so a and b (or NaN, which
        // converts to 0 either way) fit i32: the same indices as `as usize`, in one instruction.
        let (i, j) = (a as i32, b as i32);
        let (fa, fb) = (a - i as f32, b - j as f32);
        let (i, j) = (i as usize, j as usize);
        let mut lit = |ii: usize, jj: usize| -> f32 {
            if self.occluder(world, ii, jj) < depth_p - SHADOW_BIAS {
                0.0
            } else {
                1.0
            }
        };
        let l00 = lit(i, j);
        let l10 = lit(i + 1, j);
        let l01 = lit(i, j + 1);
        let l11 = lit(i + 1, j + 1);
        (l00 * (1.0 - fa) + l10 * fa) * (1.0 - fb) + (l01 * (1.0 - fa) + l11 * fa) * fb
    }
}

/// The filmic tone curve with gamma, `255 · (1 − e^(−1.7·lin))^(1/2.2)`, as a table over
/// √(lin / LIN_MAX) with linear interpolation (the curve is steep near black, so the table is
/// denser there); within a few hundredths of a level of the formula, at a fraction of its cost.
struct ToneCurve {
    table: Vec<f32>,
}

const TONE_STEPS: usize = 1024;
/// Beyond this linear value the curve is within 0.3 levels of white; it is clamped there.
const LIN_MAX: f32 = 4.0;

impl ToneCurve {
    fn exact(lin: f32) -> f32 {
        (1.0 - (-1.7 * lin).exp()).powf(1.0 / 2.2) * 255.0
    }

    fn new() -> ToneCurve {
        let table = (0..=TONE_STEPS + 1)
            .map(|k| {
                let u = (k.min(TONE_STEPS)) as f32 / TONE_STEPS as f32;
                Self::exact(u * u * LIN_MAX)
            })
            .collect();
        ToneCurve { table }
    }

    fn map(&self, lin: f32) -> f32 {
        let u = (lin.clamp(0.0, LIN_MAX) / LIN_MAX).sqrt() * TONE_STEPS as f32;
        let i = (u as usize).min(TONE_STEPS);
        let f = u - i as f32;
        let a = self.table.get(i).copied().unwrap_or(255.0);
        let b = self.table.get(i + 1).copied().unwrap_or(a);
        a + (b - a) * f
    }
}

/// Coarse-to-fine texel ratio of the two shadow cascades.
const CASCADE: f32 = 3.0;

/// Two shadow maps: the fine one where a pixel is smaller than a coarse texel, the coarse one
/// farther away, where fine texels would only alias (and each pixel would need its own rays).
struct Shadows {
    fine: ShadowMap,
    coarse: ShadowMap,
}

impl Shadows {
    /// Sun fraction at `p`, seen by a pixel of `footprint` metres there.
    fn light(&mut self, world: &World, p: Vec3, footprint: f32) -> f32 {
        if footprint < self.coarse.texel * 0.5 {
            self.fine.light(world, p)
        } else {
            self.coarse.light(world, p)
        }
    }
}

/// Renders frames of one world under one lighting.
#[derive(Debug)]
pub struct Renderer<'w> {
    /// The scene.
    pub world: &'w World,
    /// Sun and sky.
    pub lighting: Lighting,
}

fn mul(c: [f32; 3], s: f32) -> [f32; 3] {
    [c[0] * s, c[1] * s, c[2] * s]
}
fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn modulate(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}
fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    add(mul(a, 1.0 - t), mul(b, t))
}
fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A camera with its axes and focal length worked out once per frame: the same arithmetic as
/// [`Camera::unproject`] and [`Camera::project`] (so the same rays, bit for bit), without their
/// sine, cosine and tangent on every call.
struct View {
    position: Vec3,
    f: Vec3,
    r: Vec3,
    d: Vec3,
    k: f32,
    cx: f32,
    cy: f32,
}

impl View {
    fn new(camera: &Camera) -> View {
        let (f, r, d) = camera.pose.axes();
        View {
            position: camera.pose.position,
            f,
            r,
            d,
            k: camera.intrinsics.focal(),
            cx: camera.intrinsics.width as f32 * 0.5,
            cy: camera.intrinsics.height as f32 * 0.5,
        }
    }

    /// [`Camera::pixel_ray`].
    #[inline]
    fn pixel_ray(&self, px: usize, py: usize) -> Vec3 {
        let (u, v) = (px as f32 + 0.5, py as f32 + 0.5);
        let x = (u - self.cx) / self.k;
        let y = (v - self.cy) / self.k;
        (self.f + self.r * x + self.d * y).normalize()
    }

    /// [`Camera::project`].
    #[inline]
    fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let rel = p - self.position;
        let z = rel.dot(self.f);
        if z <= 1e-6 {
            return None;
        }
        let u = self.cx + self.k * rel.dot(self.r) / z;
        let v = self.cy + self.k * rel.dot(self.d) / z;
        Some((u, v))
    }
}

/// The soil texture's noise with the last lattice cell of each layer kept (neighbouring pixels
/// share cells), and the stone and grain seeds mixed once: same values as uncached noise.
struct GroundNoise {
    patches: Fbm2Cache,
    clod_a: Value2Cache,
    clod_b: Value2Cache,
    grain: Value2Cache,
    litter: Value2Cache,
    stones: Seed,
}

impl GroundNoise {
    fn new(seed: u32) -> GroundNoise {
        GroundNoise {
            patches: Fbm2Cache::new(3, seed),
            clod_a: Value2Cache::new(seed ^ 0xC10D),
            clod_b: Value2Cache::new(seed ^ 0xC10E),
            grain: Value2Cache::new(seed ^ 0x6A11),
            litter: Value2Cache::new(seed ^ 0x1177),
            stones: Seed::new(seed),
        }
    }

    /// Clod-scale soil noise: two value-noise layers on rotated grids, so no lattice shows.
    /// Returns the value and its gradient per metre (for the bump).
    fn clod(&mut self, x: f32, y: f32) -> (f32, f32, f32) {
        let (a, ax, ay) = self.clod_a.grad(x * 22.0, y * 22.0);
        let (b, bu, bw) = self
            .clod_b
            .grad((x * 0.8 + y * 0.6) * 37.0, (y * 0.8 - x * 0.6) * 37.0);
        (
            0.6 * a + 0.4 * b,
            0.6 * 22.0 * ax + 0.4 * 37.0 * (0.8 * bu - 0.6 * bw),
            0.6 * 22.0 * ay + 0.4 * 37.0 * (0.6 * bu + 0.8 * bw),
        )
    }
}

/// Seeds of the plant textures, mixed once per frame.
struct PlantNoise {
    jitter: Seed,
    leaf: Seed,
    edge: Seed,
    bark: Seed,
}

impl PlantNoise {
    fn new(seed: u32) -> PlantNoise {
        PlantNoise {
            jitter: Seed::new(seed ^ 1),
            leaf: Seed::new(seed ^ 4),
            edge: Seed::new(seed ^ 6),
            bark: Seed::new(seed ^ 5),
        }
    }
}

/// Per-band shading state: shadow maps and texture caches.
struct Shading {
    shadow: Option<Shadows>,
    ground: GroundNoise,
    plant: PlantNoise,
}

/// Per-pixel result before post-processing.
#[derive(Clone, Copy)]
struct Sample {
    colour: [f32; 3],
    plant: bool,
    depth: f32,
}

impl<'w> Renderer<'w> {
    /// A renderer for `world` under `lighting`.
    pub fn new(world: &'w World, lighting: Lighting) -> Self {
        Renderer { world, lighting }
    }

    fn garden(&self) -> &Garden {
        &self.world.garden
    }

    /// Renders one frame from `camera`.
    pub fn render(&self, camera: &Camera, opts: &RenderOptions) -> Result<Frame, SimError> {
        camera.intrinsics.validate()?;
        camera.pose.validate()?;
        opts.validate()?;
        let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
        let mut samples = vec![
            Sample {
                colour: [0.0; 3],
                plant: false,
                depth: f32::INFINITY
            };
            w * h
        ];
        let threads = opts.threads.min(h);
        if threads <= 1 {
            self.render_rows(camera, opts, 0, &mut samples);
        } else {
            let rows_per = h.div_ceil(threads);
            std::thread::scope(|s| {
                for (k, chunk) in samples.chunks_mut(rows_per * w).enumerate() {
                    s.spawn(move || self.render_rows(camera, opts, k * rows_per, chunk));
                }
            });
        }
        let mut colour: Vec<[f32; 3]> = samples.iter().map(|s| s.colour).collect();
        if let Some(m) = opts.motion {
            colour = motion_blur(camera, &samples, &colour, m);
        }
        let mut rgb = Vec::with_capacity(w * h * 3);
        let cx = w as f32 * 0.5;
        let cy = h as f32 * 0.5;
        let rmax2 = cx * cx + cy * cy;
        let seed = Seed::new((opts.noise_seed ^ (opts.noise_seed >> 32)) as u32);
        static TONE: std::sync::OnceLock<ToneCurve> = std::sync::OnceLock::new();
        let tone = TONE.get_or_init(ToneCurve::new);
        // Row by row: no division per pixel; the hash coordinates are the pixel indices (the
        // truncated pixel centres).
        for (py, row) in colour.chunks(w.max(1)).enumerate() {
            let (yi, y) = (py as i32, py as f32 + 0.5);
            for (px, c) in row.iter().enumerate() {
                let (xi, x) = (px as i32, px as f32 + 0.5);
                let r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / rmax2;
                let vig = 1.0 - opts.vignette * r2 * (0.6 + 0.4 * r2);
                let lum_noise = (hash3_s(xi, yi, 7, seed) + hash3_s(xi, yi, 8, seed) - 1.0) * 1.7;
                for (ch, &v) in c.iter().enumerate() {
                    let lin = (v * self.lighting.exposure * vig).max(0.0);
                    let srgb = tone.map(lin);
                    let chroma = (hash3_s(xi, yi, ch as i32, seed) - 0.5) * 1.2;
                    let n = opts.sensor_noise * (lum_noise + chroma);
                    rgb.push(to_u8(srgb + n));
                }
            }
        }
        if let Some(q) = opts.jpeg_quality {
            rgb = jpeg_round_trip(&rgb, w, h, q)?;
        }
        Ok(Frame {
            width: w,
            height: h,
            rgb,
            mask: samples
                .iter()
                .map(|s| if s.plant { 255 } else { 0 })
                .collect(),
            depth: samples.iter().map(|s| s.depth).collect(),
        })
    }

    fn render_rows(&self, camera: &Camera, opts: &RenderOptions, row0: usize, out: &mut [Sample]) {
        let w = camera.intrinsics.width;
        let rows = out.len() / w.max(1);
        let seed = self.garden().texture_seed;
        let mut st = Shading {
            shadow: self.lighting.sun_dir.map(|s| Shadows {
                fine: ShadowMap::new(s, camera, opts.shadow_texel),
                coarse: ShadowMap::new(s, camera, opts.shadow_texel * CASCADE),
            }),
            ground: GroundNoise::new(seed),
            plant: PlantNoise::new(seed),
        };
        let view = View::new(camera);
        let o = camera.pose.position;
        let terrain = &self.garden().terrain;
        let px_angle = 1.0 / camera.intrinsics.focal();
        // Primary rays go tile by tile through one BVH traversal per tile (same hits as one
        // traversal per ray; see World::trace_tile).
        let mut tile: Vec<(usize, Vec3, Option<f32>)> = Vec::with_capacity(TILE * TILE);
        let mut rays: Vec<(Vec3, f32)> = Vec::with_capacity(TILE * TILE);
        let mut hits: Vec<Option<Hit>> = Vec::with_capacity(TILE * TILE);
        for ty in (0..rows).step_by(TILE) {
            let y1 = (ty + TILE).min(rows);
            for tx in (0..w).step_by(TILE) {
                let x1 = (tx + TILE).min(w);
                tile.clear();
                rays.clear();
                for y in ty..y1 {
                    for x in tx..x1 {
                        let d = view.pixel_ray(x, row0 + y);
                        let tg = terrain.intersect(o, d, opts.max_distance);
                        tile.push((y * w + x, d, tg));
                        rays.push((d, tg.unwrap_or(opts.max_distance)));
                    }
                }
                let corners = [
                    view.pixel_ray(tx, row0 + ty),
                    view.pixel_ray(x1 - 1, row0 + ty),
                    view.pixel_ray(x1 - 1, row0 + y1 - 1),
                    view.pixel_ray(tx, row0 + y1 - 1),
                ];
                self.world.trace_tile(o, corners, &rays, &mut hits);
                for (&(k, d, tg), &hit) in tile.iter().zip(&hits) {
                    if let Some(s) = out.get_mut(k) {
                        *s = self.sample(o, d, hit, tg, px_angle, &mut st);
                    }
                }
            }
        }
    }

    fn sample(
        &self,
        o: Vec3,
        d: Vec3,
        hit: Option<Hit>,
        tg: Option<f32>,
        px_angle: f32,
        st: &mut Shading,
    ) -> Sample {
        let (colour, plant, depth) = match (hit, tg) {
            (Some(h), _) => {
                let p = o + d * h.t;
                let light = st
                    .shadow
                    .as_mut()
                    .map_or(1.0, |m| m.light(self.world, p, h.t * px_angle));
                (self.shade_plant(h, p, d, light, st), true, h.t)
            }
            (None, Some(t)) => {
                let p = o + d * t;
                let light = st
                    .shadow
                    .as_mut()
                    .map_or(1.0, |m| m.light(self.world, p, t * px_angle));
                (
                    self.shade_ground(p, t * px_angle, light, &mut st.ground),
                    false,
                    t,
                )
            }
            (None, None) => (self.sky(d), false, f32::INFINITY),
        };
        // Aerial perspective: distant things fade toward the horizon colour.
        let fog = if depth.is_finite() {
            1.0 - (-depth / 90.0).exp()
        } else {
            0.0
        };
        Sample {
            colour: lerp3(colour, self.lighting.sky_horizon, fog),
            plant,
            depth,
        }
    }

    fn sky(&self, d: Vec3) -> [f32; 3] {
        let l = &self.lighting;
        let e = d.z.max(0.0).sqrt();
        let mut c = lerp3(l.sky_horizon, l.sky_zenith, e);
        if let Some(s) = l.sun_dir {
            let g = d.dot(s).max(0.0).powi(64);
            c = add(c, mul(l.sun_colour, g * 0.5));
        }
        mul(c, 1.6)
    }

    fn direct(&self, n: Vec3, light: f32) -> [f32; 3] {
        match self.lighting.sun_dir {
            Some(s) => mul(self.lighting.sun_colour, n.dot(s).max(0.0) * light),
            None => [0.0; 3],
        }
    }

    /// Soil at `p`; `footprint` is the pixel's size on the ground (m, across the view), so
    /// texture finer than a pixel fades to its mean instead of aliasing into noise (and is then
    /// not evaluated).
    fn shade_ground(&self, p: Vec3, footprint: f32, light: f32, nz: &mut GroundNoise) -> [f32; 3] {
        let g = self.garden();
        let spec = &g.spec;
        let (dy, _) = g.nearest_row(p.x, p.y);
        let half = spec.row_spacing * 0.5;
        let c_dist = half - dy.abs();
        let rut = 1.0 - ((c_dist - g.rut_offset).abs() / 0.14).min(1.0);
        // Albedo: large patches, clods, grain; ruts compacted and smoother.
        let patches = 0.82 + 0.36 * nz.patches.value(p.x * 0.6, p.y * 0.6);
        let coarse = smoothstep(0.02, 0.04, footprint);
        let fine = smoothstep(0.006, 0.012, footprint);
        let (clod_n, clod_gx, clod_gy) = if coarse < 1.0 {
            let (n, gx, gy) = nz.clod(p.x, p.y);
            let keep = 1.0 - coarse;
            (0.5 + (n - 0.5) * keep, gx * keep, gy * keep)
        } else {
            (0.5, 0.0, 0.0)
        };
        let clod = 0.8 + 0.4 * smoothstep(0.25, 0.75, clod_n) * (1.0 - 0.6 * rut);
        let grain_n = if fine < 1.0 {
            0.5 + (nz.grain.value(p.x * 110.0, p.y * 110.0) - 0.5) * (1.0 - fine)
        } else {
            0.5
        };
        let grain = 0.9 + 0.2 * grain_n;
        let mut albedo = mul(g.soil_colour, patches * clod * grain * (1.0 - 0.1 * rut));
        // Litter and damp soil under the canopies.
        let under = 1.0
            - smoothstep(
                spec.canopy_radius.0 * 0.5,
                spec.canopy_radius.1 * 1.1,
                dy.abs(),
            );
        let litter = nz.litter.value(p.x * 9.0, p.y * 9.0);
        albedo = lerp3(albedo, [0.16, 0.12, 0.08], under * (0.35 + 0.4 * litter));
        // Stones: a few per square metre, lighter or darker than the soil.
        let cell = 0.12;
        let (ci, cj) = (floor_i(p.x / cell), floor_i(p.y / cell));
        let mut n = g.terrain.normal(p.x, p.y);
        if hash3_s(ci, cj, 11, nz.stones) < 0.09 {
            let sx = (ci as f32 + 0.2 + 0.6 * hash3_s(ci, cj, 12, nz.stones)) * cell;
            let sy = (cj as f32 + 0.2 + 0.6 * hash3_s(ci, cj, 13, nz.stones)) * cell;
            let sr = 0.008 + 0.022 * hash3_s(ci, cj, 14, nz.stones);
            let (ex, ey) = (p.x - sx, p.y - sy);
            let r2 = (ex * ex + ey * ey) / (sr * sr);
            if r2 < 1.0 {
                let tone = 0.7 + 0.6 * hash3_s(ci, cj, 15, nz.stones);
                albedo = mul([0.5, 0.48, 0.45], tone);
                let bulge = (1.0 - r2).sqrt();
                n = (Vec3::new(ex / sr, ey / sr, bulge * 1.5)).normalize();
            } else if r2 < 1.6 {
                albedo = mul(albedo, 0.8);
            }
        }
        // Clod relief: bump the normal with the clod noise's gradient (per 1 cm, as the finite
        // difference it replaces).
        let bump = 0.025 * (1.0 - 0.7 * rut);
        n = (n - Vec3::new(clod_gx, clod_gy, 0.0) * bump).normalize();
        // Sky light is blocked by nearby canopies.
        let open = smoothstep(
            spec.canopy_radius.0 * 0.3,
            spec.canopy_radius.1 * 1.9,
            dy.abs(),
        );
        let ao = 0.3 + 0.7 * open;
        let sky = mul(self.lighting.sky_colour, ao * (0.6 + 0.4 * n.z));
        modulate(albedo, add(self.direct(n, light), sky))
    }

    fn shade_plant(&self, h: Hit, p: Vec3, d: Vec3, light: f32, st: &mut Shading) -> [f32; 3] {
        let g = self.garden();
        let pn = &st.plant;
        match h.material {
            Material::Leaf | Material::Weed => {
                let Some(b) = g.blobs.get(h.index) else {
                    return [0.0; 3];
                };
                let ns = (p - b.centre) / b.radius;
                let (nc, ao) = match g.plants.get(b.plant) {
                    Some(pl) => {
                        let axis = pl.base + Vec3::new(0.0, 0.0, pl.height * 0.55);
                        let rel = p - axis;
                        let radial = (Vec3::new(rel.x, rel.y, 0.0).length() / pl.radius).min(1.2);
                        let hgt = ((p.z - pl.base.z) / pl.height).clamp(0.0, 1.2);
                        (
                            rel.normalize(),
                            (0.25 + 0.75 * radial).min(1.0) * (0.55 + 0.45 * hgt),
                        )
                    }
                    None => (Vec3::new(0.0, 0.0, 1.0), 0.8),
                };
                let f = 40.0;
                let [jx, jy, jz] = value3x3_s(p.x * f, p.y * f, p.z * f, pn.jitter);
                let jitter = Vec3::new(jx - 0.5, jy - 0.5, jz - 0.5);
                let n = (ns * 0.45 + nc * 0.55 + jitter * 1.6).normalize();
                // Leaf-scale texture: bright blades, dark gaps between them.
                let leaf = value3_s(p.x * 70.0, p.y * 70.0, p.z * 70.0, pn.leaf);
                let edge = value3_s(p.x * 140.0, p.y * 140.0, p.z * 140.0, pn.edge);
                let tone = (0.55 + 0.8 * leaf) * if edge < 0.22 { 0.55 } else { 1.0 };
                let albedo = mul(b.colour, tone);
                let mut c = modulate(
                    albedo,
                    add(
                        self.direct(n, light),
                        mul(self.lighting.sky_colour, ao * (0.6 + 0.4 * n.z)),
                    ),
                );
                if let Some(s) = self.lighting.sun_dir {
                    // Back-lit leaves glow yellow-green; glossy ones catch a highlight.
                    let back = (-n.dot(s)).max(0.0) * light * 0.3;
                    c = add(
                        c,
                        modulate(mul(b.colour, back * 1.4), self.lighting.sun_colour),
                    );
                    let r = d - n * (2.0 * d.dot(n));
                    let spec_hl = r.dot(s).max(0.0).powi(16) * light * 0.05;
                    c = add(c, mul(self.lighting.sun_colour, spec_hl));
                }
                c
            }
            Material::Bark => {
                let Some(tw) = g.twigs.get(h.index) else {
                    return [0.0; 3];
                };
                let ab = tw.b - tw.a;
                let t = ((p - tw.a).dot(ab) / ab.dot(ab).max(1e-9)).clamp(0.0, 1.0);
                let n = (p - (tw.a + ab * t)).normalize();
                let tone = 0.75 + 0.5 * value3_s(p.x * 60.0, p.y * 60.0, p.z * 60.0, pn.bark);
                let albedo = mul(tw.colour, tone);
                // Winter shoots stand in the open (no foliage around them), summer ones in the shade
                // of the leaves.
                let ao = if self.garden().spec.season == crate::garden::Season::Winter {
                    0.75
                } else {
                    0.45
                };
                modulate(
                    albedo,
                    add(
                        self.direct(n, light),
                        mul(self.lighting.sky_colour, ao * (0.6 + 0.4 * n.z)),
                    ),
                )
            }
            Material::Soil => self.shade_ground(p, 0.0, light, &mut st.ground),
        }
    }

    /// Category of the lighting (convenience for exporters).
    pub fn category(&self) -> Category {
        self.lighting.category
    }
}

/// `v.round().clamp(0.0, 255.0) as u8` without the libm `roundf` call (x86_64 without SSE4.1
/// has no rounding instruction): the same value for every input, NaN included (0).
#[inline]
fn to_u8(v: f32) -> u8 {
    // Values beyond [-1, 256] round to beyond [-1, 256] and clamp the same way; NaN stays NaN
    // and converts to 0, as `NaN as u8` does.
    let v = v.clamp(-1.0, 256.0);
    let i = v as i32;
    // Exact: the fractional part of a float is representable.
    let f = v - i as f32;
    let r = i + i32::from(f >= 0.5) - i32::from(f <= -0.5);
    r.clamp(0, 255) as u8
}

/// Blurs along each pixel's image motion during the exposure (5 taps), using its depth.
fn motion_blur(
    camera: &Camera,
    samples: &[Sample],
    colour: &[[f32; 3]],
    m: Motion,
) -> Vec<[f32; 3]> {
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    let at = |dt: f32| {
        let mut c = *camera;
        c.pose.position += m.velocity * dt;
        c.pose.yaw += m.yaw_rate * dt;
        c
    };
    let (c0, c1) = (
        View::new(&at(-0.5 * m.exposure_s)),
        View::new(&at(0.5 * m.exposure_s)),
    );
    let view = View::new(camera);
    let mut out = colour.to_vec();
    for (i, s) in samples.iter().enumerate() {
        let (px, py) = (i % w, i / w);
        let dir = view.pixel_ray(px, py);
        let p = if s.depth.is_finite() {
            camera.pose.position + dir * s.depth
        } else {
            camera.pose.position + dir * 1.0e4
        };
        let (Some(a), Some(b)) = (c0.project(p), c1.project(p)) else {
            continue;
        };
        let mut acc = [0.0f32; 3];
        let taps = 5;
        for k in 0..taps {
            let t = k as f32 / (taps - 1) as f32 - 0.5;
            let u = px as f32 + (b.0 - a.0) * t;
            let v = py as f32 + (b.1 - a.1) * t;
            let (ui, vi) = (
                crate::noise::round(u).clamp(0.0, (w - 1) as f32) as usize,
                crate::noise::round(v).clamp(0.0, (h - 1) as f32) as usize,
            );
            acc = add(acc, colour.get(vi * w + ui).copied().unwrap_or([0.0; 3]));
        }
        if let Some(o) = out.get_mut(i) {
            *o = mul(acc, 1.0 / taps as f32);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_u8_matches_round_clamp_cast() {
        let mut rng = crate::noise::Rng::new(8);
        let want = |v: f32| v.round().clamp(0.0, 255.0) as u8;
        for v in [
            -0.5,
            -0.49,
            0.49,
            0.5,
            254.5,
            255.49,
            255.5,
            256.0,
            1e9,
            -1e9,
            f32::NAN,
        ] {
            assert_eq!(to_u8(v), want(v), "{v}");
        }
        for _ in 0..200_000 {
            let v = rng.range(-20.0, 280.0);
            assert_eq!(to_u8(v), want(v), "{v}");
        }
    }

    #[test]
    fn view_rays_and_projections_are_the_cameras() {
        use crate::camera::{CameraPose, Intrinsics};
        let mut rng = crate::noise::Rng::new(2);
        for _ in 0..20 {
            let cam = Camera::new(
                Intrinsics::default(),
                CameraPose {
                    position: Vec3::new(rng.range(0.0, 9.0), rng.range(-1.0, 1.0), 0.6),
                    yaw: rng.range(-0.3, 0.3),
                    pitch: rng.range(0.2, 0.6),
                    roll: rng.range(-0.03, 0.03),
                },
            )
            .unwrap();
            let view = View::new(&cam);
            for (x, y) in [(0, 0), (415, 207), (208, 104), (13, 170)] {
                let (a, b) = (view.pixel_ray(x, y), cam.pixel_ray(x, y));
                assert_eq!(
                    a.to_array().map(f32::to_bits),
                    b.to_array().map(f32::to_bits)
                );
                let p = cam.pose.position + b * rng.range(0.5, 30.0);
                assert_eq!(view.project(p), cam.project(p));
            }
            assert_eq!(view.project(cam.pose.position - b_fwd(&cam)), None);
        }
    }

    fn b_fwd(cam: &Camera) -> Vec3 {
        cam.pose.axes().0
    }

    #[test]
    fn tone_table_follows_the_formula() {
        let t = ToneCurve::new();
        let mut worst = 0.0f32;
        for k in 0..20_000 {
            let lin = k as f32 * 0.00025;
            let want = if lin <= LIN_MAX {
                ToneCurve::exact(lin)
            } else {
                ToneCurve::exact(LIN_MAX)
            };
            worst = worst.max((t.map(lin) - want).abs());
        }
        assert!(worst < 0.05, "worst error {worst} levels");
        assert!((ToneCurve::exact(100.0) - t.map(100.0)).abs() < 0.3);
        assert_eq!(t.map(0.0), 0.0);
    }
}
