//! 4-connected component labelling with areas, in bounded memory.
//!
//! Run-based, two passes, no per-pixel label table. Pass 1
//! ([`Labeler::label`]) walks the runs of set pixels row by row, gives a run
//! the label of the runs it touches in the row above (uniting them in a
//! union-find over provisional labels) or a fresh provisional label, and sums
//! areas at the roots; afterwards the labels are flattened to dense region
//! numbers. Pass 2 ([`Labeler::keep_min_area`]) walks the same runs in the
//! same order, so it re-derives every run's region from the row above or from
//! the next fresh provisional label, and writes the runs it keeps. Only the
//! region numbers of two rows of runs are stored between rows.
//!
//! Memory: [`Labeler`] is 10,264 bytes on every target: one 8 KiB table of
//! `u32` entries packing a 12-bit link (union-find parent, later the region
//! number) with a 20-bit area, 2 × 512 `u16` run labels and a few scalars.

use crate::{Error, Geometry, MAX_PIXELS, MAX_WIDTH, Mask};

/// Capacity for provisional labels: runs with no set pixel directly above
/// them. A mask that needs more gives [`Error::TooManyRegions`].
pub const MAX_LABELS: usize = 2048;

/// Most runs one row can hold (alternating pixels in the widest row).
const MAX_RUNS: usize = MAX_WIDTH.div_ceil(2);

/// Runs of set pixels in one row, left to right, as `[start, end)` columns.
/// Relies on the mask invariant that padding bits are zero.
#[derive(Debug, Clone)]
pub(crate) struct Runs<'a> {
    words: &'a [u64],
    index: usize,
    /// Unvisited bits of `words[index]` (visited ones cleared).
    bits: u64,
}

impl<'a> Runs<'a> {
    pub(crate) fn new(words: &'a [u64]) -> Self {
        Runs {
            words,
            index: 0,
            bits: words.first().copied().unwrap_or(0),
        }
    }
}

impl Iterator for Runs<'_> {
    type Item = (u32, u32);

    #[inline]
    fn next(&mut self) -> Option<(u32, u32)> {
        while self.bits == 0 {
            self.index += 1;
            self.bits = *self.words.get(self.index)?;
        }
        let tz = self.bits.trailing_zeros();
        let start = self.index as u32 * 64 + tz;
        // First clear bit at or above the start, in this word…
        let zeros = !self.bits & (u64::MAX << tz);
        if zeros != 0 {
            let e = zeros.trailing_zeros(); // < 64
            self.bits &= u64::MAX << e;
            return Some((start, self.index as u32 * 64 + e));
        }
        // …or in a later one (the run reaches this word's end).
        loop {
            self.index += 1;
            match self.words.get(self.index) {
                None => {
                    self.bits = 0;
                    return Some((start, self.index as u32 * 64));
                }
                Some(&u64::MAX) => {}
                Some(&w) => {
                    let e = (!w).trailing_zeros(); // < 64
                    self.bits = w & (u64::MAX << e);
                    return Some((start, self.index as u32 * 64 + e));
                }
            }
        }
    }
}

/// Sets columns `[s, e)` of a row.
#[inline]
pub(crate) fn fill_run(row: &mut [u64], s: u32, e: u32) {
    if e <= s {
        return;
    }
    let (s, e) = (s as usize, e as usize);
    let (first, last) = (s / 64, (e - 1) / 64);
    let head = u64::MAX << (s % 64);
    let tail = u64::MAX >> (63 - (e - 1) % 64);
    if first == last {
        if let Some(w) = row.get_mut(first) {
            *w |= head & tail;
        }
        return;
    }
    if let Some(w) = row.get_mut(first) {
        *w |= head;
    }
    if let Some(mid) = row.get_mut(first + 1..last) {
        mid.fill(u64::MAX);
    }
    if let Some(w) = row.get_mut(last) {
        *w |= tail;
    }
}

/// Table entries: a link in the high bits, an area in the low ones. During
/// pass 1 the link of label `i` is its union-find parent and the area field
/// of a root is its region's area so far; after flattening, entry `i` holds
/// the region number of label `i` *and*, independently, the area of region
/// `i` (regions never outnumber labels, so both fit one table).
const AREA_BITS: u32 = 20;
const AREA_MASK: u32 = (1 << AREA_BITS) - 1;
const _: () = assert!(MAX_LABELS <= 1 << (32 - AREA_BITS) && MAX_PIXELS <= AREA_MASK as usize);

type Table = [u32; MAX_LABELS];

#[inline]
fn link(t: &Table, i: u16) -> u16 {
    t.get(usize::from(i))
        .map_or(i, |&e| (e >> AREA_BITS) as u16)
}

#[inline]
fn set_link(t: &mut Table, i: u16, to: u16) {
    if let Some(e) = t.get_mut(usize::from(i)) {
        *e = (u32::from(to) << AREA_BITS) | (*e & AREA_MASK);
    }
}

#[inline]
fn area_of(t: &Table, i: usize) -> u32 {
    t.get(i).map_or(0, |&e| e & AREA_MASK)
}

/// Adds to the area field; areas are bounded by the pixel count (< 2^20),
/// the clamp only keeps a corrupted call from spilling into the link.
#[inline]
fn add_area(t: &mut Table, i: u16, n: u32) {
    if let Some(e) = t.get_mut(usize::from(i)) {
        let a = ((*e & AREA_MASK) + n.min(AREA_MASK)).min(AREA_MASK);
        *e = (*e & !AREA_MASK) | a;
    }
}

/// Root of `x` with path halving. Parents always point to smaller labels,
/// so the walk ends.
#[inline]
fn find(t: &mut Table, mut x: u16) -> u16 {
    loop {
        let p = link(t, x);
        if p >= x {
            return x;
        }
        let gp = link(t, p);
        set_link(t, x, gp);
        x = gp;
    }
}

/// Unites the set of root `a` with that of `b`; the smaller label becomes
/// the root (which keeps `link(i) ≤ i`, needed by the flattening) and
/// takes the area.
#[inline]
fn union(t: &mut Table, a: u16, b: u16) -> u16 {
    let b = find(t, b);
    if a == b {
        return a;
    }
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    set_link(t, hi, lo);
    add_area(t, lo, area_of(t, usize::from(hi)));
    lo
}

/// A cheap fingerprint of a mask (four independent multiply-xor lanes), so
/// the filter pass can refuse a mask other than the one labelled.
fn fingerprint(mask: &Mask) -> u64 {
    const K: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut lanes = [K, K ^ 1, K ^ 2, K ^ 3];
    let mut chunks = mask.words().chunks_exact(4);
    for c in &mut chunks {
        for (l, &w) in lanes.iter_mut().zip(c) {
            *l = (*l ^ w).wrapping_mul(K).rotate_left(29);
        }
    }
    for (l, &w) in lanes.iter_mut().zip(chunks.remainder()) {
        *l = (*l ^ w).wrapping_mul(K).rotate_left(29);
    }
    let geometry = (mask.width() as u64) << 32 | mask.height() as u64;
    lanes.iter().fold(geometry, |acc, &l| {
        (acc ^ l).wrapping_mul(K).rotate_left(31)
    })
}

/// Labels of the previous row's runs (read) and the current row's (written).
fn row_pair(rows: &mut [[u16; MAX_RUNS]; 2], y: usize) -> (&[u16; MAX_RUNS], &mut [u16; MAX_RUNS]) {
    let [a, b] = rows;
    if y.is_multiple_of(2) { (b, a) } else { (a, b) }
}

/// Connected-component labeller with fixed tables only, so a firmware can
/// keep it in a `static` (10,264 bytes; see the module docs).
///
/// Regions are numbered in raster order of their first pixel (topmost row,
/// then leftmost column); [`Labeler::areas`] follows that order.
pub struct Labeler {
    /// Links and areas (see [`AREA_BITS`]).
    table: Table,
    /// Per-run labels of the previous and the current row.
    rows: [[u16; MAX_RUNS]; 2],
    fingerprint: u64,
    /// Geometry of the mask last labelled; `None` if none or it failed.
    geometry: Option<Geometry>,
    provisional: u32,
    regions: u32,
}

impl core::fmt::Debug for Labeler {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Labeler")
            .field("geometry", &self.geometry)
            .field("provisional", &self.provisional)
            .field("regions", &self.regions)
            .finish_non_exhaustive()
    }
}

impl Default for Labeler {
    fn default() -> Self {
        Labeler::new()
    }
}

impl Labeler {
    /// An empty labeller; `const` so it can initialise a `static`.
    pub const fn new() -> Self {
        Labeler {
            table: [0; MAX_LABELS],
            rows: [[0; MAX_RUNS]; 2],
            fingerprint: 0,
            geometry: None,
            provisional: 0,
            regions: 0,
        }
    }

    /// Labels the 4-connected regions of set pixels in `mask` and returns
    /// their number. On error the labeller holds no labelling.
    pub fn label(&mut self, mask: &Mask) -> Result<usize, Error> {
        self.geometry = None;
        self.provisional = 0;
        self.regions = 0;
        let Labeler { table, rows, .. } = self;
        let mut count = 0usize;
        for y in 0..mask.height() {
            let (prev_lab, cur_lab) = row_pair(rows, y);
            let mut prev = Runs::new(if y > 0 { mask.row(y - 1) } else { &[] });
            let mut p = prev.next();
            let mut pj = 0usize;
            for (cj, (s, e)) in Runs::new(mask.row(y)).enumerate() {
                let mut lab: Option<u16> = None;
                while let Some((ps, pe)) = p {
                    if pe <= s {
                        p = prev.next();
                        pj += 1;
                        continue;
                    }
                    if ps >= e {
                        break;
                    }
                    let l = prev_lab.get(pj).copied().unwrap_or(0);
                    lab = Some(match lab {
                        None => find(table, l),
                        Some(a) => union(table, a, l),
                    });
                    if pe > e {
                        break; // may touch the next run too
                    }
                    p = prev.next();
                    pj += 1;
                }
                let root = match lab {
                    Some(r) => r,
                    None => {
                        if count >= MAX_LABELS {
                            return Err(Error::TooManyRegions {
                                capacity: MAX_LABELS,
                            });
                        }
                        let r = count as u16;
                        if let Some(entry) = table.get_mut(count) {
                            *entry = u32::from(r) << AREA_BITS; // own root, area 0
                        }
                        count += 1;
                        r
                    }
                };
                add_area(table, root, e - s);
                if let Some(slot) = cur_lab.get_mut(cj) {
                    *slot = root;
                }
            }
        }
        // Flatten: link(i) ≤ i, so one ascending pass turns every label's
        // link into its dense region number (labels below i are done) and
        // moves each root's area to its region's entry (regions ≤ labels, so
        // that entry is at or below i: done with too).
        let mut regions = 0u16;
        for i in 0..count as u16 {
            let p = link(table, i);
            let region = if p < i {
                link(table, p)
            } else {
                let a = area_of(table, usize::from(i));
                if let Some(e) = table.get_mut(usize::from(regions)) {
                    *e = (*e & !AREA_MASK) | a;
                }
                regions += 1;
                regions - 1
            };
            set_link(table, i, region);
        }
        self.fingerprint = fingerprint(mask);
        self.geometry = Some(mask.geometry());
        self.provisional = count as u32;
        self.regions = u32::from(regions);
        Ok(usize::from(regions))
    }

    /// Number of regions found by the last successful [`Labeler::label`].
    pub fn region_count(&self) -> usize {
        self.regions as usize
    }

    /// Provisional labels the last labelling used (≤ [`MAX_LABELS`]).
    pub fn provisional_count(&self) -> usize {
        self.provisional as usize
    }

    /// Areas of the regions, in raster order of each region's first pixel.
    pub fn areas(&self) -> impl Iterator<Item = u32> + '_ {
        self.table
            .get(..self.region_count())
            .unwrap_or(&[])
            .iter()
            .map(|&e| e & AREA_MASK)
    }

    /// The `k`-th largest area (`k = 1` is the largest; equal areas count
    /// separately, so areas 9, 9, 4 give 9 for `k = 2`). `None` for `k = 0`
    /// or fewer than `k` regions. Binary search on the value: no sorting,
    /// no scratch memory.
    pub fn kth_largest_area(&self, k: usize) -> Option<u32> {
        if k == 0 || k > self.region_count() {
            return None;
        }
        let at_least = |v: u32| self.areas().filter(|&a| a >= v).count();
        // Invariant: at_least(lo) ≥ k (every area is ≥ 1), answer ≤ hi.
        let (mut lo, mut hi) = (1u32, self.areas().max()?);
        while lo < hi {
            let mid = lo + (hi - lo).div_ceil(2);
            if at_least(mid) >= k {
                lo = mid;
            } else {
                hi = mid - 1;
            }
        }
        Some(lo)
    }

    /// Writes into `out` the regions of `mask` (as last labelled) whose area
    /// ≥ `min_area`; `out` takes `mask`'s geometry.
    ///
    /// Errors: nothing labelled (or the labelling failed), `mask` of another
    /// geometry ([`Error::GeometryMismatch`]) or with other content than the
    /// mask labelled ([`Error::BadConfig`], by fingerprint).
    pub fn keep_min_area(
        &mut self,
        mask: &Mask,
        min_area: u32,
        out: &mut Mask,
    ) -> Result<(), Error> {
        let geometry = self
            .geometry
            .ok_or(Error::BadConfig("keep_min_area before a successful label"))?;
        if mask.geometry() != geometry {
            return Err(Error::GeometryMismatch);
        }
        if fingerprint(mask) != self.fingerprint {
            return Err(Error::BadConfig(
                "keep_min_area on a mask other than the one labelled",
            ));
        }
        // Shortcuts: everything or nothing survives. (Reset first so no word
        // of an earlier, larger geometry lingers past the copied ones.)
        out.reset(geometry);
        if self.areas().all(|a| a >= min_area) {
            out.copy_from(mask);
            return Ok(());
        }
        if self.areas().all(|a| a < min_area) {
            return Ok(());
        }
        let provisional = self.provisional as usize;
        let Labeler { table, rows, .. } = self;
        let mut next = 0usize; // the next fresh provisional label, as in pass 1
        for y in 0..mask.height() {
            let (prev_reg, cur_reg) = row_pair(rows, y);
            let mut prev = Runs::new(if y > 0 { mask.row(y - 1) } else { &[] });
            let mut p = prev.next();
            let mut pj = 0usize;
            let dst = out.row_mut(y);
            for (cj, (s, e)) in Runs::new(mask.row(y)).enumerate() {
                let mut reg: Option<u16> = None;
                while let Some((ps, pe)) = p {
                    if pe <= s {
                        p = prev.next();
                        pj += 1;
                        continue;
                    }
                    if ps >= e {
                        break;
                    }
                    // Every run touched is in the same region: the first will do.
                    if reg.is_none() {
                        reg = prev_reg.get(pj).copied();
                    }
                    if pe > e {
                        break;
                    }
                    p = prev.next();
                    pj += 1;
                }
                let r = match reg {
                    Some(r) => r,
                    None => {
                        // Fresh in pass 1 too: its provisional label is `next`.
                        if next >= provisional {
                            return Err(Error::BadConfig(
                                "keep_min_area on a mask other than the one labelled",
                            ));
                        }
                        next += 1;
                        link(table, (next - 1) as u16)
                    }
                };
                if area_of(table, usize::from(r)) >= min_area {
                    fill_run(dst, s, e);
                }
                if let Some(slot) = cur_reg.get_mut(cj) {
                    *slot = r;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod reference {
    //! Flood fill on a `Vec<Vec<bool>>`: the obvious definition.
    extern crate std;
    use crate::Mask;
    use std::vec;
    use std::vec::Vec;

    /// Region index per pixel (`usize::MAX` for clear pixels) and the areas,
    /// regions numbered in raster order of their first pixel.
    pub(crate) fn flood(m: &Mask) -> (Vec<Vec<usize>>, Vec<u32>) {
        let (w, h) = (m.width(), m.height());
        let px: Vec<Vec<bool>> = (0..h)
            .map(|y| (0..w).map(|x| m.get(x, y)).collect())
            .collect();
        let mut lab = vec![vec![usize::MAX; w]; h];
        let mut areas = Vec::new();
        for y0 in 0..h {
            for x0 in 0..w {
                if !px[y0][x0] || lab[y0][x0] != usize::MAX {
                    continue;
                }
                let id = areas.len();
                let mut stack = vec![(x0, y0)];
                lab[y0][x0] = id;
                let mut area = 0;
                while let Some((x, y)) = stack.pop() {
                    area += 1;
                    let mut nb = Vec::new();
                    if x > 0 {
                        nb.push((x - 1, y));
                    }
                    if x + 1 < w {
                        nb.push((x + 1, y));
                    }
                    if y > 0 {
                        nb.push((x, y - 1));
                    }
                    if y + 1 < h {
                        nb.push((x, y + 1));
                    }
                    for (nx, ny) in nb {
                        if px[ny][nx] && lab[ny][nx] == usize::MAX {
                            lab[ny][nx] = id;
                            stack.push((nx, ny));
                        }
                    }
                }
                areas.push(area);
            }
        }
        (lab, areas)
    }

    /// The pixels of regions with area ≥ `min_area`.
    pub(crate) fn keep_min_area(m: &Mask, min_area: u32) -> Mask {
        let (lab, areas) = flood(m);
        let mut out = Mask::new(m.geometry());
        for (y, row) in lab.iter().enumerate() {
            for (x, &l) in row.iter().enumerate() {
                if l != usize::MAX && areas[l] >= min_area {
                    out.set(x, y, true);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::morph::tests::{ascii, masks, pic};
    use proptest::prelude::*;
    use std::vec::Vec;

    fn labelled(m: &Mask) -> (Labeler, usize) {
        let mut l = Labeler::new();
        let n = l.label(m).unwrap();
        (l, n)
    }

    #[test]
    fn labeler_is_small_and_const() {
        assert_eq!(core::mem::size_of::<Labeler>(), 10_264);
        static _IN_A_STATIC: Labeler = Labeler::new();
    }

    #[test]
    fn runs_cross_word_boundaries() {
        let mut m = Mask::new(Geometry::new(200, 4).unwrap());
        for x in (60..130).chain(190..200).chain([0, 2, 63, 64, 128]) {
            m.set(x, 0, true);
        }
        let runs: Vec<_> = Runs::new(m.row(0)).collect();
        assert_eq!(runs, [(0, 1), (2, 3), (60, 130), (190, 200)]);
        let mut full = Mask::new(Geometry::new(128, 4).unwrap());
        full.fill(true);
        assert_eq!(Runs::new(full.row(1)).collect::<Vec<_>>(), [(0, 128)]);
        assert_eq!(Runs::new(&[]).count(), 0);
        let mut row = [0u64; 4];
        fill_run(&mut row, 60, 130);
        fill_run(&mut row, 3, 4);
        fill_run(&mut row, 200, 256);
        assert_eq!(row, [(0xF << 60) | 8, u64::MAX, 3, u64::MAX << 8]);
    }

    #[test]
    fn fixture_four_connectivity_and_merging() {
        let m = Mask::from_ascii(
            "
            #.#.....##
            #.#..#..#.
            ###.#.#.#.
            ....#.#...
            .#...#..##
            ",
        )
        .unwrap();
        let (l, n) = labelled(&m);
        // The U (its arms merge in row 2), the hook at the right, the
        // diamond's pixels touching only diagonally stay apart (a single and
        // two vertical pairs, the bottom single), the lone pixel, the pair.
        assert_eq!(n, 8);
        assert_eq!(l.areas().collect::<Vec<_>>(), [7, 4, 1, 2, 2, 1, 1, 2]);
        assert_eq!(l.kth_largest_area(1), Some(7));
        assert_eq!(l.kth_largest_area(2), Some(4));
        assert_eq!(l.kth_largest_area(3), Some(2));
        assert_eq!(l.kth_largest_area(5), Some(2));
        assert_eq!(l.kth_largest_area(6), Some(1));
        assert_eq!(l.kth_largest_area(8), Some(1));
        assert_eq!(l.kth_largest_area(9), None);
        assert_eq!(l.kth_largest_area(0), None);
        let mut l = l;
        let mut out = Mask::default();
        l.keep_min_area(&m, 2, &mut out).unwrap();
        assert_eq!(
            ascii(&out),
            pic("
                #.#.....##
                #.#.....#.
                ###.#.#.#.
                ....#.#...
                ........##
            ")
        );
    }

    #[test]
    fn comb_uses_many_provisional_labels_for_one_region() {
        let m = Mask::from_ascii(
            "
            #.#.#.#.#.#.#.#.
            #.#.#.#.#.#.#.#.
            ################
            ................
            ",
        )
        .unwrap();
        let (l, n) = labelled(&m);
        assert_eq!(n, 1);
        assert_eq!(l.provisional_count(), 8);
        assert_eq!(l.areas().collect::<Vec<_>>(), [32]);
    }

    #[test]
    fn checkerboard_is_too_many_regions() {
        let mut m = Mask::default();
        for y in 0..208 {
            for x in 0..416 {
                m.set(x, y, (x + y) % 2 == 0);
            }
        }
        let mut l = Labeler::new();
        assert_eq!(
            l.label(&m),
            Err(Error::TooManyRegions {
                capacity: MAX_LABELS
            })
        );
        assert_eq!(l.region_count(), 0);
        assert_eq!(l.areas().count(), 0);
        let mut out = Mask::default();
        assert!(matches!(
            l.keep_min_area(&m, 1, &mut out),
            Err(Error::BadConfig(_))
        ));
    }

    #[test]
    fn capacity_boundary_is_exact() {
        let dots = |n: usize| {
            let mut m = Mask::default();
            for i in 0..n {
                m.set((i % 208) * 2, (i / 208) * 2, true);
            }
            m
        };
        let mut l = Labeler::new();
        assert_eq!(l.label(&dots(MAX_LABELS)), Ok(MAX_LABELS));
        assert!(l.areas().all(|a| a == 1));
        let mut out = Mask::default();
        let m = dots(MAX_LABELS);
        l.keep_min_area(&m, 1, &mut out).unwrap();
        assert_eq!(out, m);
        assert_eq!(
            l.label(&dots(MAX_LABELS + 1)),
            Err(Error::TooManyRegions {
                capacity: MAX_LABELS
            })
        );
    }

    #[test]
    fn filter_refuses_other_masks() {
        let m = Mask::from_ascii("##......\n........\n......##\n......##").unwrap();
        let mut l = Labeler::new();
        let mut out = Mask::default();
        assert!(matches!(
            l.keep_min_area(&m, 1, &mut out),
            Err(Error::BadConfig(_))
        ));
        l.label(&m).unwrap();
        let other = Mask::from_ascii("##......\n........\n.......#\n......##").unwrap();
        assert!(matches!(
            l.keep_min_area(&other, 3, &mut out),
            Err(Error::BadConfig(_))
        ));
        let wide = Mask::new(Geometry::new(9, 4).unwrap());
        assert_eq!(
            l.keep_min_area(&wide, 3, &mut out),
            Err(Error::GeometryMismatch)
        );
        l.keep_min_area(&m, 3, &mut out).unwrap();
        assert_eq!(out.count_ones(), 4);
        assert!(out.get(7, 3) && !out.get(0, 0));
        l.keep_min_area(&m, 5, &mut out).unwrap();
        assert_eq!((out.count_ones(), out.geometry()), (0, m.geometry()));
    }

    #[test]
    fn outputs_carry_no_stale_words() {
        // `out` held a full default frame; the small result must equal a
        // fresh mask word for word, including the capacity past its rows.
        let m = Mask::from_ascii("##......\n........\n......##\n......##").unwrap();
        let mut l = Labeler::new();
        l.label(&m).unwrap();
        for min_area in [0, 3, 9] {
            let mut out = Mask::default();
            out.fill(true);
            l.keep_min_area(&m, min_area, &mut out).unwrap();
            assert_eq!(out, reference::keep_min_area(&m, min_area), "{min_area}");
        }
    }

    #[test]
    fn empty_and_full_masks() {
        let mut m = Mask::new(Geometry::new(100, 9).unwrap());
        let (l, n) = labelled(&m);
        assert_eq!((n, l.kth_largest_area(1)), (0, None));
        m.fill(true);
        let (l, n) = labelled(&m);
        assert_eq!(n, 1);
        assert_eq!(l.kth_largest_area(1), Some(900));
        // The largest possible area fits the table's 20-bit field.
        let mut full = Mask::default();
        full.fill(true);
        let (l, _) = labelled(&full);
        assert_eq!(l.areas().collect::<Vec<_>>(), [86_528]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        #[test]
        fn label_matches_flood_fill(m in masks(260, 40), k in 1usize..6, frac in 0u32..=100) {
            let (mut l, n) = labelled(&m);
            let (_, areas) = reference::flood(&m);
            prop_assert_eq!(n, areas.len());
            prop_assert_eq!(l.areas().collect::<Vec<_>>(), areas.clone());
            let mut sorted = areas.clone();
            sorted.sort_unstable_by(|a, b| b.cmp(a));
            prop_assert_eq!(l.kth_largest_area(k), sorted.get(k - 1).copied());
            // Thresholds at, between and around real areas.
            let max = sorted.first().copied().unwrap_or(0);
            for min_area in [max * frac / 100, sorted.get(k - 1).copied().unwrap_or(1), 0, max + 1] {
                let mut out = Mask::default();
                l.keep_min_area(&m, min_area, &mut out).unwrap();
                let want = reference::keep_min_area(&m, min_area);
                prop_assert_eq!(ascii(&out), ascii(&want));
                prop_assert_eq!(&out, &want);
            }
        }
    }
}
