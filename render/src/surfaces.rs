//! What the renderer needs of a material beyond its diffuse texture, built
//! once per frame: coverage (opacity and cutout masks), emission and
//! normal-map layers, each a fragtex texture looked up over the same
//! footprint quad as the diffuse colour.
//!
//! Coverage, the share of a footprint where the surface is present:
//! - **cutout** (`opacityThreshold > 0`): the integral over the footprint
//!   of the thresholded mask `m = [o >= threshold]`, `o` the opacity
//!   channel after the texture's scale and bias. The mask is built as a
//!   tree of 0/1 texels ([`fragtex::build_tree`]'s grid builder), so the
//!   lookup integrates the mask exactly (up to the lookup's own accuracy
//!   `delta`): the covered fraction of the pixel, not the mean opacity.
//!   When opacity and diffuse colour come from one texture (same file,
//!   wrap, colour space, `st` transform), one RGBA tree holds both:
//!   `RGB = c·m` (the straight diffuse colour times the mask) and `A = m`,
//!   so one lookup gives `∫m` and the colour averaged over the covered part
//!   only, `∫c·m / ∫m`. A cutout whose opacity is another texture gets its
//!   colour from the diffuse lookup over the whole footprint.
//! - **partial** (`opacityThreshold = 0`): the mean opacity over the
//!   footprint (a 1-channel tree of `o`, clamped to `[0, 1]`), or the
//!   diffuse texture's own alpha when opacity is its `outputs:a` unscaled
//!   (the premultiplied lookup already weights the colour by alpha).
//! - a constant opacity: that constant (a cutout: 0 or 1).
//!
//! Emission: the emissive texture's RGB mean over the footprint, after its
//! scale and bias. Normal maps: the map's mean over the footprint (linear
//! data), after scale and bias, renormalised: the footprint-filtered
//! normal, which [`crate::shading`] uses in the tangent frame.
//!
//! Unreadable files warn once and use the texture's `fallback` (a normal
//! map: the geometric normal).

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use fragtex::Texture;
use fragtex::lookup::wrap::Wrap;
use fragtex::texture::prefix_tables::DEFAULT_PREFIX_BYTES;
use fragtex::texture::raster::build_tree_from_fn;
use fragtex::texture::tree::Tree;
use fragtex::yardstick::mip::Mip;

use crate::mapping::Affine2;
use crate::scene::{Channel, ColourInput, Opacity, Scene, TextureRef};
use crate::textures::{Tex, read_texture};

/// Largest grid a mask or opacity tree is built for (texels): 64 M, so
/// the builder's texel copy stays under 1 GiB.
pub const MAX_LAYER_TEXELS: u64 = 1 << 26;

/// One texture layer of a surface: its tree, pyramid (MIP-based filters),
/// wrap and `F2`, and the scale and bias applied after filtering.
#[derive(Clone)]
pub(crate) struct Layer {
    pub tex: Arc<Texture>,
    pub mip: Option<Arc<Mip>>,
    pub wrap: [Wrap; 2],
    pub transform: Affine2,
    pub scale: [f64; 4],
    pub bias: [f64; 4],
}

/// Where a surface's coverage comes from (module docs).
#[derive(Clone)]
pub(crate) enum Coverage {
    /// In `[0, 1]`.
    Constant(f64),
    /// The diffuse texture's alpha (premultiplied lookup, `raw[3]`).
    DiffuseAlpha,
    /// The alpha of the cutout colour layer (`∫m`).
    CutoutAlpha,
    /// A 1-channel layer of the mask or of the opacity.
    Layer(Layer),
}

/// Emission source.
#[derive(Clone)]
pub(crate) enum Emission {
    Constant([f64; 3]),
    /// Fallback colour when the file can't be read.
    Layer(Layer),
}

/// What a prim's material adds to the diffuse colour.
#[derive(Clone)]
pub(crate) struct Surface {
    pub coverage: Option<Coverage>,
    /// A cutout's combined colour-and-mask layer; replaces the diffuse
    /// lookup (its RGB is `c·m`, its scale/bias are the diffuse texture's).
    pub cutout_colour: Option<Layer>,
    pub emission: Option<Emission>,
    pub normal: Option<Layer>,
}

impl Surface {
    /// Whether the surface can let anything through.
    pub fn transparent(&self) -> bool {
        !matches!(self.coverage, None | Some(Coverage::Constant(1.0)))
    }
}

/// What a layer tree is made of, for the cache.
#[derive(Clone, PartialEq, Eq, Hash)]
enum LayerKind {
    /// The file as it is.
    Plain,
    /// 1 channel: `o` clamped (`threshold` None) or `[o >= threshold]`;
    /// `o = channel * scale + bias` (bits of the f64s).
    Opacity {
        channel: usize,
        scale: u64,
        bias: u64,
        threshold: Option<u64>,
    },
    /// RGBA: `straight rgb * m`, `m`.
    CutoutColour {
        channel: usize,
        scale: u64,
        bias: u64,
        threshold: u64,
    },
}

type Key = (PathBuf, bool, LayerKind);

/// A built layer tree and its pyramid (`None`: it could not be made).
type Built = Option<(Arc<Texture>, Option<Arc<Mip>>)>;

struct Loader<'a> {
    mip: bool,
    warnings: &'a mut Vec<String>,
    files: HashMap<(PathBuf, bool), Option<Arc<Texture>>>,
    layers: HashMap<Key, Built>,
}

/// Per prim, what its material adds (`None`: a plain opaque surface with
/// no emission and no normal map). `diffuse` is [`crate::textures::load_textures`]'s
/// result, whose trees are reused for cutouts of the diffuse texture.
pub(crate) fn load_surfaces(
    scene: &Scene,
    diffuse: &[Option<Tex>],
    mip: bool,
    warnings: &mut Vec<String>,
) -> Vec<Option<Surface>> {
    let mut l = Loader {
        mip,
        warnings,
        files: HashMap::new(),
        layers: HashMap::new(),
    };
    scene
        .prims
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let m = &p.material;
            if !m.has_extras() {
                return None;
            }
            let diffuse_tree = match diffuse.get(i) {
                Some(Some(Tex::Loaded(t, _))) => Some(t.clone()),
                _ => None,
            };
            let cutout = m.is_cutout();
            let thr = m.opacity_threshold;
            let mut cutout_colour = None;
            let coverage = match &m.opacity {
                None => None,
                Some(Opacity::Constant(o)) => Some(Coverage::Constant(if cutout {
                    f64::from(u8::from(*o >= thr))
                } else {
                    *o
                })),
                Some(Opacity::Texture { texture, channel }) => {
                    let same = m.texture.as_ref().is_some_and(|d| same_image(d, texture))
                        && diffuse_tree.is_some();
                    let (c, s, b) = (
                        channel.index(),
                        texture.scale[channel.index()],
                        texture.bias[channel.index()],
                    );
                    if cutout && same {
                        let kind = LayerKind::CutoutColour {
                            channel: c,
                            scale: s.to_bits(),
                            bias: b.to_bits(),
                            threshold: thr.to_bits(),
                        };
                        cutout_colour = l.layer(texture, kind, diffuse_tree.clone());
                        if cutout_colour.is_some() {
                            Some(Coverage::CutoutAlpha)
                        } else {
                            Some(Coverage::Constant(fallback_opacity(
                                texture, *channel, thr, cutout,
                            )))
                        }
                    } else if !cutout && same && *channel == Channel::A && s == 1.0 && b == 0.0 {
                        Some(Coverage::DiffuseAlpha)
                    } else {
                        let kind = LayerKind::Opacity {
                            channel: c,
                            scale: s.to_bits(),
                            bias: b.to_bits(),
                            threshold: cutout.then_some(thr.to_bits()),
                        };
                        let reuse = if same { diffuse_tree.clone() } else { None };
                        match l.layer(texture, kind, reuse) {
                            Some(layer) => Some(Coverage::Layer(Layer {
                                // the layer's values are final: no scale/bias
                                scale: [1.0; 4],
                                bias: [0.0; 4],
                                ..layer
                            })),
                            None => Some(Coverage::Constant(fallback_opacity(
                                texture, *channel, thr, cutout,
                            ))),
                        }
                    }
                }
            };
            let emission = match &m.emission {
                None => None,
                Some(ColourInput::Constant(c)) => Some(Emission::Constant(*c)),
                Some(ColourInput::Texture(t)) => Some(match l.layer(t, LayerKind::Plain, None) {
                    Some(layer) => Emission::Layer(layer),
                    None => Emission::Constant([t.fallback[0], t.fallback[1], t.fallback[2]]),
                }),
            };
            let normal = m
                .normal_map
                .as_ref()
                .and_then(|t| l.layer(t, LayerKind::Plain, None));
            Some(Surface {
                coverage,
                cutout_colour,
                emission,
                normal,
            })
        })
        .collect()
}

/// Whether two texture references read the same image the same way.
fn same_image(a: &TextureRef, b: &TextureRef) -> bool {
    a.file == b.file
        && a.colour_space == b.colour_space
        && a.wrap == b.wrap
        && a.transform == b.transform
        && a.varname == b.varname
}

/// The opacity a texture's fallback colour gives.
fn fallback_opacity(t: &TextureRef, ch: Channel, thr: f64, cutout: bool) -> f64 {
    let o = t.fallback[ch.index()];
    if cutout {
        f64::from(u8::from(o >= thr))
    } else {
        o.clamp(0.0, 1.0)
    }
}

impl Loader<'_> {
    /// The tree of a file (once per file and colour rule).
    fn file(&mut self, t: &TextureRef) -> Option<Arc<Texture>> {
        let key = (
            t.file.clone(),
            t.colour_space == fragtex::ColourSpace::Linear,
        );
        if let Some(f) = self.files.get(&key) {
            return f.clone();
        }
        let got = match read_texture(t) {
            Ok(tex) => Some(Arc::new(tex)),
            Err(e) => {
                self.warnings.push(format!(
                    "{}: texture {:?} can't be read ({e}); fallback used",
                    t.shader, t.authored
                ));
                None
            }
        };
        self.files.insert(key, got.clone());
        got
    }

    /// A layer of `kind` made from `t`'s image (`source`: its tree when
    /// the caller has it loaded already).
    fn layer(
        &mut self,
        t: &TextureRef,
        kind: LayerKind,
        source: Option<Arc<Texture>>,
    ) -> Option<Layer> {
        let key = (
            t.file.clone(),
            t.colour_space == fragtex::ColourSpace::Linear,
            kind.clone(),
        );
        let built = match self.layers.get(&key) {
            Some(b) => b.clone(),
            None => {
                let src = source.or_else(|| self.file(t));
                let b = src.and_then(|src| {
                    let made = match &kind {
                        LayerKind::Plain => Ok(src),
                        LayerKind::Opacity {
                            channel,
                            scale,
                            bias,
                            threshold,
                        } => opacity_texture(
                            src.tree(),
                            *channel,
                            f64::from_bits(*scale),
                            f64::from_bits(*bias),
                            threshold.map(f64::from_bits),
                        )
                        .map(Arc::new),
                        LayerKind::CutoutColour {
                            channel,
                            scale,
                            bias,
                            threshold,
                        } => cutout_colour_texture(
                            src.tree(),
                            *channel,
                            f64::from_bits(*scale),
                            f64::from_bits(*bias),
                            f64::from_bits(*threshold),
                        )
                        .map(Arc::new),
                    };
                    match made {
                        Ok(tex) => {
                            let mip = self.mip.then(|| Arc::new(Mip::from_tree(tex.tree())));
                            Some((tex, mip))
                        }
                        Err(e) => {
                            self.warnings
                                .push(format!("{}: {e}; fallback used", t.shader));
                            None
                        }
                    }
                });
                self.layers.insert(key, b.clone());
                b
            }
        };
        built.map(|(tex, mip)| Layer {
            tex,
            mip,
            wrap: t.wrap,
            transform: t.transform,
            scale: t.scale,
            bias: t.bias,
        })
    }
}

/// A straight (un-premultiplied) channel of a tree colour with `channels`
/// channels (module docs of [`crate::scene::materials`]: grey is `r = g =
/// b`, no alpha is `a = 1`).
pub fn channel_value(c: [f32; 4], channels: u8, ch: Channel) -> f64 {
    let c = c.map(f64::from);
    let un = |v: f64, a: f64| if a > 0.0 { v / a } else { 0.0 };
    match (channels, ch) {
        (1, Channel::A) | (3, Channel::A) => 1.0,
        (1, _) => c[0],
        (2, Channel::A) => c[1],
        (2, _) => un(c[0], c[1]),
        (3, k) => c[k.index()],
        (_, Channel::A) => c[3],
        (_, k) => un(c[k.index()], c[3]),
    }
}

/// Straight RGB of a tree colour.
pub fn straight_rgb(c: [f32; 4], channels: u8) -> [f64; 3] {
    [Channel::R, Channel::G, Channel::B].map(|k| channel_value(c, channels, k))
}

/// Every texel of a tree (its leaves spread over their cells), row-major.
fn texels(tree: &Tree) -> Result<Vec<[f32; 4]>, String> {
    let (w, h) = (tree.width(), tree.height());
    let n = u64::from(w) * u64::from(h);
    if n > MAX_LAYER_TEXELS {
        return Err(format!(
            "{w} x {h} texels are too many for a coverage tree (at most {MAX_LAYER_TEXELS})"
        ));
    }
    let mut out = vec![[0.0f32; 4]; n as usize];
    let mut stack = vec![tree.root()];
    while let Some(node) = stack.pop() {
        match tree.children(&node) {
            Some(c) => stack.extend(c),
            None => {
                let r = node.rect;
                let mean = tree.node(node.index).mean;
                for y in r.y0..r.y1 {
                    let row = y as usize * w as usize;
                    out[row + r.x0 as usize..row + r.x1 as usize].fill(mean);
                }
            }
        }
    }
    Ok(out)
}

/// 1-channel tree of `o = channel * scale + bias` per texel: `[o >=
/// threshold]` (0 or 1) with a threshold, else `o` clamped to `[0, 1]`.
pub fn opacity_texture(
    src: &Tree,
    channel: usize,
    scale: f64,
    bias: f64,
    threshold: Option<f64>,
) -> Result<Texture, String> {
    let px = texels(src)?;
    let (w, ch) = (src.width() as usize, src.channels());
    let k = [Channel::R, Channel::G, Channel::B, Channel::A][channel.min(3)];
    let tree = build_tree_from_fn(
        src.width(),
        src.height(),
        1,
        |x, y| {
            let o = channel_value(px[y as usize * w + x as usize], ch, k) * scale + bias;
            let v = match threshold {
                Some(t) => f32::from(u8::from(o >= t)),
                None => o.clamp(0.0, 1.0) as f32,
            };
            [v, 0.0, 0.0, 0.0]
        },
        None,
    )
    .map_err(|e| e.to_string())?;
    Ok(Texture::new(tree).with_prefix_tables(DEFAULT_PREFIX_BYTES))
}

/// RGBA tree of a cutout: `RGB = straight colour * m`, `A = m`, with `m =
/// [channel * scale + bias >= threshold]` per texel (module docs).
pub fn cutout_colour_texture(
    src: &Tree,
    channel: usize,
    scale: f64,
    bias: f64,
    threshold: f64,
) -> Result<Texture, String> {
    let px = texels(src)?;
    let (w, ch) = (src.width() as usize, src.channels());
    let k = [Channel::R, Channel::G, Channel::B, Channel::A][channel.min(3)];
    let tree = build_tree_from_fn(
        src.width(),
        src.height(),
        4,
        |x, y| {
            let c = px[y as usize * w + x as usize];
            let m = f64::from(u8::from(
                channel_value(c, ch, k) * scale + bias >= threshold,
            ));
            let rgb = straight_rgb(c, ch);
            [
                (rgb[0] * m) as f32,
                (rgb[1] * m) as f32,
                (rgb[2] * m) as f32,
                m as f32,
            ]
        },
        None,
    )
    .map_err(|e| e.to_string())?;
    Ok(Texture::new(tree).with_prefix_tables(DEFAULT_PREFIX_BYTES))
}

#[cfg(test)]
mod tests {
    use super::*;
    use fragtex::Texels;

    #[test]
    fn cutout_tree_holds_colour_times_mask_and_the_mask() {
        // 2 x 2 RGBA: straight alphas 0.2, 0.6, 0.9, 0.5 (premultiplied in)
        let a = [0.2f32, 0.6, 0.9, 0.5];
        let mut data = Vec::new();
        for &x in &a {
            data.extend_from_slice(&[0.5 * x, 0.25 * x, x, x]);
        }
        let t = Texels::from_linear_premultiplied(data, 2, 2, 4).unwrap();
        let src = fragtex::build_tree(&t, None).unwrap();
        let c = cutout_colour_texture(&src, 3, 1.0, 0.0, 0.5).unwrap();
        let mean = c.tree().mean();
        // mask 0, 1, 1, 1: mean 3/4; colour (0.5, 0.25, 1) over the covered part
        assert!((mean[3] - 0.75).abs() < 1e-6, "{mean:?}");
        assert!((mean[0] / mean[3] - 0.5).abs() < 1e-6);
        assert!((mean[1] / mean[3] - 0.25).abs() < 1e-6);
        let o = opacity_texture(&src, 3, 2.0, -0.5, None).unwrap();
        // 2a - 0.5 clamped: 0, 0.7, 1, 0.5
        assert!((f64::from(o.tree().mean()[0]) - 2.2 / 4.0).abs() < 1e-6);
        assert_eq!(channel_value([0.3, 0.0, 0.0, 0.0], 1, Channel::A), 1.0);
        assert_eq!(channel_value([0.3, 0.6, 0.0, 0.0], 2, Channel::R), 0.5);
    }
}
