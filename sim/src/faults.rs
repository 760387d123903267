//! Seeded faults between the renderer and the detector of the closed loop, plus the two world
//! faults a camera cannot cause (a gap in the rows, a camera knocked off its mount).
//!
//! A real camera hands over frames with a sequence number. [`Injector::capture`] plays that
//! camera: it renders, then may drop the frame (none is delivered), freeze (the previous frame's
//! bytes come again under the previous sequence number), jump the exposure, dirty the lens, put a
//! blinding sun patch in the view or smear the frame with motion blur. The loop never looks at
//! the fault schedule; it sees only what arrives and judges freshness itself with a [`Freshness`]
//! (sequence number, then a hash of the bytes, so a sensor that freezes while its counter runs on
//! is caught too). Everything is drawn from the scenario's seed: the same seed gives the same
//! faults, frame for frame.

use crate::camera::Camera;
use crate::error::{SimError, check_range};
use crate::garden::Garden;
use crate::noise::{Rng, mix64};
use crate::render::Frame;

/// What can go wrong, all off by default. Several may be on at once.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultSpec {
    /// Share of frames never delivered (0–0.3).
    pub drop_rate: f32,
    /// Chance per frame that the camera freezes (0–0.5).
    pub freeze_rate: f32,
    /// Frames a freeze lasts: the frame before it is delivered again this often.
    pub freeze_frames: u32,
    /// Chance per frame of a sudden exposure jump (0–0.5).
    pub exposure_rate: f32,
    /// Frames until the auto-exposure has recovered from a jump.
    pub exposure_frames: u32,
    /// Dark, soft dirt spots on the lens (0–16), fixed for the run.
    pub dirt_spots: u32,
    /// A blinding sun patch in the upper part of the view.
    pub sun_patch: bool,
    /// Length of a heavy motion-blur smear (px, 0 = none, up to 64), direction per run.
    pub blur_px: u32,
    /// Camera knocked off its mount: extra yaw (deg, + = left) the controller does not know.
    pub knock_yaw_deg: f32,
    /// Camera knocked off its mount: extra downward pitch (deg).
    pub knock_pitch_deg: f32,
    /// A gap with no plant on either side of the corridor: (start x, length) in metres.
    pub gap: Option<(f32, f32)>,
}

impl FaultSpec {
    /// True when nothing is injected.
    pub fn is_none(&self) -> bool {
        *self == FaultSpec::default()
    }

    /// Rejects fault settings outside the modelled range, naming the setting.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("faults.drop_rate", self.drop_rate, 0.0, 0.3)?;
        check_range("faults.freeze_rate", self.freeze_rate, 0.0, 0.5)?;
        check_range("faults.exposure_rate", self.exposure_rate, 0.0, 0.5)?;
        check_range("faults.knock_yaw_deg", self.knock_yaw_deg, -10.0, 10.0)?;
        check_range("faults.knock_pitch_deg", self.knock_pitch_deg, -10.0, 10.0)?;
        if self.freeze_frames > 100 || self.exposure_frames > 100 {
            return Err(SimError::spec("faults", "a fault lasts at most 100 frames"));
        }
        if self.dirt_spots > 16 {
            return Err(SimError::spec("faults.dirt_spots", "at most 16"));
        }
        if self.blur_px > 64 {
            return Err(SimError::spec("faults.blur_px", "at most 64 px"));
        }
        if let Some((x, len)) = self.gap {
            check_range("faults.gap start", x, 0.0, 200.0)?;
            check_range("faults.gap length", len, 0.0, 20.0)?;
        }
        Ok(())
    }
}

/// One delivered frame and the camera's sequence number for it.
#[derive(Debug, Clone)]
pub struct Shot {
    /// What the detector gets.
    pub frame: Frame,
    /// The camera's frame counter; a frozen camera repeats it.
    pub seq: u32,
}

/// A lens dirt spot or the sun patch: a disc with a soft edge.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spot {
    x: f32,
    y: f32,
    /// Fully covered inside this radius (px).
    core: f32,
    /// Soft edge out to this radius (px).
    edge: f32,
}

impl Spot {
    /// Cover 0..=1 at pixel centre (x, y).
    fn cover(&self, x: f32, y: f32) -> f32 {
        let d = ((x - self.x).powi(2) + (y - self.y).powi(2)).sqrt();
        if d <= self.core {
            1.0
        } else if d >= self.edge {
            0.0
        } else {
            let t = 1.0 - (d - self.core) / (self.edge - self.core);
            t * t
        }
    }
}

/// The camera of a faulty run: renders through a closure, then applies the faults.
#[derive(Debug, Clone)]
pub struct Injector {
    spec: FaultSpec,
    rng: Rng,
    seq: u32,
    last: Option<Shot>,
    freeze_left: u32,
    exposure_left: u32,
    exposure_gain: f32,
    dirt: Vec<Spot>,
    sun: Option<Spot>,
    blur_dir: (f32, f32),
}

impl Injector {
    /// Faults `spec` drawn from `seed` (the scenario's); validates the spec.
    pub fn new(spec: &FaultSpec, seed: u64, width: usize, height: usize) -> Result<Self, SimError> {
        spec.validate()?;
        let mut rng = Rng::new(mix64(seed ^ 0xFA_017));
        let (w, h) = (width as f32, height as f32);
        let dirt = (0..spec.dirt_spots)
            .map(|_| {
                let core = rng.range(0.03, 0.07) * h;
                Spot {
                    x: rng.range(0.1, 0.9) * w,
                    y: rng.range(0.15, 0.95) * h,
                    core,
                    edge: core * rng.range(1.6, 2.4),
                }
            })
            .collect();
        let sun = spec.sun_patch.then(|| Spot {
            x: rng.range(0.3, 0.7) * w,
            y: rng.range(0.1, 0.35) * h,
            core: 0.18 * h,
            edge: 0.6 * h,
        });
        let a = rng.range(0.0, std::f32::consts::PI);
        Ok(Injector {
            spec: *spec,
            rng,
            seq: 0,
            last: None,
            freeze_left: 0,
            exposure_left: 0,
            exposure_gain: 1.0,
            dirt,
            sun,
            blur_dir: (a.cos(), a.sin()),
        })
    }

    /// The camera as it really sits: the nominal pose plus the knock (the controller keeps
    /// using the nominal mount).
    pub fn mount(&self, mut camera: Camera) -> Camera {
        camera.pose.yaw += self.spec.knock_yaw_deg.to_radians();
        camera.pose.pitch += self.spec.knock_pitch_deg.to_radians();
        camera
    }

    /// Removes every plant whose foot lies in the gap (its leaves and branches with it), on
    /// every row. Weeds stay.
    pub fn cut_gap(&self, garden: &mut Garden) {
        let Some((x0, len)) = self.spec.gap else {
            return;
        };
        let inside = |x: f32| x >= x0 && x <= x0 + len;
        let gone: Vec<bool> = garden.plants.iter().map(|p| inside(p.base.x)).collect();
        let gone_plants: Vec<(f32, f32, f32)> = garden
            .plants
            .iter()
            .filter(|p| inside(p.base.x))
            .map(|p| (p.base.x, p.base.y, p.radius + 0.3))
            .collect();
        garden
            .blobs
            .retain(|b| !gone.get(b.plant).copied().unwrap_or(false));
        // Branches carry no owner: drop those that start near a removed plant's foot.
        garden.twigs.retain(|t| {
            !gone_plants
                .iter()
                .any(|&(x, y, r)| (t.a.x - x).powi(2) + (t.a.y - y).powi(2) <= r * r)
        });
        for (p, g) in garden.plants.iter_mut().zip(&gone) {
            if *g {
                p.height = 0.0;
                p.radius = 0.0;
            }
        }
    }

    /// Takes one picture: `render` draws the (already knocked) camera's view, then the faults
    /// apply. `Ok(None)`: the frame was dropped.
    pub fn capture(
        &mut self,
        render: impl FnOnce() -> Result<Frame, SimError>,
    ) -> Result<Option<Shot>, SimError> {
        let s = self.spec;
        // Fixed draw order per frame, so one fault's schedule does not shift another's.
        let drop = self.rng.chance(s.drop_rate);
        let freeze = self.rng.chance(s.freeze_rate);
        let jump = self.rng.chance(s.exposure_rate);
        let bright = self.rng.chance(0.5);
        if self.freeze_left > 0 {
            self.freeze_left -= 1;
            if let Some(last) = &self.last {
                return Ok((!drop).then(|| last.clone()));
            }
        } else if freeze && self.last.is_some() && s.freeze_frames > 0 {
            self.freeze_left = s.freeze_frames - 1;
            return Ok((!drop).then(|| self.last.clone()).flatten());
        }
        let mut frame = render()?;
        self.seq = self.seq.wrapping_add(1);
        // A jump holds for `exposure_frames` frames, then the auto-exposure has caught up.
        if self.exposure_left == 0 {
            self.exposure_gain = 1.0;
            if jump && s.exposure_frames > 0 {
                self.exposure_left = s.exposure_frames;
                self.exposure_gain = if bright { 2.6 } else { 0.3 };
            }
        }
        self.exposure_left = self.exposure_left.saturating_sub(1);
        self.apply(&mut frame);
        let shot = Shot {
            frame,
            seq: self.seq,
        };
        self.last = Some(shot.clone());
        Ok((!drop).then_some(shot))
    }

    /// The image faults on a frame, in the order light meets them: sun, dirt, blur, exposure.
    fn apply(&self, frame: &mut Frame) {
        if let Some(sun) = &self.sun {
            glare(frame, sun);
        }
        for d in &self.dirt {
            dirt(frame, d);
        }
        if self.spec.blur_px > 1 {
            motion_blur(frame, self.blur_dir, self.spec.blur_px);
        }
        if self.exposure_gain != 1.0 {
            exposure(frame, self.exposure_gain);
        }
    }
}

/// Multiplies every channel by `gain` (saturating), like a sudden exposure change.
pub fn exposure(frame: &mut Frame, gain: f32) {
    for v in &mut frame.rgb {
        *v = (f32::from(*v) * gain).round().clamp(0.0, 255.0) as u8;
    }
}

/// Adds a blinding white glare that saturates the disc's core.
fn glare(frame: &mut Frame, spot: &Spot) {
    let w = frame.width;
    for (i, px) in frame.rgb.chunks_exact_mut(3).enumerate() {
        let c = spot.cover((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
        if c > 0.0 {
            for v in px {
                *v = (f32::from(*v) + 300.0 * c).min(255.0) as u8;
            }
        }
    }
}

/// Blends a dark, grey-brown smudge over the frame.
fn dirt(frame: &mut Frame, spot: &Spot) {
    const MUD: [f32; 3] = [52.0, 46.0, 38.0];
    let w = frame.width;
    for (i, px) in frame.rgb.chunks_exact_mut(3).enumerate() {
        let c = 0.92 * spot.cover((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
        if c > 0.0 {
            for (v, m) in px.iter_mut().zip(MUD) {
                *v = (f32::from(*v) * (1.0 - c) + m * c).round() as u8;
            }
        }
    }
}

/// Averages `len` samples along `dir` (unit vector) centred on each pixel, clamped at the border.
pub fn motion_blur(frame: &mut Frame, dir: (f32, f32), len: u32) {
    let (w, h) = (frame.width as i64, frame.height as i64);
    let src = frame.rgb.clone();
    let offsets: Vec<(i64, i64)> = (0..len)
        .map(|k| {
            let t = k as f32 - (len as f32 - 1.0) / 2.0;
            ((t * dir.0).round() as i64, (t * dir.1).round() as i64)
        })
        .collect();
    let n = offsets.len().max(1) as u32;
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0u32; 3];
            for &(dx, dy) in &offsets {
                let sx = (x + dx).clamp(0, w - 1);
                let sy = (y + dy).clamp(0, h - 1);
                let j = ((sy * w + sx) * 3) as usize;
                for (a, v) in acc.iter_mut().zip(src.get(j..j + 3).unwrap_or(&[0; 3])) {
                    *a += u32::from(*v);
                }
            }
            let i = ((y * w + x) * 3) as usize;
            if let Some(px) = frame.rgb.get_mut(i..i + 3) {
                for (v, a) in px.iter_mut().zip(acc) {
                    *v = ((a + n / 2) / n) as u8;
                }
            }
        }
    }
}

/// FNV-1a over the frame bytes: cheap, and a repeated buffer gives the same value.
pub fn frame_hash(rgb: &[u8]) -> u64 {
    rgb.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// What the loop keeps to tell a fresh frame from a stale one: a frame is fresh when its
/// sequence number is new *and* its bytes differ from the last fresh frame's.
#[derive(Debug, Clone, Copy, Default)]
pub struct Freshness {
    last: Option<(u32, u64)>,
    stale: u32,
}

impl Freshness {
    /// Judges a delivered frame; only fresh frames may count as evidence.
    pub fn admit(&mut self, shot: &Shot) -> bool {
        let hash = frame_hash(&shot.frame.rgb);
        let fresh = match self.last {
            Some((seq, h)) => seq != shot.seq && h != hash,
            None => true,
        };
        if fresh {
            self.last = Some((shot.seq, hash));
        } else {
            self.stale += 1;
        }
        fresh
    }

    /// Stale frames refused so far.
    pub fn stale(&self) -> u32 {
        self.stale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: usize, h: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> Frame {
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                rgb.extend_from_slice(&f(x, y));
            }
        }
        Frame {
            width: w,
            height: h,
            rgb,
            mask: vec![0; w * h],
            depth: vec![1.0; w * h],
        }
    }

    #[test]
    fn a_spot_covers_its_core_and_fades_out() {
        let s = Spot {
            x: 10.0,
            y: 10.0,
            core: 2.0,
            edge: 6.0,
        };
        assert_eq!(s.cover(10.0, 11.0), 1.0);
        assert_eq!(s.cover(20.0, 10.0), 0.0);
        let mid = s.cover(14.0, 10.0);
        assert!(mid > 0.0 && mid < 1.0, "{mid}");
    }

    #[test]
    fn bad_specs_are_rejected() {
        for spec in [
            FaultSpec {
                drop_rate: 0.5,
                ..FaultSpec::default()
            },
            FaultSpec {
                blur_px: 100,
                ..FaultSpec::default()
            },
            FaultSpec {
                knock_yaw_deg: f32::NAN,
                ..FaultSpec::default()
            },
        ] {
            assert!(spec.validate().is_err(), "{spec:?}");
            assert!(Injector::new(&spec, 1, 8, 8).is_err());
        }
        assert!(FaultSpec::default().is_none());
    }

    #[test]
    fn blur_of_a_flat_frame_is_the_same_frame() {
        let mut f = frame(16, 8, |_, _| [90, 120, 30]);
        let before = f.rgb.clone();
        motion_blur(&mut f, (0.6, 0.8), 9);
        assert_eq!(f.rgb, before);
    }
}
