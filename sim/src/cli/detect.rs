//! `goji detect IMAGE…`: navigation lines of image files, overlays, JSON.

use goji_core::Workspace;
use goji_sim::tools::ToolError;
use goji_sim::tools::detect::detect_file;
use goji_sim::tools::eval::{ConfigChoice, load_weights};
use std::path::PathBuf;

/// Options of `goji detect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// PNG or JPEG files (other sizes are resized to 416x208, and the output says so).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Folder for overlays (STEM.overlay.png: plant mask tinted, octagon, line).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print a JSON array of {"image","confident","fitness","line":{"rows","cols"}}.
    #[arg(long)]
    pub json: bool,
    /// Weights blob (default: the built-in weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Pipeline: default or paper.
    #[arg(long, default_value = "default")]
    pub config: String,
    /// Seed of the GA (per image mixed with its path).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub record: goji_sim::recording::RecordArgs,
}

/// Detects on every image; failures are reported as they happen and make the exit non-zero at
/// the end, after the other images.
pub fn run(a: Args) -> Result<(), ToolError> {
    let cfg = match a.config.parse()? {
        ConfigChoice::Both => {
            return Err(ToolError::Option(
                "--config must be default or paper for detect".into(),
            ));
        }
        c => c.configs().remove(0).1,
    };
    a.record.check_available().map_err(ToolError::Option)?;
    let weights = load_weights(a.weights.as_deref())?;
    let mut ws = Box::new(Workspace::new());
    let mut json = Vec::new();
    let mut failed = 0;
    #[cfg(feature = "rerun")]
    let mut rec = a
        .record
        .recorder("goji-detect", goji_viz::FRAME)
        .map_err(ToolError::Option)?;
    #[cfg_attr(not(feature = "rerun"), allow(unused_variables))]
    for (i, path) in a.images.iter().enumerate() {
        #[cfg(feature = "rerun")]
        if let Some(r) = rec.as_mut() {
            // Detects again on the recorder's side (same seed, same line) to get every stage.
            let recorded = goji_sim::tools::images::load_rgb(path)
                .and_then(|x| {
                    goji_sim::tools::detect::to_detector_size(x)
                        .map(|(rgb, _)| rgb)
                        .map_err(ToolError::Option)
                })
                .map_err(|e| e.to_string())
                .and_then(|rgb| {
                    let name = path.to_string_lossy();
                    let run = (&weights, &cfg, a.seed);
                    goji_sim::recording::record_still(
                        r,
                        i as u32,
                        &name,
                        &rgb,
                        None,
                        run,
                        &mut ws,
                        a.record.rrd_ga,
                    )
                });
            if let Err(e) = recorded {
                eprintln!("goji: recording {}: {e}", path.display());
                failed += 1;
                continue;
            }
        }
        match detect_file(path, a.out.as_deref(), &weights, &cfg, a.seed, &mut ws) {
            Ok(d) => {
                if let Some([w, h]) = d.json.resized_from {
                    eprintln!(
                        "note: {} is {w}x{h}, resized to {}x{} for the detector (line in those coordinates)",
                        path.display(),
                        goji_core::WIDTH,
                        goji_core::HEIGHT
                    );
                }
                if !a.json {
                    let l = &d.json.line;
                    println!(
                        "{}: {} fitness {:.2}% line cols {:.1} {:.1} {:.1} {:.1} at rows {:?}{}\n  {}",
                        path.display(),
                        if d.json.confident {
                            "confident"
                        } else {
                            "NO LINE"
                        },
                        100.0 * d.json.fitness,
                        l.cols[0],
                        l.cols[1],
                        l.cols[2],
                        l.cols[3],
                        l.rows,
                        d.overlay
                            .as_ref()
                            .map_or_else(String::new, |p| format!(" -> {}", p.display())),
                        d.text
                    );
                }
                json.push(d.json);
            }
            Err(e) => {
                eprintln!("goji: {e}");
                failed += 1;
            }
        }
    }
    #[cfg(feature = "rerun")]
    if let Some(r) = rec {
        r.finish().map_err(|e| ToolError::Option(e.to_string()))?;
    }
    if a.json {
        let text =
            serde_json::to_string(&json).map_err(|e| ToolError::Option(format!("json: {e}")))?;
        println!("{text}");
    }
    if failed > 0 {
        return Err(ToolError::Failed {
            failed,
            total: a.images.len(),
        });
    }
    Ok(())
}
