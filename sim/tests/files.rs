//! Bad files on purpose: each gives an error whose text names the file and the problem; and
//! writers that fail part-way leave the previous file as it was.

use goji_core::weights;
use goji_sim::render::Frame;
use goji_sim::tools::eval::load_weights;
use goji_sim::tools::images::{self, Split};
use goji_sim::tools::{write_atomic, write_atomic_io};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh empty folder under the system temp dir, unique per test and process.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("goji-files-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `w`×`h` corridor: green plants at the sides, brown soil in the middle, and its mask.
fn write_frame(dir: &Path, stem: &str, w: u32, h: u32) {
    let plant = |x: u32| x < w / 4 || x >= w - w / 4;
    image::RgbImage::from_fn(w, h, |x, _| {
        image::Rgb(if plant(x) {
            [40, 140, 40]
        } else {
            [120, 90, 60]
        })
    })
    .save(dir.join(format!("{stem}.png")))
    .unwrap();
    image::GrayImage::from_fn(w, h, |x, _| image::Luma([if plant(x) { 255 } else { 0 }]))
        .save(dir.join(format!("{stem}.mask.png")))
        .unwrap();
}

/// A two-frame 16×8 dataset with line files and a split.
fn small_dataset(name: &str) -> PathBuf {
    let d = scratch(name);
    for stem in ["0001", "0002"] {
        write_frame(&d, stem, 16, 8);
        std::fs::write(
            d.join(format!("{stem}.line.json")),
            r#"{"rows":[0,2,5,7],"cols":[8,8,8,8],"visible":[true,true,true,true]}"#,
        )
        .unwrap();
    }
    std::fs::write(
        d.join("split.json"),
        r#"{"train":["0001"],"test":["0002"]}"#,
    )
    .unwrap();
    d
}

/// Loads `split` of `dir` the way `goji eval` and `goji train` do; the error text.
fn load_error(dir: &Path, split: Split) -> String {
    match images::select(dir, split).and_then(|f| images::load_frames(&f)) {
        Ok(frames) => panic!("{} loaded {} frames", dir.display(), frames.len()),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(text: &str, parts: &[&str]) {
    for p in parts {
        assert!(text.contains(p), "{text:?} does not mention {p:?}");
    }
}

#[test]
fn a_good_small_dataset_loads() {
    let d = small_dataset("good");
    let frames = images::load_frames(&images::select(&d, Split::Train).unwrap()).unwrap();
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0].line.as_ref().unwrap().points.len(), 4);
}

#[test]
fn a_mask_of_the_wrong_size_is_named_with_both_sizes() {
    let d = scratch("mask-415");
    write_frame(&d, "0001", 416, 208);
    image::GrayImage::new(415, 208)
        .save(d.join("0001.mask.png"))
        .unwrap();
    let e = load_error(&d, Split::All);
    assert_mentions(
        &e,
        &["0001.mask.png", "mask is 415x208 but its image is 416x208"],
    );
}

#[test]
fn a_line_file_needs_four_finite_points_inside_the_image() {
    let cases = [
        (
            r#"{"rows":[0,3,7],"cols":[8,8,8]}"#,
            "a line has 4 points (the rows of I, J, K, L), this one has 3",
        ),
        (
            r#"{"rows":[0,3,5,7],"cols":[8,8,8]}"#,
            "rows, cols and visible must have the same length",
        ),
        (
            r#"{"rows":[0,3,5,300],"cols":[8,8,8,8]}"#,
            "row 300 is outside the 8-row image",
        ),
        (
            r#"{"rows":[0,3,5,-1],"cols":[8,8,8,8]}"#,
            "row -1 is outside",
        ),
        (
            r#"{"rows":[0,1,2,3],"cols":[8,8,8,1e999]}"#,
            "bad line file",
        ),
        (r#"{"rows":[0,1,2,3]"#, "bad line file: EOF"),
        ("", "bad line file"),
    ];
    for (text, want) in cases {
        let d = small_dataset("line");
        std::fs::write(d.join("0002.line.json"), text).unwrap();
        let e = load_error(&d, Split::All);
        assert_mentions(&e, &["0002.line.json", want]);
    }
    // An invisible row outside the image is the simulator's extrapolation: accepted.
    let d = small_dataset("line-invisible");
    std::fs::write(
        d.join("0002.line.json"),
        r#"{"rows":[0,3,5,300],"cols":[8,8,8,8],"visible":[true,true,true,false]}"#,
    )
    .unwrap();
    assert!(images::load_frames(&images::select(&d, Split::All).unwrap()).is_ok());
}

#[test]
fn the_free_line_is_optional_and_checked_like_the_line() {
    let parse = |text: &str| images::parse_line(Path::new("x.line.json"), text);
    // Old files: no free line.
    let t =
        parse(r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"visible":[true,true,true,true]}"#).unwrap();
    assert_eq!(t.free, None);
    assert!(t.free_line().is_none());
    // New files: the free line's visible points only.
    let t = parse(
        r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"visible":[true,true,true,true],"free_cols":[1,2,3,4.5],"free_visible":[false,true,true,true]}"#,
    )
    .unwrap();
    assert_eq!(t.free, Some(vec![(3.0, 2.0), (5.0, 3.0), (7.0, 4.5)]));
    assert_eq!(t.free_line().unwrap().points.len(), 3);
    // free_visible is optional like visible: all visible.
    let t = parse(r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"free_cols":[1,2,3,4]}"#).unwrap();
    assert_eq!(t.free.unwrap().len(), 4);
    let cases = [
        (
            r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"free_cols":[1,2,3]}"#,
            "free_cols and free_visible must have one value per row (4), got 3 and none",
        ),
        (
            r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"free_cols":[1,2,3,4],"free_visible":[true]}"#,
            "got 4 and 1",
        ),
        (
            r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"free_visible":[true,true,true,true]}"#,
            "free_visible without free_cols",
        ),
        (
            r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"free_cols":[1,2,3,1e999]}"#,
            "bad line file",
        ),
        (
            r#"{"rows":[0,3,5,7],"cols":[8,8,8,8],"free_cols":[1,2,3,null]}"#,
            "bad line file",
        ),
        (
            r#"{"rows":[0,3,5,300],"cols":[8,8,8,8],"visible":[true,true,true,false],"free_cols":[1,2,3,4]}"#,
            "row 300 is outside the 8-row image",
        ),
    ];
    for (text, want) in cases {
        let d = small_dataset("free-line");
        std::fs::write(d.join("0002.line.json"), text).unwrap();
        let e = load_error(&d, Split::All);
        assert_mentions(&e, &["0002.line.json", want]);
    }
    // A free point outside the image that is not visible: accepted.
    let d = small_dataset("free-line-invisible");
    std::fs::write(
        d.join("0002.line.json"),
        r#"{"rows":[0,3,5,300],"cols":[8,8,8,8],"visible":[true,true,true,false],"free_cols":[1,2,3,4],"free_visible":[true,true,true,false]}"#,
    )
    .unwrap();
    let frames = images::load_frames(&images::select(&d, Split::All).unwrap()).unwrap();
    assert!(frames.iter().any(|f| {
        f.line
            .as_ref()
            .is_some_and(|l| l.free.as_ref().is_some_and(|p| p.len() == 3))
    }));
}

#[test]
fn empty_truncated_and_oversized_images_are_named() {
    for victim in ["0001.png", "0001.mask.png"] {
        let d = small_dataset("empty");
        std::fs::write(d.join(victim), b"").unwrap();
        assert_mentions(
            &load_error(&d, Split::All),
            &[victim, "empty file (0 bytes)"],
        );

        let d = small_dataset("truncated");
        let bytes = std::fs::read(d.join(victim)).unwrap();
        std::fs::write(d.join(victim), &bytes[..bytes.len() / 2]).unwrap();
        assert_mentions(
            &load_error(&d, Split::All),
            &[victim, "cannot decode image"],
        );

        let d = small_dataset("garbage");
        std::fs::write(d.join(victim), b"GIF89a, not a png").unwrap();
        assert_mentions(
            &load_error(&d, Split::All),
            &[victim, "cannot decode image"],
        );
    }
    // A PNG header claiming 100000×100000 pixels: refused before any allocation.
    let d = small_dataset("huge");
    let mut png = std::fs::read(d.join("0001.png")).unwrap();
    png[16..24].copy_from_slice(&[0, 1, 0x86, 0xA0, 0, 1, 0x86, 0xA0]);
    let crc = weights::crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(d.join("0001.png"), &png).unwrap();
    assert_mentions(
        &load_error(&d, Split::All),
        &["0001.png", "cannot decode image"],
    );
}

#[test]
fn missing_files_and_bad_splits_are_named() {
    let d = small_dataset("missing-mask");
    std::fs::remove_file(d.join("0002.mask.png")).unwrap();
    assert_mentions(
        &load_error(&d, Split::All),
        &["0002.png", "missing mask 0002.mask.png"],
    );

    let d = small_dataset("orphan-mask");
    std::fs::remove_file(d.join("0002.png")).unwrap();
    assert_mentions(
        &load_error(&d, Split::All),
        &["0002.mask.png", "mask without an image"],
    );

    let d = small_dataset("split-missing-frame");
    std::fs::write(
        d.join("split.json"),
        r#"{"train":["0001","0007"],"test":["0002"]}"#,
    )
    .unwrap();
    assert_mentions(
        &load_error(&d, Split::Train),
        &[
            "split.json",
            "lists frame 0007, which has no image and mask",
        ],
    );

    let d = small_dataset("split-bad-json");
    std::fs::write(d.join("split.json"), r#"{"train":["0001"]}"#).unwrap();
    assert_mentions(
        &load_error(&d, Split::Test),
        &["split.json", "bad split file: missing field `test`"],
    );

    let d = small_dataset("split-empty");
    std::fs::write(d.join("split.json"), r#"{"train":[],"test":["0002"]}"#).unwrap();
    assert_mentions(
        &load_error(&d, Split::Train),
        &["split.json", "the selected split is empty"],
    );
}

#[test]
fn weights_files_that_are_truncated_corrupt_of_another_version_or_size_are_named() {
    let d = scratch("weights");
    let good = weights::builtin().to_blob();
    let mut corrupt = good;
    corrupt[500] ^= 0x10;
    let mut version3 = good;
    version3[4] = 3;
    // An input mode this build does not know, checksum resealed.
    let mut mode = good;
    mode[14] = 7;
    let crc = weights::crc32(&mode[..1584]);
    mode[1584..].copy_from_slice(&crc.to_le_bytes());
    let mut shape = good;
    shape[8] = 28;
    let mut longer = good.to_vec();
    longer.push(0);
    let cases: [(&str, &[u8], &str); 9] = [
        ("empty.bin", b"", "truncated: need 16 bytes, got 0"),
        (
            "half.bin",
            &good[..800],
            "truncated: need 1588 bytes, got 800",
        ),
        ("corrupt.bin", &corrupt, "checksum mismatch"),
        ("v3.bin", &version3, "unsupported version 3"),
        ("mode.bin", &mode, "unknown input mode 7"),
        ("shape.bin", &shape, "layer sizes are not 27-27-1"),
        ("long.bin", &longer, "trailing bytes after the blob"),
        ("png.bin", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0", "bad magic"),
        ("good.bin", &good, ""),
    ];
    for (name, bytes, want) in cases {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        match load_weights(Some(&p)) {
            Ok(w) => {
                assert!(want.is_empty(), "{name} parsed");
                assert_eq!(w, weights::builtin());
            }
            Err(e) => assert_mentions(&e.to_string(), &[name, "weights blob: ", want]),
        }
    }
    let e = load_weights(Some(&d.join("absent.bin"))).unwrap_err();
    assert_mentions(&e.to_string(), &["absent.bin", "No such file"]);
}

/// Names of the files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_failed_atomic_write_keeps_the_old_file_and_leaves_no_temporary() {
    let d = scratch("atomic");
    let p = d.join("w.bin");
    write_atomic(&p, b"old").unwrap();
    write_atomic(&p, b"new contents").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"new contents");
    assert_eq!(listing(&d), ["w.bin"]);

    // The rename fails (a non-empty folder is in the way): the folder and its file survive.
    let blocked = d.join("blocked");
    std::fs::create_dir(&blocked).unwrap();
    std::fs::write(blocked.join("keep"), b"keep").unwrap();
    let e = write_atomic(&blocked, b"x").unwrap_err().to_string();
    assert_mentions(&e, &["blocked"]);
    assert_eq!(std::fs::read(blocked.join("keep")).unwrap(), b"keep");
    assert_eq!(listing(&d), ["blocked", "w.bin"]);

    // A folder that does not exist: an error naming the path, nothing created.
    let e = write_atomic_io(&d.join("nope/w.bin"), b"x").unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::NotFound);
    assert_eq!(listing(&d), ["blocked", "w.bin"]);
}

#[test]
fn an_encode_failure_does_not_touch_the_old_image() {
    let d = scratch("encode");
    let p = d.join("frame.png");
    std::fs::write(&p, b"old image").unwrap();
    // A frame whose pixel buffer disagrees with its size: the encoder would panic on it.
    let f = Frame {
        width: 16,
        height: 8,
        rgb: vec![0; 10],
        mask: vec![0; 16 * 8],
        depth: vec![0.0; 16 * 8],
    };
    let e = f.save_png(&p).unwrap_err().to_string();
    assert_mentions(
        &e,
        &["frame.png", "16x8 image needs 384 bytes of pixels, got 10"],
    );
    assert_eq!(std::fs::read(&p).unwrap(), b"old image");
    assert!(f.mask_png_bytes().is_ok());
}

/// Runs `goji ARGS` with the file-size limit at `kib` KiB, so a write past it fails part-way
/// (`ignore_signal`: with EFBIG; else the kernel kills the process mid-write with SIGXFSZ).
fn goji_with_file_limit(kib: u32, ignore_signal: bool, args: &[&str]) -> std::process::Output {
    let trap = if ignore_signal { "trap '' XFSZ; " } else { "" };
    Command::new("sh")
        .arg("-c")
        .arg(format!("{trap}ulimit -f {kib}; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_goji"))
        .args(args)
        .output()
        .unwrap()
}

/// A 416×208 frame of noise around a corridor: its PNG and overlay do not compress below ~100 KiB.
fn noisy_frame(path: &Path) {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    image::RgbImage::from_fn(416, 208, |x, _| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        let n = (s & 63) as u8;
        image::Rgb(if !(104..312).contains(&x) {
            [20 + n, 120 + n, 20 + n]
        } else {
            [100 + n, 80 + n, 50 + n]
        })
    })
    .save(path)
    .unwrap();
}

#[test]
fn an_overlay_write_cut_short_keeps_the_old_overlay() {
    let d = scratch("overlay");
    let img = d.join("0001.png");
    noisy_frame(&img);
    let out = d.join("out");
    let o = goji_with_file_limit(
        1 << 20,
        true,
        &[
            "detect",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let overlay = out.join("0001.overlay.png");
    let good = std::fs::read(&overlay).unwrap();
    assert!(good.len() > 64 * 1024, "overlay only {} bytes", good.len());

    // EFBIG part-way: an error naming the overlay, the old overlay intact, no temporary left.
    let o = goji_with_file_limit(
        32,
        true,
        &[
            "detect",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert_mentions(&String::from_utf8_lossy(&o.stderr), &["0001.overlay.png"]);
    assert_eq!(std::fs::read(&overlay).unwrap(), good);
    assert_eq!(listing(&out), ["0001.overlay.png"]);

    // Killed mid-write: the old overlay is still intact (a hidden temporary may remain).
    let o = goji_with_file_limit(
        32,
        false,
        &[
            "detect",
            img.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert_eq!(std::fs::read(&overlay).unwrap(), good);
}

#[test]
fn a_dataset_export_cut_short_keeps_the_old_frame() {
    let d = scratch("export");
    let old = d.join("0001.png");
    noisy_frame(&old);
    let good = std::fs::read(&old).unwrap();
    let o = goji_with_file_limit(16, true, &["dataset", d.to_str().unwrap(), "--n", "1"]);
    assert!(!o.status.success());
    assert_mentions(&String::from_utf8_lossy(&o.stderr), &["0001.png"]);
    assert_eq!(std::fs::read(&old).unwrap(), good);
    assert_eq!(listing(&d), ["0001.png"]);
}
