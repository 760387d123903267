//! `goji sweep`: presets × seeds × speeds, run in parallel on std threads (results ordered by
//! preset, speed, seed regardless of which thread finished first), a table and JSON.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use goji_sim::closed_loop::{self, NoObserver};
use goji_sim::metrics::RunSummary;
use goji_sim::scenario::{PRESETS, Scenario};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::sim::ScenarioArgs;

/// `goji sweep` arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Comma-separated presets (default: the plain ones); `faults` stands for every fault preset,
    /// `plain` for every plain one.
    #[arg(long, value_delimiter = ',')]
    pub presets: Option<Vec<String>>,
    /// How many seeds: FIRST..FIRST+N (`--first-seed`).
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// The first seed. Presets were tuned on seeds 1–10; `--first-seed 11` holds them out.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Comma-separated speeds (m/s).
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.3, 1.0])]
    pub speeds: Vec<f32>,
    /// Parallel runs (default: available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Write the runs and the per-group summary here as JSON.
    #[arg(long)]
    pub json: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub opts: ScenarioArgs,
}

/// One preset × speed over its seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Group {
    /// Preset.
    pub scenario: String,
    /// Speed (m/s).
    pub speed_m_s: f32,
    /// Runs.
    pub runs: usize,
    /// Runs that completed the row.
    pub completed: usize,
    /// Plant contacts over all runs.
    pub contacts: u32,
    /// Gating stops over all runs.
    pub stops: u32,
    /// Mean of the runs' mean cross-track error (m).
    pub cross_track_mean_m: f32,
    /// Largest run mean cross-track error (m).
    pub cross_track_mean_worst_m: f32,
    /// Largest cross-track error of any run (m).
    pub cross_track_max_m: f32,
    /// Largest run heading RMS (degrees).
    pub heading_rms_worst_deg: f32,
    /// Mean detection rate.
    pub detection_rate: f32,
    /// Mean real-time factor.
    pub real_time_factor: f32,
    /// How the runs ended: reason -> runs.
    pub ends: std::collections::BTreeMap<String, usize>,
}

#[derive(Serialize)]
struct Report<'a> {
    groups: &'a [Group],
    runs: &'a [RunSummary],
}

fn group(runs: &[&RunSummary]) -> Option<Group> {
    let first = runs.first()?;
    let n = runs.len() as f32;
    Some(Group {
        scenario: first.scenario.clone(),
        speed_m_s: first.speed_m_s,
        runs: runs.len(),
        completed: runs.iter().filter(|r| r.completed).count(),
        contacts: runs.iter().map(|r| r.contacts).sum(),
        stops: runs.iter().map(|r| r.stops).sum(),
        cross_track_mean_m: runs.iter().map(|r| r.cross_track_mean_m).sum::<f32>() / n,
        cross_track_mean_worst_m: runs
            .iter()
            .map(|r| r.cross_track_mean_m)
            .fold(0.0, f32::max),
        cross_track_max_m: runs.iter().map(|r| r.cross_track_max_m).fold(0.0, f32::max),
        heading_rms_worst_deg: runs.iter().map(|r| r.heading_rms_deg).fold(0.0, f32::max),
        detection_rate: runs.iter().map(|r| r.detection_rate).sum::<f32>() / n,
        real_time_factor: runs.iter().map(|r| r.real_time_factor).sum::<f32>() / n,
        ends: runs
            .iter()
            .fold(std::collections::BTreeMap::new(), |mut m, r| {
                *m.entry(r.end.clone()).or_insert(0) += 1;
                m
            }),
    })
}

/// Runs the sweep.
pub fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let presets: Vec<String> = a.presets.as_deref().map_or_else(
        || PRESETS.iter().map(|s| s.to_string()).collect(),
        goji_sim::scenario::expand_presets,
    );
    if a.seeds == 0 || a.speeds.is_empty() || presets.is_empty() {
        return Err("sweep: need at least one preset, seed and speed".into());
    }
    let last = a
        .first_seed
        .checked_add(a.seeds - 1)
        .ok_or("sweep: --first-seed + --seeds runs past the largest seed")?;
    let mut scenarios = Vec::new();
    for p in &presets {
        for &speed in &a.speeds {
            for seed in a.first_seed..=last {
                scenarios
                    .push(Scenario::preset(p, seed)?.with_options(&a.opts.options(Some(speed)))?);
            }
        }
    }
    let weights = a.opts.load_weights()?;
    let cfg = a.opts.config(1)?;
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, scenarios.len());
    let bar = ProgressBar::new(scenarios.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunSummary, String>>>> =
        Mutex::new(vec![None; scenarios.len()]);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(sc) = scenarios.get(i) else { break };
                    let r = closed_loop::run(sc, &weights, &cfg, &mut NoObserver)
                        .map_err(|e| format!("{} seed {}: {e}", sc.name, sc.seed));
                    if let Ok(ok) = &r {
                        bar.set_message(format!(
                            "{} s{} {:.1} m/s: {:.1} cm",
                            ok.scenario,
                            ok.seed,
                            ok.speed_m_s,
                            ok.cross_track_mean_m * 100.0
                        ));
                    }
                    if let Ok(mut v) = results.lock()
                        && let Some(slot) = v.get_mut(i)
                    {
                        *slot = Some(r);
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    let mut runs = Vec::new();
    for r in results
        .into_inner()
        .map_err(|_| "sweep: a worker panicked")?
    {
        match r {
            Some(Ok(s)) => runs.push(s),
            Some(Err(e)) => return Err(e.into()),
            None => return Err("sweep: a run did not finish".into()),
        }
    }
    let mut groups = Vec::new();
    for p in &presets {
        for &speed in &a.speeds {
            let g: Vec<&RunSummary> = runs
                .iter()
                .filter(|r| &r.scenario == p && r.speed_m_s == speed)
                .collect();
            groups.extend(group(&g));
        }
    }
    println!(
        "{:<14} {:>5} {:>4} {:>5} {:>8} {:>5} {:>9} {:>9} {:>8} {:>8} {:>6} {:>5} ends",
        "scenario",
        "m/s",
        "runs",
        "done",
        "contacts",
        "stops",
        "xt mean",
        "xt worst",
        "xt max",
        "hdg rms",
        "det %",
        "rtf"
    );
    for g in &groups {
        println!(
            "{:<14} {:>5.2} {:>4} {:>5} {:>8} {:>5} {:>6.1} cm {:>6.1} cm {:>5.1} cm {:>6.2} ° {:>6.1} {:>5.2} {}",
            g.scenario,
            g.speed_m_s,
            g.runs,
            g.completed,
            g.contacts,
            g.stops,
            g.cross_track_mean_m * 100.0,
            g.cross_track_mean_worst_m * 100.0,
            g.cross_track_max_m * 100.0,
            g.heading_rms_worst_deg,
            g.detection_rate * 100.0,
            g.real_time_factor,
            g.ends
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let json = serde_json::to_string_pretty(&Report {
        groups: &groups,
        runs: &runs,
    })?;
    match &a.json {
        Some(p) => goji_sim::tools::write_atomic_io(p, json.as_bytes())
            .map_err(|e| format!("{}: {e}", p.display()))?,
        None => println!("{json}"),
    }
    Ok(())
}
