//! Stage-1 speed: `segment` on a 416×208 frame of plant columns and soil.

use criterion::{Criterion, criterion_group, criterion_main};
use goji_core::net::{Subsample, segment};
use goji_core::weights::{self, Weights};
use goji_core::{FrameView, HEIGHT, WIDTH};
use std::hint::black_box;

/// Plant columns left and right, soil in the middle, with per-pixel noise
/// (deterministic xorshift), so every branch-free path sees varied data.
fn plant_soil_frame() -> Vec<u8> {
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let mut buf = vec![0u8; WIDTH * HEIGHT * 3];
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            // The soil corridor narrows towards the top of the image.
            let half = 60 + y / 2;
            let soil = x.abs_diff(WIDTH / 2) < half;
            let base: [i32; 3] = if soil { [150, 130, 100] } else { [60, 140, 50] };
            let r = next();
            for (c, &b) in base.iter().enumerate() {
                let n = ((r >> (8 * c)) & 63) as i32 - 32;
                buf[3 * (y * WIDTH + x) + c] = (b + n).clamp(0, 255) as u8;
            }
        }
    }
    buf
}

fn bench_segment(c: &mut Criterion) {
    let buf = plant_soil_frame();
    let frame = FrameView::new(&buf, WIDTH, HEIGHT).unwrap();
    let mut grey = vec![0u8; WIDTH * HEIGHT];
    // The hand-set colour rule has 2 live hidden units (the kernel skips the
    // other 25); the trained built-in net uses all 27.
    let nets = [
        ("", Weights::colour_rule()),
        ("_builtin", weights::builtin()),
    ];
    for ((name, sub), (net, weights)) in [("full", Subsample::Full), ("half", Subsample::Half)]
        .into_iter()
        .flat_map(|s| nets.iter().map(move |n| (s, n)))
    {
        c.bench_function(&format!("segment_416x208_{name}{net}"), |b| {
            b.iter(|| {
                segment(
                    black_box(weights),
                    black_box(&frame),
                    sub,
                    black_box(&mut grey),
                )
            })
        });
    }
}

criterion_group!(benches, bench_segment);
criterion_main!(benches);
