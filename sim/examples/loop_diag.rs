//! One closed-loop run with a per-frame trace: true cross-track and heading error at capture,
//! what the detector's ground line said, the line error, and every plant contact with the robot's
//! true errors at that moment. For finding where error and contacts come from.
//!
//! `cargo run --release -p goji-sim --example loop_diag -- PRESET SEED SPEED LENGTH [THREADS]`
//! (env `FRAMES=1` prints every frame with the far-open cue's width, `STEPS=1` the truth, the
//! estimate, the command and how far the odometry has drifted from the truth every 0.1 s;
//! always a summary of measurement bias and noise, and per metre the cross-track error beside
//! the free corridor's offset from the midline, the estimate's error and the robot's distance
//! from its estimate; `TUNE=name=value,…` sets controller tunings, `ODO=SPEC` the
//! odometry as `goji sim --odometry SPEC` does).

use goji_sim::closed_loop::{self, FrameRecord, LoopConfig, LoopEvent, LoopObserver, StepRecord};
use goji_sim::render::Frame;
use goji_sim::scenario::{Scenario, ScenarioOptions};

/// One metre of row (by the body's x), summed over its physics steps.
#[derive(Default, Clone, Copy)]
struct Metre {
    max: f32,
    /// Sums of |cross-track| and of the signed cross-track.
    abs: f32,
    signed: f32,
    steps: u32,
    /// Sum of the free-corridor centre's offset from the midline.
    free: f32,
    /// Sums of |estimate − truth| and of the signed, of |estimated offset| and of the signed,
    /// over the `estimated` steps: what the estimate gets wrong against how the robot follows it.
    est_err: f32,
    est_err_signed: f32,
    est_off: f32,
    est_off_signed: f32,
    estimated: u32,
}

#[derive(Default)]
struct Diag {
    last: Option<StepRecord>,
    /// (true offset, measured offset, true heading, measured heading) per confident frame.
    pairs: Vec<(f32, f32, f32, f32)>,
    per_metre: Vec<Metre>,
    /// The free corridor's centre minus the planting midline (m), every 0.1 m of x from 0.
    free_offset: Vec<f32>,
    frames: bool,
    steps: bool,
    /// Frame numbers saved as /tmp/loop-diag-NNNN.png (env `DUMP=first-last`).
    dump: (u32, u32),
}

impl LoopObserver for Diag {
    fn on_start(&mut self, garden: &goji_sim::garden::Garden, _cfg: &LoopConfig) {
        println!("row {:?}", garden.spec.curve);
        let n = (garden.spec.row_length * 10.0) as usize + 1;
        self.free_offset = (0..n)
            .map(|i| {
                let x = i as f32 * 0.1;
                goji_sim::truth::free_centre(garden, x)
                    .map_or(0.0, |f| f.y - garden.corridor_centre(x).y)
            })
            .collect();
    }

    fn on_step(&mut self, s: &StepRecord) {
        self.last = Some(*s);
        let m = s.pose.position.x.max(0.0) as usize;
        if self.steps && (s.t * 100.0).round() as i32 % 10 == 0 {
            println!(
                "step t {:.1} x {:.2} ct {:+.3} he {:+.2}° est {:?} cmd ω {:+.4} v {:.2} yaw_rate {:+.4} odo−true yaw {:+.3}° y {:+.3}",
                s.t,
                s.pose.position.x,
                s.cross_track,
                s.heading_error.to_degrees(),
                s.estimate.map(|(e, h)| (
                    (e * 1000.0).round() / 1000.0,
                    (h.to_degrees() * 100.0).round() / 100.0
                )),
                s.command.yaw_rate,
                s.command.speed,
                s.pose.yaw_rate,
                (s.odometry.yaw - s.pose.yaw).to_degrees(),
                s.odometry.y - s.pose.position.y
            );
        }
        if self.per_metre.len() <= m {
            self.per_metre.resize(m + 1, Metre::default());
        }
        let free = self
            .free_offset
            .get((s.pose.position.x.max(0.0) * 10.0) as usize)
            .copied()
            .unwrap_or(0.0);
        if let Some(b) = self.per_metre.get_mut(m) {
            b.max = b.max.max(s.cross_track.abs());
            b.abs += s.cross_track.abs();
            b.signed += s.cross_track;
            b.steps += 1;
            b.free += free;
            if let Some((e, _)) = s.estimate {
                b.est_err += (e - s.cross_track).abs();
                b.est_err_signed += e - s.cross_track;
                b.est_off += e.abs();
                b.est_off_signed += e;
                b.estimated += 1;
            }
        }
    }

    fn on_frame_stages(&mut self, r: &FrameRecord, frame: &Frame, ws: &goji_core::Workspace) {
        if self.frames {
            // Plant share of the net output in 9-row bands around the line's upper three vertex
            // rows (far first): how much canopy bounds the corridor there.
            let (w, g) = (frame.width, ws.grey());
            let band = |row: usize| {
                let rows = row.saturating_sub(4)..(row + 5).min(frame.height);
                let n = rows.len() * w;
                let plant = rows
                    .flat_map(|y| g.get(y * w..(y + 1) * w).unwrap_or(&[]))
                    .filter(|&&v| v >= 128)
                    .count();
                plant as f32 / n.max(1) as f32
            };
            println!("bands {:.2} {:.2} {:.2}", band(0), band(69), band(138));
        }
        self.on_frame(r, frame);
    }

    fn on_frame(&mut self, r: &FrameRecord, frame: &Frame) {
        if (self.dump.0..=self.dump.1).contains(&r.index) {
            let path = std::path::PathBuf::from(format!("/tmp/loop-diag-{:04}.png", r.index));
            if let Err(e) = frame.save_png(&path) {
                eprintln!("{}: {e}", path.display());
            }
        }
        let Some(s) = self.last else { return };
        if let Some(g) = r.ground_line {
            // Measured offset of the robot from the line (+ = robot left) against the truth.
            self.pairs
                .push((s.cross_track, g.offset(), s.heading_error, g.heading()));
        }
        if self.frames {
            println!(
                "frame {:4} share {:.3} far {:4.2} x {:6.2} ct {:+.3} he {:+.2}° meas {} conf {:3} {:?} line_err {:?} oct {:?}",
                r.index,
                r.lower_plant_share,
                r.far_width.unwrap_or(f32::NAN),
                r.pose.position.x,
                s.cross_track,
                s.heading_error.to_degrees(),
                r.ground_line.map_or(
                    match r.measurement {
                        goji_sim::control::Measurement::Edge { line, left, .. } => format!(
                            "{} edge {:+.3} {:+.2}°",
                            if left { "left" } else { "right" },
                            line.offset(),
                            line.heading().to_degrees()
                        ),
                        _ => "none".to_string(),
                    },
                    |g| format!(
                        "{:+.3} {:+.2}° n{} {:.2}..{:.2}",
                        g.offset(),
                        g.heading().to_degrees(),
                        g.points,
                        g.range.0,
                        g.range.1
                    )
                ),
                r.detection.confidence,
                r.detection.no_line,
                r.line_error_px,
                r.detection.octagon.x.map(|v| v / 64),
            );
            println!(
                "      cmd κ {:+.4}/m est {:?} held {:?} truth cols {:?} detected {:?} sides {:?} inliers {:?}",
                s.command.yaw_rate / s.command.speed.max(1e-3),
                s.curvature.map(|k| (k * 1e4).round() / 1e4),
                s.held_curvature.map(|k| (k * 1e4).round() / 1e4),
                r.truth
                    .iter()
                    .map(|p| p.col.round() as i32)
                    .collect::<Vec<_>>(),
                r.detection.line.cols_q6.map(|c| c / 64),
                r.detection
                    .sides
                    .map(|l| l.map(|l| l.cols_q6.map(|c| c / 64))),
                r.detection.evidence.edge_inliers
            );
        }
    }

    fn on_event(&mut self, e: &LoopEvent) {
        if let LoopEvent::Contact { .. } = e {
            let s = self.last;
            println!(
                "{e:?} ct {:?} he {:?}",
                s.map(|s| s.cross_track),
                s.map(|s| s.heading_error.to_degrees())
            );
        } else {
            println!("{e:?}");
        }
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let name = a.get(1).map_or("straight", String::as_str);
    let seed: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let speed: f32 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let length: f32 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let threads: usize = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(1);
    let sc = Scenario::preset(name, seed)
        .and_then(|s| {
            s.with_options(&ScenarioOptions {
                speed: Some(speed),
                length: Some(length),
                ..ScenarioOptions::default()
            })
        })
        .expect("scenario");
    let mut cfg = LoopConfig::default();
    cfg.render.threads = threads;
    if let Ok(spec) = std::env::var("ODO") {
        cfg.odometry = goji_sim::odometry::parse_spec(&spec).expect("ODO");
    }
    if let Some(n) = std::env::var("GATE_RESET")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        cfg.control.gate_reset = n;
    }
    if let Some(w) = std::env::var("CLIPW").ok().and_then(|s| s.parse().ok()) {
        cfg.control.clipped_weight = w;
    }
    if let Some(v) = std::env::var("SIGMA_PER_M")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        cfg.control.sigma_per_m = v;
    }
    if let Some(v) = std::env::var("GATE").ok().and_then(|s| s.parse().ok()) {
        cfg.control.gate_offset = v;
    }
    // TUNE="name=value,name=value": any ControlParams field (see `goji sim --tune`).
    for kv in std::env::var("TUNE").unwrap_or_default().split(',') {
        if let Some((k, v)) = kv.split_once('=') {
            let v: f32 = v.parse().expect("TUNE value");
            cfg.control.set(k, v).expect("TUNE name");
        }
    }
    let mut d = Diag {
        frames: std::env::var_os("FRAMES").is_some(),
        steps: std::env::var_os("STEPS").is_some(),
        dump: std::env::var("DUMP")
            .ok()
            .and_then(|d| {
                let (a, b) = d.split_once('-')?;
                Some((a.parse().ok()?, b.parse().ok()?))
            })
            .unwrap_or((1, 0)),
        ..Diag::default()
    };
    let s = closed_loop::run(&sc, &closed_loop::default_weights(), &cfg, &mut d).expect("run");
    let n = d.pairs.len().max(1) as f32;
    let (mut be, mut bh, mut se, mut sh) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for &(te, me, th, mh) in &d.pairs {
        be += me - te;
        bh += mh - th;
        se += (me - te).powi(2);
        sh += (mh - th).powi(2);
    }
    println!(
        "measurement − truth over {} frames: offset bias {:+.2} cm rms {:.2} cm; heading bias {:+.2}° rms {:.2}°",
        d.pairs.len(),
        be / n * 100.0,
        (se / n).sqrt() * 100.0,
        (bh / n).to_degrees(),
        (sh / n).sqrt().to_degrees()
    );
    println!(
        "per metre of row (cm): max |cross-track| / mean |cross-track| / mean cross-track / free centre − midline / mean |estimate − truth| / mean |estimated offset|"
    );
    for (m, b) in d.per_metre.iter().enumerate() {
        if b.steps > 0 {
            let k = 100.0 / b.steps as f32;
            let ke = 100.0 / b.estimated.max(1) as f32;
            println!(
                "  {m:3} m  {:5.1} / {:4.1} / {:+5.1} / {:+5.1} / {:4.1} / {:4.1}",
                b.max * 100.0,
                b.abs * k,
                b.signed * k,
                b.free * k,
                b.est_err * ke,
                b.est_off * ke
            );
        }
    }
    let row = d.per_metre.iter().fold(Metre::default(), |a, b| Metre {
        signed: a.signed + b.signed,
        steps: a.steps + b.steps,
        est_err: a.est_err + b.est_err,
        est_err_signed: a.est_err_signed + b.est_err_signed,
        est_off: a.est_off + b.est_off,
        est_off_signed: a.est_off_signed + b.est_off_signed,
        estimated: a.estimated + b.estimated,
        ..a
    });
    let ke = 100.0 / row.estimated.max(1) as f32;
    println!(
        "whole row: mean cross-track {:+.2} cm, mean |estimate − truth| {:.2} cm ({:+.2} signed), mean |estimated offset| {:.2} cm ({:+.2} signed)",
        row.signed * 100.0 / row.steps.max(1) as f32,
        row.est_err * ke,
        row.est_err_signed * ke,
        row.est_off * ke,
        row.est_off_signed * ke
    );
    println!("{}", serde_json::to_string(&s).expect("json"));
}
