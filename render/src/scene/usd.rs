//! USD loader (`.usda`, `.usdc`, `.usdz`) through the `openusd` crate.
//!
//! `openusd` 0.6 composes the stage but applies no schema defaults, has no
//! world-transform cache and no PrimvarsAPI: this module fills those in.
//!
//! One frame is loaded. Every attribute is read at one time code: the one
//! [`load_at`] is given (`fragtex render --time T`), else the stage's
//! `startTimeCode` when the root layer authors one, else the **earliest
//! time** (pxr's `Usd.TimeCode.EarliestTime()`): a time-sampled attribute
//! then gives its first sample, an unsampled one its default. Samples are
//! interpolated as the stage says (linear by default) when the time falls
//! between two, and held before the first and after the last; a scene with
//! time samples gets one warning saying which time was read. What is read:
//! - transforms: `xformOpOrder` composed per prim (translate, scale, rotate*,
//!   orient, transform, `!invert!`, `!resetXformStack!`), multiplied down the
//!   ancestors like `ComputeLocalToWorldTransform`;
//! - `Mesh`: points, counts/indices (polygons fan-triangulated), the `st`
//!   primvar with `constant`/`uniform`/`vertex`/`varying`/`faceVarying`
//!   interpolation and `:indices`;
//! - `Sphere`, `Cylinder`, `Plane` with their schema defaults; `Cube`,
//!   `Cone`, `Capsule` as meshes ([`super::shapes`]: their mappings);
//!   `Camera` (perspective or orthographic);
//! - `GeomSubset`s of a mesh in the `materialBind` family (face elements):
//!   per-face materials, each subset becoming its own primitive named by
//!   its path;
//! - `DistantLight`; `SphereLight`, `RectLight`, `DiskLight` as area lights
//!   and `DomeLight` / `DomeLight_1` ([`super::lights`]);
//! - material binding (`material:binding`, inherited from ancestors) to a
//!   `UsdPreviewSurface` whose `diffuseColor` is a constant or a
//!   `UsdUVTexture`, optionally through `UsdTransform2d`, with its
//!   `opacity`, `opacityThreshold`, `emissiveColor` and `normal`
//!   ([`super::materials`]);
//! - `PointInstancer`s and native instancing ([`super::instancing`]);
//! - `RenderSettings.resolution` and its `camera` relationship; every
//!   `Camera` is kept ([`Scene::select_camera`]), and a stage without one
//!   gets usdrecord's framing camera ([`super::framing`], with a warning).
//!
//! Everything else is skipped with a warning naming the prim (MaterialX
//! and other non-`UsdPreviewSurface` shaders, subdivision surfaces as their
//! cage, curves, points, volumes, ...); malformed data is an error naming
//! the prim.
//!
//! fragtex attributes (custom, optional): `bool fragtex:infinite` on a
//! `Plane` makes it infinite; `token fragtex:mapping = "planar"` with
//! `double4 fragtex:planarS`, `double4 fragtex:planarT` overrides `F1`
//! (see [`crate::mapping::Mapping::Planar`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat4, DVec2, DVec3};
use openusd::{sdf, usd};

use super::charts::charts;
use super::guard::{Guard, Limits};
use super::{Light, LightKind, Material, MeshData, Prim, Scene, Shape, TextureRef};
use crate::camera::{CameraDesc, Projection};
use crate::mapping::{Affine2, Axis, Mapping};
use fragtex::lookup::wrap::Wrap;
use fragtex::texture::colour::ColourSpace;

pub(super) type R<T> = std::result::Result<T, String>;

/// A `GeomSubset` binding a material to some faces of its parent mesh.
struct Subset {
    path: String,
    /// Face indices (`indices`), unchecked.
    indices: Vec<i64>,
    material: Material,
}

/// Load a USD file into a [`Scene`] in this process. Errors are messages
/// naming the file or prim.
///
/// Every layer is checked before openusd reads it ([`super::guard`], with
/// the default [`Limits`]), and a panic inside openusd (an index out of
/// bounds in its usdc reader: `fuzz/regressions/usd/`) is caught and
/// becomes an error. What the checks cannot bound (fan-out across layers)
/// only a child process can: hosts loading untrusted files use
/// [`super::isolate::load`].
pub fn load(path: &Path) -> R<Scene> {
    load_at(path, None)
}

/// [`load`] with every attribute read at time code `time` (USD time codes,
/// not seconds; `None`: `startTimeCode`, else the earliest samples). A time
/// that is not finite is an error.
pub fn load_at(path: &Path, time: Option<f64>) -> R<Scene> {
    load_with(path, time, &Limits::default())
}

/// [`load_at`] with the in-process checks' bounds given.
pub fn load_with(path: &Path, time: Option<f64>, limits: &Limits) -> R<Scene> {
    if let Some(t) = time.filter(|t| !t.is_finite()) {
        return Err(format!(
            "{}: time code must be a finite number, got {t}",
            path.display()
        ));
    }
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        load_unguarded(path, time, limits)
    })) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(format!(
                "{}: the USD reader failed on this file ({what})",
                path.display()
            ))
        }
    }
}

fn load_unguarded(path: &Path, time: Option<f64>, limits: &Limits) -> R<Scene> {
    let ps = path
        .to_str()
        .ok_or_else(|| format!("{}: path is not UTF-8", path.display()))?;
    if !path.exists() {
        return Err(format!("{ps}: no such file"));
    }
    let guard = Guard::open(ps, limits)?;
    // a layer opened while composing (a reference, a payload) may be refused
    guard.finish(ps, read_stage(&guard.stage, path, ps, time))
}

fn read_stage(stage: &usd::Stage, path: &Path, ps: &str, time: Option<f64>) -> R<Scene> {
    let mut paths = Vec::new();
    stage
        .traverse(usd::PrimPredicate::DEFAULT, |p| paths.push(p.clone()))
        .map_err(|e| format!("{ps}: traversal failed: {e:#}"))?;
    let start = stage
        .stage_metadata("startTimeCode")
        .map_err(|e| format!("{ps}: startTimeCode: {e:#}"))?
        .and_then(|v| scalar(&v))
        .filter(|t| t.is_finite());
    let at = match (time, start) {
        (Some(t), _) => ReadAt::Given(t),
        (None, Some(t)) => ReadAt::Start(t),
        (None, None) => ReadAt::Earliest,
    };
    let up_axis = match stage
        .stage_metadata("upAxis")
        .map_err(|e| format!("{ps}: upAxis: {e:#}"))?
        .and_then(|v| token(&v))
        .as_deref()
    {
        Some("Z") => Axis::Z,
        _ => Axis::Y,
    };
    let mut l = Loader {
        stage,
        up_axis,
        instancers: Vec::new(),
        instance_keys: HashMap::new(),
        time: match at {
            ReadAt::Given(t) | ReadAt::Start(t) => usd::TimeCode::new(t),
            ReadAt::Earliest => usd::TimeCode::EARLIEST,
        },
        at,
        sampled: Default::default(),
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        usdz: path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("usdz"))
            .then(|| path.to_path_buf()),
        xf: HashMap::new(),
        scene: Scene {
            source: path.to_path_buf(),
            ..Scene::default()
        },
        cameras: Vec::new(),
        settings_camera: None,
    };
    for p in &paths {
        // prims beneath a PointInstancer are its prototypes (or their
        // parts): drawn only through its instances, as UsdImaging does
        if l.instancers.iter().any(|i| p.has_prefix(i) && p != i) {
            continue;
        }
        l.prim(p)?;
    }
    l.finish()
}

/// Which time code the attributes are read at (module docs).
#[derive(Clone, Copy)]
enum ReadAt {
    /// Given by the caller ([`load_at`]).
    Given(f64),
    /// The stage's `startTimeCode`.
    Start(f64),
    /// `Usd.TimeCode.EarliestTime()`.
    Earliest,
}

pub(super) struct Loader<'a> {
    pub(super) stage: &'a usd::Stage,
    /// The stage's `upAxis` (Y unless it says Z).
    pub(super) up_axis: Axis,
    /// `PointInstancer` prims met so far: their subtrees are skipped.
    pub(super) instancers: Vec<sdf::Path>,
    /// Prototypes made so far, by what makes them equal ([`super::instancing`]).
    pub(super) instance_keys: HashMap<String, u32>,
    /// The time every attribute is read at (module docs).
    time: usd::TimeCode,
    /// Where `time` came from, for the warning.
    at: ReadAt,
    /// Time-sampled attributes read (paths), for the warning.
    sampled: std::cell::RefCell<std::collections::BTreeSet<String>>,
    dir: PathBuf,
    usdz: Option<PathBuf>,
    pub(super) xf: HashMap<String, DMat4>,
    pub(super) scene: Scene,
    cameras: Vec<CameraDesc>,
    settings_camera: Option<String>,
}

impl Loader<'_> {
    pub(super) fn warn(&mut self, msg: String) {
        self.scene.warnings.push(msg);
    }

    /// Attribute value, `None` if unauthored or blocked.
    pub(super) fn val(&self, prim: &usd::Prim, name: &str) -> R<Option<sdf::Value>> {
        // names can come from the file (xformOpOrder, varname)
        super::guard::property_name(name).map_err(|e| format!("{}: {e}", prim.path().as_str()))?;
        let attr = prim.attribute(name);
        let v = attr
            .get_at::<sdf::Value>(self.time)
            .map_err(|e| format!("{}.{name}: cannot read: {e:#}", prim.path().as_str()))?;
        if v.is_some() && attr.num_time_samples().unwrap_or(0) > 0 {
            self.sampled
                .borrow_mut()
                .insert(format!("{}.{name}", prim.path().as_str()));
        }
        Ok(v.filter(|v| !matches!(v, sdf::Value::None | sdf::Value::ValueBlock)))
    }

    pub(super) fn f64_or(&self, prim: &usd::Prim, name: &str, default: f64) -> R<f64> {
        match self.val(prim, name)? {
            None => Ok(default),
            Some(v) => scalar(&v).ok_or_else(|| bad(prim, name, "a number", &v)),
        }
    }

    pub(super) fn vec_or(&self, prim: &usd::Prim, name: &str, default: &[f64]) -> R<Vec<f64>> {
        match self.val(prim, name)? {
            None => Ok(default.to_vec()),
            Some(v) => vector(&v)
                .filter(|x| x.len() == default.len())
                .ok_or_else(|| bad(prim, name, &format!("{} numbers", default.len()), &v)),
        }
    }

    pub(super) fn token(&self, prim: &usd::Prim, name: &str) -> R<Option<String>> {
        match self.val(prim, name)? {
            None => Ok(None),
            Some(v) => token(&v)
                .map(Some)
                .ok_or_else(|| bad(prim, name, "a token", &v)),
        }
    }

    pub(super) fn bool_or(&self, prim: &usd::Prim, name: &str, default: bool) -> R<bool> {
        match self.val(prim, name)? {
            None => Ok(default),
            Some(sdf::Value::Bool(b)) => Ok(b),
            Some(v) => scalar(&v)
                .map(|x| x != 0.0)
                .ok_or_else(|| bad(prim, name, "a bool", &v)),
        }
    }

    /// Local-to-parent of one prim and whether it resets the stack.
    pub(super) fn local_xform(&self, prim: &usd::Prim) -> R<(DMat4, bool)> {
        let pp = prim.path().as_str().to_string();
        let order: Vec<String> = match self.val(prim, "xformOpOrder")? {
            None => return Ok((DMat4::IDENTITY, false)),
            Some(sdf::Value::TokenVec(v)) => v.iter().map(|t| t.as_str().to_string()).collect(),
            Some(sdf::Value::StringVec(v)) => v,
            Some(v) => return Err(bad(prim, "xformOpOrder", "token[]", &v)),
        };
        let mut m = DMat4::IDENTITY;
        let mut reset = false;
        for (i, op) in order.iter().enumerate() {
            if op == "!resetXformStack!" {
                if i != 0 {
                    return Err(format!(
                        "{pp}: !resetXformStack! must be first in xformOpOrder"
                    ));
                }
                reset = true;
                continue;
            }
            let (inv, name) = match op.strip_prefix("!invert!") {
                Some(n) => (true, n),
                None => (false, op.as_str()),
            };
            let Some(v) = self.val(prim, name)? else {
                return Err(format!(
                    "{pp}: xformOpOrder lists {name}, which has no value"
                ));
            };
            let kind = name
                .strip_prefix("xformOp:")
                .unwrap_or(name)
                .split(':')
                .next()
                .unwrap_or("");
            let b = || bad(prim, name, "a value of the op's type", &v);
            let s = || scalar(&v).ok_or_else(b);
            let v3 = || {
                vector(&v)
                    .filter(|x| x.len() == 3)
                    .map(|x| DVec3::new(x[0], x[1], x[2]))
                    .ok_or_else(b)
            };
            let rx = |a: f64| DMat4::from_rotation_x(a.to_radians());
            let ry = |a: f64| DMat4::from_rotation_y(a.to_radians());
            let rz = |a: f64| DMat4::from_rotation_z(a.to_radians());
            let om = match kind {
                "translate" => DMat4::from_translation(v3()?),
                "translateX" => DMat4::from_translation(DVec3::new(s()?, 0.0, 0.0)),
                "translateY" => DMat4::from_translation(DVec3::new(0.0, s()?, 0.0)),
                "translateZ" => DMat4::from_translation(DVec3::new(0.0, 0.0, s()?)),
                "scale" => DMat4::from_scale(v3()?),
                "scaleX" => DMat4::from_scale(DVec3::new(s()?, 1.0, 1.0)),
                "scaleY" => DMat4::from_scale(DVec3::new(1.0, s()?, 1.0)),
                "scaleZ" => DMat4::from_scale(DVec3::new(1.0, 1.0, s()?)),
                "rotateX" => rx(s()?),
                "rotateY" => ry(s()?),
                "rotateZ" => rz(s()?),
                "rotateXYZ" | "rotateXZY" | "rotateYXZ" | "rotateYZX" | "rotateZXY"
                | "rotateZYX" => {
                    let a = v3()?;
                    let r = [rx(a.x), ry(a.y), rz(a.z)];
                    // first listed axis applied first (column vectors: rightmost)
                    let ax: Vec<usize> = kind[6..]
                        .chars()
                        .map(|c| (c as u8 - b'X') as usize)
                        .collect();
                    r[ax[2]] * r[ax[1]] * r[ax[0]]
                }
                "orient" => {
                    let q = vector(&v).filter(|x| x.len() == 4).ok_or_else(b)?;
                    // quaternion values are (real, i, j, k) in `vector`
                    let q = glam::DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize();
                    DMat4::from_quat(q)
                }
                "transform" => match &v {
                    sdf::Value::Matrix4d(m) => DMat4::from_cols_array(&m.0),
                    _ => return Err(b()),
                },
                other => return Err(format!("{pp}: unsupported xformOp type {other:?} ({name})")),
            };
            let om = if inv {
                if om.determinant().abs() < 1e-300 {
                    return Err(format!("{pp}: {op} is singular and cannot be inverted"));
                }
                om.inverse()
            } else {
                om
            };
            // ops listed first are outermost
            m *= om;
        }
        Ok((m, reset))
    }

    /// Local-to-world (memoised down the hierarchy).
    pub(super) fn world(&mut self, path: &sdf::Path) -> R<DMat4> {
        if path.is_abs_root() {
            return Ok(DMat4::IDENTITY);
        }
        if let Some(m) = self.xf.get(path.as_str()) {
            return Ok(*m);
        }
        let prim = self.stage.prim(path.clone());
        let (local, reset) = self.local_xform(&prim)?;
        let m = if reset {
            local
        } else {
            let parent = path.parent().unwrap_or_else(sdf::Path::abs_root);
            self.world(&parent)? * local
        };
        self.xf.insert(path.as_str().to_string(), m);
        Ok(m)
    }

    /// Whether the prim or an ancestor is invisible or has a non-render
    /// purpose.
    pub(super) fn hidden(&self, path: &sdf::Path) -> R<bool> {
        for a in path.ancestors() {
            if a.is_abs_root() {
                break;
            }
            let p = self.stage.prim(a.clone());
            if self.token(&p, "visibility")?.as_deref() == Some("invisible") {
                return Ok(true);
            }
            if matches!(
                self.token(&p, "purpose")?.as_deref(),
                Some("guide" | "proxy")
            ) {
                return Ok(true);
            }
        }
        Ok(false)
    }

    fn prim(&mut self, path: &sdf::Path) -> R<()> {
        let prim = self.stage.prim(path.clone());
        let pp = path.as_str().to_string();
        let ty = prim
            .type_name()
            .map_err(|e| format!("{pp}: {e:#}"))?
            .map(|t| t.as_str().to_string())
            .unwrap_or_default();
        // an instance's children are its prototype's (traversal stops here)
        if prim.is_instance().map_err(|e| format!("{pp}: {e:#}"))? {
            self.native_instance(&prim)?;
        }
        self.prim_of_type(&prim, path, &pp, &ty)
    }

    /// Read one prim by its type (geometry, camera, light, settings).
    pub(super) fn prim_of_type(
        &mut self,
        prim: &usd::Prim,
        path: &sdf::Path,
        pp: &str,
        ty: &str,
    ) -> R<()> {
        let prim = prim.clone();
        match ty {
            "" | "Xform" | "Scope" | "Material" | "Shader" | "NodeGraph" | "RenderProduct"
            | "RenderVar" => Ok(()),
            "Mesh" | "Sphere" | "Cylinder" | "Plane" | "Cube" | "Cone" | "Capsule" => {
                if self.hidden(path)? {
                    return Ok(());
                }
                self.geometry(&prim, ty)
            }
            "PointInstancer" => {
                self.instancers.push(path.clone());
                if self.hidden(path)? {
                    return Ok(());
                }
                self.point_instancer(&prim)
            }
            "Camera" => {
                let cam = self.camera(&prim)?;
                self.cameras.push(cam);
                Ok(())
            }
            "DistantLight" | "SphereLight" | "RectLight" | "DiskLight" => {
                if self.hidden(path)? {
                    return Ok(());
                }
                self.light(&prim, ty)
            }
            "DomeLight" | "DomeLight_1" => {
                if self.hidden(path)? {
                    return Ok(());
                }
                self.dome_light(&prim, ty)
            }
            "RenderSettings" => {
                if let Some(v) = self.val(&prim, "resolution")? {
                    let r = vector(&v)
                        .filter(|r| r.len() == 2 && r.iter().all(|x| (1.0..=65536.0).contains(x)))
                        .ok_or_else(|| bad(&prim, "resolution", "int2 in 1..65536", &v))?;
                    self.scene.resolution = Some([r[0] as u32, r[1] as u32]);
                }
                let t = prim
                    .relationship("camera")
                    .targets()
                    .map_err(|e| format!("{pp}.camera: {e:#}"))?;
                if let Some(t) = t.first() {
                    self.settings_camera = Some(t.as_str().to_string());
                }
                Ok(())
            }
            "GeomSubset" => {
                // read by the parent Mesh (per-face materials, see `subsets`)
                let parent = path.parent().unwrap_or_else(sdf::Path::abs_root);
                let pty = self
                    .stage
                    .prim(parent)
                    .type_name()
                    .map_err(|e| format!("{pp}: {e:#}"))?
                    .map(|t| t.as_str().to_string());
                if pty.as_deref() != Some("Mesh") {
                    self.warn(format!(
                        "{pp}: GeomSubset whose parent is not a Mesh is not supported; skipped"
                    ));
                }
                Ok(())
            }
            other => {
                self.warn(format!("{pp}: prim type {other} is not supported; skipped"));
                Ok(())
            }
        }
    }

    fn camera(&mut self, prim: &usd::Prim) -> R<CameraDesc> {
        let pp = prim.path().as_str().to_string();
        let projection = match self.token(prim, "projection")?.as_deref() {
            None | Some("perspective") => Projection::Perspective,
            Some("orthographic") => Projection::Orthographic,
            Some(p) => {
                return Err(format!(
                    "{pp}: projection {p:?} is not perspective or orthographic"
                ));
            }
        };
        let d = CameraDesc::default();
        let clip = self.vec_or(prim, "clippingRange", &d.clipping_range)?;
        Ok(CameraDesc {
            path: pp,
            to_world: self.world(prim.path())?,
            focal_length: self.f64_or(prim, "focalLength", d.focal_length)?,
            horizontal_aperture: self.f64_or(prim, "horizontalAperture", d.horizontal_aperture)?,
            vertical_aperture: self.f64_or(prim, "verticalAperture", d.vertical_aperture)?,
            horizontal_aperture_offset: self.f64_or(prim, "horizontalApertureOffset", 0.0)?,
            vertical_aperture_offset: self.f64_or(prim, "verticalApertureOffset", 0.0)?,
            clipping_range: [clip[0], clip[1]],
            projection,
        })
    }

    /// `intensity * 2^exposure * color` of a UsdLux light (linear RGB).
    pub(super) fn light_radiance(&mut self, prim: &usd::Prim) -> R<[f64; 3]> {
        let pp = prim.path().as_str().to_string();
        let intensity = self.lux_f64(prim, "intensity", 1.0)?;
        let exposure = self.lux_f64(prim, "exposure", 0.0)?;
        let colour = match self.val(prim, "inputs:color")? {
            Some(_) => self.vec_or(prim, "inputs:color", &[1.0; 3])?,
            None => self.vec_or(prim, "color", &[1.0; 3])?,
        };
        if self.bool_or(prim, "inputs:enableColorTemperature", false)? {
            self.warn(format!(
                "{pp}: colour temperature is not supported; ignored"
            ));
        }
        // the LightAPI's diffuse multiplier (the renderer shades diffuse only)
        let diffuse = self.lux_f64(prim, "diffuse", 1.0)?;
        let k = intensity * exposure.exp2() * diffuse;
        let radiance = [colour[0] * k, colour[1] * k, colour[2] * k];
        if !radiance.iter().all(|x| x.is_finite()) {
            return Err(format!("{pp}: light intensity is not finite"));
        }
        Ok(radiance)
    }

    /// A UsdLux number input (`inputs:NAME`, else the pre-connectable
    /// `NAME`), `default` if neither is authored.
    pub(super) fn lux_f64(&self, prim: &usd::Prim, name: &str, default: f64) -> R<f64> {
        match self.val(prim, &format!("inputs:{name}"))? {
            Some(_) => self.f64_or(prim, &format!("inputs:{name}"), default),
            None => self.f64_or(prim, name, default),
        }
    }

    fn light(&mut self, prim: &usd::Prim, ty: &str) -> R<()> {
        let pp = prim.path().as_str().to_string();
        let radiance = self.light_radiance(prim)?;
        let shadows = self.bool_or(prim, "inputs:shadow:enable", true)?;
        let m = self.world(prim.path())?;
        let kind = if ty == "DistantLight" {
            let d = m
                .transform_vector3(DVec3::Z)
                .try_normalize()
                .ok_or_else(|| format!("{pp}: light transform is singular"))?;
            LightKind::Distant { to_light: d }
        } else {
            // SphereLight, RectLight, DiskLight: area lights (super::lights)
            self.area_light_kind(prim, ty, m)?
        };
        let radiance = self.area_normalised(prim, &kind, radiance)?;
        self.scene.lights.push(Light {
            path: pp,
            kind,
            radiance,
            shadows,
        });
        Ok(())
    }

    pub(super) fn geometry(&mut self, prim: &usd::Prim, ty: &str) -> R<()> {
        let pp = prim.path().as_str().to_string();
        let to_world = self.world(prim.path())?;
        let material = self.material(prim)?;
        let axis = |l: &Self| -> R<Axis> {
            match l.token(prim, "axis")? {
                None => Ok(Axis::Z),
                Some(a) => {
                    Axis::from_token(&a).ok_or_else(|| format!("{pp}.axis: {a:?} is not X, Y or Z"))
                }
            }
        };
        let pos = |x: f64, n: &str| -> R<f64> {
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err(format!("{pp}.{n}: {x} must be > 0"))
            }
        };
        let shape = match ty {
            "Sphere" => Shape::Sphere {
                radius: pos(self.f64_or(prim, "radius", 1.0)?, "radius")?,
            },
            "Cylinder" => Shape::Cylinder {
                radius: pos(self.f64_or(prim, "radius", 1.0)?, "radius")?,
                height: pos(self.f64_or(prim, "height", 2.0)?, "height")?,
                axis: axis(self)?,
            },
            "Plane" => Shape::Plane {
                width: pos(self.f64_or(prim, "width", 2.0)?, "width")?,
                length: pos(self.f64_or(prim, "length", 2.0)?, "length")?,
                axis: axis(self)?,
                infinite: self.bool_or(prim, "fragtex:infinite", false)?,
            },
            "Cube" => Shape::Mesh(super::shapes::cube(pos(
                self.f64_or(prim, "size", 2.0)?,
                "size",
            )?)),
            "Cone" => {
                self.warn(format!(
                    "{pp}: Cone rendered as a mesh of {} side facets (polygonal silhouette)",
                    super::shapes::SEGMENTS
                ));
                Shape::Mesh(super::shapes::cone(
                    pos(self.f64_or(prim, "radius", 1.0)?, "radius")?,
                    pos(self.f64_or(prim, "height", 2.0)?, "height")?,
                    axis(self)?,
                ))
            }
            "Capsule" => {
                self.warn(format!(
                    "{pp}: Capsule rendered as a mesh of {} x {} facets (polygonal silhouette)",
                    super::shapes::SEGMENTS,
                    super::shapes::RINGS
                ));
                Shape::Mesh(super::shapes::capsule(
                    pos(self.f64_or(prim, "radius", 0.5)?, "radius")?,
                    pos(self.f64_or(prim, "height", 1.0)?, "height")?,
                    axis(self)?,
                ))
            }
            _ => {
                let subsets = self.subsets(prim)?;
                // the primvar the materials read: the mesh's, else the first
                // textured subset's
                let varname = std::iter::once(&material)
                    .chain(subsets.iter().map(|s| &s.material))
                    .find_map(|m| m.texture.as_ref().map(|t| t.varname.clone()))
                    .unwrap_or_else(|| "st".to_string());
                let want_st = std::iter::once(&material)
                    .chain(subsets.iter().map(|s| &s.material))
                    .any(|m| m.texture.is_some());
                for sub in &subsets {
                    if let Some(t) = &sub.material.texture
                        && t.varname != varname
                    {
                        self.warn(format!(
                            "{}: material reads primvar {:?}, the mesh's other materials {varname:?}; {varname:?} used",
                            sub.path, t.varname
                        ));
                    }
                }
                let (mesh, tri_face, nface) = self.mesh(prim, &varname, want_st)?;
                if !subsets.is_empty() {
                    return self.push_subsets(prim, mesh, &tri_face, nface, subsets, material);
                }
                Shape::Mesh(mesh)
            }
        };
        let mapping = self.mapping(prim)?;
        self.push_prim(pp, shape, to_world, mapping, material);
        Ok(())
    }

    /// `F1` of a prim: natural, or the `fragtex:mapping` override.
    fn mapping(&mut self, prim: &usd::Prim) -> R<Mapping> {
        let pp = prim.path().as_str().to_string();
        Ok(match self.token(prim, "fragtex:mapping")?.as_deref() {
            None | Some("natural") => Mapping::Natural,
            Some("planar") => {
                let s = self.vec_or(prim, "fragtex:planarS", &[1.0, 0.0, 0.0, 0.0])?;
                let t = self.vec_or(prim, "fragtex:planarT", &[0.0, 1.0, 0.0, 0.0])?;
                Mapping::Planar {
                    s: [s[0], s[1], s[2], s[3]],
                    t: [t[0], t[1], t[2], t[3]],
                }
            }
            Some(o) => {
                self.warn(format!(
                    "{pp}: fragtex:mapping {o:?} is not supported (natural, planar); natural used"
                ));
                Mapping::Natural
            }
        })
    }

    fn push_prim(
        &mut self,
        pp: String,
        shape: Shape,
        to_world: DMat4,
        mapping: Mapping,
        material: Material,
    ) {
        if let Shape::Mesh(m) = &shape
            && m.st.is_none()
            && material.texture.is_some()
            && mapping == Mapping::Natural
        {
            self.warn(format!(
                "{pp}: textured mesh has no st primvar; texture sampled at st = (0, 0)"
            ));
        }
        self.scene.prims.push(Prim {
            path: pp,
            shape,
            to_world,
            mapping,
            material,
        });
    }

    /// The mesh's `GeomSubset` children of the `materialBind` family with
    /// face elements, each with its bound material (its own binding, else
    /// the mesh's). Subsets of other families are not materials and are
    /// left alone; a binding on one is warned about.
    fn subsets(&mut self, prim: &usd::Prim) -> R<Vec<Subset>> {
        let pp = prim.path().as_str().to_string();
        let mut out = Vec::new();
        let children = prim.children().map_err(|e| format!("{pp}: {e:#}"))?;
        for c in children {
            let ty = c.type_name().map_err(|e| format!("{pp}: {e:#}"))?;
            if ty.as_ref().map(|t| t.as_str()) != Some("GeomSubset") {
                continue;
            }
            let cp = c.path().as_str().to_string();
            let bound = !c
                .relationship("material:binding")
                .targets()
                .map_err(|e| format!("{cp}.material:binding: {e:#}"))?
                .is_empty();
            let family = self.token(&c, "familyName")?.unwrap_or_default();
            if family != "materialBind" {
                if bound {
                    self.warn(format!(
                        "{cp}: material:binding on a GeomSubset of family {family:?}, not \"materialBind\"; ignored"
                    ));
                }
                continue;
            }
            let element = self
                .token(&c, "elementType")?
                .unwrap_or_else(|| "face".into());
            if element != "face" {
                self.warn(format!(
                    "{cp}: GeomSubset elementType {element:?} is not supported (face only); skipped"
                ));
                continue;
            }
            let indices = match self.val(&c, "indices")? {
                None => Vec::new(),
                Some(v) => int_array(&v).ok_or_else(|| bad(&c, "indices", "int[]", &v))?,
            };
            let material = self.material(&c)?;
            out.push(Subset {
                path: cp,
                indices,
                material,
            });
        }
        Ok(out)
    }

    /// Push a mesh split by its material subsets: one prim per subset (named
    /// by the subset's path) holding the subset's faces, and one for the
    /// faces in no subset (the mesh's path and material). A face listed in
    /// two subsets goes to the first (with a warning).
    fn push_subsets(
        &mut self,
        prim: &usd::Prim,
        mesh: MeshData,
        tri_face: &[u32],
        nface: usize,
        subsets: Vec<Subset>,
        material: Material,
    ) -> R<()> {
        let pp = prim.path().as_str().to_string();
        let to_world = self.world(prim.path())?;
        let mapping = self.mapping(prim)?;
        // owner[face]: index of its subset, or subsets.len() for none
        let none = subsets.len() as u32;
        let mut owner = vec![none; nface];
        for (k, sub) in subsets.iter().enumerate() {
            for &i in &sub.indices {
                if i < 0 || i as usize >= nface {
                    return Err(format!(
                        "{}: indices holds {i}, outside the mesh's {nface} faces",
                        sub.path
                    ));
                }
                let o = &mut owner[i as usize];
                if *o == none {
                    *o = k as u32;
                } else if *o != k as u32 {
                    self.warn(format!(
                        "{}: face {i} is also in {}; the first subset's material used",
                        sub.path, subsets[*o as usize].path
                    ));
                }
            }
        }
        let groups = subsets
            .into_iter()
            .map(|s| (s.path, s.material))
            .chain(std::iter::once((pp, material)));
        for (k, (path, mat)) in groups.enumerate() {
            let keep: Vec<usize> = (0..mesh.triangles.len())
                .filter(|&t| owner[tri_face[t] as usize] == k as u32)
                .collect();
            if keep.is_empty() {
                continue;
            }
            let triangles: Vec<[u32; 3]> = keep.iter().map(|&t| mesh.triangles[t]).collect();
            let st = mesh
                .st
                .as_ref()
                .map(|st| keep.iter().map(|&t| st[t]).collect::<Vec<_>>());
            let charts = match &st {
                Some(st) => charts(&mesh.points, &triangles, st),
                None => vec![0; triangles.len()],
            };
            let part = MeshData {
                points: mesh.points.clone(),
                triangles,
                st,
                charts,
                st_flat: mesh.st_flat.clone(),
            };
            self.push_prim(path, Shape::Mesh(part), to_world, mapping.clone(), mat);
        }
        Ok(())
    }

    /// The mesh, the face each triangle came from, and the face count.
    fn mesh(
        &mut self,
        prim: &usd::Prim,
        varname: &str,
        want_st: bool,
    ) -> R<(MeshData, Vec<u32>, usize)> {
        let pp = prim.path().as_str().to_string();
        let points = match self.val(prim, "points")? {
            None => Vec::new(),
            Some(v) => vec3_array(&v).ok_or_else(|| bad(prim, "points", "point3f[]", &v))?,
        };
        let ints = |l: &Self, n: &str| -> R<Vec<i64>> {
            match l.val(prim, n)? {
                None => Ok(Vec::new()),
                Some(v) => int_array(&v).ok_or_else(|| bad(prim, n, "int[]", &v)),
            }
        };
        let counts = ints(self, "faceVertexCounts")?;
        let indices = ints(self, "faceVertexIndices")?;
        let total: i64 = counts.iter().map(|&c| c.max(0)).sum();
        if counts.iter().any(|&c| c < 0) || total != indices.len() as i64 {
            return Err(format!(
                "{pp}: faceVertexCounts sum to {total} but there are {} faceVertexIndices",
                indices.len()
            ));
        }
        if let Some(bad_i) = indices
            .iter()
            .find(|&&i| i < 0 || i as usize >= points.len())
        {
            return Err(format!(
                "{pp}: faceVertexIndices holds {bad_i}, outside the {} points",
                points.len()
            ));
        }
        if !points.iter().all(|p| p.is_finite()) {
            return Err(format!("{pp}: points are not all finite"));
        }
        if let Some(s) = self.token(prim, "subdivisionScheme")?
            && s != "none"
        {
            self.warn(format!(
                "{pp}: subdivisionScheme {s:?} is not supported; rendered as its polygonal cage"
            ));
        } else if self.val(prim, "subdivisionScheme")?.is_none() {
            self.warn(format!(
                "{pp}: subdivisionScheme unauthored (USD default catmullClark); rendered as its polygonal cage"
            ));
        }
        // st primvar
        let st_name = format!("primvars:{varname}");
        let st_raw = match self.val(prim, &st_name)? {
            None => None,
            Some(v) => Some(vec2_array(&v).ok_or_else(|| bad(prim, &st_name, "texCoord2f[]", &v))?),
        };
        let interp = prim
            .attribute(st_name.as_str())
            .get_metadata::<sdf::Value>("interpolation")
            .ok()
            .flatten()
            .and_then(|v| token(&v))
            .unwrap_or_else(|| "constant".to_string());
        let st_idx = match self.val(prim, &format!("{st_name}:indices"))? {
            None => None,
            Some(v) => Some(
                int_array(&v)
                    .ok_or_else(|| bad(prim, &format!("{st_name}:indices"), "int[]", &v))?,
            ),
        };
        let st_flat = match (&st_raw, st_idx) {
            (Some(vals), Some(idx)) => {
                if let Some(i) = idx.iter().find(|&&i| i < 0 || i as usize >= vals.len()) {
                    return Err(format!(
                        "{pp}: {st_name}:indices holds {i}, outside the {} values",
                        vals.len()
                    ));
                }
                Some(idx.iter().map(|&i| vals[i as usize]).collect::<Vec<_>>())
            }
            (Some(vals), None) => Some(vals.clone()),
            _ => None,
        };
        let nface = counts.len();
        let need = match interp.as_str() {
            "constant" => 1,
            "uniform" => nface,
            "vertex" | "varying" => points.len(),
            "faceVarying" => indices.len(),
            other => {
                return Err(format!(
                    "{pp}: {st_name} has unknown interpolation {other:?}"
                ));
            }
        };
        if let Some(f) = &st_flat
            && f.len() < need
        {
            return Err(format!(
                "{pp}: {st_name} ({interp}) has {} values, needs {need}",
                f.len()
            ));
        }
        if want_st && st_flat.is_none() && varname != "st" {
            self.warn(format!(
                "{pp}: primvar {varname:?} read by the material is missing"
            ));
        }
        let mut triangles = Vec::new();
        let mut tri_st = Vec::new();
        let mut tri_face = Vec::new();
        let mut fv = 0usize;
        for (face, &c) in counts.iter().enumerate() {
            let c = c as usize;
            if c < 3 {
                self.warn(format!("{pp}: face {face} has {c} vertices; skipped"));
                fv += c;
                continue;
            }
            let st_at = |k: usize| -> DVec2 {
                let Some(f) = &st_flat else {
                    return DVec2::ZERO;
                };
                match interp.as_str() {
                    "constant" => f[0],
                    "uniform" => f[face],
                    "vertex" | "varying" => f[indices[fv + k] as usize],
                    _ => f[fv + k],
                }
            };
            for k in 1..c - 1 {
                triangles.push([0, k, k + 1].map(|j| indices[fv + j] as u32));
                tri_st.push([st_at(0), st_at(k), st_at(k + 1)]);
                tri_face.push(face as u32);
            }
            fv += c;
        }
        let charts = charts(&points, &triangles, &tri_st);
        let mesh = MeshData {
            points,
            triangles,
            st: st_flat.is_some().then_some(tri_st),
            charts,
            st_flat: st_flat.map(|f| (interp, f)),
        };
        Ok((mesh, tri_face, nface))
    }

    /// Bound material (direct or inherited) as a `UsdPreviewSurface`.
    pub(super) fn material(&mut self, prim: &usd::Prim) -> R<Material> {
        let mut target = None;
        for a in prim.path().ancestors() {
            if a.is_abs_root() {
                break;
            }
            let p = self.stage.prim(a.clone());
            let t = p
                .relationship("material:binding")
                .targets()
                .map_err(|e| format!("{}.material:binding: {e:#}", a.as_str()))?;
            if let Some(t) = t.into_iter().next() {
                target = Some(t);
                break;
            }
        }
        let default = Material {
            diffuse: [0.18; 3],
            ..Material::default()
        };
        let Some(mpath) = target else {
            return Ok(default);
        };
        let ms = mpath.as_str().to_string();
        let mat = self.stage.prim(mpath.clone());
        let mut m = Material {
            path: Some(ms.clone()),
            ..default
        };
        let surf = self.source(&mat, "outputs:surface")?;
        let Some((shader, _)) = surf else {
            self.warn(format!(
                "{ms}: material has no outputs:surface connection; grey used"
            ));
            return Ok(m);
        };
        let id = self.token(&shader, "info:id")?.unwrap_or_default();
        let sp = shader.path().as_str().to_string();
        if id != "UsdPreviewSurface" {
            self.warn(format!(
                "{sp}: surface shader {id:?} is not UsdPreviewSurface; grey used"
            ));
            return Ok(m);
        }
        // opacity, opacityThreshold, emissiveColor, normal (super::materials)
        self.surface_extras(&shader, &mut m)?;
        match self.source(&shader, "inputs:diffuseColor")? {
            None => {
                let d = self.vec_or(&shader, "inputs:diffuseColor", &[0.18; 3])?;
                m.diffuse = [d[0], d[1], d[2]];
            }
            Some((tex, output)) => {
                let tid = self.token(&tex, "info:id")?.unwrap_or_default();
                let tp = tex.path().as_str().to_string();
                if tid != "UsdUVTexture" {
                    self.warn(format!(
                        "{tp}: diffuseColor source {tid:?} is not UsdUVTexture; grey used"
                    ));
                } else {
                    if output != "rgb" {
                        self.warn(format!(
                            "{tp}: output {output:?} feeds diffuseColor; only outputs:rgb is supported, rgb used"
                        ));
                    }
                    m.texture = Some(self.texture(&tex)?);
                }
            }
        }
        Ok(m)
    }

    pub(super) fn texture(&mut self, tex: &usd::Prim) -> R<TextureRef> {
        let tp = tex.path().as_str().to_string();
        let (authored, file) = match self.val(tex, "inputs:file")? {
            Some(sdf::Value::AssetPath(a)) => {
                let auth = a.asset_path().to_string();
                let resolved = a.resolved_path().map(PathBuf::from);
                let file = resolved.unwrap_or_else(|| self.resolve(&auth));
                (auth, file)
            }
            Some(sdf::Value::String(s)) => (s.clone(), self.resolve(&s)),
            Some(v) => return Err(bad(tex, "inputs:file", "an asset", &v)),
            None => (String::new(), PathBuf::new()),
        };
        let wrap = |l: &mut Self, n: &str| -> R<Wrap> {
            let w = l
                .token(tex, n)?
                .unwrap_or_else(|| "useMetadata".to_string());
            Ok(match w.as_str() {
                // PNG/JPEG/EXR carry no wrap metadata here; USD's fallback is black
                "useMetadata" => Wrap::Black,
                other => Wrap::from_name(other).unwrap_or_else(|| {
                    l.warn(format!("{tp}.{n}: unknown wrap {other:?}; black used"));
                    Wrap::Black
                }),
            })
        };
        let ws = wrap(self, "inputs:wrapS")?;
        let wt = wrap(self, "inputs:wrapT")?;
        let v4 = |l: &Self, n: &str, d: [f64; 4]| -> R<[f64; 4]> {
            let v = l.vec_or(tex, n, &d)?;
            Ok([v[0], v[1], v[2], v[3]])
        };
        let colour_space = match self.token(tex, "inputs:sourceColorSpace")?.as_deref() {
            Some("raw") => ColourSpace::Linear,
            None | Some("auto" | "sRGB") => ColourSpace::Srgb,
            Some(o) => {
                self.warn(format!(
                    "{tp}.inputs:sourceColorSpace {o:?} unknown; sRGB used"
                ));
                ColourSpace::Srgb
            }
        };
        let mut transform = Affine2::default();
        let mut varname = "st".to_string();
        let mut src = self.source(tex, "inputs:st")?;
        for _ in 0..4 {
            let Some((p, _)) = src.take() else { break };
            let id = self.token(&p, "info:id")?.unwrap_or_default();
            let path = p.path().as_str().to_string();
            if id == "UsdTransform2d" {
                let s = self.vec_or(&p, "inputs:scale", &[1.0, 1.0])?;
                let r = self.f64_or(&p, "inputs:rotation", 0.0)?;
                let t = self.vec_or(&p, "inputs:translation", &[0.0, 0.0])?;
                transform = Affine2::usd_transform2d([s[0], s[1]], r, [t[0], t[1]]);
                src = self.source(&p, "inputs:in")?;
            } else if id.starts_with("UsdPrimvarReader") {
                if let Some(v) = self.token(&p, "inputs:varname")? {
                    varname = v;
                }
            } else {
                self.warn(format!("{path}: st source {id:?} not supported; st used"));
            }
        }
        Ok(TextureRef {
            shader: tp,
            authored,
            file,
            wrap: [ws, wt],
            fallback: v4(self, "inputs:fallback", [0.0, 0.0, 0.0, 1.0])?,
            scale: v4(self, "inputs:scale", [1.0; 4])?,
            bias: v4(self, "inputs:bias", [0.0; 4])?,
            colour_space,
            transform,
            varname,
            make_with: self.token(tex, "fragtex:makeWith")?,
        })
    }

    pub(super) fn resolve(&self, authored: &str) -> PathBuf {
        if let Some(z) = &self.usdz {
            return PathBuf::from(format!("{}[{authored}]", z.display()));
        }
        let p = Path::new(authored);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.dir.join(p)
        }
    }

    /// The prim and output name an input is connected to.
    pub(super) fn source(&self, prim: &usd::Prim, input: &str) -> R<Option<(usd::Prim, String)>> {
        let c = prim
            .attribute(input)
            .connections()
            .map_err(|e| format!("{}.{input}: {e:#}", prim.path().as_str()))?;
        Ok(c.first().map(|p| {
            let out = p
                .split_property()
                .map(|(_, n)| n.strip_prefix("outputs:").unwrap_or(n).to_string())
                .unwrap_or_default();
            (self.stage.prim(p.prim_path()), out)
        }))
    }

    fn finish(mut self) -> R<Scene> {
        let cam = match &self.settings_camera {
            Some(c) => self
                .cameras
                .iter()
                .find(|d| &d.path == c)
                .cloned()
                .ok_or_else(|| format!("RenderSettings camera {c} is not a Camera prim"))?,
            None => match self.cameras.first().cloned() {
                Some(first) => {
                    if self.cameras.len() > 1 {
                        let n = self.cameras.len();
                        self.warn(format!(
                            "{}: {n} cameras and no RenderSettings.camera; this one used (--camera picks another)",
                            first.path
                        ));
                    }
                    first
                }
                None => {
                    // usdrecord's free camera (super::framing)
                    let (cam, how) = super::framing::default_camera(&self.scene, self.up_axis);
                    self.warn(format!(
                        "{}: the scene has no Camera prim; {how}",
                        self.scene.source.display()
                    ));
                    self.scene.default_camera = true;
                    cam
                }
            },
        };
        self.scene.camera = cam;
        self.scene.cameras = std::mem::take(&mut self.cameras);
        let sampled = self.sampled.take();
        if let Some(first) = sampled.iter().next() {
            let at = match self.at {
                ReadAt::Given(t) => format!("at time code {t}"),
                ReadAt::Start(t) => format!("at startTimeCode {t}"),
                ReadAt::Earliest => "at their earliest samples (no startTimeCode)".to_string(),
            };
            let n = sampled.len();
            self.warn(format!(
                "{first}: {n} time-sampled attribute(s) read {at}; one frame is rendered, no motion blur"
            ));
        }
        Ok(self.scene)
    }
}

pub(super) fn bad(prim: &usd::Prim, name: &str, want: &str, got: &sdf::Value) -> String {
    let mut g = format!("{got:?}");
    g.truncate(60);
    format!(
        "{}.{name}: expected {want}, found {g}",
        prim.path().as_str()
    )
}

pub(super) fn scalar(v: &sdf::Value) -> Option<f64> {
    use sdf::Value as V;
    Some(match v {
        V::Double(x) => *x,
        V::Float(x) => f64::from(*x),
        V::Half(x) => f64::from(x.to_f32()),
        V::Int(x) => f64::from(*x),
        V::Int64(x) => *x as f64,
        V::Uint(x) => f64::from(*x),
        V::Uchar(x) => f64::from(*x),
        _ => return None,
    })
}

/// Small vectors and quaternions as numbers (quaternions real part first).
pub(super) fn vector(v: &sdf::Value) -> Option<Vec<f64>> {
    use sdf::Value as V;
    Some(match v {
        V::Vec2f(a) => vec![a.x.into(), a.y.into()],
        V::Vec2d(a) => vec![a.x, a.y],
        V::Vec2h(a) => vec![f64::from(a.x.to_f32()), f64::from(a.y.to_f32())],
        V::Vec2i(a) => vec![a.x.into(), a.y.into()],
        V::Vec3f(a) => vec![a.x.into(), a.y.into(), a.z.into()],
        V::Vec3d(a) => vec![a.x, a.y, a.z],
        V::Vec3h(a) => vec![
            f64::from(a.x.to_f32()),
            f64::from(a.y.to_f32()),
            f64::from(a.z.to_f32()),
        ],
        V::Vec4f(a) => vec![a.x.into(), a.y.into(), a.z.into(), a.w.into()],
        V::Vec4d(a) => vec![a.x, a.y, a.z, a.w],
        V::Vec4h(a) => vec![
            f64::from(a.x.to_f32()),
            f64::from(a.y.to_f32()),
            f64::from(a.z.to_f32()),
            f64::from(a.w.to_f32()),
        ],
        V::Quatf(q) => vec![q.w.into(), q.x.into(), q.y.into(), q.z.into()],
        V::Quatd(q) => vec![q.w, q.x, q.y, q.z],
        V::FloatVec(a) => a.iter().map(|&x| f64::from(x)).collect(),
        V::DoubleVec(a) => a.clone(),
        V::IntVec(a) => a.iter().map(|&x| f64::from(x)).collect(),
        other => vec![scalar(other)?],
    })
}

pub(super) fn token(v: &sdf::Value) -> Option<String> {
    match v {
        sdf::Value::Token(t) => Some(t.as_str().to_string()),
        sdf::Value::String(s) => Some(s.clone()),
        _ => None,
    }
}

pub(super) fn int_array(v: &sdf::Value) -> Option<Vec<i64>> {
    use sdf::Value as V;
    Some(match v {
        V::IntVec(a) => a.iter().map(|&x| i64::from(x)).collect(),
        V::Int64Vec(a) => a.clone(),
        V::UintVec(a) => a.iter().map(|&x| i64::from(x)).collect(),
        _ => return None,
    })
}

pub(super) fn vec3_array(v: &sdf::Value) -> Option<Vec<DVec3>> {
    use sdf::Value as V;
    Some(match v {
        V::Vec3fVec(a) => a
            .iter()
            .map(|p| DVec3::new(p.x.into(), p.y.into(), p.z.into()))
            .collect(),
        V::Vec3dVec(a) => a.iter().map(|p| DVec3::new(p.x, p.y, p.z)).collect(),
        V::Vec3hVec(a) => a
            .iter()
            .map(|p| {
                DVec3::new(
                    p.x.to_f32().into(),
                    p.y.to_f32().into(),
                    p.z.to_f32().into(),
                )
            })
            .collect(),
        _ => return None,
    })
}

fn vec2_array(v: &sdf::Value) -> Option<Vec<DVec2>> {
    use sdf::Value as V;
    Some(match v {
        V::Vec2fVec(a) => a
            .iter()
            .map(|p| DVec2::new(p.x.into(), p.y.into()))
            .collect(),
        V::Vec2dVec(a) => a.iter().map(|p| DVec2::new(p.x, p.y)).collect(),
        V::Vec2hVec(a) => a
            .iter()
            .map(|p| DVec2::new(p.x.to_f32().into(), p.y.to_f32().into()))
            .collect(),
        _ => return None,
    })
}
