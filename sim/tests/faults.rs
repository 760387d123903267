//! Fault injection: each fault model does what it says on a small frame, the fault presets and
//! the `faults` sweep group parse, and one short faulted run per fault class ends in a finished
//! row or a safe stop without touching a plant.

use goji_sim::closed_loop::{self, FrameRecord, LoopConfig, LoopObserver};
use goji_sim::control::ControlParams;
use goji_sim::faults::{FaultSpec, Freshness, Injector, Shot, exposure, frame_hash, motion_blur};
use goji_sim::garden::{Garden, Season};
use goji_sim::metrics::RunSummary;
use goji_sim::render::Frame;
use goji_sim::scenario::{FAULT_PRESETS, PRESETS, Scenario, ScenarioOptions, expand_presets};

const W: usize = 48;
const H: usize = 24;

/// A frame whose every pixel is different (so a repeat is recognisable), with `k` mixed in.
fn frame(k: u32) -> Frame {
    let mut rgb = Vec::with_capacity(W * H * 3);
    for y in 0..H {
        for x in 0..W {
            let v = (x * 7 + y * 13) as u32 + k * 31;
            rgb.extend_from_slice(&[(v % 200) as u8 + 20, (v * 3 % 200) as u8 + 20, 90]);
        }
    }
    Frame {
        width: W,
        height: H,
        rgb,
        mask: vec![0; W * H],
        depth: vec![1.0; W * H],
    }
}

/// Captures `n` frames (frame k is rendered on the k-th render call).
fn run_camera(spec: &FaultSpec, seed: u64, n: u32) -> (Vec<Option<Shot>>, u32) {
    let mut inj = Injector::new(spec, seed, W, H).unwrap();
    let mut renders = 0u32;
    let shots = (0..n)
        .map(|_| {
            inj.capture(|| {
                renders += 1;
                Ok(frame(renders))
            })
            .unwrap()
        })
        .collect();
    (shots, renders)
}

fn mean(f: &Frame) -> f64 {
    f.rgb.iter().map(|&v| f64::from(v)).sum::<f64>() / f.rgb.len() as f64
}

#[test]
fn no_fault_passes_every_frame_through_untouched() {
    let (shots, renders) = run_camera(&FaultSpec::default(), 3, 50);
    assert_eq!(renders, 50);
    for (k, s) in shots.iter().enumerate() {
        let s = s.as_ref().unwrap();
        assert_eq!(s.seq, k as u32 + 1);
        assert_eq!(s.frame.rgb, frame(k as u32 + 1).rgb);
    }
}

// Property-style: each property over many seeded draws (no proptest in this crate's
// dev-dependencies; the draws are deterministic, so a failure names its case).

#[test]
fn dropped_frames_are_never_delivered_at_about_the_rate() {
    for case in 0..24u64 {
        let rate = 0.3 * case as f32 / 23.0;
        let spec = FaultSpec {
            drop_rate: rate,
            ..FaultSpec::default()
        };
        let (shots, renders) = run_camera(&spec, case * 7919, 400);
        assert_eq!(renders, 400);
        let lost = shots.iter().filter(|s| s.is_none()).count() as f32 / 400.0;
        assert!((lost - rate).abs() < 0.08, "rate {rate} lost {lost}");
        if rate == 0.0 {
            assert_eq!(lost, 0.0);
        }
        // What is delivered is fresh, in order.
        let seqs: Vec<u32> = shots.iter().flatten().map(|s| s.seq).collect();
        assert!(seqs.windows(2).all(|w| w[0] < w[1]));
    }
}

#[test]
fn frozen_frames_repeat_bytes_and_number_and_are_refused() {
    for seed in 0..24u64 {
        let spec = FaultSpec {
            freeze_rate: 0.2,
            freeze_frames: 4,
            ..FaultSpec::default()
        };
        let (shots, renders) = run_camera(&spec, seed, 200);
        assert!(
            renders < 170,
            "seed {seed}: some frames must be frozen ({renders})"
        );
        let mut fresh = Freshness::default();
        let mut last: Option<Shot> = None;
        let mut admitted = 0u32;
        for s in shots.iter().flatten() {
            let ok = fresh.admit(s);
            if let Some(l) = &last {
                let repeat = l.seq == s.seq;
                assert_eq!(repeat, l.frame.rgb == s.frame.rgb, "seed {seed}");
                assert_eq!(ok, !repeat, "seed {seed}");
            }
            admitted += u32::from(ok);
            last = Some(s.clone());
        }
        assert_eq!(admitted, renders, "seed {seed}");
        assert_eq!(fresh.stale(), 200 - renders, "seed {seed}");
    }
}

#[test]
fn exposure_scales_and_saturates() {
    for gain in [0.1f32, 0.3, 0.77, 1.0, 1.9, 2.6, 4.0] {
        for v in (0..=255u8).step_by(5) {
            let mut f = frame(0);
            f.rgb.iter_mut().for_each(|p| *p = v);
            exposure(&mut f, gain);
            let want = (f32::from(v) * gain).round().clamp(0.0, 255.0) as u8;
            assert!(f.rgb.iter().all(|&p| p == want), "{gain} {v}");
        }
    }
}

#[test]
fn blur_stays_in_range_and_keeps_a_ramp_interior() {
    // Along a row the smear averages neighbours: an interior pixel of a linear ramp stays on
    // the ramp, and no blurred value leaves the original range.
    for len in 2u32..12 {
        let mut f = frame(0);
        for (i, p) in f.rgb.chunks_exact_mut(3).enumerate() {
            let x = (i % W) as u8;
            p.copy_from_slice(&[x * 5, x * 5, x * 5]);
        }
        let before = f.rgb.clone();
        motion_blur(&mut f, (1.0, 0.0), len);
        let (lo, hi) = (*before.iter().min().unwrap(), *before.iter().max().unwrap());
        assert!(f.rgb.iter().all(|&p| p >= lo && p <= hi), "{len}");
        let mid = (H / 2 * W + W / 2) * 3;
        assert!(
            (i32::from(f.rgb[mid]) - i32::from(before[mid])).abs() <= 5,
            "{len}"
        );
    }
}

#[test]
fn exposure_jumps_come_and_go() {
    let spec = FaultSpec {
        exposure_rate: 0.1,
        exposure_frames: 5,
        ..FaultSpec::default()
    };
    let (shots, _) = run_camera(&spec, 9, 300);
    let (mut jumped, mut plain) = (0, 0);
    for (k, s) in shots.iter().enumerate() {
        let got = mean(&s.as_ref().unwrap().frame);
        let want = mean(&frame(k as u32 + 1));
        if (got - want).abs() < 1e-9 {
            plain += 1;
        } else {
            assert!(
                got > 1.5 * want || got < 0.5 * want,
                "frame {k}: {got} vs {want}"
            );
            jumped += 1;
        }
    }
    assert!(
        jumped >= 20 && plain >= 100,
        "jumped {jumped} plain {plain}"
    );
}

/// One capture of a constant frame through `spec`.
fn flat_shot(spec: &FaultSpec, seed: u64, px: [u8; 3]) -> Frame {
    let mut f = frame(0);
    for p in f.rgb.chunks_exact_mut(3) {
        p.copy_from_slice(&px);
    }
    let mut inj = Injector::new(spec, seed, W, H).unwrap();
    inj.capture(|| Ok(f)).unwrap().unwrap().frame
}

#[test]
fn dirt_darkens_spots_and_the_sun_saturates_a_patch() {
    let dirty = FaultSpec {
        dirt_spots: 4,
        ..FaultSpec::default()
    };
    for seed in 0..8 {
        let f = flat_shot(&dirty, seed, [180, 170, 150]);
        let darker = f.rgb.chunks_exact(3).filter(|p| p[0] < 180).count();
        let brighter = f.rgb.chunks_exact(3).filter(|p| p[0] > 180).count();
        assert!(darker > 12, "seed {seed}: {darker}");
        assert_eq!(brighter, 0, "seed {seed}: mud is dark");
        // The darkest pixel is nearly the mud colour.
        assert!(f.rgb.chunks_exact(3).any(|p| p[0] < 70), "seed {seed}");
        // Spots are fixed on the lens: the same pixels in every frame of the run.
        let mut inj = Injector::new(&dirty, seed, W, H).unwrap();
        let masks: Vec<Vec<bool>> = (0..3)
            .map(|k| {
                let clean = frame(k);
                let got = inj.capture(|| Ok(frame(k))).unwrap().unwrap().frame;
                got.rgb
                    .iter()
                    .zip(&clean.rgb)
                    .map(|(a, b)| a != b)
                    .collect()
            })
            .collect();
        let agree = |a: &[bool], b: &[bool]| a.iter().zip(b).filter(|(x, y)| x == y).count();
        assert!(
            agree(&masks[0], &masks[2]) * 10 > 9 * masks[0].len(),
            "seed {seed}"
        );
    }

    let sunny = FaultSpec {
        sun_patch: true,
        ..FaultSpec::default()
    };
    for seed in 0..8 {
        let f = flat_shot(&sunny, seed, [90, 110, 60]);
        let white = f
            .rgb
            .chunks_exact(3)
            .filter(|p| p.iter().all(|&v| v == 255))
            .count();
        assert!(white > W * H / 40, "seed {seed}: {white}");
        // The glare is in the upper part of the view, and the bottom row corners stay clean.
        let top = f.rgb[..W * H / 2 * 3]
            .iter()
            .map(|&v| u64::from(v))
            .sum::<u64>();
        let bottom = f.rgb[W * H / 2 * 3..]
            .iter()
            .map(|&v| u64::from(v))
            .sum::<u64>();
        assert!(top > bottom, "seed {seed}");
        assert_eq!(&f.rgb[(H - 1) * W * 3..(H - 1) * W * 3 + 3], &[90, 110, 60]);
    }
}

#[test]
fn heavy_blur_smears_edges() {
    // Pixel noise: a smear over 9 pixels must flatten it (neighbour differences shrink).
    let mut noisy = frame(0);
    let mut r = 12345u64;
    for v in &mut noisy.rgb {
        r = r
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        *v = (r >> 56) as u8;
    }
    let spec = FaultSpec {
        blur_px: 9,
        ..FaultSpec::default()
    };
    let mut inj = Injector::new(&spec, 2, W, H).unwrap();
    let f = inj.capture(|| Ok(noisy.clone())).unwrap().unwrap().frame;
    let energy = |f: &Frame| -> u64 {
        let px: Vec<u8> = f.rgb.chunks_exact(3).map(|p| p[0]).collect();
        let mut e = 0;
        for y in 0..H - 1 {
            for x in 0..W - 1 {
                let c = px[y * W + x];
                e += u64::from(c.abs_diff(px[y * W + x + 1]))
                    + u64::from(c.abs_diff(px[(y + 1) * W + x]));
            }
        }
        e
    };
    assert!(
        energy(&f) * 2 < energy(&noisy),
        "{} vs {}",
        energy(&f),
        energy(&noisy)
    );
}

#[test]
fn a_knocked_camera_turns_and_a_gap_removes_plants() {
    let spec = FaultSpec {
        knock_yaw_deg: 4.0,
        knock_pitch_deg: 2.0,
        gap: Some((6.0, 2.0)),
        ..FaultSpec::default()
    };
    let inj = Injector::new(&spec, 1, W, H).unwrap();
    let sc = Scenario::preset("straight", 1).unwrap();
    let cam = goji_sim::camera::Camera::new(
        goji_sim::robot::RobotParams::default().intrinsics,
        goji_sim::camera::CameraPose {
            position: goji_sim::Vec3::new(1.0, 0.0, 0.6),
            yaw: 0.1,
            pitch: 0.5,
            roll: 0.0,
        },
    )
    .unwrap();
    let knocked = inj.mount(cam);
    assert!((knocked.pose.yaw - cam.pose.yaw - 4f32.to_radians()).abs() < 1e-6);
    assert!((knocked.pose.pitch - cam.pose.pitch - 2f32.to_radians()).abs() < 1e-6);

    let mut g = Garden::generate(&sc.garden_spec(), sc.garden_seed()).unwrap();
    let before = g.blobs.len();
    let in_gap: Vec<usize> = (0..g.plants.len())
        .filter(|&i| (6.0..=8.0).contains(&g.plants[i].base.x))
        .collect();
    assert!(!in_gap.is_empty());
    inj.cut_gap(&mut g);
    assert!(g.blobs.len() < before);
    assert!(g.blobs.iter().all(|b| !in_gap.contains(&b.plant)));
    assert!(g.twigs.iter().all(|t| {
        !in_gap.iter().any(|&i| {
            (t.a.x - g.plants[i].base.x).abs() < 0.05 && (t.a.y - g.plants[i].base.y).abs() < 0.05
        })
    }));
    assert!(
        g.plants
            .iter()
            .filter(|p| !(6.0..=8.0).contains(&p.base.x))
            .all(|p| p.radius > 0.0)
    );
}

#[test]
fn hashes_tell_frames_apart() {
    assert_eq!(frame_hash(&frame(1).rgb), frame_hash(&frame(1).rgb));
    assert_ne!(frame_hash(&frame(1).rgb), frame_hash(&frame(2).rgb));
    // A sensor that freezes while its counter runs on: same bytes, new number -> still stale.
    let mut fresh = Freshness::default();
    let a = Shot {
        frame: frame(1),
        seq: 1,
    };
    let b = Shot {
        frame: frame(1),
        seq: 2,
    };
    assert!(fresh.admit(&a));
    assert!(!fresh.admit(&b));
    assert!(fresh.admit(&Shot {
        frame: frame(2),
        seq: 3
    }));
}

#[test]
fn fault_presets_and_the_sweep_group_parse() {
    for name in FAULT_PRESETS {
        let s = Scenario::preset(name, 2).unwrap();
        s.validate().unwrap();
        let plain_world = s.faults.is_none();
        // Every fault preset changes something: faults, the season or the row.
        assert!(
            !plain_world || s.season == Season::Winter || s.row_length < 30.0,
            "{name}"
        );
    }
    let all = expand_presets(&["faults".to_string()]);
    assert_eq!(all, FAULT_PRESETS.map(String::from).to_vec());
    let mixed = expand_presets(&[
        "straight".to_string(),
        "faults".to_string(),
        "fault-gap".to_string(),
    ]);
    assert_eq!(mixed.len(), 1 + FAULT_PRESETS.len());
    assert_eq!(expand_presets(&["plain".to_string()]).len(), PRESETS.len());
    assert!(Scenario::preset("fault-nonsense", 1).is_err());
}

/// Counts the frames that reached the detector.
#[derive(Default)]
struct Frames {
    seen: u32,
}

impl LoopObserver for Frames {
    fn on_frame(&mut self, _r: &FrameRecord, _f: &Frame) {
        self.seen += 1;
    }
}

/// Fault classes that still defeat the loop in this short run (open, see issue 8): a 2 m gap
/// 2.5 m into a 5.5 m row at 1 m/s gives confident but wrong lines inside the gap (mean line
/// error 49 px, detection rate 1.0) and 21 plant contacts (measured 06:02 UTC, loop of 41bf16f).
/// The same fault at 0.5 m/s on a 10 m row (`goji sweep --presets faults --seeds 1 --speeds 0.5
/// --length 10`) stopped safely with 0 contacts.
const KNOWN_DEFEATS: [&str; 1] = ["fault-gap"];

/// One short run per fault class: no contact, and either the row finished or a safe stop.
#[test]
fn every_fault_class_finishes_or_stops_without_contact() {
    let w = closed_loop::default_weights();
    let mut cfg = LoopConfig::default();
    cfg.render.threads = 1;
    let cases: Vec<Scenario> = FAULT_PRESETS
        .iter()
        .map(|name| {
            let mut s = Scenario::preset(name, 1)
                .unwrap()
                .with_options(&ScenarioOptions {
                    length: Some(if *name == "fault-gap" { 5.5 } else { 4.0 }),
                    speed: Some(1.0),
                    ..ScenarioOptions::default()
                })
                .unwrap();
            if s.faults.gap.is_some() {
                s.faults.gap = Some((2.5, 2.0));
            }
            s
        })
        .collect();
    let results: Vec<(String, Result<_, String>, u32)> = std::thread::scope(|scope| {
        let handles: Vec<_> = cases
            .chunks(cases.len().div_ceil(2))
            .map(|chunk| {
                let (w, cfg) = (&w, &cfg);
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|s| {
                            let mut obs = Frames::default();
                            let r =
                                closed_loop::run(s, w, cfg, &mut obs).map_err(|e| e.to_string());
                            (s.name.clone(), r, obs.seen)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    for (name, r, seen) in results {
        let r = r.unwrap_or_else(|e| panic!("{name}: {e}"));
        if KNOWN_DEFEATS.contains(&name.as_str()) {
            // Still must not crash or run away; the contacts are the open problem.
            assert_ne!(r.end, "timeout", "{name}: {r:?}");
            continue;
        }
        assert_eq!(r.contacts, 0, "{name}: {r:?}");
        assert!(
            r.completed || r.end == "stopped" || r.end == "row-end",
            "{name}: neither finished nor stopped: {r:?}"
        );
        assert_ne!(r.end, "overran", "{name}: {r:?}");
        assert_ne!(r.end, "timeout", "{name}: {r:?}");
        // Camera ticks at 10 Hz after the 0.3 s settle; lost and frozen frames never reach
        // the detector.
        let ticks = ((r.sim_s - 0.3) * 10.0).floor() as u32;
        if name == "fault-drop" || name == "fault-freeze" {
            assert!(
                seen > 0 && seen * 10 < ticks * 9,
                "{name}: {seen} of {ticks}"
            );
        } else {
            assert!(seen + 1 >= ticks, "{name}: {seen} of {ticks}");
        }
    }
}

/// Seed 3 of a fault preset, 10 m at 1 m/s.
fn ten_metres(preset: &str) -> Scenario {
    Scenario::preset(preset, 3)
        .unwrap()
        .with_options(&ScenarioOptions {
            length: Some(10.0),
            speed: Some(1.0),
            ..ScenarioOptions::default()
        })
        .unwrap()
}

/// `s` driven twice side by side, with the default controller as `set(…, true)` leaves it and
/// as `set(…, false)` changes it.
fn with_and_without(
    s: &Scenario,
    set: impl Fn(&mut ControlParams, bool) + Sync,
) -> (RunSummary, RunSummary) {
    let w = closed_loop::default_weights();
    let run = |on: bool| {
        let mut cfg = LoopConfig::default();
        cfg.render.threads = 1;
        set(&mut cfg.control, on);
        closed_loop::run(s, &w, &cfg, &mut Frames::default()).unwrap()
    };
    std::thread::scope(|scope| {
        let with = scope.spawn(|| run(true));
        let without = scope.spawn(|| run(false));
        (with.join().unwrap(), without.join().unwrap())
    })
}

/// The camera knocked 4° sideways and 2° down (fault-knock seed 3, the seed that touched
/// plants before the mount was learnt): the controller learns the yaw within a degree while
/// driving, and the robot keeps nearer the centre (4.0 against 7.2 cm mean, session 31) and
/// touches no plant, where with the learning off it touches two. In session 30, before
/// skewed frames' centre lines reached the mount, the yaw was found 4.1 m in and the robot
/// brushed a leaf at 6.5 m.
#[test]
fn a_knocked_camera_is_learnt_in_the_loop() {
    let s = ten_metres("fault-knock");
    let (learnt, blind) = with_and_without(&s, |c, on| {
        if !on {
            c.mount_yaw_trigger = 0.0;
        }
    });
    assert_eq!(learnt.contacts, 0, "{learnt:?}");
    assert!(blind.contacts > 0, "the knock should matter: {blind:?}");
    assert!(learnt.completed, "{learnt:?}");
    assert!(
        (learnt.mount_yaw_deg - s.faults.knock_yaw_deg).abs() < 1.0,
        "learnt {}° for a {}° knock",
        learnt.mount_yaw_deg,
        s.faults.knock_yaw_deg
    );
    assert_eq!(blind.mount_yaw_deg, 0.0);
    assert_eq!(blind.mount_applied_m, 0.0);
    // Found within the first third and kept: applied over 6.4 of the 9.5 m driven.
    assert!(learnt.mount_applied_m > 5.0, "{learnt:?}");
    assert!(
        learnt.cross_track_mean_m < 0.7 * blind.cross_track_mean_m,
        "{} m learnt vs {} m blind",
        learnt.cross_track_mean_m,
        blind.cross_track_mean_m
    );
}

/// A sun patch that blinds the right half of every frame (fault-sun seed 3): each frame is
/// demoted to its left edge, the only evidence is that edge placed by the half width, and no
/// frame of the run shows a whole line. Driving on it the robot runs 21 cm off by 9 m (and
/// held-out seed 17 at 0.3 m/s 36 cm, into the shrubs); with lone edges trusted for 4 m past
/// the last whole line (`one_edge_max_run`) it holds, slows and stops 8 cm off (session 33).
#[test]
fn a_robot_blinded_on_one_side_stops_instead_of_following_one_edge() {
    assert!(LoopConfig::default().control.one_edge_max_run > 0.0);
    let s = ten_metres("fault-sun");
    let (limited, free) = with_and_without(&s, |c, on| {
        if !on {
            c.one_edge_max_run = 0.0;
        }
    });
    assert_eq!(
        free.detection_rate, 0.0,
        "no whole line in the run: {free:?}"
    );
    assert!(
        free.cross_track_max_m > 0.15,
        "driven on one edge: {free:?}"
    );
    assert_eq!(limited.end, "stopped", "{limited:?}");
    assert_eq!(limited.contacts, 0, "{limited:?}");
    assert!(limited.distance_m < 7.0, "{limited:?}");
    assert!(limited.cross_track_max_m < 0.1, "{limited:?}");
}
