//! The host tools' file loaders on arbitrary bytes: image decode (PNG/JPEG),
//! label masks, `line.json`, `split.json`, and a whole one-frame dataset
//! folder (listing, split selection, loading). The loader sources are
//! compiled here directly (`#[path]`), so this target does not build the
//! simulator's physics and Rerun dependencies.
//!
//! Beyond "no panic": a decoded image has `width·height·3` bytes and sides
//! within `MAX_IMAGE_SIDE`; a mask has one value per pixel of the size it
//! was asked for; a line has the four points' visible subset, all finite;
//! every error of the dataset loader names a file or folder of the dataset.
#![no_main]

#[allow(dead_code)]
#[path = "../../sim/src/tools/error.rs"]
mod error;
#[allow(dead_code)]
#[path = "../../sim/src/tools/images.rs"]
mod images;
use error::ToolError;

use images::{
    LINE_POINTS, MAX_IMAGE_SIDE, Split, decode_mask, decode_rgb, parse_line, parse_split,
};
use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};

/// A scratch folder in memory, one per fuzzing process.
fn scratch() -> PathBuf {
    let base = if Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    base.join(format!("goji-fuzz-loaders-{}", std::process::id()))
}

/// Splits `data` into parts at the first bytes `0xFF 0x00 0xFF 0x00` (so the
/// fuzzer can grow each part on its own).
fn parts(data: &[u8], n: usize) -> Vec<&[u8]> {
    const SEP: &[u8] = &[0xFF, 0x00, 0xFF, 0x00];
    let mut out = Vec::with_capacity(n);
    let mut rest = data;
    while out.len() + 1 < n {
        match rest.windows(SEP.len()).position(|w| w == SEP) {
            Some(i) => {
                out.push(&rest[..i]);
                rest = &rest[i + SEP.len()..];
            }
            None => break,
        }
    }
    out.push(rest);
    out.resize(n, &[]);
    out
}

fn check_rgb(bytes: &[u8]) -> Option<(usize, usize)> {
    let rgb = decode_rgb(Path::new("f.png"), bytes).ok()?;
    assert_eq!(rgb.data.len(), rgb.width * rgb.height * 3);
    assert!(rgb.width <= MAX_IMAGE_SIDE as usize && rgb.height <= MAX_IMAGE_SIDE as usize);
    Some((rgb.width, rgb.height))
}

fn dataset(data: &[u8], flags: u8) {
    let dir = scratch();
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let p = parts(data, 4);
    let ext = if flags & 1 != 0 { "jpg" } else { "png" };
    std::fs::write(dir.join(format!("0001.{ext}")), p[0]).expect("write");
    if flags & 2 == 0 {
        std::fs::write(dir.join("0001.mask.png"), p[1]).expect("write");
    }
    if flags & 4 == 0 {
        std::fs::write(dir.join("0001.line.json"), p[2]).expect("write");
    }
    if flags & 8 == 0 {
        std::fs::write(dir.join("split.json"), p[3]).expect("write");
    }
    let split = match flags >> 4 & 3 {
        0 => Split::All,
        1 => Split::Train,
        _ => Split::Test,
    };
    let result = images::select(&dir, split).and_then(|files| images::load_frames(&files));
    match result {
        Ok(frames) => {
            for f in &frames {
                assert_eq!(f.plant.len(), f.rgb.width * f.rgb.height);
                assert_eq!(f.rgb.data.len(), 3 * f.plant.len());
                if let Some(l) = &f.line {
                    let inside = |&(r, c): &(f64, f64)| {
                        r.is_finite() && c.is_finite() && r >= 0.0 && r < f.rgb.height as f64
                    };
                    assert!(l.points.len() <= LINE_POINTS);
                    assert!(l.points.iter().all(inside));
                    // The second truth (the free corridor's centre) obeys the same rules.
                    let free = l.free.as_deref().unwrap_or(&[]);
                    assert!(free.len() <= LINE_POINTS);
                    assert!(free.iter().all(inside));
                }
            }
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(dir.to_str().unwrap_or("?")),
                "error names no file of the dataset: {msg}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    match mode % 5 {
        0 => {
            check_rgb(rest);
        }
        1 => {
            let [a, b, c, d, mask @ ..] = rest else {
                return;
            };
            let expect = (
                usize::from(u16::from_le_bytes([*a, *b])),
                usize::from(u16::from_le_bytes([*c, *d])),
            );
            if let Ok(m) = decode_mask(Path::new("f.mask.png"), mask, expect) {
                assert_eq!(m.len(), expect.0 * expect.1);
            }
        }
        2 => {
            if let Ok(l) = parse_line(Path::new("f.line.json"), &String::from_utf8_lossy(rest)) {
                let finite = |(r, c): &(f64, f64)| r.is_finite() && c.is_finite();
                assert!(l.points.len() <= LINE_POINTS);
                assert!(l.points.iter().all(finite));
                let free = l.free.as_deref().unwrap_or(&[]);
                assert!(free.len() <= LINE_POINTS && free.iter().all(finite));
            }
        }
        3 => {
            let _ = parse_split(Path::new("split.json"), &String::from_utf8_lossy(rest));
        }
        _ => dataset(rest, mode / 5),
    }
});
