//! Frame geometry and the validated RGB888 frame view.
//!
//! Geometry is checked once, here, so every later stage can index rows and
//! pixels without re-validating (smoltcp's "validated view" idea).

use crate::mask::MASK_WORDS;
use crate::{Error, HEIGHT, MAX_HEIGHT, MAX_PIXELS, MAX_WIDTH, WIDTH};

/// Smallest width the pipeline accepts (a 3×3 neighbourhood and an octagon
/// need a few columns).
pub const MIN_WIDTH: usize = 8;
/// Smallest height: the octagon needs four distinct vertex rows.
pub const MIN_HEIGHT: usize = 4;

/// A checked image size: fits every fixed buffer of the [`crate::Mask`] and
/// the workspace.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Geometry {
    width: u16,
    height: u16,
}

impl Geometry {
    /// The paper's 416×208.
    pub const DEFAULT: Geometry = Geometry {
        width: WIDTH as u16,
        height: HEIGHT as u16,
    };

    /// The 0×0 size of a buffer nothing has been written to yet. All-zero
    /// bytes, so a `static` workspace lands in `.bss`, not in a flash copy
    /// of `.data`; [`Geometry::new`] never returns it.
    pub(crate) const UNSET: Geometry = Geometry {
        width: 0,
        height: 0,
    };

    /// Validates a size against the fixed capacities.
    pub const fn new(width: usize, height: usize) -> Result<Self, Error> {
        let bad = Error::BadGeometry { width, height };
        if width < MIN_WIDTH || height < MIN_HEIGHT || width > MAX_WIDTH || height > MAX_HEIGHT {
            return Err(bad);
        }
        if width * height > MAX_PIXELS || words_per_row(width) * height > MASK_WORDS {
            return Err(bad);
        }
        Ok(Geometry {
            width: width as u16,
            height: height as u16,
        })
    }

    pub const fn width(self) -> usize {
        self.width as usize
    }

    pub const fn height(self) -> usize {
        self.height as usize
    }

    pub const fn pixels(self) -> usize {
        self.width() * self.height()
    }

    /// Number of `u64` words one mask row occupies.
    pub const fn words_per_row(self) -> usize {
        words_per_row(self.width())
    }
}

impl Default for Geometry {
    fn default() -> Self {
        Geometry::DEFAULT
    }
}

pub(crate) const fn words_per_row(width: usize) -> usize {
    width.div_ceil(64)
}

/// A borrowed RGB888 frame: `width × height` pixels, rows `stride` bytes
/// apart, pixel `(x, y)` at `data[y * stride + 3 * x ..][..3]` as R, G, B.
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a> {
    data: &'a [u8],
    geometry: Geometry,
    stride: usize,
}

impl<'a> FrameView<'a> {
    /// A tightly packed frame (`stride = 3 * width`).
    pub fn new(data: &'a [u8], width: usize, height: usize) -> Result<Self, Error> {
        Self::with_stride(data, width, height, width.saturating_mul(3))
    }

    /// A frame whose rows may be padded (a camera DMA buffer often is).
    pub fn with_stride(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<Self, Error> {
        let geometry = Geometry::new(width, height)?;
        let min = width * 3;
        if stride < min {
            return Err(Error::BadStride { stride, min });
        }
        // The last row needs only its pixels, not its padding.
        let needed = stride
            .checked_mul(height - 1)
            .and_then(|v| v.checked_add(min))
            .ok_or(Error::BadStride { stride, min })?;
        if data.len() < needed {
            return Err(Error::BufferTooSmall {
                needed,
                got: data.len(),
            });
        }
        Ok(FrameView {
            data,
            geometry,
            stride,
        })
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

    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The `3 * width` bytes of row `y`; rows past the bottom clamp to the
    /// last row (callers replicate edges this way).
    pub fn row(&self, y: usize) -> &'a [u8] {
        let y = y.min(self.height() - 1);
        let start = y * self.stride;
        // In range: checked in `with_stride`.
        self.data
            .get(start..start + 3 * self.width())
            .unwrap_or(&[])
    }

    /// RGB of pixel `(x, y)`, coordinates clamped into the frame.
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let x = x.min(self.width() - 1);
        match self.row(y).get(3 * x..3 * x + 3) {
            Some(&[r, g, b]) => [r, g, b],
            _ => [0, 0, 0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_geometry_is_valid() {
        assert_eq!(Geometry::new(WIDTH, HEIGHT), Ok(Geometry::DEFAULT));
        assert_eq!(Geometry::DEFAULT.words_per_row(), 7);
    }

    #[test]
    fn bad_geometry_is_rejected() {
        for (w, h) in [
            (0, 0),
            (0, 208),
            (416, 0),
            (7, 208),
            (416, 3),
            (2000, 10),
            (416, 209),
        ] {
            assert_eq!(
                Geometry::new(w, h),
                Err(Error::BadGeometry {
                    width: w,
                    height: h
                }),
                "{w}x{h}"
            );
        }
        assert!(Geometry::new(320, 240).is_ok());
    }

    #[test]
    fn frame_checks_lengths_and_stride() {
        let buf = [7u8; 416 * 208 * 3];
        assert!(FrameView::new(&buf, 416, 208).is_ok());
        assert_eq!(
            FrameView::new(&buf[..100], 416, 208).unwrap_err(),
            Error::BufferTooSmall {
                needed: 416 * 208 * 3,
                got: 100
            }
        );
        assert_eq!(
            FrameView::with_stride(&buf, 416, 208, 10).unwrap_err(),
            Error::BadStride {
                stride: 10,
                min: 1248
            }
        );
        assert!(FrameView::with_stride(&buf, 16, 16, usize::MAX).is_err());
    }

    #[test]
    fn padded_rows_and_clamped_pixels() {
        // 8×4 frame with 4 padding bytes per row.
        let stride = 8 * 3 + 4;
        let mut buf = [0u8; 28 * 3 + 24];
        for y in 0..4 {
            for x in 0..8 {
                let i = y * stride + 3 * x;
                buf[i] = x as u8;
                buf[i + 1] = y as u8;
                buf[i + 2] = 9;
            }
        }
        let f = FrameView::with_stride(&buf, 8, 4, stride).unwrap();
        assert_eq!(f.pixel(3, 2), [3, 2, 9]);
        assert_eq!(f.pixel(100, 100), [7, 3, 9]);
        assert_eq!(f.row(3).len(), 24);
    }
}
