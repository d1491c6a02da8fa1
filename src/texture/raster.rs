//! Raster textures: texel grids and the tree built from them.
//!
//! Pure numeric code; reading files is in [`crate::texture::load`].
//!
//! A [`Texels`] grid is `width x height` texels, row 0 first (the first row of
//! the file, `t in [0, 1/H)`), each pixel `channels` linear premultiplied
//! values. [`build_tree`] turns it into a [`Tree`] whose full-depth cells are
//! the texels; every square whose texels are all equal collapses into one
//! uniform leaf.

use crate::error::{Error, Result};
use crate::texture::Texture;
use crate::texture::colour::{ColourSpace, to_linear_premultiplied};
use crate::texture::dense::Dense;
use crate::texture::prefix_tables::DEFAULT_PREFIX_BYTES;
use crate::texture::tree::{CellRect, MAX_GRID_SIDE, Node, NodeArray, Source, Tree, record_size};

/// A texel grid in linear light with premultiplied alpha.
#[derive(Clone, Debug, PartialEq)]
pub struct Texels {
    width: u32,
    height: u32,
    channels: u8,
    data: Vec<f32>,
}

/// Progress of a long build: a fraction in `[0, 1]`; return `false` to cancel.
pub type Progress<'a> = &'a mut dyn FnMut(f64) -> bool;

fn check_shape(width: u32, height: u32, channels: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::InvalidTexels(format!(
            "empty image {width} x {height}"
        )));
    }
    if width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
        return Err(Error::InvalidTexels(format!(
            "image {width} x {height} larger than {MAX_GRID_SIDE} on a side"
        )));
    }
    if !(1..=4).contains(&channels) {
        return Err(Error::InvalidTexels(format!(
            "{channels} channels (1 to 4 supported)"
        )));
    }
    Ok(())
}

impl Texels {
    /// Texels from rows of samples of any scalar type, converted by `scale` to
    /// `[0, 1]` (or to linear values for float data), straight alpha in.
    ///
    /// `row_stride` is in samples between the starts of consecutive rows and
    /// must be at least `width * channels`; `data` must hold every row.
    fn from_samples<T: Copy>(
        data: &[T],
        width: u32,
        height: u32,
        channels: u32,
        row_stride: usize,
        space: ColourSpace,
        scale: impl Fn(T) -> f32,
    ) -> Result<Self> {
        check_shape(width, height, channels)?;
        let row_len = width as usize * channels as usize;
        if row_stride < row_len {
            return Err(Error::InvalidTexels(format!(
                "row stride {row_stride} samples is less than a row ({row_len} samples)"
            )));
        }
        let needed = row_stride
            .checked_mul(height as usize - 1)
            .and_then(|v| v.checked_add(row_len))
            .ok_or_else(|| Error::InvalidTexels("image size overflows".into()))?;
        if data.len() < needed {
            return Err(Error::InvalidTexels(format!(
                "{} samples given, {needed} needed for {width} x {height} x {channels} with stride {row_stride}",
                data.len()
            )));
        }
        let c = channels as usize;
        let mut out = Vec::with_capacity(row_len * height as usize);
        for y in 0..height as usize {
            let row = &data[y * row_stride..y * row_stride + row_len];
            for px in row.chunks_exact(c) {
                let mut v = [0.0f32; 4];
                for (d, s) in v.iter_mut().zip(px) {
                    *d = scale(*s);
                }
                if v[..c].iter().any(|x| !x.is_finite()) {
                    return Err(Error::InvalidTexels(format!("non-finite texel in row {y}")));
                }
                to_linear_premultiplied(&mut v[..c], space);
                out.extend_from_slice(&v[..c]);
            }
        }
        Ok(Texels {
            width,
            height,
            channels: channels as u8,
            data: out,
        })
    }

    /// 8-bit samples (`code / 255`), decoded from `space`.
    pub fn from_u8(
        data: &[u8],
        width: u32,
        height: u32,
        channels: u32,
        row_stride: usize,
        space: ColourSpace,
    ) -> Result<Self> {
        Self::from_samples(data, width, height, channels, row_stride, space, |v| {
            f32::from(v) / 255.0
        })
    }

    /// 16-bit samples (`code / 65535`), decoded from `space`.
    pub fn from_u16(
        data: &[u16],
        width: u32,
        height: u32,
        channels: u32,
        row_stride: usize,
        space: ColourSpace,
    ) -> Result<Self> {
        Self::from_samples(data, width, height, channels, row_stride, space, |v| {
            f32::from(v) / 65535.0
        })
    }

    /// Linear float samples, straight alpha. Non-finite values are an error.
    pub fn from_f32(
        data: &[f32],
        width: u32,
        height: u32,
        channels: u32,
        row_stride: usize,
    ) -> Result<Self> {
        Self::from_samples(
            data,
            width,
            height,
            channels,
            row_stride,
            ColourSpace::Linear,
            |v| v,
        )
    }

    /// Build directly from linear premultiplied values, `width * height * channels`.
    pub fn from_linear_premultiplied(
        data: Vec<f32>,
        width: u32,
        height: u32,
        channels: u32,
    ) -> Result<Self> {
        check_shape(width, height, channels)?;
        if data.len() != width as usize * height as usize * channels as usize {
            return Err(Error::InvalidTexels(
                "data length does not match the size".into(),
            ));
        }
        if data.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidTexels("non-finite texel".into()));
        }
        Ok(Texels {
            width,
            height,
            channels: channels as u8,
            data,
        })
    }

    #[inline]
    pub fn width(&self) -> u32 {
        self.width
    }

    #[inline]
    pub fn height(&self) -> u32 {
        self.height
    }

    #[inline]
    pub fn channels(&self) -> u8 {
        self.channels
    }

    /// Texel `(x, y)` (column, row), unused channels 0.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> [f32; 4] {
        let c = self.channels as usize;
        let i = (y as usize * self.width as usize + x as usize) * c;
        let mut v = [0.0; 4];
        v[..c].copy_from_slice(&self.data[i..i + c]);
        v
    }

    /// Bytes of texel storage (what the raw image costs in memory as floats).
    pub fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<f32>()
    }
}

/// Build the texture of a texel grid: its tree ([`build_tree`]) with prefix
/// tables ([`crate::texture::prefix_tables`]) for the levels that fit
/// [`DEFAULT_PREFIX_BYTES`] (resize or drop them with
/// [`Texture::with_prefix_tables`]).
pub fn build_texture(texels: &Texels, progress: Option<Progress<'_>>) -> Result<Texture> {
    Ok(Texture::new(build_tree(texels, progress)?).with_prefix_tables(DEFAULT_PREFIX_BYTES))
}

/// Build the classification-square tree of a texel grid (no tables: see
/// [`build_texture`]), in whichever layout holds it in fewer bytes: the
/// dense one ([`crate::texture::dense`]) for detailed textures, node
/// records where uniform squares are many (a checker's few hundred nodes).
/// Both layouts hold the same squares and bit-identical means. Grids too
/// large for the dense layout's 32-bit indices use records.
///
/// Time is linear in the texel count; memory is the dense layout (about
/// 4/3 of the texels) plus, when records win, their few bytes.
pub fn build_tree(texels: &Texels, progress: Option<Progress<'_>>) -> Result<Tree> {
    let (w, h, ch) = (texels.width, texels.height, texels.channels);
    build_tree_from_fn(w, h, ch, |x, y| texels.get(x, y), progress)
}

/// [`build_tree`] of a `width x height` grid whose texel `(x, y)` (column,
/// row; linear, premultiplied, unused channels 0) is `texel(x, y)`, without
/// holding the texels: for procedural or streamed textures.
pub fn build_tree_from_fn(
    width: u32,
    height: u32,
    channels: u8,
    texel: impl Fn(u32, u32) -> [f32; 4],
    progress: Option<Progress<'_>>,
) -> Result<Tree> {
    check_shape(width, height, u32::from(channels))?;
    let dense = match Dense::build(width, height, channels, &texel, progress) {
        Ok(d) => d,
        Err(Error::InvalidTexels(_)) => {
            return build_records_from_fn(width, height, channels, texel, None);
        }
        Err(e) => return Err(e),
    };
    let tree = Tree::from_dense(channels, width, height, dense, Source::Raster)?;
    let records = tree.record_count().saturating_mul(record_size(channels));
    if records < tree.bytes() {
        tree.to_records()
    } else {
        Ok(tree)
    }
}

/// The tree of [`build_tree_from_fn`] built straight in the record layout
/// (whatever its size), without holding the texels or the dense squares.
///
/// Depth-first: a node's four children are allocated as a block, built, and
/// dropped again if they turn out to be uniform leaves of one colour.
pub fn build_records_from_fn(
    width: u32,
    height: u32,
    channels: u8,
    texel: impl Fn(u32, u32) -> [f32; 4],
    progress: Option<Progress<'_>>,
) -> Result<Tree> {
    check_shape(width, height, u32::from(channels))?;
    let mut out = NodeArray::new(channels);
    out.push(Node {
        mean: [0.0; 4],
        first_child: Node::LEAF,
    });
    let mut b = Builder {
        texel,
        out,
        done: 0,
        total: u64::from(width) * u64::from(height),
        next_report: 0,
        progress,
    };
    let root = CellRect {
        x0: 0,
        y0: 0,
        x1: width,
        y1: height,
    };
    let node = b.build(root)?;
    b.out.set(0, node);
    if let Some(p) = b.progress.as_deref_mut() {
        p(1.0);
    }
    Tree::from_array(width, height, b.out, Source::Raster)
}

struct Builder<'p, F> {
    texel: F,
    out: NodeArray,
    done: u64,
    total: u64,
    next_report: u64,
    progress: Option<Progress<'p>>,
}

/// Report progress about every 2^20 texels.
const REPORT_EVERY: u64 = 1 << 20;

impl<F: Fn(u32, u32) -> [f32; 4]> Builder<'_, F> {
    fn build(&mut self, rect: CellRect) -> Result<Node> {
        if rect.is_empty() {
            return Ok(Node {
                mean: [0.0; 4],
                first_child: Node::LEAF,
            });
        }
        if rect.cells() == 1 {
            self.done += 1;
            if self.done >= self.next_report {
                self.next_report = self.done + REPORT_EVERY;
                if let Some(p) = self.progress.as_deref_mut()
                    && !p(self.done as f64 / self.total as f64)
                {
                    return Err(Error::Cancelled);
                }
            }
            return Ok(Node {
                mean: (self.texel)(rect.x0, rect.y0),
                first_child: Node::LEAF,
            });
        }
        let base = self.out.len();
        if base + 4 > u32::MAX as usize {
            return Err(Error::InvalidTexels(
                "tree exceeds 2^32 nodes; use a smaller image".into(),
            ));
        }
        for _ in 0..4 {
            self.out.push(Node {
                mean: [0.0; 4],
                first_child: Node::LEAF,
            });
        }
        let mut sum = [0.0f64; 4];
        let mut uniform: Option<[f32; 4]> = None;
        let mut all_uniform = true;
        for (i, child) in rect.split().into_iter().enumerate() {
            let n = self.build(child)?;
            self.out.set(base + i, n);
            if child.is_empty() {
                continue;
            }
            let w = child.cells() as f64;
            for (s, m) in sum.iter_mut().zip(n.mean) {
                *s += w * f64::from(m);
            }
            match (n.is_leaf(), uniform) {
                (false, _) => all_uniform = false,
                (true, None) => uniform = Some(n.mean),
                (true, Some(u)) => all_uniform &= u == n.mean,
            }
        }
        if all_uniform && let Some(u) = uniform {
            // Children that are leaves appended nothing beyond their block.
            self.out.truncate(base);
            return Ok(Node {
                mean: u,
                first_child: Node::LEAF,
            });
        }
        let cells = rect.cells() as f64;
        let mean = sum.map(|s| (s / cells) as f32);
        Ok(Node {
            mean,
            first_child: base as u32,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Texels {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        Texels::from_linear_premultiplied(data, w, h, 1).unwrap()
    }

    #[test]
    fn constant_image_is_one_leaf() {
        let t = build_tree(&grey(37, 5, |_, _| 0.25), None).unwrap();
        assert_eq!(t.node_count(), 1);
        assert_eq!(t.mean()[0], 0.25);
    }

    #[test]
    fn every_cell_reads_back_and_means_are_exact() {
        for (w, h) in [(1, 1), (3, 5), (16, 16), (17, 4), (1, 9)] {
            let tex = grey(w, h, |x, y| ((x * 7 + y * 3) % 5) as f32 / 4.0);
            let t = build_tree(&tex, None).unwrap();
            for y in 0..h {
                for x in 0..w {
                    assert_eq!(t.cell(x, y), tex.get(x, y), "{w}x{h} at {x},{y}");
                }
            }
            let mean: f64 = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| f64::from(tex.get(x, y)[0]))
                .sum::<f64>()
                / f64::from(w * h);
            assert!((f64::from(t.mean()[0]) - mean).abs() < 1e-6);
        }
    }

    #[test]
    fn flat_regions_collapse() {
        // a 64 x 64 image, left half black, right half white: root plus four
        // uniform quadrant leaves
        let t = build_tree(&grey(64, 64, |x, _| if x < 32 { 0.0 } else { 1.0 }), None).unwrap();
        assert_eq!(t.node_count(), 5);
        assert_eq!(t.leaf_count(), 4);
    }

    #[test]
    fn stride_and_size_are_checked() {
        let d = [0u8; 10];
        assert!(Texels::from_u8(&d, 3, 3, 1, 2, ColourSpace::Linear).is_err());
        assert!(Texels::from_u8(&d, 3, 3, 1, 4, ColourSpace::Linear).is_err());
        assert!(Texels::from_u8(&d, 3, 3, 1, 3, ColourSpace::Linear).is_ok());
        assert!(Texels::from_u8(&d, 0, 3, 1, 3, ColourSpace::Linear).is_err());
        assert!(Texels::from_u8(&d, 1, 1, 5, 5, ColourSpace::Linear).is_err());
        assert!(Texels::from_f32(&[f32::NAN], 1, 1, 1, 1).is_err());
    }

    #[test]
    fn progress_is_reported_and_can_cancel() {
        let tex = grey(1100, 1000, |x, y| ((x ^ y) & 1) as f32);
        let mut calls = 0;
        let mut p = |f: f64| {
            assert!((0.0..=1.0).contains(&f));
            calls += 1;
            true
        };
        build_tree(&tex, Some(&mut p)).unwrap();
        assert!(calls >= 2);
        let mut stop = |_f: f64| false;
        assert!(matches!(
            build_tree(&tex, Some(&mut stop)),
            Err(Error::Cancelled)
        ));
    }
}
