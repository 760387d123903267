//! Local refinement of the GA's best octagon: a deterministic pattern search.
//!
//! The paper's GA with binary coding finds the right basin quickly but
//! polishes slowly: on clean corridors its best IoU stalls around 0.95, and
//! the narrow top chord, which weighs little in the IoU, stays off by tens of
//! pixels — exactly the chord that swings the navigation line. A few hundred
//! extra IoU evaluations of a coordinate search (each vertex alone, and each
//! chord shifted whole, at halving step sizes) close most of that gap. It
//! uses no randomness, so it keeps the detection reproducible per seed.

use crate::octagon::{Fitness, ONE_PX, Octagon, SoilIndex, iou};

/// How far and how long the search may go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RefineConfig {
    /// First step in Q6 px; halved until it is below `min_step_q6`.
    pub start_step_q6: i32,
    /// Smallest step in Q6 px (≥ 1).
    pub min_step_q6: i32,
    /// Evaluation budget for the whole search.
    pub max_evaluations: u32,
}

impl RefineConfig {
    /// 16 px down to ½ px, at most 2,000 evaluations (≈ 16 % of a 250-generation GA).
    pub const DEFAULT: RefineConfig = RefineConfig {
        start_step_q6: 16 * ONE_PX,
        min_step_q6: ONE_PX / 2,
        max_evaluations: 2_000,
    };
}

/// Result of a refinement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refined {
    pub best: Octagon,
    pub fitness: Fitness,
    pub evaluations: u32,
}

/// The four chords, as (left, right) parameter indices: top, r1, r2, bottom.
const CHORDS: [(usize, usize); 4] = [(0, 1), (7, 2), (6, 3), (5, 4)];

/// Moves of one pass: each parameter alone, then each chord shifted whole.
const MOVES: usize = 8 + 4;

/// Climbs from `start` (whose fitness is `start_fit`) while any single move
/// improves the IoU strictly; parameters stay within `[min_q6, (W−1) px]`.
pub fn refine(
    index: &SoilIndex,
    start: &Octagon,
    start_fit: Fitness,
    min_q6: i32,
    cfg: &RefineConfig,
) -> Refined {
    let hi = (index.geometry().width() as i32 - 1) * ONE_PX;
    let mut best = *start;
    let mut fit = start_fit;
    let mut evals = 0u32;
    let mut step = cfg.start_step_q6.max(1);
    let min_step = cfg.min_step_q6.max(1);
    'search: while step >= min_step {
        let mut improved = true;
        while improved {
            improved = false;
            for m in 0..MOVES {
                for sign in [1i32, -1] {
                    if evals >= cfg.max_evaluations {
                        break 'search;
                    }
                    let Some(candidate) = moved(&best, m, sign * step, min_q6, hi) else {
                        continue;
                    };
                    evals += 1;
                    let f = iou(index, &candidate);
                    if f.cmp_iou(&fit).is_gt() {
                        best = candidate;
                        fit = f;
                        improved = true;
                    }
                }
            }
        }
        step /= 2;
    }
    Refined {
        best,
        fitness: fit,
        evaluations: evals,
    }
}

/// `oct` after move `m` by `delta`, or `None` if the move leaves the range.
fn moved(oct: &Octagon, m: usize, delta: i32, lo: i32, hi: i32) -> Option<Octagon> {
    let mut out = *oct;
    let shift = |out: &mut Octagon, i: usize| -> Option<()> {
        let v = out.x.get(i)?.checked_add(delta)?;
        if !(lo..=hi).contains(&v) {
            return None;
        }
        *out.x.get_mut(i)? = v;
        Some(())
    };
    if m < 8 {
        shift(&mut out, m)?;
    } else {
        let (l, r) = *CHORDS.get(m - 8)?;
        shift(&mut out, l)?;
        shift(&mut out, r)?;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octagon::iou_by_raster;
    use crate::{Geometry, Mask};

    fn soil_of(oct: &Octagon, g: Geometry) -> Mask {
        let mut m = Mask::new(g);
        oct.rasterise(&mut m);
        m
    }

    #[test]
    fn climbs_to_the_true_octagon_from_a_rough_start() {
        let g = Geometry::DEFAULT;
        let truth = Octagon::from_px([180, 236, 260, 300, 356, 60, 100, 140]);
        let soil = soil_of(&truth, g);
        let mut index = SoilIndex::new();
        index.build(&soil);
        let start = Octagon::from_px([170, 210, 250, 310, 340, 70, 95, 150]);
        let f0 = iou(&index, &start);
        let r = refine(&index, &start, f0, 7, &RefineConfig::DEFAULT);
        assert!(r.fitness.cmp_iou(&f0).is_gt());
        assert!(r.fitness.as_f32() > 0.99, "{:?}", r);
        assert_eq!(r.fitness, iou_by_raster(&soil, &r.best));
        for (a, b) in r.best.to_px().iter().zip(truth.to_px()) {
            assert!(
                (a - b).abs() <= 2,
                "{:?} vs {:?}",
                r.best.to_px(),
                truth.to_px()
            );
        }
    }

    #[test]
    fn never_worse_and_respects_budget_and_range() {
        let g = Geometry::new(64, 32).unwrap();
        let truth = Octagon::from_px([20, 40, 45, 50, 60, 2, 10, 18]);
        let soil = soil_of(&truth, g);
        let mut index = SoilIndex::new();
        index.build(&soil);
        for budget in [0, 1, 5, 50, 5000] {
            let start = Octagon::from_px([1, 62, 62, 62, 62, 1, 1, 1]);
            let f0 = iou(&index, &start);
            let cfg = RefineConfig {
                max_evaluations: budget,
                ..RefineConfig::DEFAULT
            };
            let r = refine(&index, &start, f0, 7, &cfg);
            assert!(r.evaluations <= budget);
            assert!(!r.fitness.cmp_iou(&f0).is_lt());
            assert!(r.best.x.iter().all(|&v| (7..=63 * ONE_PX).contains(&v)));
        }
    }

    #[test]
    fn empty_soil_is_harmless() {
        let g = Geometry::DEFAULT;
        let mut index = SoilIndex::new();
        index.build(&Mask::new(g));
        let start = Octagon::from_px([100, 300, 300, 300, 300, 100, 100, 100]);
        let r = refine(
            &index,
            &start,
            iou(&index, &start),
            7,
            &RefineConfig::DEFAULT,
        );
        assert_eq!(r.fitness.q16(), 0);
        assert_eq!(r.best, start);
    }
}
