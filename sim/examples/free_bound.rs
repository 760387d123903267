//! What a robot that follows the free corridor perfectly would score against the planting
//! midline, which is what `goji sim` measures cross-track against. The camera sees crowns, not
//! stems: where one side's shrubs are wider the free corridor's centre is off the midline, and
//! a follower that averages it over a window of driving is off by the window's mean of that.
//!
//! `cargo run --release -p goji-sim --example free_bound [SEEDS] [LENGTH]` prints, per plain
//! preset (winter excluded) and averaging window, the worst and the median over seeds of the
//! row's largest |offset| (1 m from each end), and the mean |offset| over the row.

use goji_sim::garden::Garden;
use goji_sim::scenario::{PRESETS, Scenario};

/// Averaging windows (m) along the row, centred; 0 = the raw offset.
const WINDOWS: [f32; 5] = [0.0, 2.0, 4.0, 8.0, 16.0];
const STEP: f32 = 0.1;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let length: f32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(30.0);
    println!("free-corridor centre − planting midline, {seeds} seeds, {length} m rows (cm)");
    println!("preset     window   max worst  max median  mean |.|");
    for name in PRESETS.iter().filter(|n| **n != "winter") {
        let mut per_window: Vec<(Vec<f32>, Vec<f32>)> =
            vec![(Vec::new(), Vec::new()); WINDOWS.len()];
        for seed in 1..=seeds {
            let mut sc = Scenario::preset(name, seed).expect("preset");
            sc.row_length = length;
            let g = Garden::generate(&sc.garden_spec(), sc.garden_seed()).expect("garden");
            let n = (length / STEP) as usize + 1;
            let offset: Vec<Option<f32>> = (0..n)
                .map(|i| {
                    let x = i as f32 * STEP;
                    let mid = g.corridor_centre(x);
                    goji_sim::truth::free_centre(&g, x).map(|f| (f.y - mid.y) * g.heading(x).cos())
                })
                .collect();
            for (w, acc) in WINDOWS.iter().zip(per_window.iter_mut()) {
                let half = (w / (2.0 * STEP)).round() as usize;
                let (mut worst, mut sum, mut count) = (0.0f32, 0.0f32, 0u32);
                for i in (1.0 / STEP) as usize..n.saturating_sub((1.0 / STEP) as usize) {
                    let span = &offset[i.saturating_sub(half)..(i + half + 1).min(n)];
                    let seen: Vec<f32> = span.iter().flatten().copied().collect();
                    if seen.is_empty() {
                        continue;
                    }
                    let m = seen.iter().sum::<f32>() / seen.len() as f32;
                    worst = worst.max(m.abs());
                    sum += m.abs();
                    count += 1;
                }
                acc.0.push(worst);
                acc.1.push(sum / count.max(1) as f32);
            }
        }
        for (w, (maxes, means)) in WINDOWS.iter().zip(per_window.iter_mut()) {
            maxes.sort_by(f32::total_cmp);
            let worst = maxes.last().copied().unwrap_or(0.0);
            let median = maxes[maxes.len() / 2];
            let mean = means.iter().sum::<f32>() / means.len() as f32;
            println!(
                "{name:<10} {w:>4.0} m   {:>7.1}   {:>9.1}   {:>7.1}",
                worst * 100.0,
                median * 100.0,
                mean * 100.0
            );
        }
    }
}
