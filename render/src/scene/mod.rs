//! The renderer's internal scene: what a loader ([`usd`]) understood.
//!
//! All geometry is stored in each primitive's **local** space with its
//! local-to-world matrix (column vectors, `p_world = to_world * p_local`);
//! world space is right-handed, in the stage's units. Texture coordinates are
//! USD `st` (tile units, `t` up); see [`crate::mapping`].

pub mod charts;
pub mod framing;
pub mod guard;
pub mod instancing;
pub mod isolate;
pub mod lights;
pub mod materials;
pub mod shapes;
pub mod usd;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use glam::{DMat4, DVec2, DVec3};

use crate::camera::CameraDesc;
use crate::mapping::{Affine2, Axis, Mapping};
use fragtex::lookup::wrap::Wrap;
use fragtex::texture::colour::ColourSpace;
pub use instancing::{Instance, Prototype};
pub use lights::DomeLight;
pub use materials::{Channel, ColourInput, Opacity};

/// A loaded scene. Serialisable (postcard) so the isolated loader
/// ([`isolate`]) can hand it back from its child process.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Scene {
    /// Renderable primitives, in traversal order. The members of a
    /// [`Prototype`] are here too, their `to_world` then in the prototype's
    /// own space; only its [`Instance`]s place them in the world.
    pub prims: Vec<Prim>,
    /// The camera the scene renders from: the `RenderSettings` camera, else
    /// the first `Camera` prim, else the default camera framing the stage
    /// ([`framing`], `default_camera`).
    pub camera: CameraDesc,
    /// Every `Camera` prim, in traversal order ([`Scene::select_camera`]).
    pub cameras: Vec<CameraDesc>,
    /// `camera` is the default framing camera (the scene has no `Camera`).
    pub default_camera: bool,
    /// Distant, sphere, rect and disk lights (the dome is `dome`).
    pub lights: Vec<Light>,
    /// The `DomeLight`, if any (the first, if several).
    pub dome: Option<DomeLight>,
    /// Shared geometry of `PointInstancer`s and native (`instanceable`)
    /// instancing.
    pub prototypes: Vec<Prototype>,
    /// Placements of the prototypes in the world.
    pub instances: Vec<Instance>,
    /// Image size the scene asks for (`RenderSettings.resolution`).
    pub resolution: Option<[u32; 2]>,
    /// Things the loader skipped or approximated, each naming its prim.
    pub warnings: Vec<String>,
    /// The file loaded.
    pub source: PathBuf,
}

/// One renderable primitive.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Prim {
    /// Scene path (`/World/Plane`).
    pub path: String,
    pub shape: Shape,
    /// Local-to-world, column vectors.
    pub to_world: DMat4,
    pub mapping: Mapping,
    pub material: Material,
}

/// Geometry in local space.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Shape {
    Mesh(MeshData),
    Sphere {
        radius: f64,
    },
    /// Closed cylinder (side and both caps), centred on the origin.
    Cylinder {
        radius: f64,
        height: f64,
        axis: Axis,
    },
    /// `width` along `e1`, `length` along `e2` of the axis frame
    /// ([`Axis::frame`]); `infinite` (the `fragtex:infinite` attribute)
    /// ignores both.
    Plane {
        width: f64,
        length: f64,
        axis: Axis,
        infinite: bool,
    },
}

impl Shape {
    pub fn type_name(&self) -> &'static str {
        match self {
            Shape::Mesh(_) => "Mesh",
            Shape::Sphere { .. } => "Sphere",
            Shape::Cylinder { .. } => "Cylinder",
            Shape::Plane { .. } => "Plane",
        }
    }
}

/// A triangulated mesh.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MeshData {
    /// Local points.
    pub points: Vec<DVec3>,
    /// Triangles as point indices (polygons fan-triangulated).
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle corner texture coordinates (USD `st`), if the mesh has
    /// the primvar the material reads.
    pub st: Option<Vec<[DVec2; 3]>>,
    /// UV chart (island) of each triangle: triangles sharing an edge with the
    /// same `st` on both ends are in one chart, and charts cut by their own
    /// seam are split ([`charts::charts`]).
    pub charts: Vec<u32>,
    /// The st primvar as authored and flattened (indices resolved), with
    /// its interpolation, for `inspect`.
    pub st_flat: Option<(String, Vec<DVec2>)>,
}

/// A material: `UsdPreviewSurface` with its diffuse colour, opacity,
/// emission and normal map ([`materials`]).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Material {
    /// Material prim path, if bound.
    pub path: Option<String>,
    /// Constant diffuse colour (linear), used when no texture is connected.
    pub diffuse: [f64; 3],
    pub texture: Option<TextureRef>,
    /// `inputs:opacity`; `None`: opaque (USD default 1).
    pub opacity: Option<Opacity>,
    /// `inputs:opacityThreshold` (USD default 0): above 0 the material is a
    /// cutout, present where opacity >= threshold and absent elsewhere.
    pub opacity_threshold: f64,
    /// `inputs:emissiveColor` (linear RGB, added unlit); `None`: black.
    pub emission: Option<ColourInput>,
    /// `inputs:normal` from a `UsdUVTexture` (tangent space, after its
    /// scale and bias); `None`: the geometric normal.
    pub normal_map: Option<TextureRef>,
}

impl Material {
    /// Whether anything beyond the diffuse colour matters: opacity,
    /// emission or a normal map.
    pub fn has_extras(&self) -> bool {
        self.opacity.is_some() || self.emission.is_some() || self.normal_map.is_some()
    }

    /// Whether the material is a cutout (`opacityThreshold > 0` with an
    /// opacity).
    pub fn is_cutout(&self) -> bool {
        self.opacity.is_some() && self.opacity_threshold > 0.0
    }
}

/// A `UsdUVTexture` feeding the diffuse colour.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TextureRef {
    /// Shader prim path.
    pub shader: String,
    /// `inputs:file` as authored.
    pub authored: String,
    /// Resolved file to read; for a file inside a `.usdz` this is
    /// `package.usdz[inner/path.png]`.
    pub file: PathBuf,
    /// `[wrapS, wrapT]`.
    pub wrap: [Wrap; 2],
    /// Used when the file can't be read (linear RGBA).
    pub fallback: [f64; 4],
    /// `inputs:scale`, `inputs:bias` (RGBA).
    pub scale: [f64; 4],
    pub bias: [f64; 4],
    /// From `inputs:sourceColorSpace` (`raw` → linear).
    pub colour_space: ColourSpace,
    /// `F2` (identity without a `UsdTransform2d`).
    pub transform: Affine2,
    /// The primvar read for `st`.
    pub varname: String,
    /// `fragtex:makeWith` (custom, optional): the command that makes the
    /// file, for textures too large to ship (`examples/scenes`). A missing
    /// file that has one is an error naming it, not a fallback colour.
    pub make_with: Option<String>,
}

/// A light (UsdLux).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Light {
    pub path: String,
    pub kind: LightKind,
    /// `intensity * 2^exposure * color`, linear RGB; for an area light
    /// with `inputs:normalize` also divided by its world-space area. For
    /// area lights this is the radiance of the emitting surface.
    pub radiance: [f64; 3],
    /// `inputs:shadow:enable` (USD default true).
    pub shadows: bool,
}

/// Light geometry, world space, scene units ([`lights`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum LightKind {
    /// Unit vector, world, pointing **towards** the light (the light's
    /// local `+Z`). A hard light: one shadow ray.
    Distant { to_light: DVec3 },
    /// A sphere emitting from its whole surface (an area light): centre,
    /// radius (`inputs:radius` times the transform's mean scale).
    Sphere { position: DVec3, radius: f64 },
    /// A rectangle `width x height` centred on the light's origin in its
    /// local `XY` plane, emitting towards local `-Z` only; `to_world` is
    /// the light's local-to-world.
    Rect {
        to_world: DMat4,
        width: f64,
        height: f64,
    },
    /// A disk of `radius` in the light's local `XY` plane, emitting towards
    /// local `-Z` only.
    Disk { to_world: DMat4, radius: f64 },
}

impl LightKind {
    /// The UsdLux type name.
    pub fn type_name(&self) -> &'static str {
        match self {
            LightKind::Distant { .. } => "DistantLight",
            LightKind::Sphere { .. } => "SphereLight",
            LightKind::Rect { .. } => "RectLight",
            LightKind::Disk { .. } => "DiskLight",
        }
    }

    /// Whether the light has an area (soft shadows by sampling).
    pub fn is_area(&self) -> bool {
        !matches!(self, LightKind::Distant { .. })
    }
}

impl Scene {
    /// Whether any effect beyond the texture runs: lights or a dome make
    /// the renderer shade.
    pub fn is_lit(&self) -> bool {
        !self.lights.is_empty() || self.dome.is_some()
    }

    /// Render from the `Camera` prim at `path` instead (`--camera`). Errors
    /// name the cameras the scene has.
    pub fn select_camera(&mut self, path: &str) -> Result<(), String> {
        match self.cameras.iter().find(|c| c.path == path) {
            Some(c) => {
                self.camera = c.clone();
                self.default_camera = false;
                Ok(())
            }
            None => {
                let have: Vec<&str> = self.cameras.iter().map(|c| c.path.as_str()).collect();
                Err(if have.is_empty() {
                    format!("no Camera prim {path}: the scene has no Camera prims")
                } else {
                    format!("no Camera prim {path}: the scene has {}", have.join(", "))
                })
            }
        }
    }

    /// Whether prim `i` is a prototype member, placed only by instances.
    pub fn prototype_members(&self) -> Vec<bool> {
        let mut m = vec![false; self.prims.len()];
        for p in &self.prototypes {
            for &i in &p.prims {
                if let Some(x) = m.get_mut(i as usize) {
                    *x = true;
                }
            }
        }
        m
    }

    /// Image size in pixels for a requested width and/or height: both given
    /// are used as they are; one given takes the other from the scene's
    /// `RenderSettings.resolution` aspect, else the camera aperture aspect;
    /// neither gives the resolution, else 512 wide at the aperture aspect.
    /// Never 0 on a side.
    pub fn image_size(&self, width: Option<u32>, height: Option<u32>) -> (u32, u32) {
        let ap = self.camera.vertical_aperture / self.camera.horizontal_aperture;
        let ap = if ap.is_finite() && ap > 0.0 { ap } else { 0.75 };
        let side = |v: f64| (v.round().min(f64::from(u32::MAX)) as u32).max(1);
        match (width, height, self.resolution) {
            (Some(w), Some(h), _) => (w, h),
            (None, None, Some([w, h])) => (w, h),
            (Some(w), None, Some([rw, rh])) => {
                (w, side(f64::from(w) * f64::from(rh) / f64::from(rw)))
            }
            (None, Some(h), Some([rw, rh])) => {
                (side(f64::from(h) * f64::from(rw) / f64::from(rh)), h)
            }
            (Some(w), None, None) => (w, side(f64::from(w) * ap)),
            (None, Some(h), None) => (side(f64::from(h) / ap), h),
            (None, None, None) => (512, side(512.0 * ap)),
        }
    }
}
