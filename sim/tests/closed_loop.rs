//! Closed-loop runs on short seeded rows: the robot follows the row without touching plants,
//! with bounded error, the same seed gives the same track bit for bit, and bad options fail
//! with the option named.

use goji_sim::SimError;
use goji_sim::closed_loop::{self, LoopConfig, LoopObserver, NoObserver, StepRecord};
use goji_sim::odometry::OdometryNoise;
use goji_sim::scenario::{Scenario, ScenarioOptions};

fn short(name: &str, seed: u64, speed: f32) -> Scenario {
    Scenario::preset(name, seed)
        .unwrap()
        .with_options(&ScenarioOptions {
            length: Some(4.0),
            speed: Some(speed),
            ..ScenarioOptions::default()
        })
        .unwrap()
}

fn cfg() -> LoopConfig {
    let mut c = LoopConfig::default();
    c.render.threads = 2;
    c
}

#[derive(Default)]
struct Track(Vec<[u32; 4]>);

impl LoopObserver for Track {
    fn on_step(&mut self, s: &StepRecord) {
        let p = s.pose.position;
        self.0.push([
            p.x.to_bits(),
            p.y.to_bits(),
            p.z.to_bits(),
            s.pose.yaw.to_bits(),
        ]);
    }
}

#[test]
fn a_short_straight_row_is_followed_without_contacts_and_the_track_is_reproducible() {
    let sc = short("straight", 2, 1.0);
    let w = closed_loop::default_weights();
    let (mut a, mut b) = (Track::default(), Track::default());
    let ra = closed_loop::run(&sc, &w, &cfg(), &mut a).unwrap();
    let rb = closed_loop::run(&sc, &w, &cfg(), &mut b).unwrap();
    assert!(ra.completed, "{ra:?}");
    assert_eq!(ra.contacts, 0, "{ra:?}");
    assert!(ra.cross_track_max_m < 0.10, "{ra:?}");
    assert!(ra.heading_rms_deg < 3.0, "{ra:?}");
    assert_eq!(
        ra.mount_applied_m, 0.0,
        "a sound camera stays on its nominal mount"
    );
    assert!(ra.frames > 20);
    assert!(a.0.len() > 300);
    assert_eq!(a.0, b.0, "same seed, same track");
    assert_eq!(ra.contacts, rb.contacts);
    assert_eq!(
        ra.cross_track_mean_m.to_bits(),
        rb.cross_track_mean_m.to_bits()
    );
}

#[test]
fn a_slow_curved_row_is_followed_without_contacts() {
    let r = closed_loop::run(
        &short("curved", 3, 0.3),
        &closed_loop::default_weights(),
        &cfg(),
        &mut NoObserver,
    )
    .unwrap();
    assert_eq!(r.contacts, 0, "{r:?}");
    assert!(r.cross_track_max_m < 0.10, "{r:?}");
    // Stopped at the row's end, not where the last plants left the view 0.7 m before it.
    assert!(r.completed && r.end == "row-end", "{r:?}");
    assert_eq!(r.mount_applied_m, 0.0, "{r:?}");
}

/// The largest distance (m) and heading difference (rad) between dead reckoning and the truth.
#[derive(Default)]
struct Drift(f32, f32);

impl LoopObserver for Drift {
    fn on_step(&mut self, s: &StepRecord) {
        let (distance, heading) = s.odometry_drift();
        self.0 = self.0.max(distance);
        self.1 = self.1.max(heading.abs());
    }
}

#[test]
fn dead_reckoning_follows_the_body_and_drifts_only_by_its_noise() {
    let sc = short("bumpy", 1, 1.0);
    let w = closed_loop::default_weights();
    let drift = |noise: Option<OdometryNoise>| {
        let mut d = Drift::default();
        let c = LoopConfig {
            odometry: noise,
            ..cfg()
        };
        let r = closed_loop::run(&sc, &w, &c, &mut d).unwrap();
        assert!(r.completed && r.contacts == 0, "{r:?}");
        d
    };
    let exact = drift(Some(OdometryNoise {
        gyro_bias: 0.0,
        gyro_noise: 0.0,
        scale: 0.0,
    }));
    // Without noise only the unseen sideways slip remains: 6 mm over this bumpy 4 m row.
    assert!(
        exact.0 < 0.015 && exact.1 < 0.05f32.to_radians(),
        "{:?}",
        (exact.0, exact.1)
    );
    let ideal = drift(None);
    assert_eq!((ideal.0, ideal.1), (0.0, 0.0));
    // A gyro biased by 1°/s turns the odometry frame by about 4° over the 4 m row's 4 s.
    let biased = drift(Some(OdometryNoise {
        gyro_bias: 1f32.to_radians(),
        gyro_noise: 0.0,
        scale: 0.0,
    }));
    assert!(biased.1 > 1f32.to_radians(), "{}", biased.1.to_degrees());
}

#[test]
fn bad_loop_settings_are_rejected_by_name() {
    let sc = short("straight", 1, 0.5);
    let w = closed_loop::default_weights();
    let bad = [
        (
            LoopConfig {
                camera_hz: 7.0,
                ..cfg()
            },
            "camera_hz",
        ),
        (
            LoopConfig {
                latency_s: -0.1,
                ..cfg()
            },
            "latency_s",
        ),
        (
            LoopConfig {
                physics_hz: f32::NAN,
                ..cfg()
            },
            "physics_hz",
        ),
        (
            {
                let mut c = cfg();
                c.control.window = 0.0;
                c
            },
            "control.window",
        ),
        (
            {
                let mut c = cfg();
                c.control.rate_window = -1.0;
                c
            },
            "control.rate_window",
        ),
        (
            LoopConfig {
                odometry: Some(OdometryNoise {
                    scale: -0.5,
                    ..OdometryNoise::default()
                }),
                ..cfg()
            },
            "odometry.scale",
        ),
    ];
    for (c, field) in bad {
        match closed_loop::run(&sc, &w, &c, &mut NoObserver) {
            Err(SimError::InvalidSpec { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn a_bad_odometry_spec_is_named_on_the_command_line() {
    for (spec, says) in [
        ("wheel=1", "unknown \"wheel\""),
        ("scale=-1", "odometry.scale"),
        ("gyro_bias", "expected NAME=VALUE"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_goji"))
            .args(["sim", "--length", "3", "--odometry", spec])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{spec}: exited 0");
        assert!(
            err.contains("odometry") && err.contains(says),
            "{spec}: {err}"
        );
    }
}

#[test]
fn a_sweep_can_hold_out_seeds_and_says_when_they_run_out() {
    let json = std::env::temp_dir().join(format!("goji-sweep-first-{}.json", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_goji"))
        .args([
            "sweep",
            "--presets",
            "fault-row-end",
            "--speeds",
            "1",
            "--length",
            "3",
        ])
        .args([
            "--first-seed",
            "11",
            "--seeds",
            "2",
            "--jobs",
            "2",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&json).unwrap();
    std::fs::remove_file(&json).ok();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let seeds: Vec<u64> = v["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [11, 12]);

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_goji"))
        .args([
            "sweep",
            "--first-seed",
            &u64::MAX.to_string(),
            "--seeds",
            "2",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--first-seed"),
        "{err}"
    );
}
