//! Fixtures shared by the integration tests.
//!
//! Frames here are drawn procedurally (not rendered by the simulator) so a
//! golden vector depends on goji-core alone.

use goji_core::rng::SplitMix64;
use goji_core::{HEIGHT, WIDTH};

/// A 416×208 RGB corridor: green plant columns whose inner edges run
/// linearly from `top` (left, right) at row 0 to `bottom` at the last row,
/// noisy grey-yellow soil between, and a few dark "weeds" on the soil.
pub fn corridor_frame(top: (f32, f32), bottom: (f32, f32), seed: u64) -> Vec<u8> {
    let mut rng = SplitMix64::new(seed);
    let mut data = Vec::with_capacity(WIDTH * HEIGHT * 3);
    for y in 0..HEIGHT {
        let t = y as f32 / (HEIGHT - 1) as f32;
        let l = top.0 + (bottom.0 - top.0) * t;
        let r = top.1 + (bottom.1 - top.1) * t;
        for x in 0..WIDTH {
            let n = (rng.next() % 24) as u8;
            let xf = x as f32;
            let weed = (x * 7 + y * 13) % 997 == 0;
            let px = if xf > l && xf < r && !weed {
                [150 + n, 135 + n, 110 + n]
            } else {
                [40 + n / 2, 110 + n, 30 + n / 2]
            };
            data.extend_from_slice(&px);
        }
    }
    data
}
