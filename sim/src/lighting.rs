//! The paper's four lighting categories as sun and sky parameters.

use crate::camera::Vec3;
use crate::error::SimError;
use crate::noise::Rng;

/// Lighting category of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Category {
    /// 1: morning or evening: low warm sun, long shadows.
    LowSun = 1,
    /// 2: strong light, few shadows (sun high).
    Bright = 2,
    /// 3: strong light, many dappled shadows (sun across the rows).
    Dappled = 3,
    /// 4: cloudy, flat light, no cast shadows.
    Cloudy = 4,
}

impl Category {
    /// From the paper's number 1–4.
    pub fn from_number(n: u8) -> Result<Category, SimError> {
        match n {
            1 => Ok(Category::LowSun),
            2 => Ok(Category::Bright),
            3 => Ok(Category::Dappled),
            4 => Ok(Category::Cloudy),
            _ => Err(SimError::spec(
                "category",
                format!("must be 1, 2, 3 or 4, got {n}"),
            )),
        }
    }

    /// The paper's number.
    pub fn number(self) -> u8 {
        self as u8
    }

    /// All four, in order.
    pub const ALL: [Category; 4] = [
        Category::LowSun,
        Category::Bright,
        Category::Dappled,
        Category::Cloudy,
    ];
}

/// Sun and sky for one frame. Colours are linear RGB radiance scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Category this was drawn from.
    pub category: Category,
    /// Unit vector toward the sun (None: overcast, no direct light).
    pub sun_dir: Option<Vec3>,
    /// Direct sun radiance.
    pub sun_colour: [f32; 3],
    /// Sky (ambient) radiance from above.
    pub sky_colour: [f32; 3],
    /// Colour of the sky itself as seen by the camera at the horizon and at the zenith.
    pub sky_horizon: [f32; 3],
    /// Zenith colour.
    pub sky_zenith: [f32; 3],
    /// Exposure multiplier applied before the tone curve.
    pub exposure: f32,
}

impl Lighting {
    /// Draws a lighting of the given category; `row_heading` (radians) orients the sun relative
    /// to the rows (category 3 puts it across them so canopy shadows fall into the corridor).
    pub fn sample(category: Category, row_heading: f32, rng: &mut Rng) -> Lighting {
        let dir = |elev_deg: f32, az: f32| {
            let (e, a) = (elev_deg.to_radians(), az);
            Vec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
        };
        let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
        match category {
            Category::LowSun => {
                let elev = rng.range(7.0, 18.0);
                let az = rng.range(0.0, std::f32::consts::TAU);
                let warm = rng.range(0.0, 1.0);
                Lighting {
                    category,
                    sun_dir: Some(dir(elev, az)),
                    sun_colour: [1.7, 1.15 - 0.15 * warm, 0.66 - 0.2 * warm],
                    sky_colour: [0.27, 0.27, 0.3],
                    sky_horizon: [0.95, 0.75, 0.55],
                    sky_zenith: [0.45, 0.55, 0.75],
                    exposure: rng.range(0.9, 1.15),
                }
            }
            Category::Bright => {
                let elev = rng.range(62.0, 80.0);
                let az = rng.range(0.0, std::f32::consts::TAU);
                Lighting {
                    category,
                    sun_dir: Some(dir(elev, az)),
                    sun_colour: [1.75, 1.66, 1.5],
                    sky_colour: [0.38, 0.4, 0.44],
                    sky_horizon: [0.85, 0.9, 0.95],
                    sky_zenith: [0.4, 0.55, 0.85],
                    exposure: rng.range(0.8, 0.95),
                }
            }
            Category::Dappled => {
                let elev = rng.range(32.0, 52.0);
                let az = row_heading + side * std::f32::consts::FRAC_PI_2 + rng.range(-0.6, 0.6);
                Lighting {
                    category,
                    sun_dir: Some(dir(elev, az)),
                    sun_colour: [1.8, 1.7, 1.52],
                    sky_colour: [0.36, 0.38, 0.42],
                    sky_horizon: [0.85, 0.9, 0.95],
                    sky_zenith: [0.4, 0.55, 0.85],
                    exposure: rng.range(0.8, 0.95),
                }
            }
            Category::Cloudy => Lighting {
                category,
                sun_dir: None,
                sun_colour: [0.0; 3],
                sky_colour: [1.05, 1.07, 1.1],
                sky_horizon: [0.85, 0.86, 0.88],
                sky_zenith: [0.75, 0.77, 0.8],
                exposure: rng.range(0.95, 1.2),
            },
        }
    }
}
