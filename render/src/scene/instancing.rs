//! Instancing: geometry loaded once as a **prototype** and placed many
//! times by **instances**, traced without copying (one BVH per prototype
//! under a top-level structure over the instances, [`crate::trace`]).
//!
//! - `PointInstancer`: `prototypes` (targets, in order), `protoIndices`
//!   (one per instance), `positions` (required, one per instance),
//!   `orientations` (`quath[]`) or `orientationsf` (`quatf[]`, preferred
//!   when authored), `scales`, `ids` and `invisibleIds`. As pxr's
//!   `ComputeInstanceTransformsAtTime` (with the prototype's transform,
//!   mask applied): instance `i` of prototype root `P` is placed at
//!   `W · T(position) · R(orientation) · S(scale) · L(P)` (column vectors),
//!   `W` the instancer's local-to-world and `L(P)` the prototype root's
//!   own local transform; the quaternion is used as stored, as pxr does.
//!   Instances whose id (`ids`, else the index) is in `invisibleIds` are
//!   not drawn; `inactiveIds` (list-op metadata openusd 0.6 does not expose)
//!   and velocities (motion blur) are not read. Everything beneath a
//!   `PointInstancer` is drawn only through its instances. A malformed
//!   instancer (a missing position, a prototype index out of range) is
//!   warned and skipped, as pxr refuses to compute it.
//! - Native instancing: a prim with `instanceable = true` and a composition
//!   arc is an instance of the prototype its subtree composes to; instances
//!   sharing a prototype (and the material bound above them, which their
//!   prims may inherit) share one prototype here, read once from the first
//!   instance met. The instance prim itself (its own type and properties)
//!   is an ordinary prim.
//!
//! A prototype's prims live in the prototype root's own space (their
//! `to_world` is relative to the root prim, its own transform excluded);
//! an instance's `to_world` takes that space to the world. Cameras, lights
//! and nested `PointInstancer`s inside a prototype are skipped with a
//! warning.

use std::collections::HashMap;

use glam::{DMat4, DVec3};
use openusd::{sdf, usd};

use super::usd::{Loader, R, int_array, vec3_array};

/// Geometry shared by instances.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Prototype {
    /// The prototype root prim (a `PointInstancer` target, or the first
    /// native instance the prototype was read from).
    pub path: String,
    /// Its prims: indices into [`super::Scene::prims`], whose `to_world`
    /// is in the prototype root's space.
    pub prims: Vec<u32>,
}

/// One placement of a prototype.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Instance {
    /// The instance prim, or `INSTANCER[i]` for instance `i` of a
    /// `PointInstancer`.
    pub path: String,
    /// Index into [`super::Scene::prototypes`].
    pub prototype: u32,
    /// Prototype space to world (column vectors).
    pub to_world: DMat4,
}

impl Loader<'_> {
    /// A native instance (`instanceable`, composed): register it and its
    /// prototype (module docs).
    pub(super) fn native_instance(&mut self, prim: &usd::Prim) -> R<()> {
        let path = prim.path().clone();
        let pp = path.as_str().to_string();
        if self.hidden(&path)? {
            return Ok(());
        }
        let proto = prim
            .prototype()
            .map_err(|e| format!("{pp}: {e:#}"))?
            .map(|p| p.as_str().to_string())
            .unwrap_or_else(|| pp.clone());
        // the binding the prototype's prims may inherit from above
        let mut inherited = String::new();
        for a in path.ancestors() {
            if a.is_abs_root() {
                break;
            }
            let t = self
                .stage
                .prim(a.clone())
                .relationship("material:binding")
                .targets()
                .map_err(|e| format!("{}.material:binding: {e:#}", a.as_str()))?;
            if let Some(t) = t.first() {
                inherited = t.as_str().to_string();
                break;
            }
        }
        let key = format!("native:{proto}|{inherited}");
        let Some(index) = self.prototype(&key, &path, false)? else {
            return Ok(());
        };
        let to_world = self.world(&path)?;
        self.scene.instances.push(super::Instance {
            path: pp,
            prototype: index,
            to_world,
        });
        Ok(())
    }

    /// A `PointInstancer` (module docs).
    pub(super) fn point_instancer(&mut self, prim: &usd::Prim) -> R<()> {
        let pp = prim.path().as_str().to_string();
        let targets = prim
            .relationship("prototypes")
            .targets()
            .map_err(|e| format!("{pp}.prototypes: {e:#}"))?;
        let ints = |l: &Self, n: &str| -> R<Option<Vec<i64>>> {
            match l.val(prim, n)? {
                None => Ok(None),
                Some(v) => int_array(&v)
                    .map(Some)
                    .ok_or_else(|| super::usd::bad(prim, n, "an int array", &v)),
            }
        };
        let vecs = |l: &Self, n: &str| -> R<Option<Vec<DVec3>>> {
            match l.val(prim, n)? {
                None => Ok(None),
                Some(v) => vec3_array(&v)
                    .map(Some)
                    .ok_or_else(|| super::usd::bad(prim, n, "a float3 array", &v)),
            }
        };
        let indices = ints(self, "protoIndices")?.unwrap_or_default();
        let n = indices.len();
        if n == 0 {
            return Ok(());
        }
        let skip = |l: &mut Self, why: String| {
            l.warn(format!("{pp}: {why}; the PointInstancer is skipped"));
            Ok(())
        };
        if targets.is_empty() {
            return skip(self, "no prototypes".into());
        }
        if let Some(bad) = indices
            .iter()
            .find(|&&i| i < 0 || i as usize >= targets.len())
        {
            return skip(
                self,
                format!(
                    "protoIndices holds {bad}, outside the {} prototypes",
                    targets.len()
                ),
            );
        }
        let positions = vecs(self, "positions")?.unwrap_or_default();
        if positions.len() != n {
            return skip(
                self,
                format!("{} positions for {n} instances", positions.len()),
            );
        }
        let mut scales = vecs(self, "scales")?.unwrap_or_default();
        if !scales.is_empty() && scales.len() != n {
            self.warn(format!(
                "{pp}: {} scales for {n} instances; scales ignored",
                scales.len()
            ));
            scales.clear();
        }
        let mut orient = match self.quats(prim, "orientationsf")? {
            Some(q) if !q.is_empty() => q,
            _ => self.quats(prim, "orientations")?.unwrap_or_default(),
        };
        if !orient.is_empty() && orient.len() != n {
            self.warn(format!(
                "{pp}: {} orientations for {n} instances; orientations ignored",
                orient.len()
            ));
            orient.clear();
        }
        // mask: ids (else the index) in invisibleIds
        let invisible: std::collections::HashSet<i64> = ints(self, "invisibleIds")?
            .unwrap_or_default()
            .into_iter()
            .collect();
        let ids = match ints(self, "ids")? {
            Some(ids) if ids.len() != n => {
                if !invisible.is_empty() {
                    return skip(self, format!("{} ids for {n} instances", ids.len()));
                }
                // ids only name instances for the mask: unused here
                None
            }
            other => other,
        };
        for unsupported in ["velocities", "angularVelocities", "accelerations"] {
            if self.val(prim, unsupported)?.is_some() {
                self.warn(format!(
                    "{pp}: {unsupported} (motion blur) are not used; instances are placed at their positions"
                ));
            }
        }
        let w = self.world(prim.path())?;
        // prototypes in use: each read once, with its root's local transform
        let mut protos: HashMap<usize, Option<(u32, DMat4)>> = HashMap::new();
        for (i, &pi) in indices.iter().enumerate() {
            let id = ids.as_ref().map_or(i as i64, |v| v[i]);
            if invisible.contains(&id) {
                continue;
            }
            let pi = pi as usize;
            if let std::collections::hash_map::Entry::Vacant(slot) = protos.entry(pi) {
                let root = targets[pi].clone();
                let local = self.local_xform(&self.stage.prim(root.clone()))?.0;
                let key = format!("instancer:{}", root.as_str());
                let got = self.prototype(&key, &root, true)?.map(|k| (k, local));
                slot.insert(got);
            }
            let Some((proto, local)) = protos[&pi] else {
                continue;
            };
            // pxr: SetScale, then *= rotation, then SetTranslateOnly
            let mut m = DMat4::IDENTITY;
            if !scales.is_empty() {
                m = DMat4::from_scale(scales[i]);
            }
            if !orient.is_empty() {
                m = quat_matrix(orient[i]) * m;
            }
            m.w_axis = positions[i].extend(1.0);
            self.scene.instances.push(super::Instance {
                path: format!("{pp}[{i}]"),
                prototype: proto,
                to_world: w * m * local,
            });
        }
        Ok(())
    }

    /// A quaternion array (`(real, i, j, k)` per element), `None` if unauthored.
    fn quats(&self, prim: &usd::Prim, name: &str) -> R<Option<Vec<[f64; 4]>>> {
        use openusd::sdf::Value as V;
        Ok(match self.val(prim, name)? {
            None => None,
            Some(V::QuathVec(v)) => Some(
                v.iter()
                    .map(|q| [q.w, q.x, q.y, q.z].map(|c| f64::from(c.to_f32())))
                    .collect(),
            ),
            Some(V::QuatfVec(v)) => Some(
                v.iter()
                    .map(|q| [q.w, q.x, q.y, q.z].map(f64::from))
                    .collect(),
            ),
            Some(V::QuatdVec(v)) => Some(v.iter().map(|q| [q.w, q.x, q.y, q.z]).collect()),
            Some(v) => return Err(super::usd::bad(prim, name, "a quaternion array", &v)),
        })
    }

    /// The prototype for `key`, read from the subtree at `root` the first
    /// time (module docs), the root prim itself included or not (a native
    /// instance prim is not part of its prototype); `None` if it holds no
    /// geometry.
    fn prototype(&mut self, key: &str, root: &sdf::Path, with_root: bool) -> R<Option<u32>> {
        if let Some(&k) = self.instance_keys.get(key) {
            return Ok((k != u32::MAX).then_some(k));
        }
        let first = self.scene.prims.len();
        // transforms relative to the root (its own excluded); restored after
        let saved = std::mem::take(&mut self.xf);
        self.xf.insert(root.as_str().to_string(), DMat4::IDENTITY);
        let r = self.prototype_subtree(root, with_root);
        self.xf = saved;
        r?;
        let prims: Vec<u32> = (first as u32..self.scene.prims.len() as u32).collect();
        let index = if prims.is_empty() {
            self.warn(format!(
                "{}: prototype holds no geometry fragtex renders; its instances draw nothing",
                root.as_str()
            ));
            u32::MAX
        } else {
            self.scene.prototypes.push(super::Prototype {
                path: root.as_str().to_string(),
                prims,
            });
            (self.scene.prototypes.len() - 1) as u32
        };
        self.instance_keys.insert(key.to_string(), index);
        Ok((index != u32::MAX).then_some(index))
    }

    /// Read the geometry below (and at) `root`, depth first through the
    /// composed children (instance proxies included).
    fn prototype_subtree(&mut self, root: &sdf::Path, with_root: bool) -> R<()> {
        let mut stack = vec![root.clone()];
        while let Some(path) = stack.pop() {
            let prim = self.stage.prim(path.clone());
            let pp = path.as_str().to_string();
            if !prim.is_active().map_err(at(&pp))? || !prim.is_defined().map_err(at(&pp))? {
                continue;
            }
            if !with_root && &path == root {
                let mut children = prim.children().map_err(at(&pp))?;
                children.reverse();
                stack.extend(children.into_iter().map(|c| c.path().clone()));
                continue;
            }
            let ty = prim
                .type_name()
                .map_err(|e| format!("{pp}: {e:#}"))?
                .map(|t| t.as_str().to_string())
                .unwrap_or_default();
            match ty.as_str() {
                "Mesh" | "Sphere" | "Cylinder" | "Plane" | "Cube" | "Cone" | "Capsule"
                    if !self.hidden(&path)? =>
                {
                    self.geometry(&prim, &ty)?;
                }
                "PointInstancer" => {
                    self.warn(format!(
                        "{pp}: a PointInstancer inside a prototype (nested instancing) is not supported; skipped"
                    ));
                    continue;
                }
                "Camera" | "DistantLight" | "SphereLight" | "RectLight" | "DiskLight"
                | "DomeLight" | "DomeLight_1" | "RenderSettings" => {
                    self.warn(format!(
                        "{pp}: {ty} inside an instanced prototype is not supported; skipped"
                    ));
                }
                _ => {}
            }
            let mut children = prim.children().map_err(|e| format!("{pp}: {e:#}"))?;
            children.reverse();
            stack.extend(children.into_iter().map(|c| c.path().clone()));
        }
        Ok(())
    }
}

/// An error naming the prim.
fn at<E: std::fmt::Display>(pp: &str) -> impl Fn(E) -> String + '_ {
    move |e| format!("{pp}: {e:#}")
}

/// pxr's `GfMatrix4d::SetRotate(GfQuat)`: the rotation of a quaternion
/// `(real, i, j, k)` as stored (not renormalised), column vectors.
fn quat_matrix([w, x, y, z]: [f64; 4]) -> DMat4 {
    DMat4::from_cols_array(&[
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + z * w),
        2.0 * (z * x - y * w),
        0.0,
        2.0 * (x * y - z * w),
        1.0 - 2.0 * (z * z + x * x),
        2.0 * (y * z + x * w),
        0.0,
        2.0 * (z * x + y * w),
        2.0 * (y * z - x * w),
        1.0 - 2.0 * (y * y + x * x),
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
    ])
}
