//! Weights of the paper's 27→27→1 sigmoid net: the float reference, its
//! fixed-point form, and the little-endian blob that carries it.
//!
//! # Fixed-point form
//!
//! Inputs are the raw bytes `x` (0..=255, meaning `x / 255`). Layer 1 weights
//! and biases are `i16` with `shift1` fractional bits: `w = q / 2^shift1`.
//! A bias is stored as one more weight acting on a constant input byte of 255
//! (= 1.0), so a hidden accumulator is one dot product of two padded
//! `[i16; LANES]` vectors, `Σ q·x = z · 255 · 2^shift1`, and it always fits an
//! `i32` (28 · 32768 · 255 < 2^31). Layer 2 weights and bias are `i16` with
//! `shift2` fractional bits; hidden activations are Q15 (`h · 32768`, at most
//! 32767), the output accumulator is `i64`. See [`crate::net`] for the
//! sigmoid tables and the accuracy bound.
//!
//! [`builtin`] is the trained default net ([`DEFAULT_BLOB`], compiled in; made
//! by `scripts/train-default-weights.sh` from simulator frames of all four
//! lighting categories). [`Weights::colour_rule`] is a hand-set net (an
//! excess-green rule) for tests; it is not a trained net.
//!
//! # Blob format, versions 1 and 2 (all integers little-endian)
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `b"GOJW"` |
//! | 4 | 2 | version, `u16` = 1 |
//! | 6 | 2 | inputs, `u16` = 27 |
//! | 8 | 2 | hidden, `u16` = 27 |
//! | 10 | 2 | outputs, `u16` = 1 |
//! | 12 | 1 | `shift1`: fractional bits of w1 and b1, in [`SHIFT1_MIN`]..=[`SHIFT1_MAX`] |
//! | 13 | 1 | `shift2`: fractional bits of w2 and b2, in [`SHIFT2_MIN`]..=[`SHIFT2_MAX`] |
//! | 14 | 1 | version 1: reserved, 0. Version 2: input mode ([`InputMode`]), 0 = raw bytes, 1 = gain-normalised, 2 = affine-normalised ([`crate::exposure`]) |
//! | 15 | 1 | reserved, must be 0 |
//! | 16 | 1458 | w1: 27×27 `i16`, row-major `[hidden][input]`, inputs in [`crate::net::neighbourhood`] order |
//! | 1474 | 54 | b1: 27 `i16` |
//! | 1528 | 54 | w2: 27 `i16` |
//! | 1582 | 2 | b2: `i16` |
//! | 1584 | 4 | CRC-32 (IEEE 802.3, as zlib's `crc32`) of bytes 0..1584 |
//!
//! Version 2 differs only in byte 14. [`Weights::write`] writes version 1
//! for a raw-input net (so such blobs are the same bytes as before version 2
//! existed) and version 2 for a normalised one.
//!
//! [`Weights::BLOB_LEN`] = 1588. [`Weights::parse`] rejects a short blob
//! (`Truncated`), a wrong magic, version or shape, a nonzero reserved field, a
//! shift out of range (`BadScale`), a checksum mismatch and trailing bytes.

use crate::Error;
use crate::error::WeightsError;

/// Net inputs: 3×3 neighbourhood × RGB.
pub const INPUTS: usize = 27;
/// Hidden units.
pub const HIDDEN: usize = 27;
/// Padded length of an input or layer-1 weight vector: 27 inputs, the bias
/// lane, zeros up to a multiple of 16 `i16` so SIMD dot products need no tail.
pub const LANES: usize = 32;
/// Lane of the padded input vector that holds the constant 255 (= 1.0) the
/// layer-1 bias multiplies.
pub const BIAS_LANE: usize = INPUTS;

/// First four bytes of a blob.
pub const MAGIC: [u8; 4] = *b"GOJW";
/// The newest blob version this build reads and writes (it reads 1 and 2).
pub const VERSION: u16 = 2;
/// Smallest `shift1`: the hidden sigmoid table index drops
/// `shift1 - net::SIG_STEP_BITS` bits, which must not be negative.
pub const SHIFT1_MIN: u8 = crate::net::SIG_STEP_BITS as u8;
/// Largest `shift1` (more fractional bits than this buy nothing).
pub const SHIFT1_MAX: u8 = 20;
/// Smallest `shift2`.
pub const SHIFT2_MIN: u8 = 0;
/// Largest `shift2`: the output accumulator is scaled up by
/// `16 - shift2` bits to meet the grey thresholds.
pub const SHIFT2_MAX: u8 = 16;

const HEADER_LEN: usize = 16;
const PAYLOAD_LEN: usize = 2 * (HIDDEN * INPUTS + HIDDEN + HIDDEN + 1);
const CRC_OFFSET: usize = HEADER_LEN + PAYLOAD_LEN;

/// The trained default weights (a version-2 blob: affine-normalised input,
/// [`crate::exposure`]). Reproduce them bit for
/// bit with `scripts/train-default-weights.sh` (simulator `--paper-split`
/// frames 1–100, seed 1).
pub const DEFAULT_BLOB: &[u8] = include_bytes!("default_weights.bin");

/// The built-in net parsed from [`DEFAULT_BLOB`]. The blob is checked by a
/// test, so the hand-set [`Weights::colour_rule`] fallback is unreachable in
/// a tested build; it exists so this never panics.
pub fn builtin() -> Weights {
    Weights::parse(DEFAULT_BLOB).unwrap_or_else(|_| Weights::colour_rule())
}

/// Float net as in the paper: inputs are bytes/255 (0..1), sigmoid hidden and
/// output units. The reference the fixed-point net is measured against.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FloatWeights {
    pub w1: [[f32; INPUTS]; HIDDEN],
    pub b1: [f32; HIDDEN],
    pub w2: [f32; HIDDEN],
    pub b2: f32,
}

fn sigmoid_f32(z: f32) -> f32 {
    1.0 / (1.0 + libm::expf(-z))
}

impl FloatWeights {
    /// Plant likelihood 0..1 of one neighbourhood (inputs in
    /// [`crate::net::neighbourhood`] order). Host-side reference, uses floats.
    pub fn forward(&self, inputs: &[u8; INPUTS]) -> f32 {
        self.forward_normalised(inputs, 1.0, 0.0)
    }

    /// The float net's inputs (0..1 at unity) for bytes mapped to
    /// `gain · x + offset`: the one place the trainer and the float reference
    /// take them from, so both round alike.
    pub fn normalised_inputs(inputs: &[u8; INPUTS], gain: f32, offset: f32) -> [f32; INPUTS] {
        let mut x = [0.0f32; INPUTS];
        for (xf, &b) in x.iter_mut().zip(inputs) {
            *xf = f32::from(b) / 255.0 * gain + offset / 255.0;
        }
        x
    }

    /// [`Self::forward`] on inputs mapped to `gain · x + offset` (bytes,
    /// unclamped): the float reference of a normalised net
    /// ([`crate::exposure::Normalisation`]). Gain 1 and offset 0 is
    /// [`Self::forward`] bit for bit, and offset 0 is the gain-only map of
    /// session 17 bit for bit.
    pub fn forward_normalised(&self, inputs: &[u8; INPUTS], gain: f32, offset: f32) -> f32 {
        let x = Self::normalised_inputs(inputs, gain, offset);
        let mut out = self.b2;
        for ((row, &b), &w2) in self.w1.iter().zip(&self.b1).zip(&self.w2) {
            let z = row.iter().zip(&x).fold(b, |acc, (&w, &xi)| acc + w * xi);
            out += w2 * sigmoid_f32(z);
        }
        sigmoid_f32(out)
    }
}

/// Fixed-point 27-27-1 net (1,788 bytes, fine in a `static`).
///
/// Invariants (kept by every constructor): lanes past [`BIAS_LANE`] of each
/// `w1` row are zero; shifts are within their ranges.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Weights {
    /// Row `j`: hidden unit `j`'s 27 input weights, its bias at
    /// [`BIAS_LANE`], then zeros. Value `q / 2^shift1`.
    pub(crate) w1: [[i16; LANES]; HIDDEN],
    /// Output weights, value `q / 2^shift2`.
    pub(crate) w2: [i16; HIDDEN],
    /// Output bias, value `q / 2^shift2`.
    pub(crate) b2: i16,
    pub(crate) shift1: u8,
    pub(crate) shift2: u8,
    /// What the net expects of its input: [`crate::net::segment`] folds
    /// each frame's normalisation into the layer-1 weights.
    pub(crate) input: InputMode,
}

/// How a net expects its input bytes (blob byte 14, version 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InputMode {
    /// The camera's bytes as they are (the paper; written as version 1).
    #[default]
    Raw,
    /// Scaled so the bright end sits at [`crate::exposure::TARGET`]
    /// (session 17).
    Gain,
    /// The bright end at [`crate::exposure::TARGET`] as with `Gain`, and a
    /// dark end below [`crate::exposure::LOW_TARGET`] lifted to it
    /// (session 18).
    Affine,
}

impl InputMode {
    /// Blob byte 14.
    pub const fn byte(self) -> u8 {
        match self {
            InputMode::Raw => 0,
            InputMode::Gain => 1,
            InputMode::Affine => 2,
        }
    }

    /// The mode of blob byte 14, `None` for one this build does not know.
    pub const fn from_byte(b: u8) -> Option<InputMode> {
        match b {
            0 => Some(InputMode::Raw),
            1 => Some(InputMode::Gain),
            2 => Some(InputMode::Affine),
            _ => None,
        }
    }
}

impl Weights {
    /// Length of a blob (both versions).
    pub const BLOB_LEN: usize = CRC_OFFSET + 4;

    /// Builds a net from its quantised parts (layout of the blob payload).
    pub fn from_parts(
        w1: &[[i16; INPUTS]; HIDDEN],
        b1: &[i16; HIDDEN],
        w2: &[i16; HIDDEN],
        b2: i16,
        shift1: u8,
        shift2: u8,
    ) -> Result<Weights, Error> {
        if !(SHIFT1_MIN..=SHIFT1_MAX).contains(&shift1)
            || !(SHIFT2_MIN..=SHIFT2_MAX).contains(&shift2)
        {
            return Err(WeightsError::BadScale.into());
        }
        let mut padded = [[0i16; LANES]; HIDDEN];
        for ((dst, src), &b) in padded.iter_mut().zip(w1).zip(b1) {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = s;
            }
            if let Some(d) = dst.get_mut(BIAS_LANE) {
                *d = b;
            }
        }
        Ok(Weights {
            w1: padded,
            w2: *w2,
            b2,
            shift1,
            shift2,
            input: InputMode::Raw,
        })
    }

    /// What the net expects of its input bytes.
    pub fn input_mode(&self) -> InputMode {
        self.input
    }

    /// Whether the net expects normalised frames (any mode but `Raw`).
    pub fn normalises_exposure(&self) -> bool {
        self.input != InputMode::Raw
    }

    /// This net, marked as trained on inputs of `mode`.
    pub fn with_input_mode(mut self, mode: InputMode) -> Weights {
        self.input = mode;
        self
    }

    /// Fractional bits of layer-1 weights and biases.
    pub fn shift1(&self) -> u8 {
        self.shift1
    }

    /// Fractional bits of layer-2 weights and bias.
    pub fn shift2(&self) -> u8 {
        self.shift2
    }

    /// Reads and validates a version-1 or version-2 blob; `blob` must be exactly
    /// [`Self::BLOB_LEN`] bytes.
    pub fn parse(blob: &[u8]) -> Result<Weights, Error> {
        Ok(parse_blob(blob)?)
    }

    /// Writes the blob into `out`, returns the bytes written
    /// ([`Self::BLOB_LEN`]).
    pub fn write(&self, out: &mut [u8]) -> Result<usize, Error> {
        let got = out.len();
        let out = out.get_mut(..Self::BLOB_LEN).ok_or(Error::BufferTooSmall {
            needed: Self::BLOB_LEN,
            got,
        })?;
        let mut w = Writer { out, pos: 0 };
        w.put(&MAGIC);
        let version: u16 = if self.input == InputMode::Raw { 1 } else { 2 };
        w.put(&version.to_le_bytes());
        for n in [INPUTS, HIDDEN, 1] {
            w.put(&(n as u16).to_le_bytes());
        }
        w.put(&[self.shift1, self.shift2, self.input.byte(), 0]);
        for row in &self.w1 {
            for &q in row.iter().take(INPUTS) {
                w.put(&q.to_le_bytes());
            }
        }
        for row in &self.w1 {
            w.put(&row.get(BIAS_LANE).copied().unwrap_or(0).to_le_bytes());
        }
        for &q in &self.w2 {
            w.put(&q.to_le_bytes());
        }
        w.put(&self.b2.to_le_bytes());
        let crc = crc32(w.out.get(..CRC_OFFSET).unwrap_or(&[]));
        w.put(&crc.to_le_bytes());
        Ok(Self::BLOB_LEN)
    }

    /// The blob as an array (host tools, tests, `include_bytes!` round trips).
    pub fn to_blob(&self) -> [u8; Self::BLOB_LEN] {
        let mut out = [0u8; Self::BLOB_LEN];
        // Cannot fail: the buffer has exactly the blob's length.
        let _ = self.write(&mut out);
        out
    }

    /// Quantises a float net, giving each layer the most fractional bits its
    /// largest weight or bias allows (round to nearest). Host-side: uses
    /// floats. `NotQuantisable` on NaN, infinities, or a weight too large
    /// even at the smallest shift.
    pub fn quantise(f: &FloatWeights) -> Result<Weights, Error> {
        let l1 = f.w1.iter().flatten().chain(&f.b1).copied();
        let l2 = f.w2.iter().chain(core::iter::once(&f.b2)).copied();
        let shift1 = choose_shift(l1, SHIFT1_MIN, SHIFT1_MAX)?;
        let shift2 = choose_shift(l2, SHIFT2_MIN, SHIFT2_MAX)?;
        let mut w1 = [[0i16; INPUTS]; HIDDEN];
        for (dst, src) in w1.iter_mut().zip(&f.w1) {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = quantise_one(s, shift1);
            }
        }
        let b1 = f.b1.map(|b| quantise_one(b, shift1));
        let w2 = f.w2.map(|w| quantise_one(w, shift2));
        let b2 = quantise_one(f.b2, shift2);
        Weights::from_parts(&w1, &b1, &w2, b2, shift1, shift2)
    }

    /// Dequantises: the float net this fixed-point net computes (up to the
    /// sigmoid table's resolution). Exact: every `i16 / 2^k` is an `f32`.
    pub fn to_float(&self) -> FloatWeights {
        let s1 = pow2_f32(self.shift1);
        let s2 = pow2_f32(self.shift2);
        let mut f = FloatWeights::default();
        for ((dst, b), src) in f.w1.iter_mut().zip(&mut f.b1).zip(&self.w1) {
            for (d, &q) in dst.iter_mut().zip(src) {
                *d = f32::from(q) / s1;
            }
            *b = f32::from(src.get(BIAS_LANE).copied().unwrap_or(0)) / s1;
        }
        f.w2 = self.w2.map(|q| f32::from(q) / s2);
        f.b2 = f32::from(self.b2) / s2;
        f
    }

    /// Worst-case `|net::classify(self, x) − round(255·f.forward(x))|` over
    /// all inputs `x`, for every float net `f` with `quantise(f) == self`
    /// (host-side, uses floats).
    ///
    /// Each weight is within ½ LSB of `f`'s, so a hidden sum moves by at most
    /// `14·2^-shift1` (28 terms, inputs ≤ 1); `σ' ≤ ¼`; the table adds half a
    /// step through `σ'` plus 2^-15; the output sum moves by `14·2^-shift2`
    /// plus `Σ|w2|` times the hidden error; the output `σ' ≤ ¼` scales by 255.
    /// A small allowance covers `forward`'s own `f32` rounding.
    pub fn error_bound(&self) -> u32 {
        let s1 = f64::from(pow2_f32(self.shift1));
        let s2 = f64::from(pow2_f32(self.shift2));
        let step = 1.0 / (255.0 * f64::from(1u32 << crate::net::SIG_STEP_BITS));
        // f32 rounding in `forward`: ~n·2^-24 relative per sum of n ≤ 28
        // terms, a few ulp for exp and the division.
        let ulp = libm::ldexp(1.0, -24);
        let dz1 = 14.0 / s1;
        let mut dz2 =
            14.0 / s2 + libm::ldexp(1.0, -31) + 32.0 * ulp * f64::from(self.b2).abs() / s2;
        for (row, &w2) in self.w1.iter().zip(&self.w2) {
            let w2 = f64::from(w2).abs() / s2;
            let row_l1: f64 = row
                .iter()
                .take(INPUTS + 1)
                .map(|&q| (f64::from(q).abs() + 0.5) / s1)
                .sum();
            let dz1_float = 32.0 * ulp * row_l1;
            let dh = (dz1 + dz1_float) / 4.0 + step / 8.0 + 1.0 / 32768.0 + 8.0 * ulp;
            dz2 += (w2 + 0.5 / s2) * (dh + 32.0 * ulp);
        }
        let d = 255.0 / 4.0 * dz2 + 255.0 * 8.0 * ulp;
        libm::ceil(d) as u32
    }

    /// Hand-set net: an excess-green colour rule, for tests and until trained
    /// weights exist. Not trained on anything.
    ///
    /// Hidden unit 0 fires on the neighbourhood mean of `2G − R − B` above
    /// 0.15 (green vs grey soil); unit 1 on the mean of `G − R` above 0.05
    /// (green vs yellow soil, which has a positive excess green too). The
    /// output is their AND: `σ(10·(h0 + h1 − 1.5))`. All other units have
    /// zero weights. Plant ≈ 250, soil ≈ 0.
    pub const fn colour_rule() -> Weights {
        // shift1 = 10: the 3×3 mean with gain 20 puts 20/9 ≈ 2.22 per unit of
        // each R/G/B input, i.e. 2276 per byte-channel at 2^10.
        const S1: f64 = 1024.0;
        const GAIN: f64 = 20.0;
        let per = GAIN / 9.0 * S1;
        let mut w1 = [[0i16; LANES]; HIDDEN];
        let mut k = 0;
        while k < INPUTS {
            // Excess green: +2 on G, -1 on R and B.
            let c = k % 3;
            w1[0][k] = if c == 1 {
                round_i16(2.0 * per)
            } else {
                round_i16(-per)
            };
            // Green minus red: +1 on G, -1 on R, 0 on B.
            w1[1][k] = match c {
                0 => round_i16(-per),
                1 => round_i16(per),
                _ => 0,
            };
            k += 1;
        }
        w1[0][BIAS_LANE] = round_i16(-GAIN * 0.15 * S1);
        w1[1][BIAS_LANE] = round_i16(-GAIN * 0.05 * S1);
        // shift2 = 11: weights 10, bias -15.
        let mut w2 = [0i16; HIDDEN];
        w2[0] = 10 * 2048;
        w2[1] = 10 * 2048;
        Weights {
            w1,
            w2,
            b2: -15 * 2048,
            shift1: 10,
            shift2: 11,
            input: InputMode::Raw,
        }
    }
}

const fn round_i16(v: f64) -> i16 {
    // Only used on small compile-time constants.
    if v < 0.0 {
        (v - 0.5) as i16
    } else {
        (v + 0.5) as i16
    }
}

fn pow2_f32(shift: u8) -> f32 {
    // Shifts are at most 20, so the value is exact.
    (1u32 << shift.min(30)) as f32
}

fn quantise_one(v: f32, shift: u8) -> i16 {
    // The caller checked |v| · 2^shift rounds into i16.
    let q = libm::round(f64::from(v) * f64::from(1u32 << shift.min(30)));
    q.clamp(-32768.0, 32767.0) as i16
}

/// Largest shift in `min..=max` at which every value rounds into `i16`.
fn choose_shift(values: impl Iterator<Item = f32>, min: u8, max: u8) -> Result<u8, Error> {
    let mut largest = 0.0f64;
    for v in values {
        if !v.is_finite() {
            return Err(WeightsError::NotQuantisable.into());
        }
        largest = largest.max(libm::fabs(f64::from(v)));
    }
    let fits = |s: u8| libm::round(largest * f64::from(1u32 << s.min(30))) <= 32767.0;
    (min..=max)
        .rev()
        .find(|&s| fits(s))
        .ok_or(WeightsError::NotQuantisable.into())
}

fn parse_blob(blob: &[u8]) -> Result<Weights, WeightsError> {
    let got = blob.len();
    if got < HEADER_LEN {
        return Err(WeightsError::Truncated {
            needed: HEADER_LEN,
            got,
        });
    }
    let mut r = Reader {
        bytes: blob,
        pos: 0,
    };
    if r.take::<4>()? != MAGIC {
        return Err(WeightsError::BadMagic);
    }
    let version = r.u16()?;
    if !(1..=VERSION).contains(&version) {
        return Err(WeightsError::UnsupportedVersion(version));
    }
    let shape = [r.u16()?, r.u16()?, r.u16()?];
    if shape != [INPUTS as u16, HIDDEN as u16, 1] {
        return Err(WeightsError::BadShape);
    }
    let needed = Weights::BLOB_LEN;
    if got < needed {
        return Err(WeightsError::Truncated { needed, got });
    }
    if got > needed {
        return Err(WeightsError::TrailingBytes);
    }
    let body = blob
        .get(..CRC_OFFSET)
        .ok_or(WeightsError::Truncated { needed, got })?;
    let stored = u32::from_le_bytes(
        blob.get(CRC_OFFSET..)
            .and_then(|s| s.try_into().ok())
            .ok_or(WeightsError::Truncated { needed, got })?,
    );
    let computed = crc32(body);
    if stored != computed {
        return Err(WeightsError::BadChecksum { stored, computed });
    }
    let [shift1, shift2, mode, reserved] = r.take::<4>()?;
    // Reserved fields a future version may use: refuse rather than silently
    // ignore them.
    if reserved != 0 || (version == 1 && mode != 0) {
        return Err(WeightsError::ReservedNotZero);
    }
    let input = InputMode::from_byte(mode).ok_or(WeightsError::BadInputMode(mode))?;
    let mut w1 = [[0i16; INPUTS]; HIDDEN];
    for q in w1.iter_mut().flatten() {
        *q = r.i16()?;
    }
    let mut b1 = [0i16; HIDDEN];
    for q in &mut b1 {
        *q = r.i16()?;
    }
    let mut w2 = [0i16; HIDDEN];
    for q in &mut w2 {
        *q = r.i16()?;
    }
    let b2 = r.i16()?;
    Weights::from_parts(&w1, &b1, &w2, b2, shift1, shift2)
        .map(|w| w.with_input_mode(input))
        .map_err(|_| WeightsError::BadScale)
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], WeightsError> {
        let end = self.pos.saturating_add(N);
        let bytes = self
            .bytes
            .get(self.pos..end)
            .and_then(|s| <[u8; N]>::try_from(s).ok())
            .ok_or(WeightsError::Truncated {
                needed: end,
                got: self.bytes.len(),
            })?;
        self.pos = end;
        Ok(bytes)
    }

    fn u16(&mut self) -> Result<u16, WeightsError> {
        self.take::<2>().map(u16::from_le_bytes)
    }

    fn i16(&mut self) -> Result<i16, WeightsError> {
        self.take::<2>().map(i16::from_le_bytes)
    }
}

/// Sequential writer into a buffer the caller sized to the blob.
struct Writer<'a> {
    out: &'a mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        let end = self.pos.saturating_add(bytes.len());
        if let Some(dst) = self.out.get_mut(self.pos..end) {
            // zip, not copy_from_slice: no length-mismatch panic path.
            for (d, &b) in dst.iter_mut().zip(bytes) {
                *d = b;
            }
        }
        self.pos = end;
    }
}

/// CRC-32/IEEE (reflected, polynomial 0xEDB88320), table built at compile
/// time: no heap, same bytes on every target.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        let i = usize::from((crc as u8) ^ b);
        crc = (crc >> 8) ^ CRC_TABLE.get(i).copied().unwrap_or(0);
    }
    !crc
}

static CRC_TABLE: [u32; 256] = crc_table();

const fn crc_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

#[cfg(test)]
pub(crate) mod tests {
    extern crate std;

    use super::*;
    use proptest::prelude::*;

    /// splitmix64: a deterministic stream for test nets.
    pub(crate) struct TestRng(pub u64);

    impl TestRng {
        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }

        /// Uniform in [-1, 1).
        pub fn signed_unit(&mut self) -> f32 {
            (self.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        }
    }

    /// A float net with every weight and bias uniform in [-scale, scale).
    pub(crate) fn random_float_net(rng: &mut TestRng, scale: f32) -> FloatWeights {
        let mut f = FloatWeights::default();
        for w in f.w1.iter_mut().flatten().chain(&mut f.b1).chain(&mut f.w2) {
            *w = scale * rng.signed_unit();
        }
        f.b2 = scale * rng.signed_unit();
        f
    }

    fn sample_net() -> Weights {
        let mut rng = TestRng(7);
        Weights::quantise(&random_float_net(&mut rng, 3.0)).unwrap()
    }

    /// Rewrites the checksum after a deliberate edit, so a test reaches the
    /// check behind it.
    fn reseal(blob: &mut [u8; Weights::BLOB_LEN]) {
        let crc = crc32(&blob[..CRC_OFFSET]);
        blob[CRC_OFFSET..].copy_from_slice(&crc.to_le_bytes());
    }

    fn parse_err(blob: &[u8]) -> WeightsError {
        match Weights::parse(blob) {
            Err(Error::Weights(e)) => e,
            other => panic!("expected a weights error, got {other:?}"),
        }
    }

    #[test]
    fn crc32_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn blob_len_and_struct_size() {
        assert_eq!(Weights::BLOB_LEN, 1588);
        assert_eq!(CRC_OFFSET, 1584);
        assert_eq!(core::mem::size_of::<Weights>(), 1788);
    }

    #[test]
    fn blob_round_trips() {
        for w in [Weights::colour_rule(), sample_net()] {
            let blob = w.to_blob();
            assert_eq!(Weights::parse(&blob), Ok(w.clone()));
            let mut big = [0xAAu8; 2000];
            assert_eq!(w.write(&mut big), Ok(Weights::BLOB_LEN));
            assert_eq!(&big[..Weights::BLOB_LEN], &blob[..]);
            assert!(big[Weights::BLOB_LEN..].iter().all(|&b| b == 0xAA));
        }
    }

    #[test]
    fn blob_fields_sit_at_documented_offsets() {
        let mut w1 = [[0i16; INPUTS]; HIDDEN];
        w1[0][0] = 0x0102;
        w1[26][26] = -2;
        let mut b1 = [0i16; HIDDEN];
        b1[0] = 0x0304;
        let mut w2 = [0i16; HIDDEN];
        w2[26] = 0x0506;
        let w = Weights::from_parts(&w1, &b1, &w2, -0x0708, 9, 13).unwrap();
        let blob = w.to_blob();
        assert_eq!(
            &blob[..16],
            b"GOJW\x01\x00\x1b\x00\x1b\x00\x01\x00\x09\x0d\x00\x00"
        );
        assert_eq!(&blob[16..18], &[0x02, 0x01]);
        assert_eq!(&blob[16 + 2 * 728..16 + 2 * 729], &[0xFE, 0xFF]);
        assert_eq!(&blob[1474..1476], &[0x04, 0x03]);
        assert_eq!(&blob[1528 + 52..1528 + 54], &[0x06, 0x05]);
        assert_eq!(&blob[1582..1584], &(-0x0708i16).to_le_bytes());
        assert_eq!(&blob[1584..], &crc32(&blob[..1584]).to_le_bytes());
    }

    #[test]
    fn write_into_a_short_buffer_fails() {
        let mut out = [0u8; Weights::BLOB_LEN - 1];
        assert_eq!(
            Weights::colour_rule().write(&mut out),
            Err(Error::BufferTooSmall {
                needed: Weights::BLOB_LEN,
                got: Weights::BLOB_LEN - 1
            })
        );
    }

    #[test]
    fn every_truncation_is_rejected() {
        let blob = sample_net().to_blob();
        for len in 0..Weights::BLOB_LEN {
            match parse_err(&blob[..len]) {
                WeightsError::Truncated { needed, got } => {
                    assert_eq!(got, len);
                    assert!(needed > len);
                }
                e => panic!("length {len}: {e:?}"),
            }
        }
    }

    #[test]
    fn every_single_byte_corruption_is_rejected() {
        let blob = sample_net().to_blob();
        let mut bad = blob;
        for i in 0..Weights::BLOB_LEN {
            for x in 1..=255u8 {
                bad[i] = blob[i] ^ x;
                assert!(Weights::parse(&bad).is_err(), "byte {i} ^ {x:#04x}");
            }
            bad[i] = blob[i];
        }
    }

    #[test]
    fn trailing_bytes_are_rejected() {
        let blob = sample_net().to_blob();
        let mut long = [0u8; Weights::BLOB_LEN + 1];
        long[..Weights::BLOB_LEN].copy_from_slice(&blob);
        assert_eq!(parse_err(&long), WeightsError::TrailingBytes);
    }

    #[test]
    fn each_header_check_names_its_error() {
        let good = sample_net().to_blob();
        let edit = |at: usize, bytes: &[u8]| {
            let mut b = good;
            b[at..at + bytes.len()].copy_from_slice(bytes);
            reseal(&mut b);
            parse_err(&b)
        };
        assert_eq!(edit(0, b"GOJX"), WeightsError::BadMagic);
        assert_eq!(
            edit(4, &3u16.to_le_bytes()),
            WeightsError::UnsupportedVersion(3)
        );
        assert_eq!(
            edit(4, &0u16.to_le_bytes()),
            WeightsError::UnsupportedVersion(0)
        );
        assert_eq!(edit(6, &26u16.to_le_bytes()), WeightsError::BadShape);
        assert_eq!(edit(8, &32u16.to_le_bytes()), WeightsError::BadShape);
        assert_eq!(edit(10, &2u16.to_le_bytes()), WeightsError::BadShape);
        assert_eq!(edit(12, &[SHIFT1_MIN - 1]), WeightsError::BadScale);
        assert_eq!(edit(12, &[SHIFT1_MAX + 1]), WeightsError::BadScale);
        assert_eq!(edit(13, &[SHIFT2_MAX + 1]), WeightsError::BadScale);
        assert_eq!(edit(14, &[0, 1]), WeightsError::ReservedNotZero);
        // Version 1 has no input mode; version 2 knows modes 0, 1 and 2.
        assert_eq!(edit(14, &[1, 0]), WeightsError::ReservedNotZero);
        let v2 = |mode: u8| {
            let mut b = good;
            b[4..6].copy_from_slice(&2u16.to_le_bytes());
            b[14] = mode;
            reseal(&mut b);
            Weights::parse(&b)
        };
        assert_eq!(v2(0).unwrap(), sample_net());
        assert_eq!(v2(1).unwrap().input_mode(), InputMode::Gain);
        assert_eq!(v2(2).unwrap().input_mode(), InputMode::Affine);
        assert!(v2(2).unwrap().normalises_exposure());
        assert_eq!(
            v2(3).unwrap_err(),
            Error::Weights(WeightsError::BadInputMode(3))
        );
        let mut b = good;
        b[100] ^= 1;
        assert!(matches!(parse_err(&b), WeightsError::BadChecksum { .. }));
    }

    #[test]
    fn a_normalised_net_round_trips_as_version_2_and_a_raw_one_as_version_1() {
        let raw = sample_net();
        let blob = raw.to_blob();
        assert_eq!(u16::from_le_bytes([blob[4], blob[5]]), 1);
        assert_eq!(blob[14], 0);
        for (mode, byte) in [(InputMode::Gain, 1), (InputMode::Affine, 2)] {
            let norm = raw.clone().with_input_mode(mode);
            let blob = norm.to_blob();
            assert_eq!(u16::from_le_bytes([blob[4], blob[5]]), 2);
            assert_eq!(blob[14], byte);
            let back = Weights::parse(&blob).unwrap();
            assert_eq!(back.input_mode(), mode);
            assert_eq!(back, norm);
            assert_ne!(back, raw);
        }
    }

    #[test]
    fn shift_range_ends_are_accepted() {
        let mut b = sample_net().to_blob();
        for (s1, s2) in [(SHIFT1_MIN, SHIFT2_MIN), (SHIFT1_MAX, SHIFT2_MAX)] {
            b[12] = s1;
            b[13] = s2;
            reseal(&mut b);
            let w = Weights::parse(&b).unwrap();
            assert_eq!((w.shift1(), w.shift2()), (s1, s2));
        }
    }

    #[test]
    fn quantise_rejects_non_finite_and_huge_weights() {
        let base = random_float_net(&mut TestRng(3), 1.0);
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1.0e6] {
            let mut f = base.clone();
            f.w1[4][5] = bad;
            assert_eq!(
                Weights::quantise(&f),
                Err(Error::Weights(WeightsError::NotQuantisable))
            );
            let mut f = base.clone();
            f.b2 = bad;
            assert_eq!(
                Weights::quantise(&f),
                Err(Error::Weights(WeightsError::NotQuantisable))
            );
        }
    }

    #[test]
    fn quantise_picks_the_finest_shift_that_fits() {
        let mut f = random_float_net(&mut TestRng(5), 0.9);
        f.w1[0][0] = 1.0; // 1.0·2^15 = 32768 does not fit: shift1 = 14.
        // -4·2^13 = -32768 would fit an i16, but the rule is symmetric in
        // sign (|w|·2^s <= 32767), so shift2 = 12.
        f.w2[0] = -4.0;
        let w = Weights::quantise(&f).unwrap();
        assert_eq!(w.shift1(), 14);
        assert_eq!(w.shift2(), 12);
    }

    #[test]
    fn builtin_blob_parses_and_is_trained() {
        let w = Weights::parse(DEFAULT_BLOB).unwrap();
        assert_eq!(builtin(), w);
        assert_ne!(w, Weights::colour_rule());
        assert_eq!(&w.to_blob()[..], DEFAULT_BLOB);
    }

    #[test]
    fn colour_rule_is_a_valid_blob() {
        let w = Weights::colour_rule();
        assert_eq!(Weights::parse(&w.to_blob()), Ok(w.clone()));
        // Dequantising is exact (i16 / 2^k is an f32).
        let f = w.to_float();
        assert_eq!(
            (f.w1[0][0], f.w1[0][1], f.w1[0][2]),
            (-2276.0 / 1024.0, 4551.0 / 1024.0, -2276.0 / 1024.0)
        );
        assert_eq!(
            (f.w1[1][0], f.w1[1][1], f.w1[1][2]),
            (-2276.0 / 1024.0, 2276.0 / 1024.0, 0.0)
        );
        assert_eq!((f.b1[0], f.b1[1], f.b1[2]), (-3.0, -1.0, 0.0));
        assert_eq!((f.w2[0], f.w2[1], f.w2[2], f.b2), (10.0, 10.0, 0.0, -15.0));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn dequantise_is_within_half_an_lsb_and_idempotent(seed in any::<u64>(), scale in 0.01f32..2000.0) {
            let f = random_float_net(&mut TestRng(seed), scale);
            let w = Weights::quantise(&f).unwrap();
            let g = w.to_float();
            let l1 = 0.5 / (1u32 << w.shift1()) as f32;
            let l2 = 0.5 / (1u32 << w.shift2()) as f32;
            for (a, b) in f.w1.iter().flatten().chain(&f.b1).zip(g.w1.iter().flatten().chain(&g.b1)) {
                prop_assert!((a - b).abs() <= l1 * 1.0001, "{a} {b}");
            }
            for (a, b) in f.w2.iter().chain([&f.b2]).zip(g.w2.iter().chain([&g.b2])) {
                prop_assert!((a - b).abs() <= l2 * 1.0001, "{a} {b}");
            }
            prop_assert_eq!(Weights::quantise(&g), Ok(w.clone()));
            prop_assert_eq!(Weights::parse(&w.to_blob()), Ok(w));
        }

        #[test]
        fn parse_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..1700), keep_header in any::<bool>()) {
            let mut b = bytes;
            if keep_header && b.len() >= 16 {
                b[..16].copy_from_slice(&sample_net().to_blob()[..16]);
            }
            prop_assert!(Weights::parse(&b).is_err());
        }
    }
}
