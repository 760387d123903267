//! Whole-frame detection at 416×208: the "whole detection ≤ 6 ms"
//! target, for the default and the paper-faithful configuration.
use criterion::{Criterion, criterion_group, criterion_main};
use goji_core::rng::SplitMix64;
use goji_core::weights::Weights;
use goji_core::{DetectorConfig, FrameView, HEIGHT, WIDTH, Workspace};
use std::hint::black_box;

/// A noisy corridor between green columns (same shape as the golden tests).
fn corridor() -> Vec<u8> {
    let mut rng = SplitMix64::new(1);
    let mut data = Vec::with_capacity(WIDTH * HEIGHT * 3);
    for y in 0..HEIGHT {
        let t = y as f32 / (HEIGHT - 1) as f32;
        let (l, r) = (180.0 - 120.0 * t, 236.0 + 120.0 * t);
        for x in 0..WIDTH {
            let n = (rng.next() % 24) as u8;
            let px = if (x as f32) > l && (x as f32) < r {
                [150 + n, 135 + n, 110 + n]
            } else {
                [40 + n / 2, 110 + n, 30 + n / 2]
            };
            data.extend_from_slice(&px);
        }
    }
    data
}

fn whole_frame(c: &mut Criterion) {
    let data = corridor();
    let frame = FrameView::new(&data, WIDTH, HEIGHT).unwrap();
    let weights = Weights::colour_rule();
    let mut ws = Box::new(Workspace::new());
    let mut g = c.benchmark_group("detect");
    for (name, cfg) in [
        ("default", DetectorConfig::DEFAULT),
        ("paper", DetectorConfig::PAPER),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut rng = SplitMix64::new(7);
                black_box(ws.detect(&weights, &frame, &cfg, &mut rng, None).unwrap())
            })
        });
    }
    let first = ws
        .detect(
            &weights,
            &frame,
            &DetectorConfig::DEFAULT,
            &mut SplitMix64::new(7),
            None,
        )
        .unwrap();
    g.bench_function("default_warm", |b| {
        b.iter(|| {
            let mut rng = SplitMix64::new(8);
            let cfg = DetectorConfig::DEFAULT;
            black_box(
                ws.detect(&weights, &frame, &cfg, &mut rng, Some(&first.octagon))
                    .unwrap(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, whole_frame);
criterion_main!(benches);
