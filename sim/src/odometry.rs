//! Dead reckoning: what the robot knows of its own motion.
//!
//! The controller keeps its row estimate in the odometry frame and fits it over 4–32 m of
//! driving (`control::ControlParams::window`), so how that frame drifts matters as much as the
//! detector's noise. Until session 25 the loop handed the controller the body's true pose. Now
//! it integrates a gyro with a per-run residual bias and white noise, and wheel odometry with a
//! per-run scale error along the body's heading: the sideways slip of a skid-steer platform is
//! not seen, as on a real one.

use crate::error::{SimError, check_range};
use crate::noise::Rng;

/// How good the robot's gyro and wheel odometry are. Defaults: a MEMS gyro with the MPU-6000
/// data sheet's rate noise density (0.005°/s/√Hz) and a residual bias of about 0.01°/s once
/// calibrated at standstill before the row (an assumption), and wheels whose distance is right
/// to 1 %.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryNoise {
    /// Standard deviation of the gyro's constant bias over a run (rad/s).
    pub gyro_bias: f32,
    /// Gyro white-noise density (rad/s/√Hz): after T seconds the heading has wandered by
    /// `gyro_noise · √T`.
    pub gyro_noise: f32,
    /// Standard deviation of the wheel odometry's scale error (fraction of distance).
    pub scale: f32,
}

impl Default for OdometryNoise {
    fn default() -> Self {
        OdometryNoise {
            gyro_bias: 0.01f32.to_radians(),
            gyro_noise: 0.005f32.to_radians(),
            scale: 0.01,
        }
    }
}

impl OdometryNoise {
    /// Rejects negative or absurd noise.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("odometry.gyro_bias", self.gyro_bias, 0.0, 0.1)?;
        check_range("odometry.gyro_noise", self.gyro_noise, 0.0, 0.1)?;
        check_range("odometry.scale", self.scale, 0.0, 0.2)
    }
}

/// Parses `--odometry`: `ideal` (the body's true pose: None), `default`, or comma-separated
/// `gyro_bias=DEG_PER_S`, `gyro_noise=DEG_PER_S_PER_RT_HZ`, `scale=FRACTION` over the defaults.
pub fn parse_spec(spec: &str) -> Result<Option<OdometryNoise>, SimError> {
    let spec = spec.trim();
    if spec == "ideal" {
        return Ok(None);
    }
    let mut n = OdometryNoise::default();
    if spec == "default" {
        return Ok(Some(n));
    }
    for part in spec.split(',') {
        let bad = |why: String| SimError::spec("odometry", format!("{part:?}: {why}"));
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=VALUE, `ideal` or `default`".into()))?;
        let value: f32 = value.trim().parse().map_err(|e| bad(format!("{e}")))?;
        match name.trim() {
            "gyro_bias" => n.gyro_bias = value.to_radians(),
            "gyro_noise" => n.gyro_noise = value.to_radians(),
            "scale" => n.scale = value,
            other => {
                return Err(bad(format!(
                    "unknown {other:?} (gyro_bias, gyro_noise, scale)"
                )));
            }
        }
    }
    n.validate()?;
    Ok(Some(n))
}

/// A gyro and wheel odometry integrated into a planar pose, seeded per run.
#[derive(Debug, Clone)]
pub struct DeadReckoning {
    noise: OdometryNoise,
    /// This run's gyro bias (rad/s) and wheel scale error (fraction), drawn once.
    bias: f32,
    scale: f32,
    rng: Rng,
    /// The gyro's last reading (rad/s).
    gyro: f32,
    /// Pose in the odometry frame: (x, y, yaw), distance driven by the wheels.
    pose: (f32, f32, f32),
    distance: f32,
}

impl DeadReckoning {
    /// Starts at pose (x, y, yaw); `seed` draws this run's bias and scale error and the noise.
    pub fn new(
        noise: OdometryNoise,
        seed: u64,
        start: (f32, f32, f32),
    ) -> Result<DeadReckoning, SimError> {
        noise.validate()?;
        let mut rng = Rng::new(seed);
        let bias = noise.gyro_bias * rng.normal();
        let scale = noise.scale * rng.normal();
        Ok(DeadReckoning {
            noise,
            bias,
            scale,
            rng,
            gyro: 0.0,
            pose: start,
            distance: 0.0,
        })
    }

    /// Integrates one step of `dt` seconds in which the body turned at `yaw_rate` (rad/s) and
    /// moved at `forward_speed` (m/s) along its heading.
    pub fn step(&mut self, yaw_rate: f32, forward_speed: f32, dt: f32) {
        if dt <= 0.0 || !dt.is_finite() {
            return;
        }
        // White noise of density N sampled every dt has a per-sample sigma of N / √dt.
        let white = self.noise.gyro_noise / dt.sqrt() * self.rng.normal();
        self.gyro = yaw_rate + self.bias + white;
        let (x, y, yaw) = self.pose;
        let ds = forward_speed * (1.0 + self.scale) * dt;
        let mid = yaw + 0.5 * self.gyro * dt;
        self.pose = (x + ds * mid.cos(), y + ds * mid.sin(), yaw + self.gyro * dt);
        self.distance += ds.abs();
    }

    /// The pose (x, y, yaw) in the odometry frame.
    pub fn pose(&self) -> (f32, f32, f32) {
        self.pose
    }

    /// Distance the wheels say the robot has driven (m).
    pub fn distance(&self) -> f32 {
        self.distance
    }

    /// The gyro's last reading (rad/s).
    pub fn gyro(&self) -> f32 {
        self.gyro
    }

    /// This run's gyro bias (rad/s) and wheel scale error (fraction).
    pub fn errors(&self) -> (f32, f32) {
        (self.bias, self.scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(noise: OdometryNoise, seed: u64, seconds: f32) -> DeadReckoning {
        let mut dr = DeadReckoning::new(noise, seed, (1.0, 0.0, 0.0)).unwrap();
        let dt = 0.01;
        for _ in 0..(seconds / dt) as usize {
            dr.step(0.0, 1.0, dt);
        }
        dr
    }

    #[test]
    fn without_noise_it_integrates_the_motion_exactly() {
        let none = OdometryNoise {
            gyro_bias: 0.0,
            gyro_noise: 0.0,
            scale: 0.0,
        };
        // A quarter circle of radius 2 m: 1 m/s at 0.5 rad/s for π seconds.
        let mut dr = DeadReckoning::new(none, 1, (0.0, 0.0, 0.0)).unwrap();
        let steps = 10_000;
        let dt = std::f32::consts::PI / steps as f32;
        for _ in 0..steps {
            dr.step(0.5, 1.0, dt);
        }
        let (x, y, yaw) = dr.pose();
        assert!(
            (x - 2.0).abs() < 2e-3 && (y - 2.0).abs() < 2e-3,
            "({x}, {y})"
        );
        assert!((yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
        assert!((dr.distance() - std::f32::consts::PI).abs() < 1e-3);
    }

    #[test]
    fn the_heading_drifts_by_the_bias_and_the_random_walk() {
        // 60 s on a straight path: the heading error is bias · t plus N · √t, so over 200 runs
        // its spread is about √((σ_b · 60)² + N² · 60).
        let noise = OdometryNoise::default();
        let yaws: Vec<f32> = (0..200).map(|s| drive(noise, s, 60.0).pose().2).collect();
        let rms = (yaws.iter().map(|y| y * y).sum::<f32>() / yaws.len() as f32).sqrt();
        let expected = ((noise.gyro_bias * 60.0).powi(2) + noise.gyro_noise.powi(2) * 60.0).sqrt();
        assert!(
            rms > 0.7 * expected && rms < 1.3 * expected,
            "rms {rms} expected {expected}"
        );
        for (s, &yaw) in yaws.iter().enumerate() {
            let dr = drive(noise, s as u64, 60.0);
            let drift = dr.errors().0 * 60.0;
            assert!(
                (yaw - drift).abs() < 5.0 * noise.gyro_noise * 60f32.sqrt(),
                "seed {s}: yaw {yaw}, bias alone {drift}"
            );
        }
    }

    #[test]
    fn the_wheels_scale_the_distance_and_the_seed_fixes_every_bit() {
        let noise = OdometryNoise::default();
        let a = drive(noise, 7, 10.0);
        let b = drive(noise, 7, 10.0);
        assert_eq!(a.pose().0.to_bits(), b.pose().0.to_bits());
        assert_eq!(a.pose().2.to_bits(), b.pose().2.to_bits());
        let scale = a.errors().1;
        assert!((a.distance() - 10.0 * (1.0 + scale)).abs() < 1e-3);
        assert_ne!(drive(noise, 8, 10.0).pose().2, a.pose().2);
    }

    #[test]
    fn specs_parse_over_the_defaults() {
        assert_eq!(parse_spec("ideal").unwrap(), None);
        assert_eq!(
            parse_spec("default").unwrap(),
            Some(OdometryNoise::default())
        );
        let n = parse_spec("gyro_bias=0.05, scale=0").unwrap().unwrap();
        assert!((n.gyro_bias - 0.05f32.to_radians()).abs() < 1e-9);
        assert_eq!(n.scale, 0.0);
        assert_eq!(n.gyro_noise, OdometryNoise::default().gyro_noise);
        for bad in ["gyro", "gyro_bias=x", "wheel=1", "scale=-0.1", "scale=inf"] {
            let e = parse_spec(bad).unwrap_err().to_string();
            assert!(e.contains("odometry"), "{bad}: {e}");
        }
    }

    #[test]
    fn bad_noise_is_refused() {
        let bad = OdometryNoise {
            gyro_bias: -1.0,
            ..OdometryNoise::default()
        };
        assert!(DeadReckoning::new(bad, 1, (0.0, 0.0, 0.0)).is_err());
        let nan = OdometryNoise {
            scale: f32::NAN,
            ..OdometryNoise::default()
        };
        assert!(nan.validate().is_err());
    }
}
