//! Loading images and labelled datasets (the DESIGN.md layout) with errors that name the file.
//!
//! A dataset folder holds, per frame `STEM`: `STEM.png` or `STEM.jpg`/`.jpeg` (RGB), `STEM.mask.png`
//! (grey, plant = non-zero) and optionally `STEM.line.json` (`{"rows":[…],"cols":[…]}`, optional
//! `"visible":[…]`, and optional `"free_cols":[…]` with optional `"free_visible":[…]`: the free
//! corridor's centre on the same rows, a second truth, see `goji_sim::truth::free_centre_line`). A frame is any image whose stem is all digits (`0001`) or that has a mask
//! beside it; an all-digit image without a mask, or a mask without an image, is an error, so a
//! half-copied dataset is noticed instead of silently shrinking. Other images (`contact-sheet.png`)
//! are ignored. `split.json` (`{"train":[stems],"test":[stems]}`), if present, names the split.

use super::ToolError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// An RGB888 image, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rgb {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width·height·3` bytes.
    pub data: Vec<u8>,
}

/// Reads a PNG or JPEG file (format from its bytes, not its name) as RGB888.
pub fn load_rgb(path: &Path) -> Result<Rgb, ToolError> {
    let bytes = std::fs::read(path).map_err(|e| ToolError::io(path, e))?;
    decode_rgb(path, &bytes)
}

/// Largest image side the tools decode: far beyond any camera the detector takes, small enough
/// that a corrupt header cannot make the decoder ask for gigabytes.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// Decodes image bytes (PNG or JPEG, any pixel type); `path` only names the file in errors.
fn decode(path: &Path, bytes: &[u8]) -> Result<image::DynamicImage, ToolError> {
    if bytes.is_empty() {
        return Err(ToolError::dataset(path, "empty file (0 bytes)"));
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| ToolError::io(path, e))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    reader.limits(limits);
    reader.decode().map_err(|e| ToolError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// [`load_rgb`] on bytes already read; `path` only names the file in errors.
pub fn decode_rgb(path: &Path, bytes: &[u8]) -> Result<Rgb, ToolError> {
    let rgb = decode(path, bytes)?.to_rgb8();
    Ok(Rgb {
        width: rgb.width() as usize,
        height: rgb.height() as usize,
        data: rgb.into_raw(),
    })
}

/// Reads a label mask: any image type, converted to 8-bit grey; plant = non-zero.
/// `expect` is the size of the image it labels; a different size is an error naming the mask.
pub fn load_mask(path: &Path, expect: (usize, usize)) -> Result<Vec<bool>, ToolError> {
    let bytes = std::fs::read(path).map_err(|e| ToolError::io(path, e))?;
    decode_mask(path, &bytes, expect)
}

/// [`load_mask`] on bytes already read; `path` only names the file in errors.
pub fn decode_mask(
    path: &Path,
    bytes: &[u8],
    expect: (usize, usize),
) -> Result<Vec<bool>, ToolError> {
    let grey = decode(path, bytes)?.to_luma8();
    let got = (grey.width() as usize, grey.height() as usize);
    if got != expect {
        return Err(ToolError::dataset(
            path,
            format!(
                "mask is {}x{} but its image is {}x{}",
                got.0, got.1, expect.0, expect.1
            ),
        ));
    }
    Ok(grey.into_raw().into_iter().map(|v| v != 0).collect())
}

/// The true navigation line of a frame: points (row, col), only the visible ones.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueLine {
    /// Visible (row, col) points, top to bottom.
    pub points: Vec<(f64, f64)>,
    /// The free corridor's centre (`free_cols`, `free_visible`), visible points only; `None` when
    /// the file has no `free_cols` (files written before it).
    pub free: Option<Vec<(f64, f64)>>,
}

impl TrueLine {
    /// A line of the given visible points, without a free line.
    pub fn new(points: Vec<(f64, f64)>) -> TrueLine {
        TrueLine { points, free: None }
    }

    /// The free corridor's centre as a line of its own (its points in `points`), if the file had
    /// one.
    pub fn free_line(&self) -> Option<TrueLine> {
        self.free.clone().map(TrueLine::new)
    }
}

#[derive(serde::Deserialize)]
struct LineFile {
    rows: Vec<f64>,
    cols: Vec<f64>,
    #[serde(default)]
    visible: Option<Vec<bool>>,
    #[serde(default)]
    free_cols: Option<Vec<f64>>,
    #[serde(default)]
    free_visible: Option<Vec<bool>>,
}

/// Reads `STEM.line.json`; invisible points (the simulator extrapolates them) are dropped.
pub fn load_line(path: &Path) -> Result<TrueLine, ToolError> {
    let text = std::fs::read_to_string(path).map_err(|e| ToolError::io(path, e))?;
    parse_line(path, &text)
}

/// Points of a line file: the four rows of I, J, K, L.
pub const LINE_POINTS: usize = 4;

/// [`load_line`] on text already read; `path` only names the file in errors.
pub fn parse_line(path: &Path, text: &str) -> Result<TrueLine, ToolError> {
    let f: LineFile = serde_json::from_str(text)
        .map_err(|e| ToolError::dataset(path, format!("bad line file: {e}")))?;
    if f.rows.len() != f.cols.len() || f.visible.as_ref().is_some_and(|v| v.len() != f.rows.len()) {
        return Err(ToolError::dataset(
            path,
            "rows, cols and visible must have the same length",
        ));
    }
    if f.rows.len() != LINE_POINTS {
        return Err(ToolError::dataset(
            path,
            format!(
                "a line has {LINE_POINTS} points (the rows of I, J, K, L), this one has {}",
                f.rows.len()
            ),
        ));
    }
    if f.rows.iter().chain(&f.cols).any(|v| !v.is_finite()) {
        return Err(ToolError::dataset(path, "non-finite row or column"));
    }
    if f.free_visible.is_some() && f.free_cols.is_none() {
        return Err(ToolError::dataset(path, "free_visible without free_cols"));
    }
    if let Some(fc) = &f.free_cols {
        if fc.len() != f.rows.len()
            || f.free_visible
                .as_ref()
                .is_some_and(|v| v.len() != f.rows.len())
        {
            return Err(ToolError::dataset(
                path,
                format!(
                    "free_cols and free_visible must have one value per row ({}), got {} and {}",
                    f.rows.len(),
                    fc.len(),
                    f.free_visible
                        .as_ref()
                        .map_or_else(|| "none".to_string(), |v| v.len().to_string())
                ),
            ));
        }
        if fc.iter().any(|v| !v.is_finite()) {
            return Err(ToolError::dataset(path, "non-finite free column"));
        }
    }
    let visible = |flags: &Option<Vec<bool>>, cols: &[f64]| -> Vec<(f64, f64)> {
        f.rows
            .iter()
            .zip(cols)
            .enumerate()
            .filter(|(i, _)| {
                flags
                    .as_ref()
                    .is_none_or(|v| v.get(*i).copied().unwrap_or(false))
            })
            .map(|(_, (&r, &c))| (r, c))
            .collect()
    };
    Ok(TrueLine {
        points: visible(&f.visible, &f.cols),
        free: f
            .free_cols
            .as_deref()
            .map(|fc| visible(&f.free_visible, fc)),
    })
}

/// The files of one labelled frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFiles {
    /// The stem, e.g. `0001`.
    pub name: String,
    /// The RGB image.
    pub image: PathBuf,
    /// The mask.
    pub mask: PathBuf,
    /// The true line, if the file exists.
    pub line: Option<PathBuf>,
}

/// One labelled frame in memory.
#[derive(Debug, Clone)]
pub struct Labelled {
    /// Its files.
    pub files: FrameFiles,
    /// The image.
    pub rgb: Rgb,
    /// Plant = true, row-major, `width·height`.
    pub plant: Vec<bool>,
    /// The true line, if known.
    pub line: Option<TrueLine>,
}

/// Which frames of a dataset to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Every frame.
    All,
    /// `split.json`'s "train" list.
    Train,
    /// `split.json`'s "test" list.
    Test,
}

impl std::str::FromStr for Split {
    type Err = ToolError;
    fn from_str(s: &str) -> Result<Self, ToolError> {
        match s {
            "all" => Ok(Split::All),
            "train" => Ok(Split::Train),
            "test" => Ok(Split::Test),
            _ => Err(ToolError::Option(format!(
                "--split must be all, train or test, got {s:?}"
            ))),
        }
    }
}

const IMAGE_EXTS: [&str; 3] = ["png", "jpg", "jpeg"];

/// Lists the labelled frames of `dir`, sorted by name. Errors: unreadable folder, no frames, an
/// all-digit image without a mask, a mask without an image.
pub fn list_dataset(dir: &Path) -> Result<Vec<FrameFiles>, ToolError> {
    let entries = std::fs::read_dir(dir).map_err(|e| ToolError::io(dir, e))?;
    let mut images: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut masks: BTreeMap<String, PathBuf> = BTreeMap::new();
    for entry in entries {
        let entry = entry.map_err(|e| ToolError::io(dir, e))?;
        let path = entry.path();
        if !path.is_file() {
            continue;
        }
        let Some(file) = path.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if let Some(stem) = file.strip_suffix(".mask.png") {
            masks.insert(stem.to_string(), path.clone());
            continue;
        }
        let Some((stem, ext)) = file.rsplit_once('.') else {
            continue;
        };
        if IMAGE_EXTS.contains(&ext.to_ascii_lowercase().as_str())
            && !stem.contains('.')
            && let Some(prev) = images.insert(stem.to_string(), path.clone())
        {
            return Err(ToolError::dataset(
                &path,
                format!("two images for frame {stem}: also {}", prev.display()),
            ));
        }
    }
    for (stem, mask) in &masks {
        if !images.contains_key(stem) {
            return Err(ToolError::dataset(mask, "mask without an image"));
        }
    }
    let mut out = Vec::new();
    for (stem, image) in images {
        let digits = !stem.is_empty() && stem.bytes().all(|b| b.is_ascii_digit());
        let Some(mask) = masks.get(&stem) else {
            if digits {
                return Err(ToolError::dataset(
                    &image,
                    format!("missing mask {stem}.mask.png"),
                ));
            }
            continue;
        };
        let line = dir.join(format!("{stem}.line.json"));
        out.push(FrameFiles {
            name: stem,
            image,
            mask: mask.clone(),
            line: line.is_file().then_some(line),
        });
    }
    if out.is_empty() {
        return Err(ToolError::dataset(
            dir,
            "no labelled frames (expected NNNN.png or NNNN.jpg with NNNN.mask.png)",
        ));
    }
    Ok(out)
}

#[derive(serde::Deserialize)]
struct SplitFile {
    train: Vec<String>,
    test: Vec<String>,
}

/// (train, test) frame stems of `split.json`.
pub type SplitLists = (Vec<String>, Vec<String>);

/// Reads `dir/split.json` if it exists: (train, test) stems.
pub fn load_split(dir: &Path) -> Result<Option<SplitLists>, ToolError> {
    let path = dir.join("split.json");
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| ToolError::io(&path, e))?;
    parse_split(&path, &text).map(Some)
}

/// The (train, test) lists of a split file's text; `path` only names the file in errors.
pub fn parse_split(path: &Path, text: &str) -> Result<SplitLists, ToolError> {
    let s: SplitFile = serde_json::from_str(text)
        .map_err(|e| ToolError::dataset(path, format!("bad split file: {e}")))?;
    Ok((s.train, s.test))
}

/// The frames of `split` (All needs no split file; Train/Test do, and every name they list must
/// exist).
pub fn select(dir: &Path, split: Split) -> Result<Vec<FrameFiles>, ToolError> {
    let all = list_dataset(dir)?;
    let names = match (split, load_split(dir)?) {
        (Split::All, _) => return Ok(all),
        (_, None) => {
            return Err(ToolError::dataset(
                dir,
                "--split train/test needs split.json in the dataset folder",
            ));
        }
        (Split::Train, Some((train, _))) => train,
        (Split::Test, Some((_, test))) => test,
    };
    let mut out = Vec::with_capacity(names.len());
    for n in &names {
        match all.iter().find(|f| &f.name == n) {
            Some(f) => out.push(f.clone()),
            None => {
                return Err(ToolError::dataset(
                    &dir.join("split.json"),
                    format!("lists frame {n}, which has no image and mask"),
                ));
            }
        }
    }
    if out.is_empty() {
        return Err(ToolError::dataset(
            &dir.join("split.json"),
            "the selected split is empty",
        ));
    }
    Ok(out)
}

/// Loads one frame's image, mask and line, checking that they agree.
pub fn load_frame(files: &FrameFiles) -> Result<Labelled, ToolError> {
    let l = load_unchecked(files)?;
    check_line_rows(&l)?;
    Ok(l)
}

/// [`load_frame`] without the check that the line's rows are inside the image ([`load_frames`]
/// first reports an image of the wrong size, the likelier cause).
fn load_unchecked(files: &FrameFiles) -> Result<Labelled, ToolError> {
    let rgb = load_rgb(&files.image)?;
    let plant = load_mask(&files.mask, (rgb.width, rgb.height))?;
    let line = files.line.as_deref().map(load_line).transpose()?;
    Ok(Labelled {
        files: files.clone(),
        rgb,
        plant,
        line,
    })
}

/// A visible line point (of either line) must lie on a row of the image.
fn check_line_rows(l: &Labelled) -> Result<(), ToolError> {
    if let (Some(line), Some(path)) = (&l.line, &l.files.line)
        && let Some(&(row, _)) = line
            .points
            .iter()
            .chain(line.free.iter().flatten())
            .find(|(r, _)| !(0.0..l.rgb.height as f64).contains(r))
    {
        return Err(ToolError::dataset(
            path,
            format!("row {row} is outside the {}-row image", l.rgb.height),
        ));
    }
    Ok(())
}

/// Loads frames, requiring every one to have the size of the first (the net and the metrics are
/// per geometry).
pub fn load_frames(files: &[FrameFiles]) -> Result<Vec<Labelled>, ToolError> {
    let mut out: Vec<Labelled> = Vec::with_capacity(files.len());
    for f in files {
        let l = load_unchecked(f)?;
        if let Some(first) = out.first()
            && (first.rgb.width, first.rgb.height) != (l.rgb.width, l.rgb.height)
        {
            return Err(ToolError::dataset(
                &f.image,
                format!(
                    "image is {}x{} but {} is {}x{}",
                    l.rgb.width,
                    l.rgb.height,
                    first.files.image.display(),
                    first.rgb.width,
                    first.rgb.height
                ),
            ));
        }
        check_line_rows(&l)?;
        out.push(l);
    }
    Ok(out)
}
