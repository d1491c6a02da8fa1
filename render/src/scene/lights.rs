//! UsdLux lights beyond the distant light: the area lights (`SphereLight`,
//! `RectLight`, `DiskLight`) and the `DomeLight`, read from the stage.
//!
//! Spaces and units: world space, scene units. Radiance is linear RGB,
//! `color * intensity * 2^exposure * diffuse` (`inputs:diffuse`, the
//! LightAPI's diffuse multiplier: the renderer shades diffuse only).
//!
//! - **Area lights** emit their radiance from their surface: a sphere from
//!   all of it, a rectangle (`inputs:width x inputs:height`, default 1 x 1,
//!   in the local `XY` plane) and a disk (`inputs:radius`, default 0.5)
//!   towards their local `-Z` only. With `inputs:normalize` the radiance is
//!   divided by the light's world-space area, so its power does not depend
//!   on its size. Light transforms may scale the shape; a sphere's radius is
//!   scaled by the mean of the transform's axis lengths. `shaping:*`
//!   (spot cones), `treatAsPoint` and `RectLight` textures are not
//!   supported (warned; the plain area light is used).
//! - **DomeLight** (and `DomeLight_1`): light from infinitely far away in
//!   every direction, `radiance` times the lat-long map
//!   `inputs:texture:file` if there is one (`inputs:texture:format`
//!   `automatic` or `latlong`; other formats are warned and the dome is its
//!   colour alone). The map's orientation is OpenEXR's lat-long convention,
//!   which UsdLux adopts: in the dome's local space `+Y` is the top row of
//!   the image (latitude `+π/2`), longitude 0 looks towards `+Z` and
//!   longitude `π/2` towards `+X`, the left column is longitude `+π`. A
//!   `DomeLight_1` with `poleAxis = "Z"` (or `"scene"` on a Z-up stage)
//!   first turns the dome by +90° about `X`, so its pole is `+Z`. Only the
//!   first dome is used (others are warned).

use std::path::PathBuf;

use glam::{DMat4, DVec3};
use openusd::{sdf, usd};

use super::usd::{Loader, R, bad};
use super::{LightKind, TextureRef};
use crate::mapping::{Affine2, Axis};
use fragtex::lookup::wrap::Wrap;
use fragtex::texture::colour::ColourSpace;

/// The dome light: the environment at infinity (module docs).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct DomeLight {
    pub path: String,
    /// `color * intensity * 2^exposure * diffuse`, linear RGB: the
    /// radiance of the dome, times the map where there is one.
    pub radiance: [f64; 3],
    /// The lat-long map (`inputs:texture:file`): wrap repeat in longitude,
    /// clamp in latitude; colour space from the file (8-bit sRGB, float
    /// linear).
    pub texture: Option<TextureRef>,
    /// Dome local-to-world (the prim's transform, with `DomeLight_1`'s pole
    /// rotation applied); only its rotation is used.
    pub to_world: DMat4,
    /// `inputs:shadow:enable` (USD default true): whether ambient light
    /// from the dome is occluded by the scene.
    pub shadows: bool,
}

impl Loader<'_> {
    /// The area-light geometry of a `SphereLight`, `RectLight` or
    /// `DiskLight` with local-to-world `m` (module docs).
    pub(super) fn area_light_kind(&mut self, prim: &usd::Prim, ty: &str, m: DMat4) -> R<LightKind> {
        let pp = prim.path().as_str().to_string();
        if !m.is_finite() || m.determinant().abs() < 1e-300 {
            return Err(format!("{pp}: light transform is singular or not finite"));
        }
        let positive = |x: f64, n: &str| -> R<f64> {
            if x.is_finite() && x >= 0.0 {
                Ok(x)
            } else {
                Err(format!("{pp}.inputs:{n}: {x} must be >= 0"))
            }
        };
        for unsupported in [
            "inputs:shaping:cone:angle",
            "inputs:shaping:focus",
            "inputs:shaping:ies:file",
        ] {
            if self.val(prim, unsupported)?.is_some() {
                self.warn(format!(
                    "{pp}: {unsupported} (light shaping) is not supported; the light emits unshaped"
                ));
            }
        }
        if self.bool_or(prim, "treatAsPoint", false)? {
            self.warn(format!(
                "{pp}: treatAsPoint is not supported; the light is sampled over its area"
            ));
        }
        Ok(match ty {
            "SphereLight" => {
                let r = positive(self.lux_f64(prim, "radius", 0.5)?, "radius")?;
                let scale = (m.x_axis.truncate().length()
                    + m.y_axis.truncate().length()
                    + m.z_axis.truncate().length())
                    / 3.0;
                LightKind::Sphere {
                    position: m.transform_point3(DVec3::ZERO),
                    radius: r * scale,
                }
            }
            "RectLight" => {
                if self.val(prim, "inputs:texture:file")?.is_some() {
                    self.warn(format!(
                        "{pp}: RectLight inputs:texture:file is not supported; its colour is used"
                    ));
                }
                LightKind::Rect {
                    to_world: m,
                    width: positive(self.lux_f64(prim, "width", 1.0)?, "width")?,
                    height: positive(self.lux_f64(prim, "height", 1.0)?, "height")?,
                }
            }
            _ => LightKind::Disk {
                to_world: m,
                radius: positive(self.lux_f64(prim, "radius", 0.5)?, "radius")?,
            },
        })
    }

    /// `radiance` divided by the light's world-space area when
    /// `inputs:normalize` is on (area lights only).
    pub(super) fn area_normalised(
        &mut self,
        prim: &usd::Prim,
        kind: &LightKind,
        radiance: [f64; 3],
    ) -> R<[f64; 3]> {
        if !kind.is_area() || !self.bool_or(prim, "inputs:normalize", false)? {
            return Ok(radiance);
        }
        let area = area_of(kind);
        if !(area.is_finite() && area > 0.0) {
            self.warn(format!(
                "{}: inputs:normalize on a light of zero area; not normalised",
                prim.path().as_str()
            ));
            return Ok(radiance);
        }
        Ok(radiance.map(|r| r / area))
    }

    /// A `DomeLight` / `DomeLight_1` (module docs).
    pub(super) fn dome_light(&mut self, prim: &usd::Prim, ty: &str) -> R<()> {
        let pp = prim.path().as_str().to_string();
        if let Some(d) = &self.scene.dome {
            let first = d.path.clone();
            self.warn(format!(
                "{pp}: a second DomeLight; only the first ({first}) is used"
            ));
            return Ok(());
        }
        let radiance = self.light_radiance(prim)?;
        let shadows = self.bool_or(prim, "inputs:shadow:enable", true)?;
        let mut to_world = self.world(prim.path())?;
        if ty == "DomeLight_1" {
            let pole = self
                .token(prim, "poleAxis")?
                .unwrap_or_else(|| "scene".to_string());
            let z = match pole.as_str() {
                "Y" => false,
                "Z" => true,
                "scene" => self.up_axis == Axis::Z,
                other => {
                    self.warn(format!(
                        "{pp}.poleAxis {other:?} is not scene, Y or Z; Y used"
                    ));
                    false
                }
            };
            if z {
                to_world *= DMat4::from_rotation_x(std::f64::consts::FRAC_PI_2);
            }
        }
        let format = self
            .token(prim, "inputs:texture:format")?
            .unwrap_or_else(|| "automatic".to_string());
        let texture = match self.asset(prim, "inputs:texture:file")? {
            None => None,
            Some(_) if !matches!(format.as_str(), "automatic" | "latlong") => {
                self.warn(format!(
                    "{pp}: inputs:texture:format {format:?} is not supported (latlong only); the dome's colour alone is used"
                ));
                None
            }
            Some((authored, file)) => Some(TextureRef {
                shader: pp.clone(),
                authored,
                file,
                wrap: [Wrap::Repeat, Wrap::Clamp],
                fallback: [1.0; 4],
                scale: [1.0; 4],
                bias: [0.0; 4],
                // float files are linear whatever this says
                colour_space: ColourSpace::Srgb,
                transform: Affine2::default(),
                varname: String::new(),
                make_with: None,
            }),
        };
        self.scene.dome = Some(DomeLight {
            path: pp,
            radiance,
            texture,
            to_world,
            shadows,
        });
        Ok(())
    }

    /// An asset-valued attribute: as authored, and the file to read.
    pub(super) fn asset(&mut self, prim: &usd::Prim, name: &str) -> R<Option<(String, PathBuf)>> {
        Ok(match self.val(prim, name)? {
            Some(sdf::Value::AssetPath(a)) => {
                let auth = a.asset_path().to_string();
                if auth.is_empty() {
                    return Ok(None);
                }
                let resolved = a.resolved_path().map(PathBuf::from);
                let file = resolved.unwrap_or_else(|| self.resolve(&auth));
                Some((auth, file))
            }
            Some(sdf::Value::String(s)) if !s.is_empty() => {
                let file = self.resolve(&s);
                Some((s, file))
            }
            Some(sdf::Value::String(_)) => None,
            Some(v) => return Err(bad(prim, name, "an asset", &v)),
            None => None,
        })
    }
}

/// World-space emitting area of an area light (0 for a distant light).
pub fn area_of(kind: &LightKind) -> f64 {
    match kind {
        LightKind::Distant { .. } => 0.0,
        LightKind::Sphere { radius, .. } => 4.0 * std::f64::consts::PI * radius * radius,
        LightKind::Rect {
            to_world,
            width,
            height,
        } => {
            let (ex, ey) = (to_world.x_axis.truncate(), to_world.y_axis.truncate());
            ex.cross(ey).length() * width * height
        }
        LightKind::Disk { to_world, radius } => {
            let (ex, ey) = (to_world.x_axis.truncate(), to_world.y_axis.truncate());
            ex.cross(ey).length() * std::f64::consts::PI * radius * radius
        }
    }
}
