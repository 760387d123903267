//! `goji train DIR --out FILE`: train the net on a labelled dataset, quantise, report, write.

use goji_core::weights::{InputMode, Weights};
use goji_sim::tools::images::{Split, load_frames, load_split, select};
use goji_sim::tools::train::{
    TrainOptions, compare_precision, max_quantisation_error, quantise_trained, sample_frames, train,
};
use goji_sim::tools::{ToolError, plot, write_atomic};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Options of `goji train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder (NNNN.png + NNNN.mask.png [+ split.json]).
    pub dir: PathBuf,
    /// Weights blob to write (atomically: temporary file, then rename).
    #[arg(long)]
    pub out: PathBuf,
    /// Passes over the sampled pixels.
    #[arg(long, default_value_t = TrainOptions::default().epochs)]
    pub epochs: usize,
    /// Per-sample step size.
    #[arg(long, default_value_t = TrainOptions::default().learning_rate)]
    pub learning_rate: f32,
    /// Momentum of the updates, in [0, 1).
    #[arg(long, default_value_t = TrainOptions::default().momentum)]
    pub momentum: f32,
    /// Pixels sampled from each frame.
    #[arg(long, default_value_t = TrainOptions::default().pixels_per_image)]
    pub pixels_per_image: usize,
    /// Sample plant and soil pixels half and half per frame (`--balanced false`: uniformly).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub balanced: bool,
    /// Photometrically changed copies of each frame (exposure, white balance, gamma, contrast,
    /// saturation, noise) sampled besides it, for a net that holds up under another camera.
    #[arg(long, default_value_t = 0)]
    pub augment: usize,
    /// What the net sees (goji-core's `exposure` module): `affine` (each frame's bright end
    /// scaled to one level and a sunken dark end lifted to another, as for the built-in
    /// weights), `gain` (the bright end alone, session 17) or `raw` (the camera's bytes, as the
    /// paper's net). The blob records it, and
    /// the detector then maps every frame the same way.
    #[arg(long, default_value = "affine", value_parser = parse_input_mode)]
    pub input: InputMode,
    /// Seed of sampling, augmentation, initial weights and shuffling.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Frames to train on: train (split.json's list; the default when it exists) or all.
    #[arg(long)]
    pub split: Option<String>,
    /// Loss-curve PNG (default: the --out path with extension .loss.png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Trains and reports.
pub fn run(a: Args) -> Result<(), ToolError> {
    let opts = TrainOptions {
        epochs: a.epochs,
        learning_rate: a.learning_rate,
        momentum: a.momentum,
        pixels_per_image: a.pixels_per_image,
        balanced: a.balanced,
        augment: a.augment,
        input: a.input,
        seed: a.seed,
    };
    opts.validate()?;
    let has_split = load_split(&a.dir)?.is_some();
    let split = match a.split.as_deref() {
        None if has_split => Split::Train,
        None => Split::All,
        Some(s) => match s.parse()? {
            Split::Test => {
                return Err(ToolError::Option(
                    "--split must be train or all (test frames are for the report)".into(),
                ));
            }
            s => s,
        },
    };
    let frames = load_frames(&select(&a.dir, split)?)?;
    let samples = sample_frames(&frames, &opts)?;
    let plant = samples.iter().filter(|s| s.plant).count();
    println!(
        "training on {} frames ({}), {} pixels ({} plant, {} soil), {} epochs, lr {}, momentum {}, seed {}",
        frames.len(),
        match split {
            Split::Train => "split.json train",
            _ => "all",
        },
        samples.len(),
        plant,
        samples.len() - plant,
        opts.epochs,
        opts.learning_rate,
        opts.momentum,
        opts.seed
    );
    let bar = ProgressBar::new(opts.epochs as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} epoch {pos}/{len} {msg} {elapsed_precise} eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (net, losses) = train(&samples, &opts, |epoch, loss| {
        // Through `suspend`, so the line is printed whether or not the bar is drawn.
        bar.suspend(|| println!("epoch {:4}  loss {loss:.6}", epoch + 1));
        bar.set_message(format!("loss {loss:.5}"));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let weights = quantise_trained(&net, &opts).map_err(|e| goji_sim::tools::ToolError::Core {
        path: a.out.clone(),
        error: e,
    })?;
    write_atomic(&a.out, &weights.to_blob())?;
    let plot_path = a.plot.unwrap_or_else(|| a.out.with_extension("loss.png"));
    plot::write_loss_curve(&plot_path, &losses)?;
    println!(
        "wrote {} ({} bytes, shift1 {}, shift2 {}) and {}",
        a.out.display(),
        Weights::BLOB_LEN,
        weights.shift1(),
        weights.shift2(),
        plot_path.display()
    );

    let (report_frames, on) = if has_split && split == Split::Train {
        (load_frames(&select(&a.dir, Split::Test)?)?, "test split")
    } else {
        (frames, "training frames (no held-out split)")
    };
    let rows = compare_precision(&net, &weights, &report_frames)?;
    println!("Eq. 4 precision (net + Otsu vs mask) on the {on}:");
    println!(
        "{:>8} {:>9} {:>9} {:>9}",
        "image", "float", "fixed", "max|dg|"
    );
    for r in &rows {
        println!(
            "{:>8} {:>8.2}% {:>8.2}% {:>9}",
            r.name,
            100.0 * r.float,
            100.0 * r.fixed,
            r.max_grey_diff
        );
    }
    let n = rows.len().max(1) as f64;
    let stat = |f: &dyn Fn(&goji_sim::tools::train::FramePrecision) -> f64| {
        let v: Vec<f64> = rows.iter().map(f).collect();
        (
            v.iter().sum::<f64>() / n,
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let (fm, fmin, fmax) = stat(&|r| r.float);
    let (qm, qmin, qmax) = stat(&|r| r.fixed);
    println!(
        "{:>8} {:>8.2}% {:>8.2}%   (min {:.2}% / {:.2}%, max {:.2}% / {:.2}%)",
        "mean",
        100.0 * fm,
        100.0 * qm,
        100.0 * fmin,
        100.0 * qmin,
        100.0 * fmax,
        100.0 * qmax
    );
    println!(
        "fixed vs float grey: max difference {} on the training pixels, {} over the report frames; proven bound {}{}",
        max_quantisation_error(&net, &weights, &samples),
        rows.iter().map(|r| r.max_grey_diff).max().unwrap_or(0),
        weights.error_bound(),
        // Each frame's mapped weights are rounded once more, which the bound does not cover.
        if opts.input == InputMode::Raw {
            ""
        } else {
            " at the identity map"
        }
    );
    Ok(())
}

/// `raw`, `gain` or `affine`.
fn parse_input_mode(s: &str) -> Result<InputMode, String> {
    match s {
        "raw" => Ok(InputMode::Raw),
        "gain" => Ok(InputMode::Gain),
        "affine" => Ok(InputMode::Affine),
        _ => Err(format!("unknown input mode {s:?} (raw, gain or affine)")),
    }
}
