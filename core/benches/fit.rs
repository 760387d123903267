//! Stage 3–4 benchmarks: one IoU evaluation, the edge reading, and whole GA runs on a
//! realistic 416×208 soil mask (a corridor narrowing toward the top, with
//! wavy edges and shrub bumps, drawn procedurally).
//!
//! `CARGO_TARGET_DIR=target-fit cargo bench -p goji-core --bench fit`

use core::hint::black_box;
use criterion::{Criterion, criterion_group, criterion_main};
use goji_core::edges::{EdgeConfig, edge_fit};
use goji_core::ga::{EarlyStop, Ga, GaConfig};
use goji_core::line::NavLine;
use goji_core::octagon::{Octagon, SoilIndex, iou};
use goji_core::rng::SplitMix64;
use goji_core::{Geometry, Mask};

/// The soil corridor: left edge from column 175 (top) to 40 (bottom), right
/// edge from 245 to 380, both bent, wobbling ±3 px, two shrub bumps, and a
/// branch hanging from the left column over rows 160–184 that splits those
/// rows' soil into two runs (as real denoised masks have).
fn corridor() -> Mask {
    let g = Geometry::DEFAULT;
    let mut m = Mask::new(g);
    let h = g.height() as f32;
    for y in 0..g.height() {
        let t = y as f32 / (h - 1.0);
        let bend = 12.0 * (t * core::f32::consts::PI).sin();
        let l = 175.0 - 135.0 * t + bend + 3.0 * (y as f32 * 0.31).sin();
        let r = 245.0 + 135.0 * t + bend + 3.0 * (y as f32 * 0.23).cos();
        let l = if (40..60).contains(&y) { l + 10.0 } else { l };
        let r = if (120..150).contains(&y) { r - 14.0 } else { r };
        let (l, r) = (l.round() as usize, (r.round() as usize).min(416));
        for x in l..r {
            // The branch: attached over rows 155–159, a stem below it.
            let branch = (155..160).contains(&y) && x < l + 20
                || (160..185).contains(&y) && (l + 8..l + 20).contains(&x);
            m.set(x, y, !branch);
        }
    }
    m
}

fn bench(c: &mut Criterion) {
    let soil = corridor();
    let mut index = SoilIndex::new();
    index.build(&soil);
    let guess = Octagon::from_px([170, 250, 140, 300, 380, 40, 90, 125]);

    c.bench_function("soil_index_build_416x208", |b| {
        let mut ix = SoilIndex::new();
        b.iter(|| ix.build(black_box(&soil)))
    });
    c.bench_function("edge_fit_416x208", |b| {
        let cfg = EdgeConfig::DEFAULT;
        b.iter(|| edge_fit(black_box(&soil), black_box(&guess), &cfg))
    });
    c.bench_function("edge_fit_far_quadratic_416x208", |b| {
        let cfg = EdgeConfig {
            far_quadratic: true,
            ..EdgeConfig::DEFAULT
        };
        b.iter(|| edge_fit(black_box(&soil), black_box(&guess), &cfg))
    });
    c.bench_function("iou_416x208", |b| {
        b.iter(|| iou(black_box(&index), black_box(&guess)))
    });

    let mut ga = Ga::new();
    let mut seed = 0u64;
    let mut run = |c: &mut Criterion, name: &str, cfg: GaConfig| {
        // Report what the timed runs achieve, once, outside the timing.
        let r = ga
            .run(&cfg, &index, &mut SplitMix64::new(1), None, None)
            .unwrap();
        let line = NavLine::from_octagon(&r.best, 208);
        println!(
            "{name}: IoU {:.4}, {} generations, {} evaluations, angle {:.2} deg",
            r.fitness.as_f32(),
            r.generations,
            r.evaluations,
            line.angle_deg()
        );
        c.bench_function(name, |b| {
            b.iter(|| {
                seed += 1;
                let mut rng = SplitMix64::new(seed);
                ga.run(&cfg, black_box(&index), &mut rng, None, None)
            })
        });
    };
    run(c, "ga_default_416x208", GaConfig::DEFAULT);
    run(
        c,
        "ga_default_early_stop_416x208",
        GaConfig {
            early_stop: Some(EarlyStop::SUGGESTED),
            ..GaConfig::DEFAULT
        },
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
