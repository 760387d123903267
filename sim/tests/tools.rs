//! Host tools end to end: training, quantisation, `goji eval --json`, bad datasets, `goji detect`.
//! Tiny datasets (a few rendered frames, a few epochs) keep the suite fast.

use goji_core::weights::Weights;
use goji_sim::dataset::{DatasetSpec, write_dataset};
use goji_sim::tools::ToolError;
use goji_sim::tools::eval::{fit_line, line_errors, median};
use goji_sim::tools::images::{self, Split, load_frames, select};
use goji_sim::tools::train::{
    TrainOptions, compare_precision, max_quantisation_error, mean_loss, quantise_trained,
    sample_frames, train,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// A fresh empty folder under the system temp dir, unique per test and process.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("goji-tools-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Four rendered frames (one per lighting category), rendered once per test binary.
fn dataset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = scratch("dataset");
        let spec = DatasetSpec {
            n: 4,
            seed: 21,
            threads: 2,
            ..DatasetSpec::default()
        };
        write_dataset(&d, &spec, &|| {}).unwrap();
        d
    })
}

fn copy_dataset(name: &str) -> PathBuf {
    let d = scratch(name);
    for e in std::fs::read_dir(dataset()).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, d.join(p.file_name().unwrap())).unwrap();
    }
    d
}

fn goji(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_goji"))
        .args(args)
        .output()
        .unwrap()
}

fn small_opts() -> TrainOptions {
    TrainOptions {
        epochs: 4,
        pixels_per_image: 1500,
        ..TrainOptions::default()
    }
}

#[test]
fn training_reduces_the_loss_and_beats_a_trivial_classifier() {
    let frames = load_frames(&select(dataset(), Split::All).unwrap()).unwrap();
    let opts = small_opts();
    let samples = sample_frames(&frames, &opts).unwrap();
    assert_eq!(samples.len(), 4 * 1500);
    let plant = samples.iter().filter(|s| s.plant).count();
    assert_eq!(plant, 4 * 750, "balanced sampling");
    let (net, losses) = train(&samples, &opts, |_, _| {}).unwrap();
    assert_eq!(losses.len(), 4);
    assert!(
        losses.last().unwrap() < &(0.6 * losses[0]),
        "loss did not fall: {losses:?}"
    );
    // A constant output c has loss ½c² on soil and ½(1−c)² on plant: at best 1/16 on balanced
    // samples.
    let trained = mean_loss(&net, &samples);
    assert!(trained < 0.5 / 16.0, "trained loss {trained}");

    let weights = quantise_trained(&net, &opts).unwrap();
    for r in compare_precision(&net, &weights, &frames).unwrap() {
        let f = frames.iter().find(|f| f.files.name == r.name).unwrap();
        let p = f.plant.iter().filter(|&&p| p).count() as f64 / f.plant.len() as f64;
        let trivial = p.max(1.0 - p);
        // Frames are mostly soil, so "all soil" already scores ~90 %: the net must make at most
        // 60 % of the trivial classifier's errors.
        let bound = 1.0 - 0.6 * (1.0 - trivial);
        assert!(
            r.fixed > bound && r.float > bound,
            "{}: float {:.4} fixed {:.4} trivial {:.4}",
            r.name,
            r.float,
            r.fixed,
            trivial
        );
    }
}

#[test]
fn same_seed_same_weights_other_seed_other_weights() {
    let frames = load_frames(&select(dataset(), Split::All).unwrap()).unwrap();
    let opts = TrainOptions {
        epochs: 1,
        pixels_per_image: 300,
        ..TrainOptions::default()
    };
    let run = |o: &TrainOptions| {
        let s = sample_frames(&frames, o).unwrap();
        Weights::quantise(&train(&s, o, |_, _| {}).unwrap().0)
            .unwrap()
            .to_blob()
    };
    assert_eq!(run(&opts), run(&opts));
    assert_ne!(run(&opts), run(&TrainOptions { seed: 2, ..opts }));
}

#[test]
fn augmentation_adds_changed_copies_and_leaves_the_originals_sampled_as_before() {
    let frames = load_frames(&select(dataset(), Split::All).unwrap()).unwrap();
    let plain = TrainOptions {
        pixels_per_image: 200,
        ..TrainOptions::default()
    };
    let aug = TrainOptions {
        augment: 2,
        ..plain
    };
    let a = sample_frames(&frames, &plain).unwrap();
    let b = sample_frames(&frames, &aug).unwrap();
    assert_eq!(a.len(), 4 * 200);
    assert_eq!(b.len(), 4 * 3 * 200);
    // The first frame's own pixels come first and from the same generator state.
    assert_eq!(a[..200], b[..200]);
    // Its two copies are the frame changed: same labels per class, other colours.
    assert_eq!(b[200..400].iter().filter(|s| s.plant).count(), 100);
    let differ = |x: &[_], y: &[_]| x.iter().zip(y).filter(|(p, q)| p != q).count();
    assert!(differ(&b[..200], &b[200..400]) > 150);
    assert!(differ(&b[200..400], &b[400..600]) > 150);
    assert_eq!(b, sample_frames(&frames, &aug).unwrap(), "seeded");
    let too_many = TrainOptions {
        augment: 101,
        ..plain
    };
    assert!(matches!(too_many.validate(), Err(ToolError::Option(_))));
}

#[test]
fn normalised_training_samples_carry_the_frame_map() {
    use goji_core::exposure::{Normalisation, normalisation};
    use goji_core::weights::InputMode;
    let frames = load_frames(&select(dataset(), Split::All).unwrap()).unwrap();
    let mut samples = Vec::new();
    for mode in [InputMode::Gain, InputMode::Affine] {
        let opts = TrainOptions {
            epochs: 2,
            pixels_per_image: 300,
            input: mode,
            ..TrainOptions::default()
        };
        samples = sample_frames(&frames, &opts).unwrap();
        for (f, chunk) in frames.iter().zip(samples.chunks(300)) {
            let view = goji_sim::tools::train::frame_view(f).unwrap();
            let n = normalisation(&view, mode);
            assert!(chunk.iter().all(|s| s.norm == n), "{}", f.files.name);
            // The affine map lifts a sunken dark end, never lowers one.
            assert!(n.offset_q8 >= 0, "{n:?}");
            if mode == InputMode::Gain {
                assert_eq!(
                    (n.gain_q8, n.offset_q8),
                    (goji_core::exposure::gain_q8(&view), 0)
                );
            }
        }
    }
    // Raw training leaves every map the identity and draws the same pixels.
    let raw = sample_frames(
        &frames,
        &TrainOptions {
            epochs: 2,
            pixels_per_image: 300,
            input: InputMode::Raw,
            ..TrainOptions::default()
        },
    )
    .unwrap();
    assert!(raw.iter().all(|s| s.norm == Normalisation::IDENTITY));
    assert!(
        samples
            .iter()
            .zip(&raw)
            .all(|(a, b)| a.inputs == b.inputs && a.plant == b.plant)
    );
}

#[test]
fn quantisation_error_is_bounded() {
    let frames = load_frames(&select(dataset(), Split::All).unwrap()).unwrap();
    let opts = small_opts();
    let samples = sample_frames(&frames, &opts).unwrap();
    let (net, _) = train(&samples, &opts, |_, _| {}).unwrap();
    let weights = quantise_trained(&net, &opts).unwrap();
    let measured = max_quantisation_error(&net, &weights, &samples);
    let bound = weights.error_bound();
    assert!(
        u32::from(measured) <= bound,
        "measured {measured} > bound {bound}"
    );
    // The trained net's weights are small: the grey images agree to a couple of levels.
    assert!(measured <= 2, "measured {measured}");
    for r in compare_precision(&net, &weights, &frames).unwrap() {
        assert!(u32::from(r.max_grey_diff) <= bound, "{r:?}");
        assert!((r.float - r.fixed).abs() < 0.002, "{r:?}");
    }
}

#[test]
fn bad_training_options_are_rejected() {
    for o in [
        TrainOptions {
            epochs: 0,
            ..TrainOptions::default()
        },
        TrainOptions {
            learning_rate: f32::NAN,
            ..TrainOptions::default()
        },
        TrainOptions {
            momentum: 1.0,
            ..TrainOptions::default()
        },
        TrainOptions {
            pixels_per_image: 0,
            ..TrainOptions::default()
        },
    ] {
        assert!(matches!(o.validate(), Err(ToolError::Option(_))), "{o:?}");
    }
}

#[test]
fn train_cli_writes_a_valid_blob_and_a_loss_curve() {
    let out = scratch("train-cli");
    let blob = out.join("w.bin");
    let o = goji(&[
        "train",
        dataset().to_str().unwrap(),
        "--out",
        blob.to_str().unwrap(),
        "--epochs",
        "2",
        "--pixels-per-image",
        "300",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("epoch    1  loss"), "{stdout}");
    assert!(stdout.contains("epoch    2  loss"), "{stdout}");
    assert!(
        stdout.contains("float") && stdout.contains("fixed"),
        "{stdout}"
    );
    // By default the net is affine-normalised, as the built-in one: a version-2 blob says so.
    let bytes = std::fs::read(&blob).unwrap();
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 2);
    assert_eq!(
        Weights::parse(&bytes).unwrap().input_mode(),
        goji_core::weights::InputMode::Affine
    );
    let png = image::open(out.join("w.loss.png")).unwrap();
    assert_eq!((png.width(), png.height()), (640, 360));
    // Only the two files: no temporary left behind.
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
}

#[test]
fn train_cli_names_a_bad_input_mode_and_writes_nothing() {
    let out = scratch("train-cli-input");
    let blob = out.join("w.bin");
    let o = goji(&[
        "train",
        dataset().to_str().unwrap(),
        "--out",
        blob.to_str().unwrap(),
        "--input",
        "linear",
    ]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("unknown input mode \"linear\" (raw, gain or affine)"),
        "{stderr}"
    );
    assert!(!blob.exists());
}

fn check_report(v: &serde_json::Value, n: usize) {
    let obj = v.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort_unstable();
    // The test dataset is rendered by `goji dataset`, so it has the free line too.
    assert_eq!(
        keys,
        [
            "calibration",
            "calibration_free",
            "images",
            "mean",
            "median",
            "timing_ns"
        ]
    );
    let images = v["images"].as_array().unwrap();
    assert_eq!(images.len(), n);
    let frac = |x: &serde_json::Value| {
        let f = x.as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f), "{x}");
    };
    for img in images {
        let mut k: Vec<&str> = img
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        k.sort_unstable();
        assert_eq!(
            k,
            [
                "angle_err_deg",
                "confidence",
                "confident",
                "free_angle_err_deg",
                "free_offset_err_px",
                "match",
                "name",
                "offset_err_px",
                "precision",
                "quality"
            ]
        );
        assert!(img["name"].is_string());
        assert!(img["confident"].is_boolean());
        for key in ["precision", "quality", "match"] {
            frac(&img[key]);
        }
        // Every rendered frame has a line.json with visible points.
        assert!(img["angle_err_deg"].as_f64().unwrap() >= 0.0);
        assert!(img["offset_err_px"].as_f64().unwrap() >= 0.0);
        assert!(img["free_angle_err_deg"].as_f64().unwrap() >= 0.0);
        assert!(img["free_offset_err_px"].as_f64().unwrap() >= 0.0);
    }
    let mut k: Vec<&str> = v["mean"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    k.sort_unstable();
    assert_eq!(
        k,
        [
            "angle_err_deg",
            "free_angle_err_deg",
            "free_offset_err_px",
            "match",
            "offset_err_px",
            "precision",
            "quality"
        ]
    );
    for key in ["precision", "quality", "match"] {
        frac(&v["mean"][key]);
    }
    let mut k: Vec<&str> = v["median"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    k.sort_unstable();
    assert_eq!(
        k,
        [
            "angle_err_deg",
            "free_angle_err_deg",
            "free_offset_err_px",
            "offset_err_px"
        ]
    );
    // The calibration against the free line has the calibration's keys.
    let keys = |o: &serde_json::Value| {
        let mut k: Vec<String> = o.as_object().unwrap().keys().cloned().collect();
        k.sort_unstable();
        k
    };
    assert_eq!(keys(&v["calibration"]), keys(&v["calibration_free"]));
    let t = v["timing_ns"].as_object().unwrap();
    let mut k: Vec<&str> = t.keys().map(String::as_str).collect();
    k.sort_unstable();
    assert_eq!(k, ["denoise", "fit", "net", "otsu", "total"]);
    for key in ["denoise", "fit", "net", "otsu", "total"] {
        assert!(t[key].as_u64().unwrap() > 0, "{key}");
    }
    assert!(t["total"].as_u64() >= t["fit"].as_u64());
}

#[test]
fn eval_json_follows_the_schema() {
    let d = dataset().to_str().unwrap();
    let o = goji(&["eval", d, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    check_report(&v, 4);
    let o = goji(&["eval", d, "--json", "--config", "both"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut k: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    k.sort_unstable();
    assert_eq!(k, ["default", "paper"]);
    check_report(&v["paper"], 4);
    check_report(&v["default"], 4);
    // The human table names both pipelines.
    let o = goji(&["eval", d, "--config", "both"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("paper") && text.contains("default") && text.contains("median"));
    // The closed loop's configuration alone, and a name that is none of them.
    let o = goji(&["eval", d, "--json", "--config", "driving"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    check_report(&serde_json::from_slice(&o.stdout).unwrap(), 4);
    let o = goji(&["eval", d, "--config", "fast"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("default, paper, driving or both"), "{err}");
}

#[test]
fn eval_under_a_photometric_change_says_so_and_rejects_a_bad_spec() {
    let d = dataset().to_str().unwrap();
    let o = goji(&["eval", d, "--photometric", "gain=0.5,noise=4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("photometric change gain=0.5,noise=4"),
        "{text}"
    );
    let json = |spec: &str| {
        let o = goji(&["eval", d, "--json", "--photometric", spec]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["mean"]["precision"]
            .as_f64()
            .unwrap()
    };
    let plain = goji(&["eval", d, "--json"]);
    let plain: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    let plain = plain["mean"]["precision"].as_f64().unwrap();
    assert_eq!(json("gain=1"), plain);
    // The built-in net normalises exposure: a frame at 30 % exposure reads as well as the
    // original (the raw net of session 16 lost 13 points at 55 %)...
    let dark = json("gain=0.3");
    assert!((dark - plain).abs() < 0.01, "{dark} vs {plain}");
    // ...but a grey frame has no colour left to tell plant from soil.
    let grey = json("saturation=0");
    assert!(grey < plain - 0.1, "{grey} vs {plain}");
    let o = goji(&["eval", d, "--photometric", "hue=2"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("hue=2") && e.contains("unknown name"), "{e}");
}

fn expect_dataset_error(dir: &Path, names: &str) {
    let files = select(dir, Split::All).unwrap();
    let msg = load_frames(&files).unwrap_err().to_string();
    assert!(msg.contains(names), "{msg:?} should name {names}");
}

#[test]
fn bad_datasets_give_errors_naming_the_file() {
    // Empty folder.
    let d = scratch("empty");
    let e = images::list_dataset(&d).unwrap_err().to_string();
    assert!(
        e.contains(d.to_str().unwrap()) && e.contains("no labelled frames"),
        "{e}"
    );
    // Missing folder.
    let e = images::list_dataset(&d.join("nope"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope"), "{e}");

    // Missing mask.
    let d = copy_dataset("missing-mask");
    std::fs::remove_file(d.join("0002.mask.png")).unwrap();
    let e = images::list_dataset(&d).unwrap_err().to_string();
    assert!(e.contains("0002.png") && e.contains("missing mask"), "{e}");

    // Mask without image.
    let d = copy_dataset("orphan-mask");
    std::fs::remove_file(d.join("0003.png")).unwrap();
    let e = images::list_dataset(&d).unwrap_err().to_string();
    assert!(e.contains("0003.mask.png"), "{e}");

    // Mask of another size.
    let d = copy_dataset("mask-size");
    image::GrayImage::new(100, 50)
        .save(d.join("0003.mask.png"))
        .unwrap();
    expect_dataset_error(&d, "0003.mask.png");
    let e = images::load_frames(&select(&d, Split::All).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("100x50") && e.contains("416x208"), "{e}");

    // Images of different sizes.
    let d = copy_dataset("image-size");
    image::RgbImage::new(208, 104)
        .save(d.join("0004.png"))
        .unwrap();
    image::GrayImage::new(208, 104)
        .save(d.join("0004.mask.png"))
        .unwrap();
    expect_dataset_error(&d, "0004.png");

    // Corrupt PNG (image and mask).
    for victim in ["0001.png", "0001.mask.png"] {
        let d = copy_dataset(&format!("corrupt-{victim}"));
        let p = d.join(victim);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() / 3]).unwrap();
        expect_dataset_error(&d, victim);
    }

    // Bad line file.
    let d = copy_dataset("bad-line");
    std::fs::write(d.join("0002.line.json"), "{\"rows\":[0,1],\"cols\":[3]}").unwrap();
    expect_dataset_error(&d, "0002.line.json");

    // A split that names a missing frame; --split without split.json.
    let d = copy_dataset("bad-split");
    std::fs::write(
        d.join("split.json"),
        "{\"train\":[\"0001\",\"0009\"],\"test\":[\"0002\"]}",
    )
    .unwrap();
    let e = select(&d, Split::Train).unwrap_err().to_string();
    assert!(e.contains("split.json") && e.contains("0009"), "{e}");
    assert_eq!(select(&d, Split::Test).unwrap().len(), 1);
    let e = select(dataset(), Split::Test).unwrap_err().to_string();
    assert!(e.contains("split.json"), "{e}");

    // The CLI says the same and exits non-zero.
    let d = copy_dataset("cli-missing-mask");
    std::fs::remove_file(d.join("0001.mask.png")).unwrap();
    for cmd in [
        vec!["eval", d.to_str().unwrap()],
        vec!["train", d.to_str().unwrap(), "--out", "/nonexistent/w.bin"],
    ] {
        let o = goji(&cmd);
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("0001.png") && e.contains("missing mask"), "{e}");
    }
}

#[test]
fn detect_reports_a_corrupt_file_and_processes_the_others() {
    let d = scratch("detect");
    let good = dataset().join("0001.png");
    let corrupt = d.join("broken.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    // A larger image is resized (and the output says so).
    let big = d.join("big.png");
    image::imageops::resize(
        &image::open(&good).unwrap().to_rgb8(),
        832,
        416,
        image::imageops::FilterType::Triangle,
    )
    .save(&big)
    .unwrap();
    let out = d.join("overlays");
    let o = goji(&[
        "detect",
        corrupt.to_str().unwrap(),
        good.to_str().unwrap(),
        big.to_str().unwrap(),
        d.join("missing.jpg").to_str().unwrap(),
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("broken.png"), "{err}");
    assert!(err.contains("missing.jpg"), "{err}");
    assert!(err.contains("2 of 4 images failed"), "{err}");
    assert!(
        err.contains("big.png is 832x416, resized to 416x208"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 2);
    for (item, name) in arr.iter().zip(["0001.png", "big.png"]) {
        assert!(item["image"].as_str().unwrap().ends_with(name));
        assert!(item["confident"].is_boolean());
        let f = item["fitness"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f));
        assert_eq!(item["line"]["rows"], serde_json::json!([0, 69, 138, 207]));
        assert_eq!(item["line"]["cols"].as_array().unwrap().len(), 4);
    }
    assert_eq!(arr[1]["resized_from"], serde_json::json!([832, 416]));
    for stem in ["0001", "big"] {
        let img = image::open(out.join(format!("{stem}.overlay.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (416, 208));
    }
    // All good: exit zero.
    let o = goji(&["detect", good.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn line_fit_and_errors_match_hand_computation() {
    // x = 0.5·row + 10 through four points.
    let pts = [(0.0, 10.0), (69.0, 44.5), (138.0, 79.0), (207.0, 113.5)];
    let (a, b) = fit_line(&pts).unwrap();
    assert!((a - 0.5).abs() < 1e-12 && (b - 10.0).abs() < 1e-9);
    assert_eq!(fit_line(&pts[..1]), None);
    assert_eq!(fit_line(&[(5.0, 1.0), (5.0, 2.0)]), None);
    assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
    assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
    assert_eq!(median(vec![]), None);

    // A detection whose line is vertical at x = 200 against a truth x = 0.5·row + 10: the
    // truth's angle is atan(0.5) = 26.565°, its bottom column 113.5 → offset 86.5.
    let oct = goji_core::octagon::Octagon::from_px([150, 250, 250, 250, 250, 150, 150, 150]);
    let mut ws = Box::new(goji_core::Workspace::new());
    let data = vec![128u8; 416 * 208 * 3];
    let frame = goji_core::FrameView::new(&data, 416, 208).unwrap();
    let cfg = goji_core::DetectorConfig::DEFAULT;
    let stats = ws
        .segment_and_denoise(&Weights::colour_rule(), &frame, &cfg)
        .unwrap();
    let mut d = ws
        .fit(
            &cfg,
            stats,
            &mut goji_core::rng::SplitMix64::new(1),
            None,
            None,
        )
        .unwrap();
    d.line = goji_core::line::NavLine::from_octagon(&oct, 208);
    let truth = images::TrueLine::new(pts.to_vec());
    let (angle, offset) = line_errors(&d, &truth, 208).unwrap();
    assert!((angle - 0.5f64.atan().to_degrees()).abs() < 1e-9, "{angle}");
    assert!((offset - 86.5).abs() < 1e-9, "{offset}");
}

#[test]
fn eval_of_a_dataset_without_free_lines_has_null_free_errors() {
    // Files written before the free line: the same keys, null errors, no calibration_free.
    let d = copy_dataset("no-free");
    for e in std::fs::read_dir(&d).unwrap() {
        let p = e.unwrap().path();
        if p.to_str().unwrap().ends_with(".line.json") {
            let mut v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            let o = v.as_object_mut().unwrap();
            assert!(o.remove("free_cols").is_some() && o.remove("free_visible").is_some());
            std::fs::write(&p, v.to_string()).unwrap();
        }
    }
    let o = goji(&["eval", d.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("calibration_free").is_none());
    assert!(v["calibration"].is_object());
    for img in v["images"].as_array().unwrap() {
        assert!(img["angle_err_deg"].as_f64().is_some());
        assert!(img["free_angle_err_deg"].is_null() && img["free_offset_err_px"].is_null());
    }
    assert!(v["median"]["free_angle_err_deg"].is_null());
    assert!(v["mean"]["free_offset_err_px"].is_null());
}
