//! Pinhole and orthographic cameras: continuous image coordinates to
//! world-space rays.
//!
//! Spaces and units:
//! - **World**: right-handed, the scene's units (USD stage units).
//! - **Image**: continuous coordinates `(x, y)`, `x` in `[0, width]` to the
//!   right, `y` in `[0, height]` **downwards**; pixel `(i, j)` is the square
//!   `[i, i+1) x [j, j+1)`, its corners are `(i, j), (i+1, j), (i+1, j+1),
//!   (i, j+1)`; pixel `(0, 0)` is top-left.
//! - Ray through `(x, y)`: `D = f + a r + b u` with
//!   `a = (2x/W - 1) tan_half_w + offset_a`, `b = (1 - 2y/H) tan_half_h + offset_b`
//!   (`f` forward, `r` screen-right, `u` screen-up, orthonormal). `D` is
//!   **not** normalised: `D . f = 1`, so the ray parameter `t` of a hit is its
//!   depth along the view axis, and the clipping range applies to `t` directly.
//!
//! The USD camera (`UsdGeomCamera`) looks down its local `-Z` with `+Y` up and
//! `+X` right. `focalLength` and the apertures are in tenths of a scene unit
//! ("mm" by convention); only their ratios matter for a pinhole:
//! `tan_half_w = horizontalAperture / (2 focalLength)`. Aperture offsets shift
//! the image window in the same units. When the image aspect differs from the
//! aperture aspect, the aperture is **expanded** on one axis to match
//! (`UsdRenderSettings` `aspectRatioConformPolicy = "expandAperture"`, its
//! default), so pixels stay square.
//!
//! **Orthographic** (`projection = "orthographic"`): every ray has the
//! direction `f` and starts on the image plane through the eye, at
//! `eye + a r + b u` with `a`, `b` as above but the window in **scene
//! units**: USD gives the apertures and their offsets in tenths of a scene
//! unit (`GfCamera`'s aperture unit), so `tan_half_w = horizontalAperture /
//! 20` and `focalLength` plays no part. `t` is again the depth along `f`.

use glam::{DMat4, DVec3};
use serde::{Deserialize, Serialize};

/// How image points become rays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Projection {
    /// Rays from the eye through the image window at unit depth.
    #[default]
    Perspective,
    /// Parallel rays along the view axis from the image window (scene units).
    Orthographic,
}

/// A ray in world space: `origin + t * dir`, `t` in `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: DVec3,
    /// Not normalised (see the module docs).
    pub dir: DVec3,
    pub tmin: f64,
    pub tmax: f64,
}

/// What a USD `Camera` prim says, in its own units (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraDesc {
    /// Prim path, for messages.
    pub path: String,
    /// Camera local-to-world (column vectors).
    pub to_world: DMat4,
    /// Tenths of a scene unit (USD default 50).
    pub focal_length: f64,
    /// Tenths of a scene unit (USD default 20.955).
    pub horizontal_aperture: f64,
    /// Tenths of a scene unit (USD default 15.2908).
    pub vertical_aperture: f64,
    pub horizontal_aperture_offset: f64,
    pub vertical_aperture_offset: f64,
    /// Near/far distances along the view axis, scene units (USD default
    /// `(1, 1000000)`).
    pub clipping_range: [f64; 2],
    /// USD `projection` (default perspective).
    pub projection: Projection,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            path: String::new(),
            to_world: DMat4::IDENTITY,
            focal_length: 50.0,
            horizontal_aperture: 20.955,
            vertical_aperture: 15.2908,
            horizontal_aperture_offset: 0.0,
            vertical_aperture_offset: 0.0,
            clipping_range: [1.0, 1_000_000.0],
            projection: Projection::Perspective,
        }
    }
}

/// A camera bound to an image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Projection centre, world.
    pub eye: DVec3,
    /// Unit view direction, world.
    pub forward: DVec3,
    /// Unit screen-right, world.
    pub right: DVec3,
    /// Unit screen-up, world (`right x forward`).
    pub up: DVec3,
    /// Half-width of the image window: at unit depth (perspective), in
    /// scene units (orthographic).
    pub tan_half_w: f64,
    /// Half-height of the image window, as `tan_half_w`.
    pub tan_half_h: f64,
    /// Window shift `[right, up]`, in the units of `tan_half_w`.
    pub offset: [f64; 2],
    /// Clipping range along the view axis (ray `t`).
    pub near: f64,
    pub far: f64,
    /// Image size, pixels.
    pub width: u32,
    pub height: u32,
    pub projection: Projection,
}

impl Camera {
    /// A look-at camera: `right = normalize(forward x up_hint)`,
    /// `up = right x forward`; vertical field of view in degrees; square
    /// pixels. `None` if the vectors are degenerate or the sizes zero.
    pub fn look(
        eye: DVec3,
        forward: DVec3,
        up_hint: DVec3,
        vfov_deg: f64,
        width: u32,
        height: u32,
    ) -> Option<Camera> {
        let f = forward.try_normalize()?;
        let r = f.cross(up_hint).try_normalize()?;
        let u = r.cross(f);
        if width == 0 || height == 0 || !(vfov_deg > 0.0 && vfov_deg < 180.0) {
            return None;
        }
        let th = (vfov_deg.to_radians() * 0.5).tan();
        Some(Camera {
            eye,
            forward: f,
            right: r,
            up: u,
            tan_half_w: th * f64::from(width) / f64::from(height),
            tan_half_h: th,
            offset: [0.0, 0.0],
            near: 0.0,
            far: f64::INFINITY,
            width,
            height,
            projection: Projection::Perspective,
        })
    }

    /// The camera a USD `Camera` prim describes, for a `width x height`
    /// image. Errors (naming the prim) on degenerate values.
    pub fn from_usd(desc: &CameraDesc, width: u32, height: u32) -> Result<Camera, String> {
        let p = &desc.path;
        if width == 0 || height == 0 {
            return Err(format!("{p}: image size {width}x{height} is empty"));
        }
        let ortho = desc.projection == Projection::Orthographic;
        // orthographic: window = aperture in tenths of a scene unit, no
        // focal length (the module docs)
        let fl = if ortho { 10.0 } else { desc.focal_length };
        let (ha, va) = (desc.horizontal_aperture, desc.vertical_aperture);
        if !(fl.is_finite() && fl > 0.0) {
            return Err(format!("{p}: focalLength {fl} must be > 0"));
        }
        if !(ha.is_finite() && ha > 0.0 && va.is_finite() && va > 0.0) {
            return Err(format!("{p}: apertures {ha} x {va} must be > 0"));
        }
        let [near, far] = desc.clipping_range;
        if !(near >= 0.0 && far > near) {
            return Err(format!("{p}: clippingRange ({near}, {far}) is not a range"));
        }
        let m = desc.to_world;
        let eye = m.transform_point3(DVec3::ZERO);
        let r = m.transform_vector3(DVec3::X);
        let u = m.transform_vector3(DVec3::Y);
        let back = m.transform_vector3(DVec3::Z);
        let (Some(r), Some(u), Some(b)) =
            (r.try_normalize(), u.try_normalize(), back.try_normalize())
        else {
            return Err(format!("{p}: camera transform is singular"));
        };
        if !eye.is_finite() {
            return Err(format!("{p}: camera transform is not finite"));
        }
        // Re-orthonormalise (shear or non-uniform scale in the stack): keep the
        // view axis, then up, then right.
        let f = -b;
        let r0 = f.cross(u).try_normalize().unwrap_or(r);
        let r = if r0.dot(r) < 0.0 { -r0 } else { r0 };
        let u = r.cross(f);
        let mut tw = ha / (2.0 * fl);
        let mut th = va / (2.0 * fl);
        let aspect = f64::from(width) / f64::from(height);
        if tw / th < aspect {
            tw = th * aspect;
        } else {
            th = tw / aspect;
        }
        Ok(Camera {
            eye,
            forward: f,
            right: r,
            up: u,
            tan_half_w: tw,
            tan_half_h: th,
            offset: [
                desc.horizontal_aperture_offset / fl,
                desc.vertical_aperture_offset / fl,
            ],
            near,
            far,
            width,
            height,
            projection: desc.projection,
        })
    }

    /// Window coordinates `(a, b)` of the continuous image point `(x, y)`
    /// (the module docs).
    #[inline]
    fn window(&self, x: f64, y: f64) -> (f64, f64) {
        let a = (2.0 * x / f64::from(self.width) - 1.0) * self.tan_half_w + self.offset[0];
        let b = (1.0 - 2.0 * y / f64::from(self.height)) * self.tan_half_h + self.offset[1];
        (a, b)
    }

    /// Direction (not normalised, `D . forward = 1`) of the ray through the
    /// continuous image point `(x, y)`; `forward` for every point of an
    /// orthographic camera.
    #[inline]
    pub fn direction(&self, x: f64, y: f64) -> DVec3 {
        match self.projection {
            Projection::Perspective => {
                let (a, b) = self.window(x, y);
                self.forward + a * self.right + b * self.up
            }
            Projection::Orthographic => self.forward,
        }
    }

    /// The ray through the continuous image point `(x, y)`, clipped to the
    /// clipping range.
    #[inline]
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        let origin = match self.projection {
            Projection::Perspective => self.eye,
            Projection::Orthographic => {
                let (a, b) = self.window(x, y);
                self.eye + a * self.right + b * self.up
            }
        };
        Ray {
            origin,
            dir: self.direction(x, y),
            tmin: self.near,
            tmax: self.far,
        }
    }

    /// Horizontal and vertical field of view, degrees (0 for an
    /// orthographic camera, whose window is `2 tan_half_w x 2 tan_half_h`
    /// scene units).
    pub fn fov_deg(&self) -> [f64; 2] {
        match self.projection {
            Projection::Perspective => [
                2.0 * self.tan_half_w.atan().to_degrees(),
                2.0 * self.tan_half_h.atan().to_degrees(),
            ],
            Projection::Orthographic => [0.0, 0.0],
        }
    }

    /// Project a world point to continuous image coordinates (`None` behind
    /// the camera, i.e. behind the image plane of an orthographic one).
    pub fn project(&self, p: DVec3) -> Option<[f64; 2]> {
        let v = p - self.eye;
        let z = v.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let z = match self.projection {
            Projection::Perspective => z,
            Projection::Orthographic => 1.0,
        };
        let a = v.dot(self.right) / z - self.offset[0];
        let b = v.dot(self.up) / z - self.offset[1];
        Some([
            (a / self.tan_half_w + 1.0) * 0.5 * f64::from(self.width),
            (1.0 - b / self.tan_half_h) * 0.5 * f64::from(self.height),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_frame() {
        let c = Camera::look(
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, -0.25, 1.0),
            DVec3::Y,
            60.0,
            512,
            384,
        )
        .unwrap();
        assert!((c.right - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-15);
        assert!((c.up - DVec3::new(0.0, 0.970142500, 0.242535625)).length() < 1e-9);
        let p = c.eye + 3.0 * c.direction(100.25, 200.5);
        let q = c.project(p).unwrap();
        assert!((q[0] - 100.25).abs() < 1e-9 && (q[1] - 200.5).abs() < 1e-9);
    }
}
