//! The default camera of a stage without a `Camera` prim: usdrecord's
//! (`UsdAppUtilsFrameRecorder`, `_ComputeCameraToFrameStage`), so a scene
//! renders as `usdrecord scene.usda out.png` frames it.
//!
//! - The lens is `GfCamera`'s default: focal length 50, apertures 20.955 x
//!   15.2908 (a 23.7° horizontal field of view), perspective.
//! - The stage's world bounds: the union of every rendered prim's local
//!   extent box (mesh points, the analytic shapes' schema extents; infinite
//!   planes excluded), transformed to world and aligned (instances: their
//!   prototype's box through each instance transform). For unrotated prims
//!   this is exactly `UsdGeomBBoxCache::ComputeWorldBound(pseudoRoot)`'s
//!   aligned range.
//! - With `upAxis = "Y"` the camera looks down `-Z` with `+Y` up; with `"Z"`
//!   it is first turned by +90° about `X`, looking down `+Y` with `+Z` up.
//!   `d` = (half the diagonal of the bounds' face across the view) /
//!   tan(half the horizontal field of view) + half the bounds' depth, and
//!   the camera sits at the bounds' centre plus `d` towards the viewer.
//! - Unlike usdrecord, the clipping range is widened to contain the
//!   bounds (near at most half the distance to their front face, far at
//!   least twice the distance to their back), so tiny and huge stages stay
//!   visible.

use glam::{DMat4, DVec3};

use super::{Scene, Shape};
use crate::camera::CameraDesc;
use crate::mapping::Axis;

/// `CameraDesc::path` of the default camera (no prim has this path).
pub const DEFAULT_CAMERA_PATH: &str = "(default camera)";

/// The default camera for `scene` (module docs) and a sentence saying how
/// it was made, for the loader's warning.
pub fn default_camera(scene: &Scene, up_axis: Axis) -> (CameraDesc, String) {
    let mut cam = CameraDesc {
        path: DEFAULT_CAMERA_PATH.to_string(),
        ..CameraDesc::default()
    };
    let Some((lo, hi)) = world_bounds(scene) else {
        return (
            cam,
            "the stage has no bounded geometry to frame: a default camera at the origin looks down -Z"
                .to_string(),
        );
    };
    let centre = 0.5 * (lo + hi);
    let dim = hi - lo;
    let z_up = up_axis == Axis::Z;
    // the face of the bounds across the view, and the depth along it
    let (across, depth) = if z_up {
        (glam::DVec2::new(dim.x, dim.z), dim.y)
    } else {
        (glam::DVec2::new(dim.x, dim.y), dim.z)
    };
    let plane_radius = (0.5 * across).length();
    let half_fov = (cam.horizontal_aperture / (2.0 * cam.focal_length)).atan();
    let front = plane_radius / half_fov.tan();
    let d = front + 0.5 * depth;
    cam.to_world = if z_up {
        DMat4::from_translation(centre + DVec3::new(0.0, -d, 0.0))
            * DMat4::from_rotation_x(std::f64::consts::FRAC_PI_2)
    } else {
        DMat4::from_translation(centre + DVec3::new(0.0, 0.0, d))
    };
    let back = d + 0.5 * depth;
    let near = if front > 0.0 {
        cam.clipping_range[0].min(0.5 * front)
    } else {
        cam.clipping_range[0]
    };
    let far = cam.clipping_range[1].max(2.0 * back);
    cam.clipping_range = [near, far];
    let how = format!(
        "a default camera frames the stage bounds as usdrecord does (GfCamera's 50 mm lens, {}-up, looking along {}, {:.4} from the centre {:?})",
        if z_up { "Z" } else { "Y" },
        if z_up { "+Y" } else { "-Z" },
        d,
        centre.to_array()
    );
    (cam, how)
}

/// Aligned world bounds `(min, max)` of what the scene renders (module
/// docs); `None` without bounded geometry.
pub fn world_bounds(scene: &Scene) -> Option<(DVec3, DVec3)> {
    let members = scene.prototype_members();
    let mut acc: Option<(DVec3, DVec3)> = None;
    let mut add = |b: (DVec3, DVec3)| {
        acc = Some(match acc {
            None => b,
            Some((l, h)) => (l.min(b.0), h.max(b.1)),
        });
    };
    for (i, p) in scene.prims.iter().enumerate() {
        if members[i] {
            continue;
        }
        if let Some(b) = local_bounds(&p.shape) {
            add(transform_box(p.to_world, b));
        }
    }
    for inst in &scene.instances {
        let Some(proto) = scene.prototypes.get(inst.prototype as usize) else {
            continue;
        };
        for &i in &proto.prims {
            let Some(p) = scene.prims.get(i as usize) else {
                continue;
            };
            if let Some(b) = local_bounds(&p.shape) {
                add(transform_box(inst.to_world * p.to_world, b));
            }
        }
    }
    acc.filter(|(l, h)| l.is_finite() && h.is_finite())
}

/// The local extent box of a shape (its schema's `extent`; a mesh's
/// points); `None` for an infinite plane or a mesh without points.
pub fn local_bounds(shape: &Shape) -> Option<(DVec3, DVec3)> {
    match shape {
        Shape::Mesh(m) => {
            let first = *m.points.first()?;
            Some(
                m.points
                    .iter()
                    .fold((first, first), |(l, h), p| (l.min(*p), h.max(*p))),
            )
        }
        Shape::Sphere { radius } => Some((DVec3::splat(-radius), DVec3::splat(*radius))),
        Shape::Cylinder {
            radius,
            height,
            axis,
        } => {
            let e = DVec3::new(*radius, *radius, 0.5 * height);
            let (a, b) = (axis.unframe(-e), axis.unframe(e));
            Some((a.min(b), a.max(b)))
        }
        Shape::Plane {
            width,
            length,
            axis,
            infinite,
        } => {
            if *infinite {
                return None;
            }
            let e = DVec3::new(0.5 * width, 0.5 * length, 0.0);
            let (a, b) = (axis.unframe(-e), axis.unframe(e));
            Some((a.min(b), a.max(b)))
        }
    }
}

/// The aligned box around a box's eight corners under `m`.
pub fn transform_box(m: DMat4, (lo, hi): (DVec3, DVec3)) -> (DVec3, DVec3) {
    let mut out = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for k in 0..8 {
        let c = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let p = m.transform_point3(c);
        out = (out.0.min(p), out.1.max(p));
    }
    out
}
