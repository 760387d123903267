//! Seeded randomness and cheap procedural noise.
//!
//! Everything random in the simulator flows from explicit seeds through [`Rng`] (SplitMix64), and
//! every texture is a pure function of world coordinates ([`hash3`], [`value3`], [`fbm2`]), so a
//! pixel's colour never depends on the order in which pixels or threads run.

/// SplitMix64: tiny, fast, good enough for scene generation, and identical on every platform.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// A generator seeded explicitly.
    pub fn new(seed: u64) -> Self {
        Rng {
            state: seed ^ 0x5851_F42D_4C95_7F2D,
        }
    }

    /// Derives an independent stream, e.g. one per frame or per plant.
    pub fn fork(&mut self, salt: u64) -> Rng {
        Rng::new(self.next_u64() ^ mix64(salt))
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.f32() < p
    }

    /// Uniform integer in [0, n) (n > 0; returns 0 for n == 0).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % n }
    }

    /// Roughly normal(0, 1): sum of four uniforms, rescaled.
    pub fn normal(&mut self) -> f32 {
        let s = self.f32() + self.f32() + self.f32() + self.f32();
        (s - 2.0) * 1.732
    }
}

/// The SplitMix64 finaliser: a strong 64-bit mixer.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

// Lattice noise runs several times per pixel, so it is kept to 32-bit integer arithmetic: each
// coordinate is multiplied by its own odd constant once per call, the corners combine them by
// XOR, and one "lowbias32" finaliser (Wellons) mixes the result. No libm floor (it is a call on
// x86_64 without SSE4.1): [`floor_i`] rounds toward -inf in integer math.

const PX: u32 = 0x8DA6_B343;
const PY: u32 = 0xD816_3841;
const PZ: u32 = 0xCB1A_B31F;

/// 1 / 2^24: maps the top 24 bits of a hash to [0, 1).
const UNIT: f32 = 1.0 / (1u32 << 24) as f32;

fn finish(mut h: u32) -> u32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^ (h >> 16)
}

fn seed_mix(seed: u32) -> u32 {
    finish(seed ^ 0x9E37_79B9)
}

fn unit(h: u32) -> f32 {
    (h >> 8) as f32 * UNIT
}

/// floor(x) as an integer, for |x| < 2^31 (texture coordinates are metres × ≤ 200).
pub fn floor_i(x: f32) -> i32 {
    let i = x as i32;
    i - i32::from(x < i as f32)
}

/// A lattice seed with its mixing hash done once: the texture loops call noise with a handful of
/// fixed seeds, so mixing the seed again on every call is wasted work. Same values as the
/// functions that take a raw seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seed(u32);

impl Seed {
    /// Mixes `seed` once.
    pub fn new(seed: u32) -> Seed {
        Seed(seed_mix(seed))
    }
}

/// `v.round()` (half away from zero, sign of zero kept) without the libm call it is on x86_64
/// without SSE4.1; the same value for every input.
#[inline]
pub fn round(v: f32) -> f32 {
    // NaN, infinities and |v| ≥ 2^23 (already integers) come back unchanged, as from `round`.
    if v.is_nan() || v.abs() >= 8_388_608.0 {
        return v;
    }
    let t = v as i32 as f32;
    // Exact: the fractional part of a float is representable.
    let f = v - t;
    let r = if f >= 0.5 {
        t + 1.0
    } else if f <= -0.5 {
        t - 1.0
    } else {
        t
    };
    r.copysign(v)
}

/// Hash of an integer lattice point and a seed → [0, 1).
pub fn hash3(x: i32, y: i32, z: i32, seed: u32) -> f32 {
    hash3_s(x, y, z, Seed::new(seed))
}

/// [`hash3`] with a pre-mixed seed.
#[inline]
pub fn hash3_s(x: i32, y: i32, z: i32, s: Seed) -> f32 {
    let h = s.0
        ^ (x as u32).wrapping_mul(PX)
        ^ (y as u32).wrapping_mul(PY)
        ^ (z as u32).wrapping_mul(PZ);
    unit(finish(h))
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// Lattice cell of one coordinate: the two corner hash terms and the fractional part.
#[inline]
fn axis(v: f32, p: u32) -> (u32, u32, f32) {
    let i = floor_i(v);
    let h0 = (i as u32).wrapping_mul(p);
    (h0, h0.wrapping_add(p), v - i as f32)
}

/// Trilinear value noise in [0, 1) with smoothstep interpolation.
pub fn value3(x: f32, y: f32, z: f32, seed: u32) -> f32 {
    value3_s(x, y, z, Seed::new(seed))
}

/// [`value3`] with a pre-mixed seed.
#[inline]
pub fn value3_s(x: f32, y: f32, z: f32, seed: Seed) -> f32 {
    let s = seed.0;
    let (x0, x1, fx) = axis(x, PX);
    let (y0, y1, fy) = axis(y, PY);
    let (z0, z1, fz) = axis(z, PZ);
    let (tx, ty, tz) = (smooth(fx), smooth(fy), smooth(fz));
    let c = |a: u32, b: u32, c: u32| unit(finish(s ^ a ^ b ^ c));
    let x00 = lerp(c(x0, y0, z0), c(x1, y0, z0), tx);
    let x10 = lerp(c(x0, y1, z0), c(x1, y1, z0), tx);
    let x01 = lerp(c(x0, y0, z1), c(x1, y0, z1), tx);
    let x11 = lerp(c(x0, y1, z1), c(x1, y1, z1), tx);
    lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz)
}

/// Three independent trilinear value noises in [0, 1) at one point (one hash per corner, split
/// into three 10-bit channels): a cheap random vector field, e.g. for normal jitter.
pub fn value3x3(x: f32, y: f32, z: f32, seed: u32) -> [f32; 3] {
    value3x3_s(x, y, z, Seed::new(seed))
}

/// [`value3x3`] with a pre-mixed seed.
#[inline]
pub fn value3x3_s(x: f32, y: f32, z: f32, seed: Seed) -> [f32; 3] {
    let s = seed.0;
    let (x0, x1, fx) = axis(x, PX);
    let (y0, y1, fy) = axis(y, PY);
    let (z0, z1, fz) = axis(z, PZ);
    let (tx, ty, tz) = (smooth(fx), smooth(fy), smooth(fz));
    let c = |a: u32, b: u32, c: u32| {
        let h = finish(s ^ a ^ b ^ c);
        let k = 1.0 / 1024.0;
        [
            (h & 0x3FF) as f32 * k,
            ((h >> 10) & 0x3FF) as f32 * k,
            ((h >> 20) & 0x3FF) as f32 * k,
        ]
    };
    let l3 = |a: [f32; 3], b: [f32; 3], t: f32| {
        [
            lerp(a[0], b[0], t),
            lerp(a[1], b[1], t),
            lerp(a[2], b[2], t),
        ]
    };
    let x00 = l3(c(x0, y0, z0), c(x1, y0, z0), tx);
    let x10 = l3(c(x0, y1, z0), c(x1, y1, z0), tx);
    let x01 = l3(c(x0, y0, z1), c(x1, y0, z1), tx);
    let x11 = l3(c(x0, y1, z1), c(x1, y1, z1), tx);
    l3(l3(x00, x10, ty), l3(x01, x11, ty), tz)
}

/// Bilinear value noise in [0, 1).
pub fn value2(x: f32, y: f32, seed: u32) -> f32 {
    value2_grad(x, y, seed).0
}

/// Bilinear value noise in [0, 1) and its gradient (d/dx, d/dy in noise units per unit of x, y),
/// so bump mapping needs one evaluation instead of three.
pub fn value2_grad(x: f32, y: f32, seed: u32) -> (f32, f32, f32) {
    let s = Seed::new(seed).0;
    let (x0, x1, fx) = axis(x, PX);
    let (y0, y1, fy) = axis(y, PY);
    let c = |a: u32, b: u32| unit(finish(s ^ a ^ b));
    let corners = [c(x0, y0), c(x1, y0), c(x0, y1), c(x1, y1)];
    interp2(corners, fx, fy)
}

/// The bilinear smoothstep blend of a cell's corner values (00, 10, 01, 11) and its gradient.
#[inline]
fn interp2([c00, c10, c01, c11]: [f32; 4], fx: f32, fy: f32) -> (f32, f32, f32) {
    let (tx, ty) = (smooth(fx), smooth(fy));
    let (dtx, dty) = (6.0 * fx * (1.0 - fx), 6.0 * fy * (1.0 - fy));
    let a = lerp(c00, c10, tx);
    let b = lerp(c01, c11, tx);
    let v = lerp(a, b, ty);
    let dx = lerp(c10 - c00, c11 - c01, ty) * dtx;
    let dy = (b - a) * dty;
    (v, dx, dy)
}

/// [`value2_grad`] that keeps the corner values of the last lattice cell it was asked about:
/// neighbouring pixels mostly land in the same cell of low-frequency noise, and a corner value
/// is a pure function of the cell and seed, so the results are the same as without the cache.
#[derive(Debug, Clone)]
pub struct Value2Cache {
    s: u32,
    /// The cell whose corners are held (always valid: starts at (i32::MIN, i32::MIN)).
    cell: (i32, i32),
    corners: [f32; 4],
}

impl Value2Cache {
    /// An empty cache for noise of this (raw) seed.
    pub fn new(seed: u32) -> Value2Cache {
        let s = Seed::new(seed).0;
        let cell = (i32::MIN, i32::MIN);
        Value2Cache {
            s,
            cell,
            corners: Self::corners(s, cell),
        }
    }

    #[inline]
    fn corners(s: u32, (i, j): (i32, i32)) -> [f32; 4] {
        let (x0, y0) = ((i as u32).wrapping_mul(PX), (j as u32).wrapping_mul(PY));
        let (x1, y1) = (x0.wrapping_add(PX), y0.wrapping_add(PY));
        let c = |a: u32, b: u32| unit(finish(s ^ a ^ b));
        [c(x0, y0), c(x1, y0), c(x0, y1), c(x1, y1)]
    }

    /// Same as `value2_grad(x, y, seed)`.
    #[inline]
    pub fn grad(&mut self, x: f32, y: f32) -> (f32, f32, f32) {
        let (i, j) = (floor_i(x), floor_i(y));
        let (fx, fy) = (x - i as f32, y - j as f32);
        if self.cell != (i, j) {
            self.cell = (i, j);
            self.corners = Self::corners(self.s, self.cell);
        }
        interp2(self.corners, fx, fy)
    }

    /// Same as `value2(x, y, seed)`.
    #[inline]
    pub fn value(&mut self, x: f32, y: f32) -> f32 {
        self.grad(x, y).0
    }
}

/// [`fbm2`] with one [`Value2Cache`] per octave (seeds `seed + o · 7919`, as fbm2 uses).
#[derive(Debug, Clone)]
pub struct Fbm2Cache {
    octaves: Vec<Value2Cache>,
}

impl Fbm2Cache {
    /// Caches for `octaves` layers of the noise of `seed`.
    pub fn new(octaves: u32, seed: u32) -> Fbm2Cache {
        Fbm2Cache {
            octaves: (0..octaves)
                .map(|o| Value2Cache::new(seed.wrapping_add(o * 7919)))
                .collect(),
        }
    }

    /// Same as `fbm2(x, y, octaves, seed)`.
    pub fn value(&mut self, x: f32, y: f32) -> f32 {
        let (mut sum, mut amp, mut norm, mut f) = (0.0, 1.0, 0.0, 1.0);
        for oct in &mut self.octaves {
            sum += amp * oct.value(x * f, y * f);
            norm += amp;
            amp *= 0.5;
            f *= 2.03;
        }
        sum / norm
    }
}

/// Fractal sum of `octaves` layers of [`value2`], normalised to [0, 1).
pub fn fbm2(x: f32, y: f32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves {
        sum += amp * value2(x * f, y * f, seed.wrapping_add(o * 7919));
        norm += amp;
        amp *= 0.5;
        f *= 2.03;
    }
    sum / norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_uniformish() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let va: Vec<u64> = (0..10).map(|_| a.next_u64()).collect();
        let vb: Vec<u64> = (0..10).map(|_| b.next_u64()).collect();
        assert_eq!(va, vb);
        let mut r = Rng::new(1);
        let mean = (0..10_000).map(|_| r.f32()).sum::<f32>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert_ne!(Rng::new(1).next_u64(), Rng::new(2).next_u64());
    }

    #[test]
    fn value_noise_in_range_and_continuous() {
        for i in 0..1000 {
            let x = i as f32 * 0.137;
            let v = value3(x, -x * 0.5, x * 0.25, 3);
            assert!((0.0..1.0).contains(&v));
            let w = value3(x + 1e-4, -x * 0.5, x * 0.25, 3);
            assert!((v - w).abs() < 0.01);
            assert!((0.0..1.0).contains(&fbm2(x, x * 0.3, 4, 9)));
            for c in value3x3(x, -x * 0.5, x * 0.25, 3) {
                assert!((0.0..1.0).contains(&c));
            }
        }
    }

    #[test]
    fn floor_i_matches_floor() {
        for i in -4000..4000 {
            let x = i as f32 * 0.0137 + 0.001;
            assert_eq!(floor_i(x), x.floor() as i32, "{x}");
        }
        assert_eq!(floor_i(-1.0), -1);
        assert_eq!(floor_i(-0.0), 0);
        assert_eq!(floor_i(3.0), 3);
    }

    #[test]
    fn value2_gradient_matches_finite_differences() {
        for i in 0..500 {
            let (x, y) = (i as f32 * 0.0731 - 7.0, i as f32 * 0.0419 + 2.0);
            let (v, dx, dy) = value2_grad(x, y, 5);
            let e = 1e-3;
            let fx = (value2(x + e, y, 5) - value2(x - e, y, 5)) / (2.0 * e);
            let fy = (value2(x, y + e, 5) - value2(x, y - e, 5)) / (2.0 * e);
            assert!((v - value2(x, y, 5)).abs() < 1e-6);
            // Central differences straddle lattice lines now and then; allow for that.
            assert!((dx - fx).abs() < 0.05 && (dy - fy).abs() < 0.05, "{x} {y}");
        }
    }

    #[test]
    fn cached_and_premixed_noise_match_the_plain_functions() {
        let mut rng = Rng::new(11);
        let (mut v2, mut fb) = (Value2Cache::new(0x1177), Fbm2Cache::new(3, 0x1177));
        for _ in 0..20_000 {
            // Small steps (cache hits) and jumps (misses), negative coordinates included.
            let (x, y, z) = if rng.chance(0.5) {
                (
                    rng.range(-3.0, 3.0),
                    rng.range(-3.0, 3.0),
                    rng.range(-3.0, 3.0),
                )
            } else {
                (rng.range(-300.0, 300.0), rng.range(-300.0, 300.0), 0.5)
            };
            let bits = |t: (f32, f32, f32)| (t.0.to_bits(), t.1.to_bits(), t.2.to_bits());
            assert_eq!(bits(v2.grad(x, y)), bits(value2_grad(x, y, 0x1177)));
            assert_eq!(v2.value(x, y).to_bits(), value2(x, y, 0x1177).to_bits());
            assert_eq!(fb.value(x, y).to_bits(), fbm2(x, y, 3, 0x1177).to_bits());
            let s = Seed::new(9);
            assert_eq!(value3_s(x, y, z, s).to_bits(), value3(x, y, z, 9).to_bits());
            assert_eq!(value3x3_s(x, y, z, s), value3x3(x, y, z, 9));
            let (i, j) = (x as i32, y as i32);
            assert_eq!(hash3_s(i, j, 7, s).to_bits(), hash3(i, j, 7, 9).to_bits());
        }
        // A first lookup in the cell of the initial key is computed, not served stale.
        let mut c = Value2Cache::new(5);
        let far = -2_147_483_648.0; // floor_i gives i32::MIN, the initial key
        assert_eq!(c.grad(far, far), value2_grad(far, far, 5));
    }

    #[test]
    fn round_matches_the_library_round() {
        let mut rng = Rng::new(5);
        let check = |v: f32| {
            assert_eq!(round(v).to_bits(), v.round().to_bits(), "{v}");
        };
        for v in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999997,
            -0.49999997,
            8388607.5,
            -8388607.5,
            8388608.0,
            1.0e20,
            -1.0e20,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
        ] {
            check(v);
        }
        assert!(round(f32::NAN).is_nan());
        for _ in 0..100_000 {
            check(rng.range(-600.0, 600.0));
            check(rng.normal() * 3.0);
        }
    }

    #[test]
    fn hash_is_spread_and_seed_dependent() {
        let mut hist = [0u32; 10];
        for x in -50..50 {
            for y in -50..50 {
                let v = hash3(x, y, 3, 17);
                hist[(v * 10.0) as usize] += 1;
            }
        }
        for h in hist {
            assert!((900..1100).contains(&h), "{hist:?}");
        }
        assert_ne!(hash3(1, 2, 3, 4), hash3(1, 2, 3, 5));
        assert_ne!(hash3(1, 2, 3, 4), hash3(2, 1, 3, 4));
    }
}
