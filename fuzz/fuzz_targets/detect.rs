//! The whole detection on arbitrary frame bytes, geometry (width, height,
//! stride: absurd ones included), configuration, warm start and weights.
//!
//! Beyond "no panic": `FrameView` rejects exactly the geometries it must;
//! `detect` errs only with `BadConfig` (and always when `validate` does); it
//! is deterministic (the same input twice on a reused workspace gives the same
//! detection); a confident detection has its line inside the image and a
//! confidence at the threshold or above.
#![no_main]

use goji_core::frame::{MIN_HEIGHT, MIN_WIDTH};
use goji_core::edges::EdgeConfig;
use goji_core::ga::{EarlyStop, GaConfig};
use goji_core::net::Subsample;
use goji_core::octagon::{ONE_PX, Octagon};
use goji_core::refine::RefineConfig;
use goji_core::rng::SplitMix64;
use goji_core::weights::{self, HIDDEN, INPUTS, Weights};
use goji_core::{DetectorConfig, Error, FrameView, Geometry, MAX_PIXELS, Workspace};
use libfuzzer_sys::fuzz_target;
use rand_core::RngCore;
use std::cell::RefCell;

/// Reads the fuzzer's bytes front to back; zeros once they run out.
struct Input<'a> {
    bytes: &'a [u8],
}

impl Input<'_> {
    fn u8(&mut self) -> u8 {
        match self.bytes.split_first() {
            Some((&b, rest)) => {
                self.bytes = rest;
                b
            }
            None => 0,
        }
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn u64(&mut self) -> u64 {
        u64::from(self.u32()) | (u64::from(self.u32()) << 32)
    }
}

/// A size: mostly near the valid range (so valid frames are common), sometimes any `u16`.
fn side(inp: &mut Input, valid_max: usize) -> usize {
    let raw = inp.u16();
    match raw & 3 {
        0 => usize::from(raw >> 2),
        _ => usize::from(raw >> 2) % (valid_max + 8),
    }
}

fn weights_from(inp: &mut Input) -> Weights {
    match inp.u8() % 4 {
        0 => Weights::colour_rule(),
        1 => {
            // Arbitrary weights at arbitrary shifts: overflow hunting in the net.
            let mut rng = SplitMix64::new(inp.u64());
            let mut q = || rng.next_u32() as i16;
            let mut w1 = [[0i16; INPUTS]; HIDDEN];
            for v in w1.iter_mut().flatten() {
                *v = q();
            }
            let b1 = [(); HIDDEN].map(|_| q());
            let w2 = [(); HIDDEN].map(|_| q());
            let b2 = q();
            let (s1, s2) = (inp.u8() % 24, inp.u8() % 20);
            Weights::from_parts(&w1, &b1, &w2, b2, s1, s2).unwrap_or_else(|_| weights::builtin())
        }
        _ => weights::builtin(),
    }
}

fn config_from(inp: &mut Input) -> DetectorConfig {
    let mut cfg = match inp.u8() & 1 {
        0 => DetectorConfig::DEFAULT,
        _ => DetectorConfig::PAPER,
    };
    let flags = inp.u8();
    cfg.subsample = if flags & 1 != 0 {
        Subsample::Half
    } else {
        Subsample::Full
    };
    if flags & 2 != 0 {
        cfg.closing_radius = inp.u8() % 20; // MAX_RADIUS is 16
    }
    // GA sizes: small, so an execution stays fast; invalid values included.
    cfg.ga = GaConfig {
        population: usize::from(inp.u8() % 70),
        generations: u16::from(inp.u8() % 12),
        bits: inp.u8() % 18,
        elitism: flags & 4 != 0,
        ..cfg.ga
    };
    if flags & 8 != 0 {
        cfg.ga.crossover_q16 = inp.u32() % 70_000;
        cfg.ga.mutation_q16 = inp.u32() % 70_000;
        cfg.ga.min_q6 = inp.u32() as i32 % 100_000;
    }
    if flags & 2 != 0 {
        // The edge reading with any knobs, or none (the octagon's midline).
        cfg.edges = match inp.u8() {
            0 => None,
            g => Some(EdgeConfig {
                merge_gap: g,
                iterations: inp.u8() % 12,
                min_points_div: inp.u8(),
                far_quadratic: inp.u8() % 2 == 1,
                far_max_shift: inp.u8(),
            }),
        };
    }
    if flags & 16 != 0 {
        cfg.ga.early_stop = Some(EarlyStop {
            patience: u16::from(inp.u8() % 4),
            min_gain_q16: inp.u32() % 70_000,
        });
    }
    if flags & 32 != 0 {
        cfg.refine = match inp.u8() % 3 {
            0 => None,
            _ => Some(RefineConfig {
                start_step_q6: inp.u32() as i32,
                min_step_q6: inp.u32() as i32,
                max_evaluations: inp.u32() % 300,
            }),
        };
    }
    if flags & 64 != 0 {
        cfg.min_fitness_q16 = inp.u32() % 70_000;
        cfg.min_soil_q16 = inp.u32() % 70_000;
        cfg.min_confidence = inp.u8();
    }
    if flags & 128 != 0 {
        cfg.ga.warm_share_q16 = inp.u32() % 70_000;
        cfg.ga.warm_mutation_q16 = inp.u32() % 70_000;
    }
    cfg
}

thread_local! {
    static WS: RefCell<Box<Workspace>> = RefCell::new(Box::new(Workspace::new()));
}

fuzz_target!(|data: &[u8]| {
    let mut inp = Input { bytes: data };
    let width = side(&mut inp, goji_core::MAX_WIDTH);
    let height = side(&mut inp, goji_core::MAX_HEIGHT);
    let geo_flags = inp.u8();
    let stride = match geo_flags & 3 {
        0 => inp.u32() as usize,
        1 => width.saturating_mul(3) + usize::from(inp.u8() % 16),
        _ => width.saturating_mul(3),
    };
    let cfg = config_from(&mut inp);
    let weights = weights_from(&mut inp);
    let seed = inp.u64();
    let warm = (geo_flags & 4 != 0).then(|| Octagon {
        x: [(); 8].map(|_| inp.u32() as i32),
    });
    // The rest is pixels, repeated to the needed length unless the flag asks
    // for the raw (usually too short) slice.
    let pixels = inp.bytes;
    let needed = stride
        .checked_mul(height.saturating_sub(1))
        .and_then(|v| v.checked_add(width.saturating_mul(3)))
        .filter(|&n| n <= 3 * MAX_PIXELS + 16 * goji_core::MAX_HEIGHT);
    let buf: Vec<u8> = match (geo_flags & 8 != 0, needed, pixels.is_empty()) {
        (false, Some(n), false) => pixels.iter().copied().cycle().take(n).collect(),
        (false, Some(n), true) => vec![0; n],
        _ => pixels.to_vec(),
    };

    let view = FrameView::with_stride(&buf, width, height, stride);
    let geometry_ok = Geometry::new(width, height).is_ok();
    match &view {
        Ok(v) => {
            assert!(geometry_ok && stride >= 3 * width);
            assert!(width >= MIN_WIDTH && height >= MIN_HEIGHT && width * height <= MAX_PIXELS);
            assert_eq!((v.width(), v.height(), v.stride()), (width, height, stride));
        }
        Err(Error::BadGeometry { .. }) => assert!(!geometry_ok),
        Err(Error::BadStride { .. }) => assert!(geometry_ok),
        Err(Error::BufferTooSmall { needed, got }) => {
            assert!(geometry_ok && needed > got && *got == buf.len())
        }
        Err(e) => panic!("FrameView: unexpected error {e:?}"),
    }
    let Ok(view) = view else { return };

    WS.with(|ws| {
        let ws = &mut **ws.borrow_mut();
        let first = ws.detect(&weights, &view, &cfg, &mut SplitMix64::new(seed), warm.as_ref());
        let again = ws.detect(&weights, &view, &cfg, &mut SplitMix64::new(seed), warm.as_ref());
        assert_eq!(first, again, "detect is not deterministic");
        let d = match (first, cfg.validate()) {
            (Ok(d), Ok(())) => d,
            (Err(Error::BadConfig(_)), Err(_)) => return,
            // Valid alone but not for this geometry (GA range vs width).
            (Err(Error::BadConfig(_)), Ok(())) => return,
            (r, v) => panic!("detect {r:?} but validate {v:?}"),
        };
        let _ = d.to_string();
        assert_eq!(ws.grey().len(), width * height);
        assert!(d.stats.soil_pixels as usize <= width * height);
        assert!(d.stats.plant_pixels as usize <= width * height);
        if d.is_confident() {
            assert!(d.confidence >= cfg.min_confidence && d.confidence > 0);
            let hi = (width as i32 - 1) * ONE_PX;
            for (&row, &col) in d.line.rows.iter().zip(&d.line.cols_q6) {
                assert!(usize::from(row) < height, "line row {row} outside {height} rows");
                assert!((0..=hi).contains(&col), "line column {col} outside 0..={hi}");
            }
            assert!(d.line.rows.windows(2).all(|r| r[0] <= r[1]));
            assert!(d.fitness.inter <= d.fitness.union);
            assert!(d.fitness.union as usize <= width * height);
        } else {
            // A frame without a line is never confident.
            assert!(d.no_line.is_some());
        }
    });
});
