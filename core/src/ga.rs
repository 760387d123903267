//! Stage 3b: the genetic algorithm that fits the octagon to the soil mask.
//!
//! The paper's operators with its numbers: binary-coded chromosome of the
//! eight parameters, roulette-wheel selection on the IoU, single-point
//! crossover (0.7), bitwise mutation (0.01), population 50, 250 generations,
//! parameters in [0.1, W−1] px. What the paper leaves open is decided here
//! and kept switchable in [`GaConfig`]:
//!
//! - **bits per parameter**: 12 (a 0.1 px step over 415 px), plain binary;
//! - **elitism**: on in [`GaConfig::DEFAULT`] (the best individual is copied
//!   into the next generation), off in [`GaConfig::PAPER`]; a reference
//!   implementation measured about 82 % match without and 86 % with it;
//! - **generation gap**: none; every generation is replaced whole (the elite
//!   aside);
//! - optional **warm start** from the previous frame's octagon and optional
//!   **early stop**; both off in the paper.
//!
//! Everything is integer and driven by one caller-supplied
//! `rand_core::RngCore`, with a fixed draw order: the same seed gives the
//! same [`GaResult`] on every platform. Probabilities are Q16 integers:
//! crossover compares a 16-bit draw, mutation samples the gaps between
//! flipped bits from an integer table (one draw per flip, not per bit; see
//! `Mutation`); uniform integers are drawn by Lemire's multiply-and-reject,
//! so without modulo bias. Clones (children that are a
//! parent unchanged), the elite and chromosomes seen recently (a small
//! direct-mapped cache) are not evaluated again, and the boundary-segment
//! sums children share with earlier individuals are looked up, not
//! recomputed (see `octagon::SegmentCache`).
//!
//! The chromosome is a `u128`: gene i (parameter x_{i+1}) occupies bits
//! `[(7−i)·b, (8−i)·b)`, so x1 is most significant and a crossover point
//! splits the string x1…x8 as the paper writes it.

use crate::Error;
use crate::octagon::{FRAC_BITS, Fitness, Octagon, SegmentCache, SoilIndex, iou_cached};
use rand_core::RngCore;

/// Largest population the fixed arrays hold.
pub const MAX_POPULATION: usize = 64;
/// Most bits per parameter (8 genes × 16 = 128 bits, one `u128`).
pub const MAX_BITS: u8 = 16;

const GENES: usize = 8;
const Q16_ONE: u32 = 1 << 16;
/// Direct-mapped fitness cache slots (a power of two).
const CACHE_SLOTS: usize = 64;
const CACHE_SHIFT: u32 = 64 - CACHE_SLOTS.trailing_zeros();

/// Stop when the best fitness has not improved by `min_gain_q16` (IoU ×
/// 65536) within `patience` generations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EarlyStop {
    pub patience: u16,
    pub min_gain_q16: u32,
}

impl EarlyStop {
    /// 30 generations without a 0.1 % IoU gain. On the 416×208 corridor
    /// benchmark runs end after ~150–180 generations on average, with a mean
    /// IoU about 1 % below the full 250.
    pub const SUGGESTED: EarlyStop = EarlyStop {
        patience: 30,
        min_gain_q16: 66,
    };
}

/// How the GA runs. Probabilities and shares are Q16 (65536 = 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GaConfig {
    /// Individuals per generation, 2..=[`MAX_POPULATION`].
    pub population: usize,
    /// Generations after the initial population, ≥ 1.
    pub generations: u16,
    /// Probability that a selected pair is crossed (else copied).
    pub crossover_q16: u32,
    /// Probability that each bit of each child flips.
    pub mutation_q16: u32,
    /// Bits per parameter, 1..=[`MAX_BITS`].
    pub bits: u8,
    /// Copy the best individual of each generation into the next.
    pub elitism: bool,
    pub early_stop: Option<EarlyStop>,
    /// Lowest parameter value in Q6 px; the highest is always W−1 px of the
    /// index's geometry, so the range scales with the image. 7/64 px is the
    /// paper's 0.1 px rounded up to the Q6 grid.
    pub min_q6: i32,
    /// Share of the initial population seeded from a warm-start octagon
    /// (the octagon itself plus mutated copies; at least the octagon).
    pub warm_share_q16: u32,
    /// Per-bit flip probability of those copies.
    pub warm_mutation_q16: u32,
}

impl GaConfig {
    /// The paper as printed: no elitism, no early stop.
    pub const PAPER: GaConfig = GaConfig {
        population: 50,
        generations: 250,
        crossover_q16: 45_875, // 0.7
        mutation_q16: 655,     // 0.01
        bits: 12,
        elitism: false,
        early_stop: None,
        min_q6: 7,
        warm_share_q16: 32_768,   // half the population
        warm_mutation_q16: 3_277, // 0.05: a few bits per copy
    };

    /// The paper's numbers with elitism: what the detector uses.
    pub const DEFAULT: GaConfig = GaConfig {
        elitism: true,
        ..GaConfig::PAPER
    };

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |what| Err(Error::BadConfig(what));
        if !(2..=MAX_POPULATION).contains(&self.population) {
            return bad("GA population must be 2..=64");
        }
        if self.generations == 0 {
            return bad("GA generations must be at least 1");
        }
        if self.bits == 0 || self.bits > MAX_BITS {
            return bad("GA bits per parameter must be 1..=16");
        }
        if self.crossover_q16 > Q16_ONE || self.mutation_q16 > Q16_ONE {
            return bad("GA crossover and mutation probabilities must be <= 1");
        }
        if self.warm_share_q16 > Q16_ONE || self.warm_mutation_q16 > Q16_ONE {
            return bad("GA warm-start share and mutation must be <= 1");
        }
        if self.min_q6 < 0 {
            return bad("GA parameter minimum must be >= 0");
        }
        if let Some(es) = self.early_stop
            && (es.patience == 0 || es.min_gain_q16 > Q16_ONE)
        {
            return bad("GA early stop needs patience >= 1 and a gain <= 1");
        }
        Ok(())
    }
}

impl Default for GaConfig {
    fn default() -> Self {
        GaConfig::DEFAULT
    }
}

/// The best octagon ever seen in a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GaResult {
    pub best: Octagon,
    pub fitness: Fitness,
    /// Generations run after the initial population (fewer than configured
    /// after an early stop).
    pub generations: u16,
    /// Fitness evaluations actually computed (cache hits, clones and elites
    /// not counted).
    pub evaluations: u32,
}

/// An evaluated individual: fitness and its roulette weight (IoU in Q16).
#[derive(Debug, Clone, Copy, Default)]
struct Scored {
    fitness: Fitness,
    q16: u32,
}

impl Scored {
    const ZERO: Scored = Scored {
        fitness: Fitness { inter: 0, union: 0 },
        q16: 0,
    };

    fn of(fitness: Fitness) -> Self {
        Scored {
            fitness,
            q16: fitness.q16(),
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    key: u128,
    scored: Scored,
    used: bool,
}

/// The GA's working memory: two generations, the chromosome cache and the
/// segment memo, all fixed arrays (about 14.8 KiB, 8 KiB of it the memo;
/// `size_of::<Ga>()` is tested), so a firmware can keep it in a `static`.
/// Reusable across runs and frames.
#[derive(Debug, Clone)]
pub struct Ga {
    pop: [u128; MAX_POPULATION],
    fit: [Scored; MAX_POPULATION],
    next: [u128; MAX_POPULATION],
    next_fit: [Scored; MAX_POPULATION],
    /// Running sums of the Q16 fitnesses: the roulette wheel.
    wheel: [u32; MAX_POPULATION],
    cache: [Slot; CACHE_SLOTS],
    segments: SegmentCache,
    mutation: Mutation,
}

impl Default for Ga {
    fn default() -> Self {
        Ga::new()
    }
}

/// Decoding of genes to Q6 parameters: `lo + round(code · step / 2^32)`
/// with `step = floor((hi − lo)·2^32 / (2^bits − 1))`, so code 0 is `lo`,
/// the top code is at most `hi`, and decoding is one multiply.
#[derive(Debug, Clone, Copy)]
struct Codec {
    bits: u32,
    lo: i32,
    hi: i32,
    step: u64,
}

impl Codec {
    fn new(bits: u8, lo: i32, hi: i32) -> Self {
        let bits = u32::from(bits);
        let span = (hi - lo) as u64; // < 2^16 for valid geometries
        let top = (1u64 << bits) - 1;
        Codec {
            bits,
            lo,
            hi,
            step: (span << 32) / top,
        }
    }

    fn len(&self) -> u32 {
        GENES as u32 * self.bits
    }

    fn gene_mask(&self) -> u128 {
        (1u128 << self.bits) - 1
    }

    fn chrom_mask(&self) -> u128 {
        ones(self.len())
    }

    fn decode(&self, chrom: u128) -> Octagon {
        let gm = self.gene_mask();
        let x = core::array::from_fn(|i| {
            let shift = (GENES - 1 - i) as u32 * self.bits;
            let code = ((chrom >> shift) & gm) as u64;
            self.lo + ((code * self.step + (1 << 31)) >> 32) as i32
        });
        Octagon { x }
    }

    /// The nearest code of each parameter (clamped into the range).
    fn encode(&self, oct: &Octagon) -> u128 {
        let top = (1i64 << self.bits) - 1;
        let span = i64::from(self.hi - self.lo);
        oct.x.iter().fold(0u128, |acc, &v| {
            let d = i64::from(v.clamp(self.lo, self.hi) - self.lo);
            let code = ((2 * d * top + span) / (2 * span)).clamp(0, top);
            (acc << self.bits) | code as u128
        })
    }
}

/// The low `len` bits set (`len ≤ 128`).
fn ones(len: u32) -> u128 {
    if len >= 128 {
        u128::MAX
    } else {
        (1u128 << len) - 1
    }
}

/// Uniform integer in `0..n` (`n ≥ 1`), Lemire's multiply-and-reject.
fn below<R: RngCore>(rng: &mut R, n: u32) -> u32 {
    let n = n.max(1);
    loop {
        let m = u64::from(rng.next_u32()) * u64::from(n);
        let low = m as u32;
        // Reject the few low words that would over-represent small results.
        if low >= n || low >= n.wrapping_neg() % n {
            return (m >> 32) as u32;
        }
    }
}

/// A 16-bit draw below `q16`: true with probability exactly `q16 / 65536`.
fn chance<R: RngCore>(rng: &mut R, q16: u32) -> bool {
    (rng.next_u32() >> 16) < q16
}

/// Longest chromosome, in bits.
const MAX_LEN: usize = GENES * MAX_BITS as usize;

/// Bitwise mutation by gap sampling.
///
/// In a string of independent flips with probability p the gaps between
/// flipped bits are geometric, `P(gap ≥ k) = (1 − p)^k`. So rather than
/// drawing a number per bit (96 compares for a 0.01 rate that flips about
/// one), the mask is built from one 32-bit draw per flip plus one to run
/// past the end: `gap = #{k ≥ 1 : u < survive[k]}` with `survive[k] =
/// 2^32·(1 − q/65536)^k`, tabulated once per rate by integer steps
/// (`survive[k+1] = survive[k]·(65536 − q) >> 16`). Each bit then flips with
/// probability `q/65536` to within `k·2^−32` — integer-only and identical on
/// every platform.
#[derive(Debug, Clone)]
struct Mutation {
    q16: u32,
    survive: [u64; MAX_LEN + 1],
}

impl Mutation {
    const fn new(q16: u32) -> Self {
        let keep = if q16 >= Q16_ONE {
            0
        } else {
            (Q16_ONE - q16) as u64
        };
        let mut survive = [0u64; MAX_LEN + 1];
        survive[0] = 1 << 32;
        let mut k = 1;
        while k <= MAX_LEN {
            survive[k] = (survive[k - 1] * keep) >> 16;
            k += 1;
        }
        Mutation { q16, survive }
    }

    /// A flip mask over the low `len ≤ 128` bits.
    fn mask<R: RngCore>(&self, rng: &mut R, len: u32) -> u128 {
        if self.q16 == 0 {
            return 0;
        }
        if self.q16 >= Q16_ONE {
            return ones(len);
        }
        let len = len.min(MAX_LEN as u32);
        let mut mask = 0u128;
        let mut pos = 0u32;
        while pos < len {
            let left = len - pos;
            let u = u64::from(rng.next_u32());
            if u < self.survive.get(left as usize).copied().unwrap_or(0) {
                break; // no flip in what is left: the likeliest draw
            }
            let table = self.survive.get(1..=left as usize).unwrap_or(&[]);
            let gap = table.partition_point(|&t| u < t) as u32;
            if gap >= left {
                break;
            }
            pos += gap;
            mask |= 1u128 << pos;
            pos += 1;
        }
        mask
    }
}

fn random_chrom<R: RngCore>(rng: &mut R, codec: &Codec) -> u128 {
    let hi = u128::from(rng.next_u64());
    let lo = u128::from(rng.next_u64());
    ((hi << 64) | lo) & codec.chrom_mask()
}

fn cache_slot(key: u128) -> usize {
    let folded = (key as u64) ^ ((key >> 64) as u64).rotate_left(29);
    (folded.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> CACHE_SHIFT) as usize
}

fn better(a: &Fitness, b: &Fitness) -> bool {
    a.cmp_iou(b) == core::cmp::Ordering::Greater
}

impl Ga {
    pub const fn new() -> Self {
        const EMPTY: Slot = Slot {
            key: 0,
            scored: Scored::ZERO,
            used: false,
        };
        Ga {
            pop: [0; MAX_POPULATION],
            fit: [Scored::ZERO; MAX_POPULATION],
            next: [0; MAX_POPULATION],
            next_fit: [Scored::ZERO; MAX_POPULATION],
            wheel: [0; MAX_POPULATION],
            cache: [EMPTY; CACHE_SLOTS],
            segments: SegmentCache::new(),
            // Zeroed rather than `Mutation::new(0)` (whose table is not all
            // zero): `mask` never reads the table at q16 = 0, and `run`
            // rebuilds it for the configured rate.
            mutation: Mutation {
                q16: 0,
                survive: [0; MAX_LEN + 1],
            },
        }
    }

    /// Fits an octagon to `index`'s soil mask.
    ///
    /// `warm`: the previous frame's octagon, seeded into the first
    /// generation (any parameters: they are clamped into the range).
    /// `observer`: called with `(0, best)` after the initial population and
    /// `(g, best)` after each generation g, with the best fitness so far (a
    /// viewer plots it). Returns the best individual ever seen; an empty
    /// soil mask simply gives fitness 0. Errors only for a bad `cfg`.
    pub fn run<R: RngCore>(
        &mut self,
        cfg: &GaConfig,
        index: &SoilIndex,
        rng: &mut R,
        warm: Option<&Octagon>,
        mut observer: Option<&mut dyn FnMut(u16, Fitness)>,
    ) -> Result<GaResult, Error> {
        cfg.validate()?;
        let g = index.geometry();
        if g.pixels() == 0 {
            // An index that was never built: nothing to fit.
            return Err(Error::BadGeometry {
                width: g.width(),
                height: g.height(),
            });
        }
        let hi = (g.width() as i32 - 1) << FRAC_BITS;
        if cfg.min_q6 >= hi {
            return Err(Error::BadConfig("GA parameter minimum is not below W-1 px"));
        }
        let codec = Codec::new(cfg.bits, cfg.min_q6, hi);
        let n = cfg.population.min(MAX_POPULATION);
        let len = codec.len();
        let mut evals = 0u32;
        for slot in self.cache.iter_mut() {
            slot.used = false;
        }
        self.segments.clear();
        if self.mutation.q16 != cfg.mutation_q16 {
            self.mutation = Mutation::new(cfg.mutation_q16);
        }

        // Initial population: warm seeds first, the rest uniformly random.
        let warm_chrom = warm.map(|o| codec.encode(o));
        let warm_mutation = warm.map(|_| Mutation::new(cfg.warm_mutation_q16));
        let n_warm = match warm_chrom {
            Some(_) => ((n as u64 * u64::from(cfg.warm_share_q16)) >> 16).clamp(1, n as u64),
            None => 0,
        } as usize;
        for i in 0..n {
            let chrom = match warm_chrom {
                Some(w) if i == 0 => w,
                Some(w) if i < n_warm => w ^ warm_mutation.as_ref().map_or(0, |m| m.mask(rng, len)),
                _ => random_chrom(rng, &codec),
            };
            let s = self.evaluate(chrom, &codec, index, &mut evals);
            if let (Some(p), Some(pf)) = (self.pop.get_mut(i), self.fit.get_mut(i)) {
                *p = chrom;
                *pf = s;
            }
        }

        let (mut best, mut best_fit) = self.best_of(n);
        if let Some(obs) = observer.as_mut() {
            obs(0, best_fit);
        }
        let mut baseline = best_fit.q16();
        let mut last_gain = 0u16;
        let mut done = 0u16;

        for g in 1..=cfg.generations {
            self.breed(cfg, &codec, index, rng, n, &mut evals);
            let (b, bf) = self.best_of(n);
            if better(&bf, &best_fit) {
                best = b;
                best_fit = bf;
            }
            done = g;
            if let Some(obs) = observer.as_mut() {
                obs(g, best_fit);
            }
            if let Some(es) = cfg.early_stop {
                let q = best_fit.q16();
                if q > baseline && q >= baseline.saturating_add(es.min_gain_q16) {
                    baseline = q;
                    last_gain = g;
                } else if g - last_gain >= es.patience {
                    break;
                }
            }
        }

        Ok(GaResult {
            best: codec.decode(best),
            fitness: best_fit,
            generations: done,
            evaluations: evals,
        })
    }

    /// One generation: elite (optional), then pairs of roulette-selected
    /// parents, crossed and mutated, until the next population is full.
    fn breed<R: RngCore>(
        &mut self,
        cfg: &GaConfig,
        codec: &Codec,
        index: &SoilIndex,
        rng: &mut R,
        n: usize,
        evals: &mut u32,
    ) {
        let mut total = 0u32;
        for (w, s) in self.wheel.iter_mut().zip(&self.fit).take(n) {
            total += s.q16;
            *w = total;
        }
        let mut filled = 0;
        if cfg.elitism {
            let i = self.best_index(n);
            let (c, s) = (self.chrom(i), self.scored(i));
            self.put_next(0, c, s);
            filled = 1;
        }
        let len = codec.len();
        while filled < n {
            let p1 = self.select(rng, n, total);
            let p2 = self.select(rng, n, total);
            let (a, b) = (self.chrom(p1), self.chrom(p2));
            let crossed = chance(rng, cfg.crossover_q16);
            let (c1, c2) = if crossed {
                let cut = 1 + below(rng, len - 1);
                let low = (1u128 << cut) - 1;
                ((a & !low) | (b & low), (b & !low) | (a & low))
            } else {
                (a, b)
            };
            for (child, parent) in [(c1, p1), (c2, p2)] {
                if filled >= n {
                    break;
                }
                let flip = self.mutation.mask(rng, len);
                let s = if !crossed && flip == 0 {
                    self.scored(parent)
                } else {
                    self.evaluate(child ^ flip, codec, index, evals)
                };
                self.put_next(filled, child ^ flip, s);
                filled += 1;
            }
        }
        core::mem::swap(&mut self.pop, &mut self.next);
        core::mem::swap(&mut self.fit, &mut self.next_fit);
    }

    /// Roulette wheel: index with probability proportional to its Q16
    /// fitness; uniform if every fitness is 0.
    fn select<R: RngCore>(&self, rng: &mut R, n: usize, total: u32) -> usize {
        if total == 0 {
            return below(rng, n as u32) as usize;
        }
        let r = below(rng, total);
        // The first running sum above r; counted, not searched: a branch-free
        // pass over ≤ 64 sums beats a mispredicting binary search.
        let wheel = self.wheel.get(..n).unwrap_or(&[]);
        wheel.iter().filter(|&&c| c <= r).count().min(n - 1)
    }

    fn chrom(&self, i: usize) -> u128 {
        self.pop.get(i).copied().unwrap_or(0)
    }

    fn scored(&self, i: usize) -> Scored {
        self.fit.get(i).copied().unwrap_or_default()
    }

    fn put_next(&mut self, i: usize, chrom: u128, s: Scored) {
        if let (Some(c), Some(cs)) = (self.next.get_mut(i), self.next_fit.get_mut(i)) {
            *c = chrom;
            *cs = s;
        }
    }

    /// The first individual with the highest IoU (exact comparison).
    fn best_index(&self, n: usize) -> usize {
        let mut best = 0;
        for (i, s) in self.fit.iter().enumerate().take(n).skip(1) {
            if better(&s.fitness, &self.scored(best).fitness) {
                best = i;
            }
        }
        best
    }

    fn best_of(&self, n: usize) -> (u128, Fitness) {
        let i = self.best_index(n);
        (self.chrom(i), self.scored(i).fitness)
    }

    fn evaluate(
        &mut self,
        chrom: u128,
        codec: &Codec,
        index: &SoilIndex,
        evals: &mut u32,
    ) -> Scored {
        let i = cache_slot(chrom);
        if let Some(slot) = self.cache.get(i)
            && slot.used
            && slot.key == chrom
        {
            return slot.scored;
        }
        let s = Scored::of(iou_cached(index, &mut self.segments, &codec.decode(chrom)));
        *evals += 1;
        if let Some(slot) = self.cache.get_mut(i) {
            *slot = Slot {
                key: chrom,
                scored: s,
                used: true,
            };
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Geometry;
    use crate::mask::Mask;
    use crate::octagon::{ONE_PX, iou};
    use crate::rng::SplitMix64;

    fn index_of(m: &Mask) -> SoilIndex {
        let mut ix = SoilIndex::new();
        ix.build(m);
        ix
    }

    /// The octagon the corridor below is drawn around.
    const CORRIDOR: Octagon = Octagon::from_px([172, 246, 130, 300, 378, 36, 84, 120]);

    /// A 416×208 soil corridor narrowing toward the top, with wavy edges
    /// and a shrub bump: the octagon's template, edges pushed in and out by
    /// a few pixels. Integer-only, deterministic.
    fn corridor() -> Mask {
        let g = Geometry::DEFAULT;
        let mut m = Mask::new(g);
        for y in 0..g.height() {
            let (l, r) = CORRIDOR.bounds(y, g.height());
            let yi = y as i32;
            // Triangle waves of period 46 and 34 rows, a few px high.
            let tri = |p: i32, a: i32| ((yi % p) - p / 2).abs() * 2 * a / p - a / 2;
            let bump = if (60..75).contains(&y) { 9 } else { 0 };
            let (l, r) = (l + tri(46, 4) + bump, r - tri(34, 5));
            for x in (l + 1).max(0)..r.min(416) {
                m.set(x as usize, y, true);
            }
        }
        m
    }

    fn run(cfg: &GaConfig, ix: &SoilIndex, seed: u64, warm: Option<&Octagon>) -> GaResult {
        let mut ga = Ga::new();
        ga.run(cfg, ix, &mut SplitMix64::new(seed), warm, None)
            .unwrap()
    }

    #[test]
    fn config_validation() {
        assert_eq!(GaConfig::DEFAULT.validate(), Ok(()));
        assert_eq!(GaConfig::PAPER.validate(), Ok(()));
        let (d, p) = (GaConfig::DEFAULT, GaConfig::PAPER);
        assert!(d.elitism && !p.elitism);
        assert_eq!(p.early_stop, None);
        assert_eq!(
            GaConfig {
                elitism: false,
                ..d
            },
            p,
            "DEFAULT = PAPER + elitism"
        );
        let d = GaConfig::DEFAULT;
        let bad = [
            GaConfig { population: 0, ..d },
            GaConfig { population: 1, ..d },
            GaConfig {
                population: MAX_POPULATION + 1,
                ..d
            },
            GaConfig { bits: 0, ..d },
            GaConfig { bits: 17, ..d },
            GaConfig {
                crossover_q16: Q16_ONE + 1,
                ..d
            },
            GaConfig {
                mutation_q16: Q16_ONE + 1,
                ..d
            },
            GaConfig {
                generations: 0,
                ..d
            },
            GaConfig {
                warm_share_q16: Q16_ONE + 1,
                ..d
            },
            GaConfig { min_q6: -1, ..d },
            GaConfig {
                early_stop: Some(EarlyStop {
                    patience: 0,
                    min_gain_q16: 0,
                }),
                ..d
            },
        ];
        for c in bad {
            assert!(matches!(c.validate(), Err(Error::BadConfig(_))), "{c:?}");
        }
        let edge = GaConfig {
            population: MAX_POPULATION,
            bits: 16,
            crossover_q16: Q16_ONE,
            mutation_q16: Q16_ONE,
            ..d
        };
        assert_eq!(edge.validate(), Ok(()));
        // A run with a bad config is an error, not a panic.
        let ix = SoilIndex::new();
        let mut ga = Ga::new();
        let mut rng = SplitMix64::new(1);
        let r = ga.run(&GaConfig { bits: 0, ..d }, &ix, &mut rng, None, None);
        assert!(r.is_err());
        let narrow = index_of(&Mask::new(Geometry::new(8, 4).unwrap()));
        let cfg = GaConfig {
            min_q6: 7 * ONE_PX,
            ..d
        };
        assert!(ga.run(&cfg, &narrow, &mut rng, None, None).is_err());
    }

    #[test]
    fn codec_round_trips_and_spans_the_range() {
        let c = Codec::new(12, 7, 415 * ONE_PX);
        assert_eq!(c.decode(0).x, [7; 8]);
        assert_eq!(c.decode(c.chrom_mask()).x, [415 * ONE_PX; 8]);
        let o = Octagon::from_px([148, 278, 368, 407, 407, 70, 42, 87]);
        let back = c.decode(c.encode(&o));
        for (a, b) in o.x.iter().zip(back.x) {
            // Half a code step: 415 px / 4095 / 2 ≈ 0.05 px ≈ 3.2 Q6 units.
            assert!((a - b).abs() <= 4, "{a} vs {b}");
        }
        // Out-of-range parameters clamp.
        let wild = Octagon {
            x: [i32::MIN, i32::MAX, 0, -5, 1 << 30, 7, 8, 9],
        };
        let w = c.decode(c.encode(&wild));
        assert!(w.x.iter().all(|v| (7..=415 * ONE_PX).contains(v)));
        // The top code decodes to the top of the range, less rounding, at
        // every resolution.
        for bits in 1..=16u8 {
            let c = Codec::new(bits, 7, 1023 * ONE_PX);
            let o = c.decode(c.chrom_mask());
            let top = 1023 * ONE_PX;
            assert!(
                o.x.iter().all(|&v| v <= top && v >= top - 1),
                "{bits}: {o:?}"
            );
        }
    }

    #[test]
    fn below_is_uniform_and_bounded() {
        let mut r = SplitMix64::new(5);
        let mut hist = [0u32; 7];
        for _ in 0..70_000 {
            hist[below(&mut r, 7) as usize] += 1;
        }
        for h in hist {
            assert!((9_500..10_500).contains(&h), "{hist:?}");
        }
        assert_eq!(below(&mut r, 1), 0);
        assert_eq!(below(&mut r, 0), 0);
    }

    #[test]
    fn mutation_table_is_the_geometric_survival() {
        let m = Mutation::new(655);
        assert_eq!(m.survive[0], 1 << 32);
        assert_eq!(m.survive[1], ((1u64 << 32) * (65536 - 655)) >> 16);
        // (1 − 655/65536)^96 = 0.3815…
        let p96 = m.survive[96] as f64 / 4_294_967_296.0;
        assert!(
            (p96 - libm::pow(1.0 - 655.0 / 65536.0, 96.0)).abs() < 1e-6,
            "{p96}"
        );
        assert!(m.survive.windows(2).all(|w| w[1] <= w[0]));
        assert_eq!(Mutation::new(Q16_ONE).survive[1], 0);
    }

    #[test]
    fn mutation_rate_is_as_configured() {
        for (q, children) in [(655u32, 20_000u32), (3_277, 4_000), (40_000, 1_000)] {
            let m = Mutation::new(q);
            let mut r = SplitMix64::new(u64::from(q));
            let mut per_bit = [0u32; 96];
            for _ in 0..children {
                let mask = m.mask(&mut r, 96);
                assert_eq!(mask >> 96, 0);
                for (b, n) in per_bit.iter_mut().enumerate() {
                    *n += ((mask >> b) & 1) as u32;
                }
            }
            let total: u32 = per_bit.iter().sum();
            let expect = f64::from(children) * 96.0 * f64::from(q) / 65536.0;
            let sigma = libm::sqrt(expect * (1.0 - f64::from(q) / 65536.0));
            assert!(
                (f64::from(total) - expect).abs() < 4.0 * sigma,
                "q {q}: {total} vs {expect}"
            );
            // Every position flips at the same rate (no bias toward the
            // low bits the gaps start from).
            let (lo, hi) = (per_bit.iter().min().unwrap(), per_bit.iter().max().unwrap());
            let per = expect / 96.0;
            let band = 5.0 * libm::sqrt(per);
            assert!(
                f64::from(*lo) > per - band && f64::from(*hi) < per + band,
                "q {q}: {lo}..{hi} vs {per}"
            );
        }
        let mut r = SplitMix64::new(1);
        assert_eq!(Mutation::new(0).mask(&mut r, 96), 0);
        assert_eq!(Mutation::new(Q16_ONE).mask(&mut r, 96), (1 << 96) - 1);
        assert_eq!(Mutation::new(Q16_ONE).mask(&mut r, 128), u128::MAX);
        assert_eq!(Mutation::new(60_000).mask(&mut r, 8) >> 8, 0);
    }

    #[test]
    fn flipped_pairs_are_independent() {
        // Gap sampling must not correlate neighbours: P(both of bits 10 and
        // 11 flip) = p² at p = 0.25.
        let m = Mutation::new(16_384);
        let mut r = SplitMix64::new(3);
        let (mut both, n) = (0u32, 40_000u32);
        for _ in 0..n {
            let mask = m.mask(&mut r, 96);
            both += u32::from((mask >> 10) & 3 == 3);
        }
        let expect = f64::from(n) / 16.0; // 2500, σ ≈ 48
        assert!((f64::from(both) - expect).abs() < 200.0, "{both}");
    }

    #[test]
    fn same_seed_same_run_different_seeds_differ() {
        let ix = index_of(&corridor());
        let a = run(&GaConfig::DEFAULT, &ix, 11, None);
        let b = run(&GaConfig::DEFAULT, &ix, 11, None);
        assert_eq!(a, b);
        // A reused Ga (caches and arrays from a previous run) gives the same.
        let mut ga = Ga::new();
        let _ = ga
            .run(&GaConfig::PAPER, &ix, &mut SplitMix64::new(3), None, None)
            .unwrap();
        let c = ga
            .run(
                &GaConfig::DEFAULT,
                &ix,
                &mut SplitMix64::new(11),
                None,
                None,
            )
            .unwrap();
        assert_eq!(a, c);
        let others = (12..16)
            .filter(|&s| run(&GaConfig::DEFAULT, &ix, s, None) != a)
            .count();
        assert!(others >= 3, "only {others} of 4 other seeds differ");
        assert_eq!(a.generations, 250);
        assert_eq!(a.fitness, iou(&ix, &a.best), "the result's own fitness");
        assert!(a.evaluations < 50 * 251, "{} evaluations", a.evaluations);
    }

    #[test]
    fn finds_a_perfect_trapezoid() {
        // Straight sides: top [170, 250], bottom [40, 380]; the inner vertices
        // on those lines (thirds in Q6).
        let (tl, tr, bl, br) = (170 * ONE_PX, 250 * ONE_PX, 40 * ONE_PX, 380 * ONE_PX);
        let third = |a: i32, b: i32, k: i32| a + (b - a) * k / 3;
        let trap = Octagon {
            x: [
                tl,
                tr,
                third(tr, br, 1),
                third(tr, br, 2),
                br,
                bl,
                third(tl, bl, 2),
                third(tl, bl, 1),
            ],
        };
        let mut soil = Mask::new(Geometry::DEFAULT);
        trap.rasterise(&mut soil);
        let ix = index_of(&soil);
        assert_eq!(iou(&ix, &trap).q16(), Q16_ONE);
        let mut sum = 0;
        for seed in 1..=8 {
            let r = run(&GaConfig::DEFAULT, &ix, seed, None);
            let q = r.fitness.q16();
            // Single runs of the paper's GA do stall (0.93 was seen); the
            // mean is the claim.
            assert!(q >= 58_982, "seed {seed}: IoU {}", r.fitness.as_f32()); // 0.90
            assert!(r.best.is_plausible(Geometry::DEFAULT), "{:?}", r.best);
            sum += q;
        }
        assert!(
            sum / 8 >= 62_259,
            "mean IoU {}",
            f64::from(sum / 8) / 65536.0
        ); // 0.95
    }

    #[test]
    fn elitism_beats_or_ties_the_paper_on_average() {
        let ix = index_of(&corridor());
        let mean = |cfg: &GaConfig| {
            (1..=8u64)
                .map(|s| u64::from(run(cfg, &ix, s, None).fitness.q16()))
                .sum::<u64>()
                / 8
        };
        let (d, p) = (mean(&GaConfig::DEFAULT), mean(&GaConfig::PAPER));
        assert!(d >= p, "DEFAULT {d} < PAPER {p} (Q16 mean IoU)");
        assert!(d > 60_000, "DEFAULT mean IoU {d}/65536 on the corridor");
    }

    #[test]
    fn warm_start_converges_as_well_in_fewer_generations() {
        let ix = index_of(&corridor());
        let cfg = GaConfig {
            early_stop: Some(EarlyStop::SUGGESTED),
            ..GaConfig::DEFAULT
        };
        for seed in [4, 5, 6] {
            let cold = run(&cfg, &ix, seed, None);
            let warm = run(&cfg, &ix, seed, Some(&CORRIDOR));
            assert!(
                warm.fitness.q16() >= cold.fitness.q16(),
                "seed {seed}: {warm:?} vs {cold:?}"
            );
            assert!(
                warm.generations < cold.generations,
                "seed {seed}: {warm:?} vs {cold:?}"
            );
        }
    }

    #[test]
    fn early_stop_and_observer() {
        let ix = index_of(&corridor());
        let cfg = GaConfig {
            early_stop: Some(EarlyStop {
                patience: 5,
                min_gain_q16: Q16_ONE,
            }),
            ..GaConfig::DEFAULT
        };
        let mut seen = [0u32; 8];
        let mut calls = 0u16;
        let mut obs = |g: u16, f: Fitness| {
            assert_eq!(g, calls);
            if let Some(s) = seen.get_mut(usize::from(g)) {
                *s = f.q16();
            }
            calls += 1;
        };
        let mut ga = Ga::new();
        let mut rng = SplitMix64::new(2);
        let r = ga.run(&cfg, &ix, &mut rng, None, Some(&mut obs)).unwrap();
        // A full-IoU gain is impossible: stops after exactly `patience`.
        assert_eq!(r.generations, 5);
        assert_eq!(calls, 6);
        assert!(seen[..6].windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
        assert_eq!(seen[5], r.fitness.q16());
    }

    #[test]
    fn best_ever_is_kept_without_elitism() {
        let ix = index_of(&corridor());
        let mut last = Fitness::default();
        let mut obs = |_: u16, f: Fitness| {
            assert!(f.cmp_iou(&last) != core::cmp::Ordering::Less);
            last = f;
        };
        let mut ga = Ga::new();
        let mut rng = SplitMix64::new(8);
        let r = ga
            .run(&GaConfig::PAPER, &ix, &mut rng, None, Some(&mut obs))
            .unwrap();
        assert_eq!(r.fitness, last);
        assert_eq!(r.fitness, iou(&ix, &r.best));
    }

    #[test]
    fn empty_soil_and_mismatched_warm_start_never_panic() {
        let cfg = GaConfig {
            generations: 10,
            ..GaConfig::DEFAULT
        };
        let empty = Mask::new(Geometry::new(40, 12).unwrap());
        let ix = index_of(&empty);
        // An octagon from a 416-wide frame, warm-starting a 40-wide one.
        let far = Octagon::from_px([300, 400, 410, 415, 415, 200, 250, 280]);
        let r = run(&cfg, &ix, 1, Some(&far));
        assert_eq!(r.fitness.inter, 0);
        assert!(r.best.x.iter().all(|&v| (7..=39 * ONE_PX).contains(&v)));
        let unbuilt = Ga::new().run(&cfg, &SoilIndex::new(), &mut SplitMix64::new(1), None, None);
        assert!(matches!(
            unbuilt,
            Err(Error::BadGeometry {
                width: 0,
                height: 0
            })
        ));
        let mut full = empty.clone();
        full.fill(true);
        let all_warm = GaConfig {
            warm_share_q16: Q16_ONE,
            ..cfg
        };
        let r = run(&all_warm, &index_of(&full), 1, Some(&Octagon::default()));
        assert!(r.fitness.q16() > 0);
        let max = GaConfig {
            population: MAX_POPULATION,
            bits: 16,
            ..cfg
        };
        let r = run(&max, &index_of(&corridor()), 1, Some(&CORRIDOR));
        assert!(r.fitness.q16() > 50_000);
    }

    #[test]
    fn workspace_size_is_documented() {
        let n = core::mem::size_of::<Ga>();
        assert!((15_000..=15_400).contains(&n), "Ga is {n} bytes");
    }
}
