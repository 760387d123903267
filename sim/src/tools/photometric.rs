//! Photometric changes of a whole frame: exposure, white balance, gamma, contrast, saturation and
//! sensor noise.
//!
//! Two uses. Training draws one at random per extra copy of each frame (`goji train --augment N`),
//! so the net learns plant against soil rather than one renderer's exposure and colours: trained
//! on the simulator alone, the net lost 11 points of precision on frames darkened to 55 %.
//! Evaluation applies one fixed change to every frame (`goji eval --photometric gain=0.55`), which
//! is how that robustness is measured.
//!
//! Every step is plain f32 arithmetic in a fixed order (the power is `libm::powf`), so a seed
//! gives the same bytes on every host.

use super::ToolError;
use crate::noise::Rng;

/// One photometric change. [`Photometric::IDENTITY`] leaves a frame as it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Photometric {
    /// Exposure: every channel times this.
    pub gain: f32,
    /// White balance: red, green, blue times these (after `gain`).
    pub channel: [f32; 3],
    /// Tone curve `v^gamma` on 0..1 (> 1 darkens the mid-tones).
    pub gamma: f32,
    /// Contrast about the frame's mean brightness (< 1 flattens).
    pub contrast: f32,
    /// Saturation about each pixel's grey (0 = grey, 1 = as is).
    pub saturation: f32,
    /// Sensor noise: standard deviation in 8-bit steps, independent per channel and pixel.
    pub noise: f32,
}

impl Photometric {
    /// No change.
    pub const IDENTITY: Photometric = Photometric {
        gain: 1.0,
        channel: [1.0; 3],
        gamma: 1.0,
        contrast: 1.0,
        saturation: 1.0,
        noise: 0.0,
    };

    /// A random change for training: exposure 0.5–1.5× and gamma 0.67–1.5 (both log-uniform),
    /// channel gains 0.85–1.15, contrast 0.6–1.2, saturation 0.5–1.5, and noise of σ up to 12 on
    /// half the draws. Wide enough to cover a cheap camera's auto-exposure and white balance.
    pub fn draw(rng: &mut Rng) -> Photometric {
        let log_uniform = |rng: &mut Rng, lo: f32, hi: f32| libm::expf(rng.range(lo.ln(), hi.ln()));
        let gain = log_uniform(rng, 0.5, 1.5);
        let channel = [
            rng.range(0.85, 1.15),
            rng.range(0.85, 1.15),
            rng.range(0.85, 1.15),
        ];
        let gamma = log_uniform(rng, 1.0 / 1.5, 1.5);
        let contrast = rng.range(0.6, 1.2);
        let saturation = rng.range(0.5, 1.5);
        let noise = if rng.chance(0.5) {
            rng.range(0.0, 12.0)
        } else {
            0.0
        };
        Photometric {
            gain,
            channel,
            gamma,
            contrast,
            saturation,
            noise,
        }
    }

    /// Parses `name=value,…` with names `gain`, `red`, `green`, `blue`, `gamma`, `contrast`,
    /// `saturation`, `noise` (unnamed ones stay at identity), e.g. `gain=0.55,noise=8`.
    pub fn parse(spec: &str) -> Result<Photometric, ToolError> {
        let mut p = Photometric::IDENTITY;
        for part in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let bad = |why: &str| ToolError::Option(format!("--photometric {part:?}: {why}"));
            let (name, value) = part
                .split_once('=')
                .ok_or_else(|| bad("expected name=value"))?;
            let v: f32 = value
                .trim()
                .parse()
                .map_err(|_| bad("the value is not a number"))?;
            let (slot, lo, hi) = match name.trim() {
                "gain" => (&mut p.gain, 0.05, 20.0),
                "red" => (&mut p.channel[0], 0.05, 20.0),
                "green" => (&mut p.channel[1], 0.05, 20.0),
                "blue" => (&mut p.channel[2], 0.05, 20.0),
                "gamma" => (&mut p.gamma, 0.1, 10.0),
                "contrast" => (&mut p.contrast, 0.0, 10.0),
                "saturation" => (&mut p.saturation, 0.0, 10.0),
                "noise" => (&mut p.noise, 0.0, 128.0),
                _ => {
                    return Err(bad(
                        "unknown name (gain, red, green, blue, gamma, contrast, saturation, noise)",
                    ));
                }
            };
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(bad(&format!("must be in [{lo}, {hi}]")));
            }
            *slot = v;
        }
        Ok(p)
    }

    /// The changed copy of packed RGB8 `rgb`; `rng` draws the noise (untouched when `noise` is 0).
    pub fn apply(&self, rgb: &[u8], rng: &mut Rng) -> Vec<u8> {
        let px = rgb.len() / 3;
        let mut v: Vec<f32> = rgb
            .chunks_exact(3)
            .flat_map(|c| {
                (0..3).map(move |k| {
                    let x = f32::from(c[k]) / 255.0 * self.gain * self.channel[k];
                    libm::powf(x.clamp(0.0, 1.0), self.gamma)
                })
            })
            .collect();
        let mean = if px == 0 {
            0.0
        } else {
            (v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64) as f32
        };
        let mut out = Vec::with_capacity(rgb.len());
        for c in v.chunks_exact_mut(3) {
            let grey = (c[0] + c[1] + c[2]) / 3.0;
            for x in c.iter_mut() {
                let s = grey + self.saturation * (*x - grey);
                let y = mean + self.contrast * (s - mean);
                let n = if self.noise > 0.0 {
                    self.noise * rng.normal()
                } else {
                    0.0
                };
                out.push((y * 255.0 + n).round().clamp(0.0, 255.0) as u8);
            }
        }
        // A trailing partial pixel (not a valid frame anyway) passes through unchanged.
        out.extend_from_slice(&rgb[px * 3..]);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> Vec<u8> {
        (0..64 * 3).map(|i| (i * 37 % 256) as u8).collect()
    }

    #[test]
    fn identity_leaves_the_frame_as_it_is() {
        let f = frame();
        assert_eq!(Photometric::IDENTITY.apply(&f, &mut Rng::new(1)), f);
    }

    #[test]
    fn gain_scales_and_clamps() {
        let p = Photometric {
            gain: 0.5,
            ..Photometric::IDENTITY
        };
        let out = p.apply(&[200, 100, 8, 254, 0, 2], &mut Rng::new(1));
        assert_eq!(out, [100, 50, 4, 127, 0, 1]);
        let p = Photometric {
            gain: 2.0,
            ..Photometric::IDENTITY
        };
        assert_eq!(p.apply(&[200, 100, 7], &mut Rng::new(1)), [255, 200, 14]);
    }

    #[test]
    fn zero_saturation_is_grey_and_zero_contrast_is_the_mean() {
        let grey = Photometric {
            saturation: 0.0,
            ..Photometric::IDENTITY
        }
        .apply(&[30, 60, 90], &mut Rng::new(1));
        assert_eq!(grey, [60, 60, 60]);
        let flat = Photometric {
            contrast: 0.0,
            ..Photometric::IDENTITY
        }
        .apply(&[0, 0, 0, 100, 100, 100], &mut Rng::new(1));
        assert_eq!(flat, [50; 6]);
    }

    #[test]
    fn noise_is_seeded_and_centred() {
        let p = Photometric {
            noise: 10.0,
            ..Photometric::IDENTITY
        };
        let f = vec![128u8; 3 * 4096];
        let a = p.apply(&f, &mut Rng::new(7));
        assert_eq!(a, p.apply(&f, &mut Rng::new(7)));
        assert_ne!(a, p.apply(&f, &mut Rng::new(8)));
        let mean = a.iter().map(|&x| f64::from(x)).sum::<f64>() / a.len() as f64;
        let var = a
            .iter()
            .map(|&x| (f64::from(x) - mean).powi(2))
            .sum::<f64>()
            / a.len() as f64;
        assert!((mean - 128.0).abs() < 0.5, "mean {mean}");
        assert!((var.sqrt() - 10.0).abs() < 0.5, "sd {}", var.sqrt());
    }

    #[test]
    fn draws_stay_in_their_ranges_and_repeat_with_the_seed() {
        let mut rng = Rng::new(3);
        for _ in 0..1000 {
            let p = Photometric::draw(&mut rng);
            assert!((0.499..=1.5).contains(&p.gain), "{p:?}");
            assert!(p.channel.iter().all(|c| (0.85..=1.15).contains(c)), "{p:?}");
            assert!((0.66..=1.5).contains(&p.gamma), "{p:?}");
            assert!((0.6..=1.2).contains(&p.contrast), "{p:?}");
            assert!((0.5..=1.5).contains(&p.saturation), "{p:?}");
            assert!((0.0..12.0).contains(&p.noise), "{p:?}");
        }
        assert_eq!(
            Photometric::draw(&mut Rng::new(3)),
            Photometric::draw(&mut Rng::new(3))
        );
    }

    #[test]
    fn specs_parse_and_bad_ones_say_why() {
        let p = Photometric::parse("gain=0.55, noise=8,blue=1.2").unwrap();
        assert_eq!(p.gain, 0.55);
        assert_eq!(p.noise, 8.0);
        assert_eq!(p.channel, [1.0, 1.0, 1.2]);
        assert_eq!(Photometric::parse("").unwrap(), Photometric::IDENTITY);
        for (spec, why) in [
            ("gain", "expected name=value"),
            ("gain=x", "not a number"),
            ("gain=0", "must be in"),
            ("gain=NaN", "must be in"),
            ("hue=3", "unknown name"),
        ] {
            let e = Photometric::parse(spec).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains(spec), "{spec}: {e}");
        }
    }
}
