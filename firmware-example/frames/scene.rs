//! Procedural test frames for the firmware example: a soil corridor between
//! two rows of green canopy, seen by a camera pitched down, at 416×208 RGB888.
//!
//! Shared by the firmware's `build.rs` (which writes the frames the firmware
//! keeps in flash) and by the host-side bit-exact test (which renders the same
//! bytes again), so neither needs a generated file in the repository. Integer
//! arithmetic only: the bytes depend on nothing but the frame index.
//!
//! These stand in for simulator renders until the simulator exports frames;
//! swapping them for files only changes `build.rs` and the test.

/// Frame width in pixels (the detector's default geometry).
pub const WIDTH: usize = 416;
/// Frame height in pixels.
pub const HEIGHT: usize = 208;
/// Bytes of one tightly packed RGB888 frame.
pub const FRAME_BYTES: usize = WIDTH * HEIGHT * 3;
/// How many frames the firmware carries.
pub const COUNT: usize = 4;

/// The GA seed used for frame `index`, on the host and on the board alike.
pub const fn seed(index: usize) -> u64 {
    0x9E37_79B9_7F4A_7C15 ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)
}

/// One scene: where the corridor runs and how it is lit.
#[derive(Debug, Clone, Copy)]
struct Scene {
    /// Corridor centre at the top and bottom row, in pixels.
    centre_top: i32,
    centre_bottom: i32,
    /// Corridor half-width at the top and bottom row (perspective).
    half_top: i32,
    half_bottom: i32,
    /// Brightness in 1/256 (256 = full sun).
    light: i32,
    /// Weeds on the soil: one per this many pixels, roughly (0 = none).
    weed_every: u32,
}

const SCENES: [Scene; COUNT] = [
    // Straight ahead, centred, bright.
    Scene {
        centre_top: 208,
        centre_bottom: 208,
        half_top: 42,
        half_bottom: 118,
        light: 256,
        weed_every: 0,
    },
    // Robot left of the row centre and turned: the corridor slants.
    Scene {
        centre_top: 236,
        centre_bottom: 168,
        half_top: 40,
        half_bottom: 112,
        light: 240,
        weed_every: 900,
    },
    // Slanted the other way, overcast.
    Scene {
        centre_top: 180,
        centre_bottom: 250,
        half_top: 46,
        half_bottom: 124,
        light: 170,
        weed_every: 400,
    },
    // Narrow corridor in dim light with weeds.
    Scene {
        centre_top: 200,
        centre_bottom: 214,
        half_top: 30,
        half_bottom: 92,
        light: 120,
        weed_every: 250,
    },
];

/// A well-mixed 32-bit hash of three coordinates (splitmix-style finaliser).
const fn hash(a: u32, b: u32, c: u32) -> u32 {
    let mut h = (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 32) as u32
}

fn clamp_u8(v: i32) -> u8 {
    v.clamp(0, 255) as u8
}

/// Renders frame `index` (taken modulo [`COUNT`]) into `out`, which must hold
/// at least [`FRAME_BYTES`] bytes; shorter buffers are filled as far as they go.
pub fn render(index: usize, out: &mut [u8]) {
    let s = SCENES[index % COUNT];
    let f = index as u32;
    let h = HEIGHT as i32 - 1;
    for (y, row) in out.chunks_mut(WIDTH * 3).take(HEIGHT).enumerate() {
        let yi = y as i32;
        let centre = s.centre_top + (s.centre_bottom - s.centre_top) * yi / h;
        let half = s.half_top + (s.half_bottom - s.half_top) * yi / h;
        // Ragged canopy edges: each side wobbles with a slow, row-wise noise.
        let wob_l = (hash(f, y as u32 / 6, 1) % 17) as i32 - 8;
        let wob_r = (hash(f, y as u32 / 6, 2) % 17) as i32 - 8;
        let left = centre - half + wob_l;
        let right = centre + half + wob_r;
        for (x, px) in row.chunks_mut(3).enumerate() {
            let xi = x as i32;
            let n = hash(f, x as u32, y as u32);
            let grain = (n & 31) as i32 - 16;
            let soil = xi > left && xi < right;
            // Weeds: small green tufts on the soil, on a coarse 4×4 grid.
            let weed = soil
                && s.weed_every != 0
                && hash(f, x as u32 / 4, y as u32 / 4 + 10_000) % s.weed_every < 16;
            // Gaps in the canopy show soil through the leaves.
            let gap = !soil && hash(f, x as u32 / 8, y as u32 / 8 + 20_000).is_multiple_of(29);
            let (r, g, b) = if (soil && !weed) || gap {
                // Brown soil, a little lighter towards the camera.
                let base = 150 + yi / 8;
                (base + grain, base * 3 / 4 + grain, base / 2 + grain / 2)
            } else {
                // Leaf green with per-leaf shade variation.
                let leaf = (hash(f, x as u32 / 3, y as u32 / 3 + 30_000) % 60) as i32;
                (
                    40 + leaf / 3 + grain / 2,
                    120 + leaf + grain,
                    30 + leaf / 4 + grain / 2,
                )
            };
            let rgb = [
                clamp_u8(r * s.light / 256),
                clamp_u8(g * s.light / 256),
                clamp_u8(b * s.light / 256),
            ];
            px.copy_from_slice(&rgb[..px.len()]);
        }
    }
}
