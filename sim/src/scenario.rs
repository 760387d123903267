//! Closed-loop scenarios: a named preset plus a seed, with options that override single knobs
//! (row length, curvature, gaps, weeds, lighting category, season, terrain roughness, speed,
//! initial offset and yaw). A scenario is plain data; [`Scenario::garden_spec`] turns it into the
//! garden, and the closed loop (closed_loop.rs) into a run.

use crate::error::{SimError, check_range};
use crate::faults::FaultSpec;
use crate::garden::{GardenSpec, Growth, RowCurve, Season};
use crate::lighting::Category;
use crate::noise::{Rng, mix64};

/// The named presets. `straight` is the default scenario.
pub const PRESETS: [&str; 8] = [
    "straight", "curved", "gaps", "shadows", "evening", "cloudy", "bumpy", "winter",
];

/// Fault-injection presets (`crate::faults`); `goji sweep --presets faults` runs them all.
/// Target: no plant contact in any, the row finished where it can be, a safe stop where not.
pub const FAULT_PRESETS: [&str; 10] = [
    "fault-drop",
    "fault-freeze",
    "fault-exposure",
    "fault-dirt",
    "fault-sun",
    "fault-blur",
    "fault-knock",
    "fault-row-end",
    "fault-gap",
    "fault-winter",
];

/// Expands preset groups in a preset list: `faults` is every fault preset, `plain` every
/// plain one; other names pass through (checked when the scenario is made). Order is kept and
/// repeats are dropped.
pub fn expand_presets(names: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        let group: Vec<&str> = match n.as_str() {
            "faults" => FAULT_PRESETS.to_vec(),
            "plain" => PRESETS.to_vec(),
            one => vec![one],
        };
        for g in group {
            if !out.iter().any(|o| o == g) {
                out.push(g.to_string());
            }
        }
    }
    out
}

/// One closed-loop run's world and start, before any simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Preset name it came from.
    pub name: String,
    /// Seed of everything random in the run (garden, light, sensor noise, GA, start).
    pub seed: u64,
    /// Row length (m); plants from x = 0 to x = row_length.
    pub row_length: f32,
    /// Signed row curvature (1/m, positive bends left); 0 = straight.
    pub curvature: f32,
    /// Probability that a plant is missing.
    pub gap_probability: f32,
    /// Weeds per m² of corridor.
    pub weed_density: f32,
    /// The paper's lighting category.
    pub category: Category,
    /// Summer or winter.
    pub season: Season,
    /// Terrain unevenness amplitude (m).
    pub roughness: f32,
    /// Cruise speed (m/s).
    pub speed: f32,
    /// Lateral start offset from the corridor centre (m, + = left).
    pub initial_offset: f32,
    /// Start heading relative to the row (rad, + = left).
    pub initial_yaw: f32,
    /// Leaf colour.
    pub growth: Growth,
    /// Injected faults (none for the plain presets).
    pub faults: FaultSpec,
}

/// Single-knob overrides of a preset (the CLI's options). `None` keeps the preset's value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScenarioOptions {
    /// Row length (m).
    pub length: Option<f32>,
    /// Curvature (1/m).
    pub curvature: Option<f32>,
    /// Gap probability.
    pub gaps: Option<f32>,
    /// Weed density (1/m²).
    pub weeds: Option<f32>,
    /// Lighting category 1–4.
    pub category: Option<u8>,
    /// "summer" or "winter".
    pub season: Option<String>,
    /// Terrain roughness (m).
    pub roughness: Option<f32>,
    /// Speed (m/s).
    pub speed: Option<f32>,
    /// Initial lateral offset (m).
    pub offset: Option<f32>,
    /// Initial yaw (degrees).
    pub yaw_deg: Option<f32>,
}

impl Scenario {
    /// The preset `name` with seed `seed`: the per-seed draws (curve direction and radius, start
    /// offset ±3 cm and yaw ±1.5°) come from the seed only.
    pub fn preset(name: &str, seed: u64) -> Result<Scenario, SimError> {
        let mut rng = Rng::new(mix64(seed ^ 0x5CE7_A810));
        let mut s = Scenario {
            name: name.to_string(),
            seed,
            row_length: 30.0,
            curvature: 0.0,
            gap_probability: 0.03,
            weed_density: 1.5,
            category: Category::Bright,
            season: Season::Summer,
            roughness: 0.02,
            speed: 0.5,
            initial_offset: rng.range(-0.03, 0.03),
            initial_yaw: rng.range(-1.5, 1.5).to_radians(),
            growth: Growth::Mixed,
            faults: FaultSpec::default(),
        };
        match name {
            "straight" => {}
            "curved" => {
                let radius = rng.range(40.0, 80.0);
                s.curvature = if rng.chance(0.5) { 1.0 } else { -1.0 } / radius;
            }
            "gaps" => s.gap_probability = 0.25,
            "shadows" => s.category = Category::Dappled,
            "evening" => s.category = Category::LowSun,
            "cloudy" => s.category = Category::Cloudy,
            "bumpy" => s.roughness = 0.08,
            "winter" => s.season = Season::Winter,
            // Faults: 30 % of frames lost; 0.5 s freezes; ×2.6 / ×0.3 exposure for 1 s; a dirty
            // lens; the sun in the lens; a 25 px smear; the camera knocked 4° left and 2° down.
            "fault-drop" => s.faults.drop_rate = 0.3,
            "fault-freeze" => {
                s.faults.freeze_rate = 0.08;
                s.faults.freeze_frames = 5;
            }
            "fault-exposure" => {
                s.faults.exposure_rate = 0.05;
                s.faults.exposure_frames = 10;
            }
            "fault-dirt" => s.faults.dirt_spots = 6,
            "fault-sun" => s.faults.sun_patch = true,
            "fault-blur" => s.faults.blur_px = 25,
            "fault-knock" => {
                s.faults.knock_yaw_deg = if rng.chance(0.5) { 4.0 } else { -4.0 };
                s.faults.knock_pitch_deg = 2.0;
            }
            // A short row: the run must end with a row-end stop, not overrun it.
            "fault-row-end" => s.row_length = 8.0,
            "fault-gap" => s.faults.gap = Some((6.0, 2.0)),
            "fault-winter" => s.season = Season::Winter,
            other => {
                return Err(SimError::spec(
                    "scenario",
                    format!(
                        "unknown preset {other:?}; one of {}, {}",
                        PRESETS.join(", "),
                        FAULT_PRESETS.join(", ")
                    ),
                ));
            }
        }
        Ok(s)
    }

    /// Applies the options that are set, then validates.
    pub fn with_options(mut self, o: &ScenarioOptions) -> Result<Scenario, SimError> {
        if let Some(v) = o.length {
            self.row_length = v;
        }
        if let Some(v) = o.curvature {
            self.curvature = v;
        }
        if let Some(v) = o.gaps {
            self.gap_probability = v;
        }
        if let Some(v) = o.weeds {
            self.weed_density = v;
        }
        if let Some(c) = o.category {
            self.category = Category::from_number(c)?;
        }
        if let Some(season) = &o.season {
            self.season = match season.as_str() {
                "summer" => Season::Summer,
                "winter" => Season::Winter,
                other => {
                    return Err(SimError::spec(
                        "season",
                        format!("must be summer or winter, got {other:?}"),
                    ));
                }
            };
        }
        if let Some(v) = o.roughness {
            self.roughness = v;
        }
        if let Some(v) = o.speed {
            self.speed = v;
        }
        if let Some(v) = o.offset {
            self.initial_offset = v;
        }
        if let Some(v) = o.yaw_deg {
            check_range("yaw_deg", v, -20.0, 20.0)?;
            self.initial_yaw = v.to_radians();
        }
        self.validate()?;
        Ok(self)
    }

    /// Rejects options that make no sensible run, naming the option.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("length", self.row_length, 3.0, 200.0)?;
        check_range("curvature", self.curvature, -0.05, 0.05)?;
        if self.curvature != 0.0 && self.row_length * self.curvature.abs() > 1.0 {
            return Err(SimError::spec(
                "curvature",
                format!(
                    "a {} m row bends past 57° at curvature {}; at most 1/length",
                    self.row_length, self.curvature
                ),
            ));
        }
        check_range("gaps", self.gap_probability, 0.0, 0.6)?;
        check_range("weeds", self.weed_density, 0.0, 50.0)?;
        check_range("roughness", self.roughness, 0.0, 0.15)?;
        check_range("speed", self.speed, 0.05, 1.5)?;
        check_range("offset", self.initial_offset, -0.3, 0.3)?;
        check_range("yaw", self.initial_yaw, -0.35, 0.35)?;
        self.faults.validate()?;
        self.garden_spec().validate()
    }

    /// The garden this scenario drives through.
    pub fn garden_spec(&self) -> GardenSpec {
        let curve = if self.curvature.abs() < 1e-5 {
            RowCurve::Straight
        } else {
            RowCurve::Arc {
                radius: 1.0 / self.curvature,
            }
        };
        GardenSpec {
            row_length: self.row_length,
            curve,
            gap_probability: self.gap_probability,
            weed_density: self.weed_density,
            ground_roughness: self.roughness,
            growth: self.growth,
            season: self.season,
            // Shrubs pruned for a machine corridor: with the generator's default of up to
            // 1.05 m, long shoots hang into the corridor down to 0.25 m from its centre at chassis
            // height (examples/corridor_clearance.rs), so a 0.6 m robot would touch them even
            // when driving perfectly. 0.9 m keeps ≥ 0.37 m free (inside the training range).
            canopy_radius: (0.8, 0.9),
            ..GardenSpec::default()
        }
    }

    /// Seed of the garden (derived, so gardens of neighbouring seeds are unrelated).
    pub fn garden_seed(&self) -> u64 {
        mix64(self.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x6A4D)
    }

    /// Seed of the lighting draw and sensor noise.
    pub fn light_seed(&self) -> u64 {
        mix64(self.seed ^ 0x11_6B7)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_and_seeded() {
        for name in PRESETS.iter().chain(&FAULT_PRESETS) {
            let a = Scenario::preset(name, 3).unwrap();
            a.validate().unwrap();
            assert_eq!(a, Scenario::preset(name, 3).unwrap());
            assert_ne!(
                a.initial_offset,
                Scenario::preset(name, 4).unwrap().initial_offset
            );
        }
        assert!(Scenario::preset("curved", 1).unwrap().curvature.abs() > 0.01);
        assert_eq!(
            Scenario::preset("winter", 1).unwrap().season,
            Season::Winter
        );
    }

    #[test]
    fn bad_options_name_the_option() {
        let cases: Vec<(ScenarioOptions, &str)> = vec![
            (
                ScenarioOptions {
                    speed: Some(-1.0),
                    ..Default::default()
                },
                "speed",
            ),
            (
                ScenarioOptions {
                    length: Some(f32::NAN),
                    ..Default::default()
                },
                "length",
            ),
            (
                ScenarioOptions {
                    curvature: Some(0.04),
                    length: Some(60.0),
                    ..Default::default()
                },
                "curvature",
            ),
            (
                ScenarioOptions {
                    category: Some(7),
                    ..Default::default()
                },
                "category",
            ),
            (
                ScenarioOptions {
                    season: Some("spring".into()),
                    ..Default::default()
                },
                "season",
            ),
            (
                ScenarioOptions {
                    offset: Some(2.0),
                    ..Default::default()
                },
                "offset",
            ),
        ];
        for (o, field) in cases {
            match Scenario::preset("straight", 1).unwrap().with_options(&o) {
                Err(SimError::InvalidSpec { field: f, reason }) => {
                    assert_eq!(f, field, "{reason}");
                }
                other => panic!("{field}: expected InvalidSpec, got {other:?}"),
            }
        }
        let e = Scenario::preset("foggy", 1).unwrap_err();
        assert!(e.to_string().contains("straight"), "{e}");
    }
}
