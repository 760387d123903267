//! Writes short recordings with the real detector's output and reads them back with Rerun's own
//! decoder (`goji_viz::inspect`): every entity path is there with the expected rows per
//! timeline; a flushed prefix survives; a file cut anywhere decodes to a prefix.

use std::path::PathBuf;

use goji_core::rng::SplitMix64;
use goji_core::{DetectorConfig, FrameView, HEIGHT, WIDTH, Workspace};
use goji_viz::inspect::read_rrd;
use goji_viz::{
    CameraImage, FRAME, GA_GENERATION, GardenScene, Ground, Level, Pinhole, Pose3, Recorder,
    SIM_TIME, Shrub, Sink,
};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("goji-viz-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A corridor picture: green shrub bands left and right, brown soil between, narrowing upwards.
fn corridor(shift: usize) -> Vec<u8> {
    let mut rgb = vec![0u8; WIDTH * HEIGHT * 3];
    for y in 0..HEIGHT {
        let half = 40 + y * 100 / HEIGHT;
        let centre = WIDTH / 2 + shift;
        for x in 0..WIDTH {
            let soil = x + half > centre && x < centre + half;
            let c = if soil { [120, 90, 60] } else { [40, 140, 40] };
            rgb[(y * WIDTH + x) * 3..][..3].copy_from_slice(&c);
        }
    }
    rgb
}

fn scene() -> GardenScene {
    GardenScene {
        shrubs: vec![
            Shrub {
                centre: [1.0, 0.7, 0.5],
                half_size: [0.3, 0.3, 0.5],
                colour: [40, 140, 40],
            },
            Shrub {
                centre: [1.0, -0.7, 0.5],
                half_size: [0.3, 0.3, 0.5],
                colour: [40, 140, 40],
            },
        ],
        ground: Some(Ground {
            origin: [0.0, -2.0],
            cell: 0.5,
            nx: 3,
            ny: 2,
            heights: vec![0.0; 6],
            colour: [120, 90, 60],
        }),
        row_centre: vec![[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]],
        robot_box_centre: [0.0, 0.0, 0.25],
        robot_half_size: [0.4, 0.3, 0.17],
    }
}

/// Logs `steps` physics steps and `frames` camera frames (one every 10 steps) like the closed
/// loop does, with a GA run on frame 1.
fn record(rec: &mut Recorder, steps: u32, frames: u32) {
    let weights = goji_core::weights::builtin();
    let cfg = DetectorConfig::DEFAULT;
    let mut ws = Box::new(Workspace::new());
    rec.log_garden(&scene()).unwrap();
    let mut track = Vec::new();
    for step in 0..steps {
        let t = f64::from(step) * 0.01;
        if step % 10 == 0 && step / 10 < frames {
            let f = step / 10;
            rec.at_frame(f, Some(t));
            let rgb = corridor(f as usize);
            let view = FrameView::new(&rgb, WIDTH, HEIGHT).unwrap();
            let mut rng = SplitMix64::new(7);
            let mut best = Vec::new();
            let mut obs = |g: u16, fit: goji_core::octagon::Fitness| best.push((g, fit.as_f32()));
            let det = ws
                .detect_observed(&weights, &view, &cfg, &mut rng, None, Some(&mut obs))
                .unwrap();
            let image = CameraImage::Rgb {
                rgb: &rgb,
                width: WIDTH as u32,
                height: HEIGHT as u32,
            };
            rec.log_camera_image(&image).unwrap();
            rec.log_stages(ws.grey(), ws.plant_mask(), ws.soil_mask())
                .unwrap();
            rec.log_detection(&det).unwrap();
            rec.log_truth_line(&[[208.0, 0.5], [208.0, 207.5]]).unwrap();
            let body = Pose3::from_yaw_pitch_roll([t as f32, 0.0, 0.0], 0.0, 0.0, 0.0);
            let cam = Pose3::from_yaw_pitch_roll([t as f32 + 0.4, 0.0, 0.9], 0.0, 0.5, 0.0);
            rec.log_robot_camera(
                &cam.relative_to(&body),
                Pinhole {
                    focal_px: 300.0,
                    width: WIDTH as u32,
                    height: HEIGHT as u32,
                },
                &image,
            )
            .unwrap();
            track.push([t as f32, 0.0, 0.0]);
            rec.log_driven(&track).unwrap();
            rec.scalar("time/detect_ms", 1.0).unwrap();
            if f == 1 {
                assert!(best.len() >= 4, "the GA ran on this frame: {best:?}");
                rec.log_ga_run(&best[..4]).unwrap();
            }
            rec.end_frame().unwrap();
        }
        rec.at_step(t);
        rec.log_robot(&Pose3::from_yaw_pitch_roll(
            [t as f32, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        ))
        .unwrap();
        rec.scalar("cross_track_m", 0.01 * t).unwrap();
        if step == 5 {
            rec.event(Level::Warn, "contact: test").unwrap();
        }
    }
}

const PER_FRAME: [&str; 11] = [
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
    "metrics/time/detect_ms",
];

#[test]
fn a_recording_reads_back_with_every_entity_and_row_count() {
    let path = tmp("roundtrip.rrd");
    let mut rec = Recorder::create("goji-viz-test", &Sink::File(path.clone()), SIM_TIME).unwrap();
    record(&mut rec, 30, 3);
    rec.finish().unwrap();

    let c = read_rrd(&path).unwrap();
    assert_eq!(c.cut, None, "a finished file decodes to the end");
    assert!(c.blueprint_chunks > 0, "the blueprint is in the file");
    for e in PER_FRAME {
        assert_eq!(c.times(e, FRAME), &[0, 1, 2], "{e} on frame");
        assert_eq!(c.rows(e, SIM_TIME), 3, "{e} on sim_time");
    }
    // Transform, pinhole and image: three rows a frame at world/robot/camera.
    assert_eq!(c.rows("world/robot/camera", FRAME), 9);
    // Step data sits on sim_time only.
    for e in ["world/robot", "metrics/cross_track_m"] {
        assert_eq!(c.rows(e, SIM_TIME), 30, "{e}");
        assert_eq!(c.rows(e, FRAME), 0, "{e}");
    }
    let ev = c.times("events", SIM_TIME);
    assert!(
        ev.len() == 1 && (49_999_999..=50_000_001).contains(&ev[0]),
        "one event at 0.05 s (ns): {ev:?}"
    );
    for e in [
        "world/garden/shrubs",
        "world/garden/ground",
        "world/path/truth",
        "world/robot/body",
        "world",
    ] {
        assert_eq!(c.entities[e].static_rows, 1, "{e} is static");
        assert!(c.entities[e].times.is_empty(), "{e} has no timeline");
    }
    assert_eq!(c.times("ga/best_fitness", GA_GENERATION), &[0, 1, 2, 3]);
    assert_eq!(
        c.times("ga/best_fitness", FRAME),
        &[1, 1, 1, 1],
        "the GA run of frame 1"
    );
    assert!(!c.entities.contains_key("log_tick"));
}

#[test]
fn flushed_frames_survive_in_a_file_that_is_still_open() {
    let path = tmp("open.rrd");
    let mut rec = Recorder::create("goji-viz-test", &Sink::File(path.clone()), SIM_TIME)
        .unwrap()
        .with_flush_every(2);
    record(&mut rec, 41, 5);
    // Five frames, flushed after the second and the fourth; frame 4 may or may not be out.
    let c = read_rrd(&path).unwrap();
    let frames = c.times("camera/image", FRAME);
    assert!(
        frames.starts_with(&[0, 1, 2, 3]),
        "frames before the last flush: {frames:?}"
    );
    drop(rec);
}

#[test]
fn a_file_cut_anywhere_decodes_to_a_prefix() {
    let path = tmp("whole.rrd");
    let mut rec = Recorder::create("goji-viz-test", &Sink::File(path.clone()), SIM_TIME)
        .unwrap()
        .with_flush_every(1);
    record(&mut rec, 50, 5);
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut last = 0;
    for k in 1..=9 {
        let cut = tmp(&format!("cut{k}.rrd"));
        std::fs::write(&cut, &bytes[..bytes.len() * k / 10]).unwrap();
        let c = read_rrd(&cut).unwrap();
        let frames = c.times("camera/image", FRAME);
        assert_eq!(frames, &(0..frames.len() as i64).collect::<Vec<_>>()[..]);
        assert!(
            frames.len() >= last,
            "a longer prefix never holds fewer frames"
        );
        last = frames.len();
    }
    assert!(last >= 3, "90 % of the file holds most frames, got {last}");
}

#[test]
fn mismatched_inputs_are_errors_not_panics() {
    let path = tmp("bad.rrd");
    let rec = Recorder::create("goji-viz-test", &Sink::File(path), FRAME).unwrap();
    let img = CameraImage::Rgb {
        rgb: &[0; 10],
        width: 4,
        height: 4,
    };
    assert!(rec.log_camera_image(&img).is_err());
    let m = goji_core::Mask::new(goji_core::Geometry::DEFAULT);
    assert!(rec.log_stages(&[0; 5], &m, &m).is_err());
    let mut bad = scene();
    bad.ground.as_mut().unwrap().heights.pop();
    assert!(rec.log_garden(&bad).is_err());
    assert_eq!(
        Sink::url(Some("10.0.0.2:9877")),
        "rerun+http://10.0.0.2:9877/proxy"
    );
    assert_eq!(Sink::url(None), rerun_default());
}

fn rerun_default() -> String {
    "rerun+http://127.0.0.1:9876/proxy".to_string()
}
