//! `UsdPreviewSurface` inputs beyond the diffuse colour: `opacity`,
//! `opacityThreshold`, `emissiveColor` and `normal`, each a constant or a
//! `UsdUVTexture` output (read with its wrap, scale, bias, colour space and
//! `UsdTransform2d` like the diffuse texture).
//!
//! - `opacity` (USD default 1): a constant, or one channel of a texture
//!   (`outputs:r`, `g`, `b` or `a`; the value is the channel times the
//!   texture's `scale` plus its `bias` for that channel). Channels of
//!   textures with fewer than four: grey `r = g = b` = the grey value,
//!   `a = 1` without alpha (grey-alpha: `a` = its alpha).
//! - `opacityThreshold` (default 0): above 0 the material is a **cutout**,
//!   fully present where opacity >= threshold and absent elsewhere; at 0 the
//!   opacity is partial transparency over what lies behind.
//! - `emissiveColor` (default black): linear RGB added to the surface
//!   colour, unlit.
//! - `normal`: a tangent-space normal from a texture's `outputs:rgb`
//!   (after scale and bias, typically `(2, 2, 2)` and `(-1, -1, -1)`), in
//!   the frame `(T, B, N)` with `T = ∂P/∂s`, `B = ∂P/∂t` (USD `st`, `t` up:
//!   green is "up" in the texture) and `N` the geometric normal. A constant
//!   normal other than `(0, 0, 1)` is warned and ignored.

use openusd::usd;

use super::usd::{Loader, R};
use super::{Material, TextureRef};

/// One channel of a texture (`UsdUVTexture` `outputs:r|g|b|a`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Channel {
    R,
    G,
    B,
    A,
}

impl Channel {
    /// The channel an output name (`r`, `g`, `b`, `a`) reads.
    pub fn from_output(name: &str) -> Option<Channel> {
        Some(match name {
            "r" => Channel::R,
            "g" => Channel::G,
            "b" => Channel::B,
            "a" => Channel::A,
            _ => return None,
        })
    }

    /// Index into RGBA.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// `inputs:opacity` when it is not the default 1.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub enum Opacity {
    /// In `[0, 1]`.
    Constant(f64),
    /// One channel of a texture (its scale and bias apply to it).
    Texture {
        texture: Box<TextureRef>,
        channel: Channel,
    },
}

/// A colour input: a constant or a texture's `outputs:rgb`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub enum ColourInput {
    /// Linear RGB.
    Constant([f64; 3]),
    Texture(Box<TextureRef>),
}

impl Loader<'_> {
    /// Read opacity, opacityThreshold, emissiveColor and normal of a
    /// `UsdPreviewSurface` into `m` (module docs).
    pub(super) fn surface_extras(&mut self, shader: &usd::Prim, m: &mut Material) -> R<()> {
        let sp = shader.path().as_str().to_string();
        // opacity
        m.opacity = match self.source(shader, "inputs:opacity")? {
            Some((tex, out)) => match self.uv_texture(&tex, "opacity")? {
                None => None,
                Some(texture) => {
                    let channel = Channel::from_output(&out).unwrap_or_else(|| {
                        self.warn(format!(
                            "{sp}: opacity reads output {out:?}; a single channel (r, g, b, a) is expected, r used"
                        ));
                        Channel::R
                    });
                    Some(Opacity::Texture {
                        texture: Box::new(texture),
                        channel,
                    })
                }
            },
            None => {
                let o = self.f64_or(shader, "inputs:opacity", 1.0)?;
                if !o.is_finite() {
                    return Err(format!("{sp}.inputs:opacity: {o} is not finite"));
                }
                (o < 1.0).then_some(Opacity::Constant(o.clamp(0.0, 1.0)))
            }
        };
        if self.source(shader, "inputs:opacityThreshold")?.is_some() {
            self.warn(format!(
                "{sp}: a connected opacityThreshold is not supported; its constant value used"
            ));
        }
        let t = self.f64_or(shader, "inputs:opacityThreshold", 0.0)?;
        if !t.is_finite() {
            return Err(format!("{sp}.inputs:opacityThreshold: {t} is not finite"));
        }
        m.opacity_threshold = t.clamp(0.0, 1.0);
        // emission
        m.emission = match self.source(shader, "inputs:emissiveColor")? {
            Some((tex, out)) => {
                let t = self.uv_texture(&tex, "emissiveColor")?;
                if t.is_some() && out != "rgb" {
                    self.warn(format!(
                        "{sp}: emissiveColor reads output {out:?}; only outputs:rgb is supported, rgb used"
                    ));
                }
                t.map(|t| ColourInput::Texture(Box::new(t)))
            }
            None => {
                let e = self.vec_or(shader, "inputs:emissiveColor", &[0.0; 3])?;
                if !e.iter().all(|x| x.is_finite()) {
                    return Err(format!("{sp}.inputs:emissiveColor is not finite"));
                }
                (e.iter().any(|&x| x != 0.0)).then_some(ColourInput::Constant([e[0], e[1], e[2]]))
            }
        };
        // normal map
        m.normal_map = match self.source(shader, "inputs:normal")? {
            Some((tex, out)) => {
                let t = self.uv_texture(&tex, "normal")?;
                if let Some(t) = &t {
                    if out != "rgb" {
                        self.warn(format!(
                            "{sp}: normal reads output {out:?}; only outputs:rgb is supported, rgb used"
                        ));
                    }
                    if t.colour_space == fragtex::ColourSpace::Srgb {
                        self.warn(format!(
                            "{}: normal map without sourceColorSpace = \"raw\": 8-bit values are sRGB-decoded as USD says",
                            t.shader
                        ));
                    }
                }
                t
            }
            None => {
                let n = self.vec_or(shader, "inputs:normal", &[0.0, 0.0, 1.0])?;
                if n != [0.0, 0.0, 1.0] {
                    self.warn(format!(
                        "{sp}: a constant normal {n:?} is not supported; the geometric normal is used"
                    ));
                }
                None
            }
        };
        Ok(())
    }

    /// The `UsdUVTexture` an input is connected to, or `None` (warned) when
    /// the source is another kind of shader.
    fn uv_texture(&mut self, tex: &usd::Prim, input: &str) -> R<Option<TextureRef>> {
        let id = self.token(tex, "info:id")?.unwrap_or_default();
        if id != "UsdUVTexture" {
            self.warn(format!(
                "{}: {input} source {id:?} is not UsdUVTexture; ignored",
                tex.path().as_str()
            ));
            return Ok(None);
        }
        self.texture(tex).map(Some)
    }
}
