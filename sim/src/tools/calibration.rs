//! How far the detector's confidence can be trusted, measured on labelled frames.
//!
//! A frame is *bad* when it has no line or its line is off by more than [`MAX_ANGLE_ERR_DEG`]
//! in angle or more than [`MAX_OFFSET_ERR_PX`] at the bottom row (the errors `goji eval` computes, see
//! [`super::eval::line_errors`]). A frame is *called confident* when the detector says so
//! ([`goji_core::Detection::is_confident`]): no gate failed and the confidence is at least
//! `DetectorConfig::min_confidence`. The calibration table bins the frames by confidence and
//! gives each bin's share of bad frames; the headline numbers are the share of bad frames among
//! those called confident (the project's target: below 1 %) and the share of frames still called
//! confident. Frames without a usable true line are left out.
//!
//! [`evidence_csv`] writes every frame's [`Evidence`] next to its errors, so the weighing in
//! `goji_core::pipeline::confidence` can be re-fitted on one dataset and checked on another.

use goji_core::pipeline::{Evidence, NoLine};
use serde::Serialize;

/// A line more than this many degrees off is wrong enough to steer into a plant.
pub const MAX_ANGLE_ERR_DEG: f64 = 5.0;
/// A line more than this many pixels off at the bottom row is wrong enough to steer into a plant.
pub const MAX_OFFSET_ERR_PX: f64 = 20.0;

/// Lower edges of the confidence bins (a bin runs up to the next edge, the last to 255).
pub const BIN_EDGES: [u8; 9] = [0, 1, 32, 64, 96, 128, 160, 192, 224];

/// True when the errors make a frame bad.
pub fn is_bad(angle_err_deg: f64, offset_err_px: f64) -> bool {
    // NaN errors count as bad: a line we cannot even measure must not pass as good.
    !(angle_err_deg <= MAX_ANGLE_ERR_DEG && offset_err_px <= MAX_OFFSET_ERR_PX)
}

/// One frame as the calibration sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The detector's confidence, 0–255.
    pub confidence: u8,
    /// The detector called the frame confident.
    pub confident: bool,
    /// (angle deg, offset px) errors; `None` without a usable true line or without a detected
    /// line (a frame stopped by the early gates).
    pub errors: Option<(f64, f64)>,
    /// The frame has a usable true line: it counts, and without `errors` it counts as bad.
    pub has_truth: bool,
}

/// One confidence bin.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Bin {
    /// Lowest confidence in the bin.
    pub from: u8,
    /// Highest confidence in the bin.
    pub to: u8,
    /// Frames with a true line in the bin.
    pub count: usize,
    /// Of those, bad ones.
    pub bad: usize,
    /// `bad / count` (0 for an empty bin).
    pub share_bad: f64,
}

/// The `calibration` object of `goji eval --json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Calibration {
    /// Angle error bound of a good frame (deg).
    pub max_angle_err_deg: f64,
    /// Offset error bound of a good frame (px).
    pub max_offset_err_px: f64,
    /// `DetectorConfig::min_confidence` of the run.
    pub min_confidence: u8,
    /// Frames with a usable true line.
    pub frames: usize,
    /// Of those, bad ones (whatever the confidence).
    pub bad: usize,
    /// Frames called confident.
    pub confident: usize,
    /// Bad frames among those called confident.
    pub confident_bad: usize,
    /// Headline: `confident_bad / confident` (0 when none is confident). Target below 0.01.
    pub share_bad_of_confident: f64,
    /// Headline: `confident / frames`.
    pub share_confident: f64,
    /// Per confidence bin.
    pub bins: Vec<Bin>,
}

/// Bins the samples and computes the headline numbers.
pub fn calibrate(samples: &[Sample], min_confidence: u8) -> Calibration {
    let measured: Vec<(Sample, bool)> = samples
        .iter()
        .filter(|s| s.has_truth)
        .map(|s| (*s, s.errors.is_none_or(|(a, o)| is_bad(a, o))))
        .collect();
    let bins = BIN_EDGES
        .iter()
        .enumerate()
        .map(|(i, &from)| {
            let to = BIN_EDGES.get(i + 1).map_or(255, |n| n - 1);
            let inside: Vec<bool> = measured
                .iter()
                .filter(|(s, _)| (from..=to).contains(&s.confidence))
                .map(|&(_, bad)| bad)
                .collect();
            let bad = inside.iter().filter(|&&b| b).count();
            Bin {
                from,
                to,
                count: inside.len(),
                bad,
                share_bad: share(bad, inside.len()),
            }
        })
        .collect();
    let confident = measured.iter().filter(|(s, _)| s.confident).count();
    let confident_bad = measured.iter().filter(|(s, b)| s.confident && *b).count();
    Calibration {
        max_angle_err_deg: MAX_ANGLE_ERR_DEG,
        max_offset_err_px: MAX_OFFSET_ERR_PX,
        min_confidence,
        frames: measured.len(),
        bad: measured.iter().filter(|(_, b)| *b).count(),
        confident,
        confident_bad,
        share_bad_of_confident: share(confident_bad, confident),
        share_confident: share(confident, measured.len()),
        bins,
    }
}

fn share(part: usize, whole: usize) -> f64 {
    if whole == 0 {
        0.0
    } else {
        part as f64 / whole as f64
    }
}

/// The table `goji eval` prints under its per-image table.
pub fn table(c: &Calibration) -> String {
    let mut out = format!(
        "calibration (bad: angle > {} deg or offset > {} px; {} frames with a true line, {} bad)\n",
        c.max_angle_err_deg, c.max_offset_err_px, c.frames, c.bad
    );
    out += &format!(
        "{:>9} {:>7} {:>5} {:>8}\n",
        "conf", "frames", "bad", "bad %"
    );
    for b in &c.bins {
        out += &format!(
            "{:>4}-{:<4} {:>7} {:>5} {:>7.2}%\n",
            b.from,
            b.to,
            b.count,
            b.bad,
            100.0 * b.share_bad
        );
    }
    out += &format!(
        "called confident (conf >= {}): {}/{} = {:.2}% of the frames; bad among them: {} = {:.2}% (target < 1%)\n",
        c.min_confidence,
        c.confident,
        c.frames,
        100.0 * c.share_confident,
        c.confident_bad,
        100.0 * c.share_bad_of_confident
    );
    out
}

/// Header of [`evidence_csv`].
pub const CSV_HEADER: &str = "name,confidence,confident,no_line,angle_err_deg,offset_err_px,fit_q16,soil_q16,separability_q16,valley_q16,chord0_q6,chord1_q6,chord2_q6,chord3_q6,narrowing_q6,kink_q6,clipped,polish_gain_q16,edge_line,edge_inliers_left,edge_inliers_right,edge_spread_left_q6,edge_spread_right_q6,line_shift_q6,free_angle_err_deg,free_offset_err_px";

/// One frame of [`evidence_csv`]: name, the calibration's sample, the no-line reason, the
/// evidence and the (angle, offset) errors against the free corridor's centre.
pub type CsvRow = (String, Sample, Option<NoLine>, Evidence, Option<(f64, f64)>);

/// One CSV row per frame: name, confidence, whether confident, the no-line reason (empty for a
/// line), the errors (empty without a true line), the evidence, then the errors against the free
/// corridor's centre (empty without a free line; last, so the earlier columns keep their places).
pub fn evidence_csv(rows: &[CsvRow]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    let errs = |e: Option<(f64, f64)>| {
        e.map_or((String::new(), String::new()), |(a, o)| {
            (format!("{a:.4}"), format!("{o:.3}"))
        })
    };
    for (name, s, no_line, e, free) in rows {
        let (a, o) = errs(s.errors);
        let (fa, fo) = errs(*free);
        out += &format!(
            "{name},{},{},{},{a},{o},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{fa},{fo}\n",
            s.confidence,
            u8::from(s.confident),
            no_line.map_or_else(String::new, |w| w.to_string()),
            e.fit_q16,
            e.soil_q16,
            e.separability_q16,
            e.valley_q16,
            e.chords_q6[0],
            e.chords_q6[1],
            e.chords_q6[2],
            e.chords_q6[3],
            e.narrowing_q6,
            e.kink_q6,
            e.clipped,
            e.polish_gain_q16,
            u8::from(e.edge_line),
            e.edge_inliers[0],
            e.edge_inliers[1],
            e.edge_spread_q6[0],
            e.edge_spread_q6[1],
            e.line_shift_q6
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(confidence: u8, confident: bool, errors: Option<(f64, f64)>) -> Sample {
        Sample {
            confidence,
            confident,
            errors,
            has_truth: errors.is_some(),
        }
    }

    #[test]
    fn bad_means_either_bound_exceeded() {
        assert!(!is_bad(5.0, 20.0));
        assert!(is_bad(5.01, 0.0));
        assert!(is_bad(0.0, 20.5));
        assert!(is_bad(f64::NAN, 0.0));
    }

    #[test]
    fn headline_counts_only_frames_with_truth() {
        let samples = [
            s(250, true, Some((1.0, 2.0))),
            s(240, true, Some((9.0, 2.0))),
            s(200, true, None),
            s(10, false, Some((30.0, 80.0))),
            s(0, false, Some((0.5, 1.0))),
            // Gated before the fit: a true line but no detected one; counts, as bad.
            Sample {
                has_truth: true,
                ..s(0, false, None)
            },
        ];
        let c = calibrate(&samples, 100);
        assert_eq!(
            (c.frames, c.bad, c.confident, c.confident_bad),
            (5, 3, 2, 1)
        );
        assert!((c.share_bad_of_confident - 0.5).abs() < 1e-12);
        assert!((c.share_confident - 0.4).abs() < 1e-12);
        let total: usize = c.bins.iter().map(|b| b.count).sum();
        assert_eq!(total, 5);
        let top = c.bins.last().unwrap();
        assert_eq!((top.from, top.to, top.count, top.bad), (224, 255, 2, 1));
        let zero = &c.bins[0];
        assert_eq!((zero.from, zero.to, zero.count, zero.bad), (0, 0, 2, 1));
        assert!(table(&c).contains("50.00%"));
    }

    #[test]
    fn empty_input_gives_zero_shares() {
        let c = calibrate(&[], 64);
        assert_eq!(c.frames, 0);
        assert_eq!(c.share_bad_of_confident, 0.0);
        assert_eq!(c.share_confident, 0.0);
        assert_eq!(c.bins.len(), BIN_EDGES.len());
    }

    #[test]
    fn csv_has_one_row_per_frame_and_matching_columns() {
        let rows = vec![
            (
                "0001".to_string(),
                s(3, false, None),
                Some(NoLine::PoorFit),
                Evidence::default(),
                None,
            ),
            (
                "0002".to_string(),
                s(200, true, Some((1.5, 3.25))),
                None,
                Evidence::default(),
                Some((0.75, 2.5)),
            ),
        ];
        let text = evidence_csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let cols = CSV_HEADER.split(',').count();
        for l in &lines {
            assert_eq!(l.split(',').count(), cols, "{l}");
        }
        assert!(lines[1].starts_with("0001,3,0,poor-fit,,,"), "{}", lines[1]);
        assert!(lines[2].starts_with("0002,200,1,,1.5000,3.250,"));
        assert!(lines[1].ends_with(",,"), "{}", lines[1]);
        assert!(lines[2].ends_with(",0.7500,2.500"), "{}", lines[2]);
    }
}
