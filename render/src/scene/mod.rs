//! The renderer's internal scene: what a loader ([`usd`]) understood.
//!
//! All geometry is stored in each primitive's **local** space with its
//! local-to-world matrix (column vectors, `p_world = to_world * p_local`);
//! world space is right-handed, in the stage's units. Texture coordinates are
//! USD `st` (tile units, `t` up); see [`crate::mapping`].

pub mod charts;
pub mod guard;
pub mod isolate;
pub mod shapes;
pub mod usd;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use glam::{DMat4, DVec2, DVec3};

use crate::camera::CameraDesc;
use crate::mapping::{Affine2, Axis, Mapping};
use fragtex::lookup::wrap::Wrap;
use fragtex::texture::colour::ColourSpace;

/// A loaded scene. Serialisable (postcard) so the isolated loader
/// ([`isolate`]) can hand it back from its child process.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Scene {
    /// Renderable primitives, in traversal order.
    pub prims: Vec<Prim>,
    /// The camera the scene renders from.
    pub camera: CameraDesc,
    pub lights: Vec<Light>,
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

/// A material: `UsdPreviewSurface` with its diffuse colour.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Material {
    /// Material prim path, if bound.
    pub path: Option<String>,
    /// Constant diffuse colour (linear), used when no texture is connected.
    pub diffuse: [f64; 3],
    pub texture: Option<TextureRef>,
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
    /// `intensity * 2^exposure * color`, linear RGB.
    pub radiance: [f64; 3],
    /// `inputs:shadow:enable` (USD default true).
    pub shadows: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum LightKind {
    /// Unit vector, world, pointing **towards** the light (the light's
    /// local `+Z`).
    Distant { to_light: DVec3 },
    /// Centre in world space; `radius` in scene units. Treated as a point
    /// light with `1/d²` falloff.
    Sphere { position: DVec3, radius: f64 },
}

impl Scene {
    /// Whether any effect beyond the texture runs.
    pub fn is_lit(&self) -> bool {
        !self.lights.is_empty()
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
