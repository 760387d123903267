//! Would curved edge fits follow a bend better than the detector's straight ones? A measurement
//! (session 20) before any change to `goji_core::edges`. Re-reads each confident closed-loop
//! frame's soil mask as the detector does (per row, the soil run overlapping the octagon's
//! template row most, plant pieces under 10 px joined), fits each side robustly as a straight
//! line (which reproduces the detector's line error) and as a quadratic in the row (along its
//! tangent beyond the rows seen), and compares both centre lines with the truth at the vertex
//! rows, in pixels.
//!
//! `cargo run --release -p goji-sim --example curved_edges -- PRESET SEED SPEED LENGTH`

use goji_core::pipeline::Workspace;
use goji_sim::closed_loop::{self, FrameRecord, LoopConfig, LoopObserver};
use goji_sim::render::Frame;
use goji_sim::scenario::{Scenario, ScenarioOptions};

const ROWS: [usize; 4] = [0, 69, 138, 207];

/// Unweighted robust polynomial fit x = Σ c_k row^k (degree 1 or 2) on (row, col) points.
fn fit(points: &[(f64, f64)], degree: usize) -> Option<Vec<f64>> {
    let mut keep: Vec<bool> = vec![true; points.len()];
    let mut coef = None;
    for _ in 0..5 {
        let n = degree + 1;
        let mut m = vec![vec![0.0f64; n + 1]; n];
        let mut count = 0;
        for (&(r, c), &k) in points.iter().zip(&keep) {
            if !k {
                continue;
            }
            count += 1;
            let pw: Vec<f64> = (0..n).map(|i| r.powi(i as i32)).collect();
            for i in 0..n {
                for j in 0..n {
                    m[i][j] += pw[i] * pw[j];
                }
                m[i][n] += pw[i] * c;
            }
        }
        if count < 35 {
            break;
        }
        // Gaussian elimination.
        for i in 0..n {
            let p = (i..n).max_by(|&a, &b| m[a][i].abs().total_cmp(&m[b][i].abs()))?;
            m.swap(i, p);
            if m[i][i].abs() < 1e-12 {
                return coef;
            }
            let pivot = m[i].clone();
            for (j, row) in m.iter_mut().enumerate() {
                if j != i {
                    let f = row[i] / pivot[i];
                    for (x, &q) in row.iter_mut().zip(&pivot).skip(i) {
                        *x -= f * q;
                    }
                }
            }
        }
        let c: Vec<f64> = (0..n).map(|i| m[i][n] / m[i][i]).collect();
        let res: Vec<f64> = points
            .iter()
            .map(|&(r, x)| (x - eval(&c, r)).abs())
            .collect();
        let mut sorted = res.clone();
        sorted.sort_by(f64::total_cmp);
        let med = sorted[sorted.len() / 2];
        let t = (2.5 * med).max(2.0);
        keep = res.iter().map(|&e| e <= t).collect();
        coef = Some(c);
    }
    coef
}

fn eval(c: &[f64], r: f64) -> f64 {
    c.iter()
        .enumerate()
        .map(|(i, &k)| k * r.powi(i as i32))
        .sum()
}

/// The fit at `row`, along the tangent outside `lo..=hi`.
fn at(c: &[f64], row: f64, lo: f64, hi: f64) -> f64 {
    let b = row.clamp(lo, hi);
    let slope: f64 = c
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, &k)| i as f64 * k * b.powi(i as i32 - 1))
        .sum();
    eval(c, b) + slope * (row - b)
}

#[derive(Default)]
struct P {
    /// (sum |straight − truth|, sum |quadratic − truth|, n) per vertex row.
    err: [(f64, f64, u32); 4],
    /// Same, mean over the frame's visible points, per frame: (straight, quadratic, pipeline).
    frames: Vec<(f64, f64, f64)>,
}

impl LoopObserver for P {
    fn on_frame_stages(&mut self, r: &FrameRecord, _f: &Frame, ws: &Workspace) {
        if r.detection.line.cols_q6 == [0; 4] || r.line_error_px.is_none() {
            return;
        }
        let soil = ws.soil_mask();
        let (w, h) = (soil.width(), soil.height());
        let oct = r.detection.octagon;
        let (mut left, mut right) = (Vec::new(), Vec::new());
        for y in 0..h {
            let (lo, hi) = oct.bounds(y, h);
            let (lo, hi) = ((lo.max(-1) + 1) as usize, hi.clamp(0, w as i32) as usize);
            // Soil runs, joined over plant pieces shorter than 10 px.
            let mut runs: Vec<(usize, usize)> = Vec::new();
            let mut x = 0;
            while x < w {
                if soil.get(x, y) {
                    let s = x;
                    while x < w && soil.get(x, y) {
                        x += 1;
                    }
                    match runs.last_mut() {
                        Some(last) if s - last.1 < 10 => last.1 = x,
                        _ => runs.push((s, x)),
                    }
                } else {
                    x += 1;
                }
            }
            let best = runs
                .iter()
                .map(|&(s, e)| (e.min(hi).saturating_sub(s.max(lo)), s, e))
                .filter(|o| o.0 > 0)
                .max_by_key(|o| o.0);
            if let Some((_, s, e)) = best {
                if s > 0 {
                    left.push((y as f64, s as f64));
                }
                if e < w {
                    right.push((y as f64, e as f64));
                }
            }
        }
        let span = |p: &[(f64, f64)]| {
            (
                p.first().map_or(0.0, |q| q.0),
                p.last().map_or(0.0, |q| q.0),
            )
        };
        let (ll, lh) = span(&left);
        let (rl, rh) = span(&right);
        let centre = |deg: usize| -> Option<[f64; 4]> {
            let (a, b) = (fit(&left, deg)?, fit(&right, deg)?);
            let mut out = [0.0; 4];
            for (o, &row) in out.iter_mut().zip(&ROWS) {
                let row = row as f64 + 0.5;
                *o = 0.5 * (at(&a, row, ll, lh) + at(&b, row, rl, rh));
            }
            Some(out)
        };
        let (Some(s), Some(q)) = (centre(1), centre(2)) else {
            return;
        };
        let (mut fs, mut fq, mut n) = (0.0, 0.0, 0.0);
        for (i, t) in r.truth.iter().enumerate().take(4) {
            if !t.visible {
                continue;
            }
            let (es, eq) = (
                (s[i] - f64::from(t.col)).abs(),
                (q[i] - f64::from(t.col)).abs(),
            );
            let e = &mut self.err[i];
            *e = (e.0 + es, e.1 + eq, e.2 + 1);
            fs += es;
            fq += eq;
            n += 1.0;
        }
        if n > 0.0 {
            self.frames
                .push((fs / n, fq / n, f64::from(r.line_error_px.unwrap_or(0.0))));
        }
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |i: usize, default: &str| a.get(i).cloned().unwrap_or_else(|| default.to_string());
    let number = |i: usize, default: &str| -> f32 {
        arg(i, default)
            .parse()
            .expect("SEED, SPEED and LENGTH are numbers")
    };
    let sc = Scenario::preset(&arg(1, "curved"), number(2, "1") as u64)
        .and_then(|s| {
            s.with_options(&ScenarioOptions {
                speed: Some(number(3, "1.0")),
                length: Some(number(4, "30")),
                ..ScenarioOptions::default()
            })
        })
        .expect("scenario");
    let mut cfg = LoopConfig::default();
    cfg.render.threads = 1;
    let mut p = P::default();
    closed_loop::run(&sc, &closed_loop::default_weights(), &cfg, &mut p).expect("run");
    let n = p.frames.len().max(1) as f64;
    let mean = |f: fn(&(f64, f64, f64)) -> f64| p.frames.iter().map(f).sum::<f64>() / n;
    let median = |f: fn(&(f64, f64, f64)) -> f64| {
        let mut v: Vec<f64> = p.frames.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    println!(
        "{} {} frames {}: mean px straight {:.2} quadratic {:.2} pipeline {:.2}; median {:.2} / {:.2} / {:.2}",
        arg(1, "curved"),
        arg(2, "1"),
        p.frames.len(),
        mean(|f| f.0),
        mean(|f| f.1),
        mean(|f| f.2),
        median(|f| f.0),
        median(|f| f.1),
        median(|f| f.2)
    );
    for (i, e) in p.err.iter().enumerate() {
        let k = f64::from(e.2.max(1));
        println!(
            "  row {:3}: straight {:.2} px, quadratic {:.2} px ({} points)",
            ROWS[i],
            e.0 / k,
            e.1 / k,
            e.2
        );
    }
}
