//! Stage benchmarks for the smoothing, Otsu, closing and the region filtering on a
//! realistic 416×208 frame.
//!
//! The frame is drawn procedurally: the soil corridor of the paper's image
//! 101 (its fitted octagon, narrowing toward the top between two plant
//! columns), weeds on the soil, bare holes in the columns and 0.3 %
//! salt-and-pepper noise. Two grey images: plant near 200 and soil near 45
//! with ±24 noise in every pixel (the worst case for the histogram: no two
//! neighbours alike), and a "confident net" image, saturated at 0/255 inside
//! regions with mid greys on boundaries and 3 % sprinkled pixels.
//!
//! Run: `cargo bench -p goji-core --bench masks`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use goji_core::denoise::{edges, paper_denoise};
use goji_core::label::Labeler;
use goji_core::morph::{close, dilate};
use goji_core::otsu::{histogram, otsu, threshold};
use goji_core::smooth::{box3, smooth};
use goji_core::{Geometry, HEIGHT, Mask, WIDTH};

/// xorshift64: deterministic and dependency-free.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

/// Plant likelihood per pixel (row-major, two noisy levels), the same
/// likelihood as a confident net gives it (see below), and the plant mask.
fn scene() -> (Vec<u8>, Vec<u8>, Mask) {
    let xs = [148i64, 278, 368, 407, 407, 70, 42, 87];
    let bound = |a: i64, b: i64, y: i64, y0: i64| a + ((b - a) * (y - y0) + 34) / 69;
    let corridor = |x: i64, y: i64| {
        let (l, r) = match y {
            0..=68 => (bound(xs[0], xs[7], y, 0), bound(xs[1], xs[2], y, 0)),
            69..=137 => (bound(xs[7], xs[6], y, 69), bound(xs[2], xs[3], y, 69)),
            _ => (bound(xs[6], xs[5], y, 138), bound(xs[3], xs[4], y, 138)),
        };
        l < x && x < r
    };
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut blobs = Vec::new(); // (cx, cy, r, is_weed)
    while blobs.len() < 40 {
        let (cx, cy) = ((rng.next() % 416) as i64, (rng.next() % 208) as i64);
        let r = 1 + (rng.next() % 6) as i64;
        blobs.push((cx, cy, r, corridor(cx, cy)));
    }
    let mut grey = vec![0u8; WIDTH * HEIGHT];
    let mut confident = vec![0u8; WIDTH * HEIGHT];
    let mut plant = Mask::default();
    for y in 0..HEIGHT as i64 {
        for x in 0..WIDTH as i64 {
            let soil = corridor(x, y);
            let blob = blobs.iter().any(|&(cx, cy, r, weed)| {
                weed == soil && (x - cx).pow(2) + (y - cy).pow(2) <= r * r
            });
            let flip = rng.next() % 1000 < 3;
            let p = (soil == blob) ^ flip;
            plant.set(x as usize, y as usize, p);
            let noise = (rng.next() % 49) as i64 - 24;
            let base = if p { 200 } else { 45 };
            let i = y as usize * WIDTH + x as usize;
            grey[i] = (base + noise).clamp(0, 255) as u8;
        }
    }
    // A confident net: saturated inside regions, unsure (mid greys) on the
    // plant/soil boundaries, 3 % unsure pixels sprinkled anywhere.
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            let p = plant.get(x, y);
            let boundary = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|&(dx, dy)| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    let inside =
                        (0..WIDTH as i64).contains(&nx) && (0..HEIGHT as i64).contains(&ny);
                    inside && plant.get(nx as usize, ny as usize) != p
                });
            let r = rng.next();
            confident[y * WIDTH + x] = if boundary || r % 100 < 3 {
                let mid = if p { 170 } else { 80 };
                (mid + (r >> 8) % 61) as u8 - 30
            } else if p {
                255
            } else {
                0
            };
        }
    }
    (grey, confident, plant)
}

fn benches(c: &mut Criterion) {
    let (grey, confident, plant) = scene();

    let mut g = c.benchmark_group("smooth");
    let mut work = grey.clone();
    g.bench_function("box3", |b| {
        b.iter(|| box3(black_box(&mut work), Geometry::DEFAULT))
    });
    g.bench_function("default_2_passes", |b| {
        b.iter(|| smooth(black_box(&mut work), Geometry::DEFAULT, 2))
    });
    g.finish();

    let mut g = c.benchmark_group("otsu");
    let mut mask = Mask::default();
    g.bench_function("histogram", |b| b.iter(|| histogram(black_box(&grey))));
    let hist = histogram(&grey);
    g.bench_function("otsu_from_histogram", |b| b.iter(|| otsu(black_box(&hist))));
    g.bench_function("threshold_pack", |b| {
        b.iter(|| threshold(black_box(&grey), 122, &mut mask))
    });
    g.bench_function("histogram+otsu+threshold", |b| {
        b.iter(|| {
            let o = otsu(&histogram(black_box(&grey)));
            threshold(&grey, o.threshold, &mut mask)
        })
    });
    g.bench_function("histogram_confident", |b| {
        b.iter(|| histogram(black_box(&confident)))
    });
    g.bench_function("histogram+otsu+threshold_confident", |b| {
        b.iter(|| {
            let o = otsu(&histogram(black_box(&confident)));
            threshold(&confident, o.threshold, &mut mask)
        })
    });
    g.finish();
    let o = otsu(&hist);
    assert!(o.two_peaked, "{o:?}");
    let oc = otsu(&histogram(&confident));
    assert!(oc.two_peaked, "{oc:?}");

    let mut g = c.benchmark_group("morph");
    let (mut tmp, mut out) = (Mask::default(), Mask::default());
    g.bench_function("dilate_r8", |b| {
        b.iter(|| dilate(black_box(&plant), 8, &mut out))
    });
    g.bench_function("close_r8", |b| {
        b.iter(|| close(black_box(&plant), 8, &mut tmp, &mut out))
    });
    g.finish();

    // The filtering on its own: paper_denoise minus the closing.
    let mut closed = Mask::default();
    close(&plant, 8, &mut tmp, &mut closed).unwrap();
    let mut labeler = Labeler::new();
    let (mut kept, mut soil) = (Mask::default(), Mask::default());
    let mut g = c.benchmark_group("denoise");
    g.bench_function("label_filter", |b| {
        b.iter(|| {
            labeler.label(black_box(&closed))?;
            let t = labeler.kth_largest_area(2).or(labeler.kth_largest_area(1));
            labeler.keep_min_area(&closed, t.unwrap_or(0), &mut kept)?;
            kept.invert();
            labeler.label(&kept)?;
            let t = labeler.kth_largest_area(1).unwrap_or(0);
            labeler.keep_min_area(&kept, t, &mut soil)
        })
    });
    g.bench_function("label_only_closed_plant", |b| {
        b.iter(|| labeler.label(black_box(&closed)))
    });
    g.bench_function("paper_denoise_r8", |b| {
        b.iter(|| paper_denoise(black_box(&plant), 8, &mut labeler, &mut tmp, &mut soil))
    });
    let stats = paper_denoise(&plant, 8, &mut labeler, &mut tmp, &mut soil).unwrap();
    g.bench_function("edges", |b| b.iter(|| edges(black_box(&soil), &mut out)));
    g.finish();
    eprintln!("scene: {o:?}\nscene (confident): {oc:?}\nscene: {stats:?}");
}

criterion_group! {
    name = masks;
    config = Criterion::default()
        .sample_size(60)
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(masks);
