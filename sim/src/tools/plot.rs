//! A loss-curve PNG drawn pixel by pixel with the `image` crate (no plotting library): axes with
//! ticks, the curve, and its first, last, largest and smallest values written in a 3×5 digit font.

use super::ToolError;
use image::{Rgb, RgbImage};
use std::path::Path;

const W: u32 = 640;
const H: u32 = 360;
const LEFT: i64 = 70;
const RIGHT: i64 = 20;
const TOP: i64 = 20;
const BOTTOM: i64 = 40;

/// 3×5 glyphs, rows top to bottom, bit 2 = left column.
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [7, 5, 7, 4, 7],
        _ => return None,
    })
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && x < i64::from(img.width()) && y < i64::from(img.height()) {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// Writes `s` with its top-left corner at (x, y), each font pixel `scale`² image pixels.
fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, scale: i64, c: Rgb<u8>) {
    for (k, ch) in s.chars().enumerate() {
        let Some(g) = glyph(ch) else { continue };
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(
                                img,
                                x + (k as i64 * 4 + col) * scale + dx,
                                y + row as i64 * scale + dy,
                                c,
                            );
                        }
                    }
                }
            }
        }
    }
}

fn line(img: &mut RgbImage, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: Rgb<u8>) {
    let n = (x1 - x0).abs().max((y1 - y0).abs()).max(1);
    for i in 0..=n {
        put(img, x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n, c);
    }
}

/// The curve as an image: x = epoch 1..=n, y from 0 to the largest loss.
pub fn loss_curve(losses: &[f32]) -> RgbImage {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let black = Rgb([0, 0, 0]);
    let grey = Rgb([200, 200, 200]);
    let blue = Rgb([20, 70, 200]);
    let (x0, x1) = (LEFT, i64::from(W) - RIGHT);
    let (y0, y1) = (i64::from(H) - BOTTOM, TOP);
    let max = losses
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let min = losses
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f32::INFINITY, f32::min);
    for k in 0..=4 {
        let y = y0 + (y1 - y0) * k / 4;
        line(&mut img, (x0, y), (x1, y), grey);
        let v = max * k as f32 / 4.0;
        text(&mut img, 4, y - 5, &format!("{v:.4}"), 2, black);
    }
    line(&mut img, (x0, y0), (x1, y0), black);
    line(&mut img, (x0, y0), (x0, y1), black);
    let n = losses.len().max(1);
    let px = |i: usize| x0 + (x1 - x0) * i as i64 / (n.max(2) - 1) as i64;
    let py = |v: f32| y0 - ((v / max).clamp(0.0, 1.0) * (y0 - y1) as f32).round() as i64;
    for (i, w) in losses.windows(2).enumerate() {
        line(&mut img, (px(i), py(w[0])), (px(i + 1), py(w[1])), blue);
        line(
            &mut img,
            (px(i), py(w[0]) + 1),
            (px(i + 1), py(w[1]) + 1),
            blue,
        );
    }
    if let [only] = losses {
        text(&mut img, px(0), py(*only), ".", 3, blue);
    }
    text(&mut img, x0, y0 + 8, "1", 2, black);
    let last = format!("{n}");
    text(
        &mut img,
        x1 - 8 * last.len() as i64,
        y0 + 8,
        &last,
        2,
        black,
    );
    if min.is_finite() {
        let label = format!("{min:.4}");
        text(
            &mut img,
            x1 - 8 * label.len() as i64,
            py(min) - 14,
            &label,
            2,
            blue,
        );
    }
    img
}

/// Writes the loss curve as PNG (atomically).
pub fn write_loss_curve(path: &Path, losses: &[f32]) -> Result<(), ToolError> {
    let img = loss_curve(losses);
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| ToolError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    super::write_atomic(path, &bytes)
}
