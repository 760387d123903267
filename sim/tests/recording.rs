//! Rerun recordings of closed-loop runs, read back with Rerun's own decoder: one row per step or
//! frame on the right timelines, and a `goji sim --rrd` process killed with SIGKILL mid-run
//! leaves a file that still holds every frame it had flushed.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use goji_core::Workspace;
use goji_sim::Garden;
use goji_sim::closed_loop::{self, FrameRecord, LoopConfig, LoopEvent, LoopObserver, StepRecord};
use goji_sim::recording::LoopRecorder;
use goji_sim::render::Frame;
use goji_sim::scenario::{Scenario, ScenarioOptions};
use goji_viz::inspect::read_rrd;
use goji_viz::{FRAME, Recorder, SIM_TIME, Sink};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("goji-sim-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Forwards to the recorder and counts what it forwarded.
struct Counting {
    inner: LoopRecorder,
    steps: usize,
    /// Steps at which the controller had an estimate.
    estimated: usize,
    frames: usize,
    low: usize,
    events: usize,
}

impl LoopObserver for Counting {
    fn on_start(&mut self, garden: &Garden, cfg: &LoopConfig) {
        self.inner.on_start(garden, cfg);
    }
    fn on_step(&mut self, s: &StepRecord) {
        self.steps += 1;
        self.estimated += usize::from(s.estimate.is_some());
        self.inner.on_step(s);
    }
    fn on_frame_stages(&mut self, r: &FrameRecord, f: &Frame, ws: &Workspace) {
        self.frames += 1;
        self.low += usize::from(r.detection.no_line.is_some());
        self.inner.on_frame_stages(r, f, ws);
    }
    fn on_event(&mut self, e: &LoopEvent) {
        self.events += 1;
        self.inner.on_event(e);
    }
}

#[test]
fn a_closed_loop_recording_has_one_row_per_step_and_frame() {
    let sc = Scenario::preset("straight", 2)
        .unwrap()
        .with_options(&ScenarioOptions {
            length: Some(3.0),
            speed: Some(1.0),
            ..ScenarioOptions::default()
        })
        .unwrap();
    let mut cfg = LoopConfig::default();
    cfg.render.threads = 2;
    let path = tmp("loop.rrd");
    let rec = Recorder::create("goji-sim-test", &Sink::File(path.clone()), SIM_TIME).unwrap();
    let mut obs = Counting {
        inner: LoopRecorder::new(rec),
        steps: 0,
        estimated: 0,
        frames: 0,
        low: 0,
        events: 0,
    };
    let s = closed_loop::run(&sc, &closed_loop::default_weights(), &cfg, &mut obs).unwrap();
    let (steps, estimated, frames, low, events) =
        (obs.steps, obs.estimated, obs.frames, obs.low, obs.events);
    obs.inner.finish().unwrap();
    assert_eq!(frames, s.frames as usize);
    assert!(frames > 10 && steps > 100, "{frames} frames, {steps} steps");

    let c = read_rrd(&path).unwrap();
    assert_eq!(c.cut, None);
    let all: Vec<i64> = (0..frames as i64).collect();
    for e in [
        "camera/image",
        "camera/net",
        "camera/otsu",
        "camera/soil",
        "camera/edges",
        "camera/octagon",
        "camera/line",
        "camera/truth",
        "world/path/driven",
        "metrics/fitness",
        "metrics/confidence",
        "metrics/time/render_ms",
        "metrics/time/segment_ms",
        "metrics/time/fit_ms",
    ] {
        assert_eq!(c.times(e, FRAME), &all[..], "{e} on frame");
        assert_eq!(c.rows(e, SIM_TIME), frames, "{e} on sim_time");
    }
    assert_eq!(c.rows("world/robot/camera", FRAME), 3 * frames);
    for e in [
        "world/robot",
        "metrics/cross_track_m",
        "metrics/heading_error_deg",
        "metrics/command/yaw_rate_rad_s",
        "metrics/command/bend_yaw_rate_rad_s",
        "metrics/command/turn_efficiency",
        "metrics/odometry/drift_m",
        "metrics/odometry/heading_drift_deg",
    ] {
        assert_eq!(c.rows(e, SIM_TIME), steps, "{e} on sim_time");
        assert_eq!(c.rows(e, FRAME), 0, "{e} not on frame");
    }
    // The controller's belief beside the truth, from its first estimate on.
    assert!(
        estimated > steps / 2,
        "{estimated} of {steps} steps estimated"
    );
    for e in [
        "metrics/estimate/cross_track_m",
        "metrics/estimate/heading_error_deg",
    ] {
        assert_eq!(c.rows(e, SIM_TIME), estimated, "{e} on sim_time");
        assert_eq!(c.rows(e, FRAME), 0, "{e} not on frame");
    }
    // Gate changes, contacts and the end, plus one warning per frame without a line.
    assert!(events >= 2, "at least a gate change and the end");
    assert_eq!(c.rows("events", SIM_TIME), events + low);
    for e in [
        "world/garden/shrubs",
        "world/garden/ground",
        "world/path/truth",
        "world/robot/body",
    ] {
        assert_eq!(c.entities[e].static_rows, 1, "{e} static");
    }
}

#[test]
fn a_killed_goji_sim_keeps_every_frame_before_its_last_flush() {
    let path = tmp("killed.rrd");
    let mut child = Command::new(env!("CARGO_BIN_EXE_goji"))
        .args([
            "sim",
            "--scenario",
            "straight",
            "--length",
            "30",
            "--threads",
            "2",
        ])
        .arg("--rrd")
        .arg(&path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let seen = loop {
        std::thread::sleep(Duration::from_millis(300));
        assert!(
            child.try_wait().unwrap().is_none(),
            "the 30 m run ended before it was killed"
        );
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "no frames after 10 min"
        );
        if !path.exists() {
            continue;
        }
        let frames = read_rrd(&path)
            .unwrap()
            .times("camera/image", FRAME)
            .to_vec();
        // A frame past the second flush (every 10 frames) is out, so that flush returned: kill.
        if frames.len() > 2 * goji_viz::DEFAULT_FLUSH_EVERY as usize {
            break frames;
        }
    };
    child.kill().unwrap(); // SIGKILL: no destructor, no footer.
    child.wait().unwrap();

    let c = read_rrd(&path).unwrap();
    let frames = c.times("camera/image", FRAME);
    assert!(
        frames.starts_with(&seen),
        "everything read before the kill is still there: {} then {}",
        seen.len(),
        frames.len()
    );
    assert_eq!(frames, &(0..frames.len() as i64).collect::<Vec<_>>()[..]);
    // Rerun writes in the background too, so the last frame's image on disk does not mean its
    // own flush ran: only that the flush before that frame began had returned.
    let every = goji_viz::DEFAULT_FLUSH_EVERY as usize;
    let flushed = (frames.len() - 1) / every * every;
    assert!(flushed >= 2 * every, "{flushed} frames surely flushed");
    for e in [
        "camera/soil",
        "camera/octagon",
        "camera/line",
        "world/robot/camera",
    ] {
        let t = c.times(e, FRAME);
        assert!(
            t.len() >= flushed * if e == "world/robot/camera" { 3 } else { 1 },
            "{e}: {} rows for {} flushed frames",
            t.len(),
            flushed
        );
    }
    assert!(c.entities["world/garden/shrubs"].static_rows == 1);
}
