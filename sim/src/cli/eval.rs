//! `goji eval DIR`: the paper's metrics and per-stage timings on a labelled dataset.

use goji_sim::noise::Rng;
use goji_sim::tools::ToolError;
use goji_sim::tools::eval::{ConfigChoice, EvalReport, evaluate, frame_seed, load_weights};
use goji_sim::tools::images::{Split, load_frames, select};
use goji_sim::tools::photometric::Photometric;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Options of `goji eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder (NNNN.png + NNNN.mask.png [+ NNNN.line.json, split.json]).
    pub dir: PathBuf,
    /// Weights blob (default: the built-in weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Print one JSON object (with --config both: {"paper":{…},"default":{…}}).
    #[arg(long)]
    pub json: bool,
    /// Pipeline: default, paper, driving (the closed loop's) or both (paper and default side by side).
    #[arg(long, default_value = "default")]
    pub config: String,
    /// Frames: all, train or test (the last two from split.json).
    #[arg(long, default_value = "all")]
    pub split: String,
    /// Seed of the GA (per frame mixed with the frame's name).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Override the closing-disk radius of every config (experiments; the paper's is 8).
    #[arg(long)]
    pub closing_radius: Option<u8>,
    /// Override the net's sampling of every config: full (every pixel) or
    /// half (stride 2, each sample fills its 2×2 block; a quarter of the work).
    #[arg(long, value_parser = ["full", "half"])]
    pub subsample: Option<String>,
    /// Change every frame before detection, e.g. `gain=0.55` or `gamma=1.5,noise=10` (names:
    /// gain, red, green, blue, gamma, contrast, saturation, noise): how the net holds up under
    /// another camera's exposure and colours. Noise is seeded by --seed and the frame's name.
    #[arg(long)]
    pub photometric: Option<String>,
    /// Write each frame's confidence evidence and line errors here (CSV, last config), for
    /// re-fitting the confidence.
    #[arg(long)]
    pub evidence_csv: Option<PathBuf>,
    /// Recording (of the first config's run, with the overrides above).
    #[command(flatten)]
    pub record: goji_sim::recording::RecordArgs,
}

fn pct(v: f64) -> String {
    format!("{:.2}%", 100.0 * v)
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.prec$}"))
}

fn table(reports: &[(&str, EvalReport)]) {
    let mut head = format!("{:>8}", "image");
    for (name, _) in reports {
        head += &format!(
            " | {:>7} {:>7} {:>7} {:>6} {:>6} {:>4}",
            format!("{name:.7}"),
            "quality",
            "match",
            "angle",
            "offset",
            "conf"
        );
    }
    println!("{head}");
    println!(
        "{:>8}{}",
        "",
        " | precis. quality   match  (deg)   (px)     ".repeat(reports.len())
    );
    let Some((_, first)) = reports.first() else {
        return;
    };
    for (i, img) in first.images.iter().enumerate() {
        let mut row = format!("{:>8}", img.name);
        for (_, r) in reports {
            if let Some(m) = r.images.get(i) {
                row += &format!(
                    " | {:>7} {:>7} {:>7} {:>6} {:>6} {:>4}",
                    pct(m.precision),
                    pct(m.quality),
                    pct(m.match_),
                    opt(m.angle_err_deg, 2),
                    opt(m.offset_err_px, 1),
                    if m.confident { "yes" } else { "no" }
                );
            }
        }
        println!("{row}");
    }
    let mut row = format!("{:>8}", "mean");
    for (_, r) in reports {
        let conf = r.images.iter().filter(|m| m.confident).count();
        row += &format!(
            " | {:>7} {:>7} {:>7} {:>6} {:>6} {:>4}",
            pct(r.mean.precision),
            pct(r.mean.quality),
            pct(r.mean.match_),
            opt(r.mean.angle_err_deg, 2),
            opt(r.mean.offset_err_px, 1),
            format!("{conf}/{}", r.images.len())
        );
    }
    println!("{row}");
    let mut row = format!("{:>8}", "median");
    for (_, r) in reports {
        row += &format!(
            " | {:>7} {:>7} {:>7} {:>6} {:>6} {:>4}",
            "",
            "",
            "",
            opt(r.median.angle_err_deg, 2),
            opt(r.median.offset_err_px, 1),
            ""
        );
    }
    println!("{row}");
    for (name, r) in reports {
        let n = r
            .images
            .iter()
            .filter(|i| i.free_angle_err_deg.is_some())
            .count();
        if n > 0 {
            println!(
                "{name}: against the free corridor's centre ({n} frames): median {} deg, {} px; mean {} deg, {} px (planting midline: median {} deg, {} px)",
                opt(r.median.free_angle_err_deg, 2),
                opt(r.median.free_offset_err_px, 1),
                opt(r.mean.free_angle_err_deg, 2),
                opt(r.mean.free_offset_err_px, 1),
                opt(r.median.angle_err_deg, 2),
                opt(r.median.offset_err_px, 1),
            );
        }
    }
    for (name, r) in reports {
        let t = r.timing_ns;
        let ms = |v: u64| v as f64 / 1e6;
        println!(
            "{name}: median time per frame: net {:.2} ms, otsu {:.3} ms, denoise {:.2} ms, fit {:.2} ms, total {:.2} ms",
            ms(t.net),
            ms(t.otsu),
            ms(t.denoise),
            ms(t.fit),
            ms(t.total)
        );
    }
}

/// Evaluates and prints.
pub fn run(a: Args) -> Result<(), ToolError> {
    a.record.check_available().map_err(ToolError::Option)?;
    let choice: ConfigChoice = a.config.parse()?;
    let split: Split = a.split.parse()?;
    let weights = load_weights(a.weights.as_deref())?;
    let mut frames = load_frames(&select(&a.dir, split)?)?;
    if let Some(spec) = &a.photometric {
        let change = Photometric::parse(spec)?;
        for f in &mut frames {
            let mut rng = Rng::new(frame_seed(a.seed, &f.files.name));
            f.rgb.data = change.apply(&f.rgb.data, &mut rng);
        }
    }
    let configs = choice.configs();
    let bar = ProgressBar::new((frames.len() * configs.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed_precise}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut reports = Vec::new();
    let mut effective = Vec::new();
    for (name, cfg) in &configs {
        let mut cfg = *cfg;
        if let Some(r) = a.closing_radius {
            cfg.closing_radius = r;
        }
        match a.subsample.as_deref() {
            Some("full") => cfg.subsample = goji_core::net::Subsample::Full,
            Some("half") => cfg.subsample = goji_core::net::Subsample::Half,
            _ => {}
        }
        let r = evaluate(&frames, &weights, &cfg, a.seed, &mut || bar.inc(1))?;
        reports.push((*name, r));
        effective.push(cfg);
    }
    bar.finish_and_clear();
    #[cfg(feature = "rerun")]
    if let (Some(mut rec), Some(cfg)) = (
        a.record
            .recorder("goji-eval", goji_viz::FRAME)
            .map_err(ToolError::Option)?,
        effective.first(),
    ) {
        goji_sim::recording::record_dataset(
            &mut rec,
            &frames,
            (&weights, cfg, a.seed),
            a.record.rrd_ga,
        )
        .and_then(|()| rec.finish().map_err(|e| e.to_string()))
        .map_err(ToolError::Option)?;
    }
    if let (Some(p), Some((_, r))) = (&a.evidence_csv, reports.last()) {
        let rows: Vec<_> = r
            .images
            .iter()
            .map(|i| {
                (
                    i.name.clone(),
                    i.sample(),
                    i.no_line,
                    i.evidence,
                    i.free_angle_err_deg.zip(i.free_offset_err_px),
                )
            })
            .collect();
        goji_sim::tools::write_atomic(
            p,
            goji_sim::tools::calibration::evidence_csv(&rows).as_bytes(),
        )?;
    }
    if a.json {
        let text = match reports.as_slice() {
            [(_, r)] => serde_json::to_string(r),
            many => {
                let map: serde_json::Map<String, serde_json::Value> = many
                    .iter()
                    .map(|(n, r)| Ok(((*n).to_string(), serde_json::to_value(r)?)))
                    .collect::<Result<_, serde_json::Error>>()
                    .map_err(|e| ToolError::Option(format!("json: {e}")))?;
                serde_json::to_string(&map)
            }
        }
        .map_err(|e| ToolError::Option(format!("json: {e}")))?;
        println!("{text}");
    } else {
        println!(
            "{} frames of {} ({}), weights {}{}",
            frames.len(),
            a.dir.display(),
            a.split,
            a.weights
                .as_ref()
                .map_or_else(|| "built-in".to_string(), |p| p.display().to_string()),
            a.photometric
                .as_ref()
                .map_or_else(String::new, |s| format!(", photometric change {s}"))
        );
        table(&reports);
        for (name, r) in &reports {
            print!(
                "{name}: {}",
                goji_sim::tools::calibration::table(&r.calibration)
            );
            if let Some(c) = &r.calibration_free {
                print!(
                    "{name}, against the free corridor's centre: {}",
                    goji_sim::tools::calibration::table(c)
                );
            }
        }
    }
    Ok(())
}
