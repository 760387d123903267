//! `goji sim`: one closed-loop row-following run; a summary, or `--json` one object.

use clap::Args as ClapArgs;
use goji_sim::closed_loop::{self, LoopConfig, NoObserver};
use goji_sim::scenario::{PRESETS, Scenario, ScenarioOptions};

/// Scenario options shared by `sim` and `sweep`.
#[derive(Debug, Clone, ClapArgs)]
pub struct ScenarioArgs {
    /// Row length (m).
    #[arg(long)]
    pub length: Option<f32>,
    /// Row curvature (1/m, + bends left).
    #[arg(long)]
    pub curvature: Option<f32>,
    /// Probability that a plant is missing.
    #[arg(long)]
    pub gaps: Option<f32>,
    /// Weeds per m².
    #[arg(long)]
    pub weeds: Option<f32>,
    /// Lighting category 1–4 (low sun, bright, dappled, cloudy).
    #[arg(long)]
    pub category: Option<u8>,
    /// summer or winter.
    #[arg(long)]
    pub season: Option<String>,
    /// Terrain roughness (m).
    #[arg(long)]
    pub roughness: Option<f32>,
    /// Initial lateral offset (m, + = left).
    #[arg(long, allow_hyphen_values = true)]
    pub offset: Option<f32>,
    /// Initial yaw relative to the row (degrees).
    #[arg(long, allow_hyphen_values = true)]
    pub yaw: Option<f32>,
    /// Detector weights blob (default: the built-in set).
    #[arg(long)]
    pub weights: Option<std::path::PathBuf>,
    /// Camera and detector rate (Hz).
    #[arg(long, default_value_t = 10.0)]
    pub camera_hz: f32,
    /// Detector latency (s).
    #[arg(long, default_value_t = 0.1)]
    pub latency: f32,
    /// Controller tuning, NAME=VALUE (repeatable), e.g. `--tune window=6` (names: the fields
    /// of `goji_sim::control::ControlParams`).
    #[arg(long, value_name = "NAME=VALUE")]
    pub tune: Vec<String>,
    /// Gyro and wheel odometry: `ideal` (the true pose), `default`, or
    /// `gyro_bias=DEG_PER_S,gyro_noise=DEG_PER_S_PER_RT_HZ,scale=FRACTION` over the defaults
    /// (0.01°/s, 0.005°/s/√Hz, 0.01).
    #[arg(long, default_value = "default")]
    pub odometry: String,
}

impl ScenarioArgs {
    /// The options part, with a speed.
    pub fn options(&self, speed: Option<f32>) -> ScenarioOptions {
        ScenarioOptions {
            length: self.length,
            curvature: self.curvature,
            gaps: self.gaps,
            weeds: self.weeds,
            category: self.category,
            season: self.season.clone(),
            roughness: self.roughness,
            speed,
            offset: self.offset,
            yaw_deg: self.yaw,
        }
    }

    /// The loop configuration with these rates, tunings and `threads` render threads.
    pub fn config(&self, threads: usize) -> Result<LoopConfig, Box<dyn std::error::Error>> {
        let mut c = LoopConfig {
            camera_hz: self.camera_hz,
            latency_s: self.latency,
            ..LoopConfig::default()
        };
        c.render.threads = threads;
        c.odometry = goji_sim::odometry::parse_spec(&self.odometry)?;
        for t in &self.tune {
            let (name, value) = t
                .split_once('=')
                .ok_or_else(|| format!("--tune {t:?}: expected NAME=VALUE"))?;
            let value: f32 = value
                .trim()
                .parse()
                .map_err(|e| format!("--tune {t:?}: {e}"))?;
            c.control.set(name.trim(), value)?;
        }
        Ok(c)
    }

    /// The detector weights.
    pub fn load_weights(&self) -> Result<goji_core::weights::Weights, Box<dyn std::error::Error>> {
        match &self.weights {
            None => Ok(closed_loop::default_weights()),
            Some(p) => {
                let bytes = std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()))?;
                Ok(goji_core::weights::Weights::parse(&bytes)
                    .map_err(|e| format!("{}: {e}", p.display()))?)
            }
        }
    }
}

/// `goji sim` arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Preset: straight, curved, gaps, shadows, evening, cloudy, bumpy, winter.
    #[arg(long, default_value = "straight")]
    pub scenario: String,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Cruise speed (m/s).
    #[arg(long)]
    pub speed: Option<f32>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Render threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    #[command(flatten)]
    pub opts: ScenarioArgs,
    #[command(flatten)]
    pub record: goji_sim::recording::RecordArgs,
}

/// Runs one scenario and prints its summary.
pub fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let scenario = Scenario::preset(&a.scenario, a.seed)?.with_options(&a.opts.options(a.speed))?;
    let weights = a.opts.load_weights()?;
    let cfg = a.opts.config(a.threads)?;
    a.record.check_available()?;
    if a.record.rrd_ga {
        return Err("--rrd-ga is for detect and eval (the loop records no GA run)".into());
    }
    #[cfg(feature = "rerun")]
    let s = match a.record.recorder("goji-sim", goji_viz::SIM_TIME)? {
        Some(rec) => {
            let mut obs = goji_sim::recording::LoopRecorder::new(rec);
            let s = closed_loop::run(&scenario, &weights, &cfg, &mut obs);
            obs.finish()?;
            s?
        }
        None => closed_loop::run(&scenario, &weights, &cfg, &mut NoObserver)?,
    };
    #[cfg(not(feature = "rerun"))]
    let s = closed_loop::run(&scenario, &weights, &cfg, &mut NoObserver)?;
    if a.json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        println!(
            "{} seed {} at {:.2} m/s on a {:.0} m row: {} ({}), {:.2} m driven",
            s.scenario,
            s.seed,
            s.speed_m_s,
            s.row_length_m,
            if s.completed {
                "completed"
            } else {
                "NOT completed"
            },
            s.end,
            s.distance_m
        );
        println!(
            "cross-track mean {:.1} cm, rms {:.1} cm, max {:.1} cm; heading rms {:.2}°",
            s.cross_track_mean_m * 100.0,
            s.cross_track_rms_m * 100.0,
            s.cross_track_max_m * 100.0,
            s.heading_rms_deg
        );
        // NaN when no frame had both a confident line and a visible truth (a row shorter than
        // the view: its end is in every frame).
        let line_error = if s.line_error_px_mean.is_finite() {
            format!("{:.1} px", s.line_error_px_mean)
        } else {
            "n/a (no confident frame)".to_string()
        };
        println!(
            "plant contacts {}, stops {}, detection rate {:.1} % of {} frames, line error {line_error}",
            s.contacts,
            s.stops,
            s.detection_rate * 100.0,
            s.frames,
        );
        if s.mount_applied_m > 0.0 {
            println!(
                "camera mount: yaw {:+.2}° learnt at the end, one applied over {:.1} m",
                s.mount_yaw_deg, s.mount_applied_m
            );
        }
        println!(
            "{:.1} s simulated in {:.1} s (real-time factor {:.2}; render {:.1} s, detect {:.1} s)",
            s.sim_s, s.wall_s, s.real_time_factor, s.render_s, s.detect_s
        );
    }
    let _ = PRESETS;
    Ok(())
}
