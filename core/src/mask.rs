//! Bit-packed binary masks with row-aligned `u64` words.
//!
//! Bit `x % 64` of word `y * words_per_row + x / 64` is pixel `(x, y)`.
//! Invariant: padding bits past `width` in each row's last word are zero, so
//! whole-word operations (popcount, invert, OR) need no per-pixel masking.

use crate::frame::Geometry;
use crate::{Error, HEIGHT, WIDTH};

/// Capacity in words: the default 416×208 frame at 7 words a row.
pub const MASK_WORDS: usize = WIDTH.div_ceil(64) * HEIGHT;

/// A binary image of up to [`MASK_WORDS`] words (11,648 bytes).
#[derive(Clone, PartialEq, Eq)]
pub struct Mask {
    geometry: Geometry,
    words: [u64; MASK_WORDS],
}

impl core::fmt::Debug for Mask {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Mask")
            .field("width", &self.width())
            .field("height", &self.height())
            .field("ones", &self.count_ones())
            .finish()
    }
}

impl Default for Mask {
    fn default() -> Self {
        Mask::new(Geometry::DEFAULT)
    }
}

impl Mask {
    /// An all-zero mask.
    pub const fn new(geometry: Geometry) -> Self {
        Mask {
            geometry,
            words: [0; MASK_WORDS],
        }
    }

    /// Clears the mask and gives it a new geometry.
    pub fn reset(&mut self, geometry: Geometry) {
        self.geometry = geometry;
        self.words = [0; MASK_WORDS];
    }

    pub fn geometry(&self) -> Geometry {
        self.geometry
    }

    pub fn width(&self) -> usize {
        self.geometry.width()
    }

    pub fn height(&self) -> usize {
        self.geometry.height()
    }

    pub fn words_per_row(&self) -> usize {
        self.geometry.words_per_row()
    }

    /// The bits of the last word of a row that belong to the image.
    pub fn last_word_mask(&self) -> u64 {
        match self.width() % 64 {
            0 => u64::MAX,
            r => (1u64 << r) - 1,
        }
    }

    /// Pixel value; `false` outside the image.
    pub fn get(&self, x: usize, y: usize) -> bool {
        if x >= self.width() || y >= self.height() {
            return false;
        }
        let i = y * self.words_per_row() + x / 64;
        self.words.get(i).is_some_and(|w| (w >> (x % 64)) & 1 == 1)
    }

    /// Sets a pixel; writes outside the image are ignored.
    pub fn set(&mut self, x: usize, y: usize, value: bool) {
        if x >= self.width() || y >= self.height() {
            return;
        }
        let i = y * self.words_per_row() + x / 64;
        if let Some(w) = self.words.get_mut(i) {
            let bit = 1u64 << (x % 64);
            if value {
                *w |= bit;
            } else {
                *w &= !bit;
            }
        }
    }

    /// The words of row `y` (empty past the bottom).
    pub fn row(&self, y: usize) -> &[u64] {
        let n = self.words_per_row();
        self.words.get(y * n..(y + 1) * n).unwrap_or(&[])
    }

    /// Mutable words of row `y`. Callers must keep padding bits zero
    /// (see [`Mask::last_word_mask`]).
    pub fn row_mut(&mut self, y: usize) -> &mut [u64] {
        let n = self.words_per_row();
        self.words.get_mut(y * n..(y + 1) * n).unwrap_or(&mut [])
    }

    /// All rows' words, `height * words_per_row` of them.
    pub fn words(&self) -> &[u64] {
        let n = self.words_per_row() * self.height();
        self.words.get(..n).unwrap_or(&[])
    }

    /// Number of set pixels.
    pub fn count_ones(&self) -> u32 {
        self.words().iter().map(|w| w.count_ones()).sum()
    }

    /// Number of pixels where `self` and `other` differ, or an error if the
    /// geometries differ (the paper's Eq. 4 and 5 numerators).
    pub fn count_diff(&self, other: &Mask) -> Result<u32, Error> {
        if self.geometry != other.geometry {
            return Err(Error::GeometryMismatch);
        }
        Ok(self
            .words()
            .iter()
            .zip(other.words())
            .map(|(a, b)| (a ^ b).count_ones())
            .sum())
    }

    /// Sets every pixel to `value`.
    pub fn fill(&mut self, value: bool) {
        let fill = if value { u64::MAX } else { 0 };
        let last = self.last_word_mask();
        let n = self.words_per_row();
        for y in 0..self.height() {
            let row = self.row_mut(y);
            row.fill(fill);
            if let Some(w) = row.get_mut(n - 1) {
                *w &= last;
            }
        }
    }

    /// Flips every pixel (soil ↔ plant).
    pub fn invert(&mut self) {
        let last = self.last_word_mask();
        let n = self.words_per_row();
        for y in 0..self.height() {
            let row = self.row_mut(y);
            for w in row.iter_mut() {
                *w = !*w;
            }
            if let Some(w) = row.get_mut(n - 1) {
                *w &= last;
            }
        }
    }

    /// Copies another mask, geometry included.
    pub fn copy_from(&mut self, other: &Mask) {
        self.geometry = other.geometry;
        let n = other.words().len();
        if let (Some(dst), Some(src)) = (self.words.get_mut(..n), other.words.get(..n)) {
            dst.copy_from_slice(src);
        }
    }

    /// Loads an ASCII picture: one line per row, `#` (or `1`) set, `.` (or
    /// `0`) clear; blank lines and surrounding spaces are ignored. Every row
    /// must be as wide as the first. For tests and fixtures
    /// (embedded-graphics style).
    pub fn from_ascii(pattern: &str) -> Result<Mask, Error> {
        let mut width = 0;
        let mut height = 0;
        for line in pattern.lines().map(str::trim).filter(|l| !l.is_empty()) {
            if height == 0 {
                width = line.len();
            } else if line.len() != width {
                return Err(Error::BadConfig("ASCII mask rows differ in width"));
            }
            height += 1;
        }
        let mut mask = Mask::new(Geometry::new(width, height)?);
        let rows = pattern.lines().map(str::trim).filter(|l| !l.is_empty());
        for (y, line) in rows.enumerate() {
            for (x, c) in line.bytes().enumerate() {
                match c {
                    b'#' | b'1' => mask.set(x, y, true),
                    b'.' | b'0' => {}
                    _ => return Err(Error::BadConfig("ASCII mask uses only '#', '.', '1', '0'")),
                }
            }
        }
        Ok(mask)
    }

    /// Writes the mask as ASCII (`#`/`.`) through a formatter; the inverse of
    /// [`Mask::from_ascii`], for test failure messages.
    pub fn write_ascii(&self, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        for y in 0..self.height() {
            for x in 0..self.width() {
                out.write_char(if self.get(x, y) { '#' } else { '.' })?;
            }
            out.write_char('\n')?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capacity_is_default_frame() {
        assert_eq!(MASK_WORDS, 1456);
        assert_eq!(core::mem::size_of::<Mask>(), 1456 * 8 + 8);
    }

    #[test]
    fn ascii_round_trip_and_counts() {
        let m = Mask::from_ascii(
            "
            ##......
            .#......
            ........
            .......#
            ",
        )
        .unwrap();
        assert_eq!((m.width(), m.height()), (8, 4));
        assert_eq!(m.count_ones(), 4);
        assert!(m.get(0, 0) && m.get(1, 1) && m.get(7, 3) && !m.get(2, 2));
        assert!(!m.get(100, 0));
        let mut inv = m.clone();
        inv.invert();
        assert_eq!(inv.count_ones(), 28);
        assert_eq!(m.count_diff(&inv), Ok(32));
        inv.fill(true);
        assert_eq!(inv.count_ones(), 32);
    }

    #[test]
    fn padding_stays_zero() {
        let mut m = Mask::new(Geometry::new(70, 5).unwrap());
        m.invert();
        assert_eq!(m.count_ones(), 350);
        m.set(69, 4, false);
        m.set(70, 4, true); // outside: ignored
        assert_eq!(m.count_ones(), 349);
    }

    #[test]
    fn bad_ascii_is_an_error() {
        assert!(Mask::from_ascii("##..\n#.").is_err());
        assert!(Mask::from_ascii("ab\ncd").is_err());
        assert!(Mask::from_ascii("").is_err());
    }

    #[test]
    fn mismatched_geometry() {
        let a = Mask::new(Geometry::new(8, 8).unwrap());
        let b = Mask::new(Geometry::new(9, 8).unwrap());
        assert_eq!(a.count_diff(&b), Err(Error::GeometryMismatch));
    }
}
