//! Walls (geometry the particles touch): the infinite plane, the sphere and the
//! finite rectangular plate (whose edges and corners are real: a particle past
//! an edge touches the edge line, past a corner the corner point), the tube,
//! the ribbed tape and triangle meshes; one file per shape in [`shapes`].
//!
//! Each wall is a rigid body: its shape is given at t = 0 and moves with a
//! prescribed motion, a constant translation velocity plus an optional turn by
//! `angle_deg` about an axis through a pivot at a constant rate (the paper's
//! rotating vice). Contacts are computed in the wall's own frame, and the wall
//! velocity at the contact point, v + ω × (x − pivot), enters damping and friction.

pub mod mesh;
pub mod motion;
pub mod ribbed;
pub mod shapes;
pub mod stl;

use super::vec3::Vec3;
use crate::error::FieldError;
pub use motion::{Mat3, Pose, Rotation};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal` pointing to the particle side.
    Plane { point: [f64; 3], normal: [f64; 3] },
    /// A rigid sphere of `radius` (particles outside it).
    Sphere { center: [f64; 3], radius: f64 },
    /// A thin rectangular plate (both faces, edges and corners are contact
    /// features): centre, unit normal, in-plane axis `u` (the other is n × u)
    /// and half extents along u and n × u (m).
    Rectangle {
        center: [f64; 3],
        normal: [f64; 3],
        u_axis: [f64; 3],
        half_extents: [f64; 2],
    },
    /// The ribbed (bionic) tape, `ribbed::RibSpec`, lying in the x–y plane with
    /// its groove bottom at `center` (x along the tape, ribs up +z). Contacts use
    /// the analytic surface (closest point by projection on the local tangent
    /// plane, valid while the ribs' curvature radius exceeds the particle's);
    /// particles on the rib side only; past the tape's edges there is no tape.
    Ribbed {
        tape: ribbed::RibSpec,
        center: [f64; 3],
        /// Only this central window (mm) of the tape is there (default: all of it).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        window_mm: Option<[f64; 2]>,
    },
    /// The inside of a cylindrical tube (a beaker's side wall; close it with a
    /// plane or a rectangle): the axis from `base` along `axis`, `radius`,
    /// `height` (m). Particles inside it touch its lateral surface.
    Tube {
        base: [f64; 3],
        axis: [f64; 3],
        radius: f64,
        height: f64,
    },
    /// A two-sided triangle mesh (`mesh::TriMesh`) in the wall's body frame (m):
    /// `triangles` index `vertices`; shared indices make shared edges. Faces,
    /// edges and vertices are contact features (a sphere across a shared edge
    /// of a flat or convex surface feels one contact; in a concave fold, one
    /// per face it touches, up to [`MAX_WALL_CONTACTS`]); each contact uses the
    /// plane's contact law. Build one from STL with `Wall::mesh(&TriMesh::from_stl(..)?, ..)`.
    Mesh {
        vertices: Vec<[f64; 3]>,
        triangles: Vec<[u32; 3]>,
        /// Concave folds flatter than this (degrees) count as a tessellated
        /// smooth surface (one contact), see `TriMesh::with_smooth_folds`; 0 = exact.
        #[serde(default)]
        smooth_fold_deg: f64,
    },
}

impl WallShape {
    /// The shape's `type` tag as specs write it (`plane`, `ribbed`, `mesh`, ...).
    pub fn type_name(&self) -> &'static str {
        match self {
            WallShape::Plane { .. } => "plane",
            WallShape::Sphere { .. } => "sphere",
            WallShape::Rectangle { .. } => "rectangle",
            WallShape::Ribbed { .. } => "ribbed",
            WallShape::Tube { .. } => "tube",
            WallShape::Mesh { .. } => "mesh",
        }
    }
}

/// Most contacts one particle has with one wall at a time (a mesh's concave
/// corner gives up to three; the deepest are kept).
pub const MAX_WALL_CONTACTS: usize = 4;

/// A particle's triangles of a mesh wall within a small margin of its
/// contact cutoff, where it was when they were listed (see
/// [`WallState::contacts_near`]): a per-step cache, rebuilt when stale.
#[derive(Debug, Clone, Copy)]
pub struct NearTris {
    /// Body-frame position they were listed at (NaN: none yet).
    at: Vec3,
    /// How many of `tris` (`OVERFLOW`: more than it holds, use the whole list).
    len: u8,
    tris: [u32; NearTris::CAP],
}

impl NearTris {
    const CAP: usize = 15;
    const OVERFLOW: u8 = u8::MAX;
    /// No list yet: the first query makes one.
    pub const NONE: NearTris = NearTris {
        at: Vec3::new(f64::NAN, f64::NAN, f64::NAN),
        len: 0,
        tris: [0; NearTris::CAP],
    };
}

impl Default for NearTris {
    fn default() -> Self {
        NearTris::NONE
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    pub shape: WallShape,
    /// Material name in the material set.
    pub material: String,
    /// Prescribed translation velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Prescribed turn (the rotating vice).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<Rotation>,
}

impl Wall {
    pub fn fixed(shape: WallShape, material: &str) -> Self {
        Wall {
            shape,
            material: material.into(),
            velocity: [0.0; 3],
            rotation: None,
        }
    }

    /// A fixed mesh wall with the mesh's vertices, triangles and smooth-fold angle.
    pub fn mesh(mesh: &mesh::TriMesh, material: &str) -> Self {
        Wall::fixed(
            WallShape::Mesh {
                vertices: mesh.vertices().iter().map(|v| [v.x, v.y, v.z]).collect(),
                triangles: mesh.triangles().to_vec(),
                smooth_fold_deg: mesh.smooth_fold_deg(),
            },
            material,
        )
    }
}

/// The geometric contact of a particle with a wall.
#[derive(Debug, Clone, Copy)]
pub struct WallContactGeom {
    /// Unit normal from the wall to the particle.
    pub n: Vec3,
    /// Overlap δ (negative = gap).
    pub delta: f64,
    /// Curvature radius of the wall at the contact (∞ for a plane, a face, an
    /// edge or a corner: edges and corners use the plane's contact law).
    pub wall_radius: f64,
    /// Which part of the wall (a mesh's flat patch; 0 for analytic walls): the
    /// first key that contact history is matched by from step to step.
    pub key: u32,
}

impl Default for WallContactGeom {
    fn default() -> Self {
        WallContactGeom {
            n: Vec3::new(0.0, 0.0, 1.0),
            delta: f64::NEG_INFINITY,
            wall_radius: f64::INFINITY,
            key: 0,
        }
    }
}

thread_local! {
    /// Per-thread query output for mesh walls (no allocation per step).
    static MESH_OUT: std::cell::RefCell<Vec<mesh::MeshContact>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// Body-frame geometry of a wall: one shape per file (`shapes/`, `mesh/`).
#[derive(Debug, Clone)]
enum Geometry {
    Plane(shapes::plane::Plane),
    Sphere(shapes::sphere::Sphere),
    Rectangle(shapes::rectangle::Rectangle),
    Ribbed(shapes::tape::Tape),
    Tube(shapes::tube::Tube),
    Mesh(std::sync::Arc<mesh::TriMesh>),
}

/// A wall prepared for the step loop.
#[derive(Debug, Clone)]
pub struct WallState {
    pub shape: WallShape,
    pub material: u16,
    pub velocity: Vec3,
    pub rotation: Option<Rotation>,
    /// Translation accumulated before the last velocity change (m).
    offset: Vec3,
    geometry: Geometry,
    /// Pose now (body → world) and the time it belongs to.
    pose: Pose,
    time: f64,
}

/// A wall's rigid motion at one instant ([`WallState::motion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallMotion {
    velocity: Vec3,
    /// The angular velocity (rad/s) and where the pivot is now, when turning.
    turn: Option<(Vec3, Vec3)>,
}

impl WallMotion {
    /// Velocity of the wall surface at world point `x`: v + ω × (x − pivot(t)).
    #[inline(always)]
    pub fn velocity_at(&self, x: Vec3) -> Vec3 {
        match self.turn {
            Some((w, pivot)) => self.velocity + w.cross(x - pivot),
            None => self.velocity,
        }
    }

    /// Angular velocity (rad/s).
    #[inline(always)]
    pub fn angular_velocity(&self) -> Vec3 {
        match self.turn {
            Some((w, _)) => w,
            None => Vec3::ZERO,
        }
    }
}

/// What a saved [`WallState`] holds: the shape (its body-frame geometry is
/// rebuilt from it on load, the same way as the first time) and the motion.
#[derive(Serialize, Deserialize)]
struct WallStateData {
    shape: WallShape,
    material: u16,
    velocity: Vec3,
    rotation: Option<Rotation>,
    offset: Vec3,
    pose: Pose,
    time: f64,
}

impl Serialize for WallState {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        WallStateData {
            shape: self.shape.clone(),
            material: self.material,
            velocity: self.velocity,
            rotation: self.rotation.clone(),
            offset: self.offset,
            pose: self.pose,
            time: self.time,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for WallState {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let w = WallStateData::deserialize(d)?;
        let wall = Wall {
            shape: w.shape,
            material: String::new(),
            velocity: w.velocity.to_array(),
            rotation: w.rotation,
        };
        let mut st = WallState::new(&wall, w.material).map_err(serde::de::Error::custom)?;
        st.offset = w.offset;
        st.pose = w.pose;
        st.time = w.time;
        Ok(st)
    }
}

use shapes::finite;

impl WallState {
    /// The wall prepared; a bad shape or motion is refused with its path
    /// (`shape.radius`, `rotation.axis`, relative to the wall).
    pub fn new(w: &Wall, material: u16) -> Result<Self, FieldError> {
        let geometry = match &w.shape {
            WallShape::Plane { point, normal } => {
                Geometry::Plane(shapes::plane::Plane::new(*point, *normal)?)
            }
            WallShape::Sphere { center, radius } => {
                Geometry::Sphere(shapes::sphere::Sphere::new(*center, *radius)?)
            }
            WallShape::Tube {
                base,
                axis,
                radius,
                height,
            } => Geometry::Tube(shapes::tube::Tube::new(*base, *axis, *radius, *height)?),
            WallShape::Mesh {
                vertices,
                triangles,
                smooth_fold_deg,
            } => {
                if !(smooth_fold_deg.is_finite() && *smooth_fold_deg >= 0.0) {
                    return Err(FieldError::new(
                        "shape.smooth_fold_deg",
                        "must be a finite number >= 0",
                    ));
                }
                let v = vertices.iter().map(|&a| Vec3::from_array(a)).collect();
                let m = mesh::TriMesh::new(v, triangles.clone())
                    .map_err(|e| FieldError::from_text(&e.to_string()).under("shape"))?
                    .with_smooth_folds(*smooth_fold_deg);
                Geometry::Mesh(std::sync::Arc::new(m))
            }
            WallShape::Ribbed {
                tape,
                center,
                window_mm,
            } => Geometry::Ribbed(shapes::tape::Tape::new(tape, *center, *window_mm)?),
            WallShape::Rectangle {
                center,
                normal,
                u_axis,
                half_extents,
            } => Geometry::Rectangle(shapes::rectangle::Rectangle::new(
                *center,
                *normal,
                *u_axis,
                *half_extents,
            )?),
        };
        if let Some(r) = &w.rotation {
            r.validate().map_err(|e| e.under("rotation"))?;
        }
        let velocity = finite(w.velocity, "velocity")?;
        Ok(WallState {
            shape: w.shape.clone(),
            material,
            velocity,
            rotation: w.rotation.clone(),
            offset: Vec3::ZERO,
            geometry,
            pose: Pose::IDENTITY,
            time: 0.0,
        })
    }

    /// Contact geometry with a sphere at `p` (world) of radius `r`; `None` when
    /// farther than `reach`.
    #[inline(always)]
    pub fn contact(&self, p: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        self.contact_from(p, r, reach, &mut shapes::tape::Foot::default())
    }

    /// [`contact`](Self::contact) for a particle whose last search on this
    /// wall ended at `foot` (updated): the ribbed tape continues its
    /// closest-point search from there; other walls ignore it.
    #[inline(always)]
    pub fn contact_from(
        &self,
        p: Vec3,
        r: f64,
        reach: f64,
        foot: &mut shapes::tape::Foot,
    ) -> Option<WallContactGeom> {
        let moving = !self.pose.is_identity();
        let pb = if moving { self.pose.to_body(p) } else { p };
        let g = match &self.geometry {
            Geometry::Mesh(_) => {
                let mut all = [WallContactGeom::default(); MAX_WALL_CONTACTS];
                return (self.contacts(p, r, reach, &mut all) > 0).then_some(all[0]);
            }
            Geometry::Tube(t) => t.contact(pb, r, reach)?,
            Geometry::Ribbed(t) => t.contact_from(pb, r, reach, foot)?,
            Geometry::Plane(pl) => pl.contact(pb, r, reach)?,
            Geometry::Sphere(sp) => sp.contact(pb, r, reach)?,
            Geometry::Rectangle(re) => re.contact(pb, r, reach)?,
        };
        Some(if moving {
            WallContactGeom {
                n: self.pose.rot.mul(g.n),
                ..g
            }
        } else {
            g
        })
    }

    /// Whether [`Self::gap`] is exact at any distance (a plane, a plate).
    #[inline]
    pub fn gap_is_exact(&self) -> bool {
        matches!(self.geometry, Geometry::Plane(_) | Geometry::Rectangle(_))
    }

    /// The gap (m) between a sphere at `p` (world) of radius `r` and a plane
    /// or plate wall at any distance (negative: overlapping); `None` for the
    /// other shapes, and for a sphere centred in a plate's plane.
    pub fn gap(&self, p: Vec3, r: f64) -> Option<f64> {
        if !self.gap_is_exact() {
            return None;
        }
        self.contact(p, r, f64::INFINITY).map(|g| -g.delta)
    }

    /// Whether the wall can give a particle more than one contact at a time.
    #[inline(always)]
    pub fn multi_contact(&self) -> bool {
        matches!(self.geometry, Geometry::Mesh(_))
    }

    /// The mesh of a mesh wall (body frame).
    pub fn trimesh(&self) -> Option<&mesh::TriMesh> {
        match &self.geometry {
            Geometry::Mesh(m) => Some(m),
            _ => None,
        }
    }

    /// Every contact of a sphere at `p` (world) of radius `r` within `reach`,
    /// deepest first, at most [`MAX_WALL_CONTACTS`]; returns how many.
    pub fn contacts(
        &self,
        p: Vec3,
        r: f64,
        reach: f64,
        out: &mut [WallContactGeom; MAX_WALL_CONTACTS],
    ) -> usize {
        self.contacts_among(p, r, reach, None, out)
    }

    /// The triangles of a mesh wall that a sphere at `p` (world) may touch
    /// while it stays within `cutoff` less its contact cutoff of `p` relative
    /// to the wall (see [`mesh::TriMesh::triangles_near`]); nothing for other
    /// walls.
    pub fn triangles_near(&self, p: Vec3, cutoff: f64, tris: &mut Vec<u32>) {
        if let Geometry::Mesh(m) = &self.geometry {
            m.triangles_near(self.body_point(p), cutoff, tris);
        }
    }

    /// [`contacts`](Self::contacts), a mesh wall looking only at `tris` when
    /// given (a [`triangles_near`](Self::triangles_near) list that holds
    /// every triangle within the contact cutoff).
    pub fn contacts_among(
        &self,
        p: Vec3,
        r: f64,
        reach: f64,
        tris: Option<&[u32]>,
        out: &mut [WallContactGeom; MAX_WALL_CONTACTS],
    ) -> usize {
        let Geometry::Mesh(m) = &self.geometry else {
            return match self.contact(p, r, reach) {
                Some(g) => {
                    out[0] = g;
                    1
                }
                None => 0,
            };
        };
        self.mesh_contacts(m, self.body_point(p), r, reach, tris, out)
    }

    /// [`contacts_among`](Self::contacts_among) of a mesh wall's `listed`
    /// triangles (a [`triangles_near`](Self::triangles_near) list) through
    /// `near`, the ones within `margin` more than the contact cutoff of where
    /// the particle was when `near` was made (body frame): made afresh from
    /// `listed` when the particle has moved farther than `margin` from there
    /// (relative to the wall) or `near` is [`NearTris::NONE`]. The same
    /// contacts as `listed` gives, in the same order, testing fewer triangles
    /// at a step; other walls ignore `near`.
    #[allow(clippy::too_many_arguments)]
    pub fn contacts_near(
        &self,
        p: Vec3,
        r: f64,
        reach: f64,
        listed: &[u32],
        margin: f64,
        near: &mut NearTris,
        out: &mut [WallContactGeom; MAX_WALL_CONTACTS],
    ) -> usize {
        let Geometry::Mesh(m) = &self.geometry else {
            return self.contacts_among(p, r, reach, Some(listed), out);
        };
        let pb = self.body_point(p);
        // A triangle within the cutoff c of pb is within c + |pb − at| of
        // `at`: the list made there with c + margin holds it while
        // |pb − at| <= margin (the 1 % spare covers rounding).
        let moved2 = (pb - near.at).norm2();
        if moved2.is_nan() || moved2 > margin * margin {
            near.at = pb;
            near.len = m
                .near_among(pb, r + reach + 1.01 * margin, listed, &mut near.tris)
                .map_or(NearTris::OVERFLOW, |k| k as u8);
        }
        let tris = if near.len == NearTris::OVERFLOW {
            listed
        } else {
            &near.tris[..near.len as usize]
        };
        self.mesh_contacts(m, pb, r, reach, Some(tris), out)
    }

    /// World point `p` in the wall's body frame (as it is for a wall at rest).
    #[inline(always)]
    fn body_point(&self, p: Vec3) -> Vec3 {
        if self.pose.is_identity() {
            p
        } else {
            self.pose.to_body(p)
        }
    }

    /// The contacts of a sphere at body-frame `pb` with mesh `m` (this
    /// wall's), among `tris` when given, deepest first, in world axes.
    fn mesh_contacts(
        &self,
        m: &mesh::TriMesh,
        pb: Vec3,
        r: f64,
        reach: f64,
        tris: Option<&[u32]>,
        out: &mut [WallContactGeom; MAX_WALL_CONTACTS],
    ) -> usize {
        let moving = !self.pose.is_identity();
        MESH_OUT.with(|cell| {
            let mut v = cell.borrow_mut();
            v.clear();
            match tris {
                Some(t) => m.contacts_among(pb, r, reach, t, &mut v),
                None => m.contacts(pb, r, reach, &mut v),
            }
            if v.len() > MAX_WALL_CONTACTS {
                v.sort_by(|a, b| b.delta.total_cmp(&a.delta));
            } else if v.len() > 1 {
                // deepest first, ties by key, so the order is deterministic
                v.sort_by(|a, b| b.delta.total_cmp(&a.delta).then(a.patch.cmp(&b.patch)));
            }
            let k = v.len().min(MAX_WALL_CONTACTS);
            for (o, c) in out.iter_mut().zip(v.iter()).take(k) {
                *o = WallContactGeom {
                    n: if moving { self.pose.rot.mul(c.n) } else { c.n },
                    delta: c.delta,
                    wall_radius: f64::INFINITY,
                    key: c.patch,
                };
            }
            k
        })
    }

    /// The wall's surface as triangles in world coordinates at the current
    /// pose, for output (VTK, STL): meshes and plates as they are, the ribbed
    /// tape sampled at its `resolution_mm`, spheres and tubes faceted, and an
    /// infinite plane as the square of half-side `extent` (m) around the point
    /// of it nearest to `around`.
    pub fn surface(&self, around: Vec3, extent: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let (v, t): (Vec<Vec3>, Vec<[u32; 3]>) = match &self.geometry {
            Geometry::Mesh(m) => (m.vertices().to_vec(), m.triangles().to_vec()),
            Geometry::Plane(pl) => pl.surface(self.pose.to_body(around), extent),
            Geometry::Rectangle(re) => re.surface(),
            Geometry::Ribbed(t) => t.surface(),
            Geometry::Sphere(sp) => sp.surface(),
            Geometry::Tube(t) => t.surface(),
        };
        let v = if self.pose.is_identity() {
            v
        } else {
            v.into_iter().map(|x| self.pose.to_world(x)).collect()
        };
        (v, t)
    }

    /// The wall's rigid motion now: what the contact law asks of it at every
    /// contact, worked out once per step rather than once per contact.
    #[inline(always)]
    pub fn motion(&self) -> WallMotion {
        WallMotion {
            velocity: self.velocity,
            turn: self.rotation.as_ref().map(|r| {
                (
                    r.angular_velocity(self.time),
                    Vec3::from_array(r.pivot) + self.offset + self.velocity * self.time,
                )
            }),
        }
    }

    /// Velocity of the wall surface at world point `x`: v + ω × (x − pivot(t)).
    #[inline(always)]
    pub fn velocity_at(&self, x: Vec3) -> Vec3 {
        self.motion().velocity_at(x)
    }

    /// Angular velocity of the wall now (rad/s).
    #[inline(always)]
    pub fn angular_velocity(&self) -> Vec3 {
        self.motion().angular_velocity()
    }

    /// The pose (body → world) at the current time.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// Sets the prescribed motion to time `t`.
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
        self.pose = Pose::at(self.velocity, self.rotation.as_ref(), t);
        self.pose.trans += self.offset;
    }

    /// Changes the translation velocity from now on, the wall staying where it
    /// is (a tensile machine's crosshead reversing, a press stopping).
    pub fn set_velocity(&mut self, v: Vec3) {
        self.offset += (self.velocity - v) * self.time;
        self.velocity = v;
        self.set_time(self.time);
    }

    /// Moves the wall by `d` at once, its prescribed motion going on from
    /// there (a crosshead's fast approach through empty space; the
    /// simulation's lists see the moved wall at the next step).
    pub fn shift(&mut self, d: Vec3) {
        self.offset += d;
        self.set_time(self.time);
    }

    /// Advances the prescribed motion by `dt`.
    pub fn advance(&mut self, dt: f64) {
        self.set_time(self.time + dt);
    }

    /// Whether the wall is still moving or will move after `t`.
    pub fn moving_after(&self, t: f64) -> bool {
        self.velocity.norm2() > 0.0
            || self
                .rotation
                .as_ref()
                .is_some_and(|r| t < r.start_s + r.duration_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shapes_type_name_is_its_serde_tag() {
        let z = [0.0; 3];
        for shape in [
            WallShape::Plane {
                point: z,
                normal: [0.0, 0.0, 1.0],
            },
            WallShape::Sphere {
                center: z,
                radius: 1.0,
            },
            WallShape::Rectangle {
                center: z,
                normal: [0.0, 0.0, 1.0],
                u_axis: [1.0, 0.0, 0.0],
                half_extents: [1.0, 1.0],
            },
            WallShape::Ribbed {
                tape: ribbed::RibSpec::default(),
                center: z,
                window_mm: None,
            },
            WallShape::Tube {
                base: z,
                axis: [0.0, 0.0, 1.0],
                radius: 1.0,
                height: 1.0,
            },
            WallShape::Mesh {
                vertices: vec![z],
                triangles: vec![],
                smooth_fold_deg: 0.0,
            },
        ] {
            let v = serde_json::to_value(&shape).unwrap();
            assert_eq!(v["type"], shape.type_name());
        }
    }

    fn rect() -> WallState {
        let w = Wall::fixed(
            WallShape::Rectangle {
                center: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
                u_axis: [1.0, 0.0, 0.0],
                half_extents: [0.01, 0.02],
            },
            "x",
        );
        WallState::new(&w, 0).unwrap()
    }

    #[test]
    fn rectangle_face_edge_and_corner() {
        let w = rect();
        let r = 1e-3;
        let f = w.contact(Vec3::new(0.005, 0.0, 0.0009), r, 0.0).unwrap();
        assert!((f.delta - 1e-4).abs() < 1e-15 && f.n.z == 1.0);
        let b = w.contact(Vec3::new(0.005, 0.0, -0.0009), r, 0.0).unwrap();
        assert!(b.n.z == -1.0, "the underside is a face too");
        // beyond the +u edge at 45°: the edge line
        let e = w.contact(Vec3::new(0.0105, 0.0, 0.0005), r, 0.0).unwrap();
        let d = (0.0005f64 * 0.0005 + 0.0005 * 0.0005).sqrt();
        assert!((e.delta - (r - d)).abs() < 1e-15 && (e.n.x - e.n.z).abs() < 1e-12);
        // beyond the corner
        let c = w.contact(Vec3::new(0.0105, 0.0205, 0.0), r, 0.0).unwrap();
        assert!((c.delta - (r - 0.0005 * 2f64.sqrt())).abs() < 1e-15);
        assert!(w.contact(Vec3::new(0.02, 0.0, 0.0), r, 0.0).is_none());
    }

    #[test]
    fn turned_plate_moves_its_contacts_and_surface_velocity() {
        let mut w = rect();
        w.rotation = Some(Rotation {
            axis: [1.0, 0.0, 0.0],
            pivot: [0.0; 3],
            angle_deg: 90.0,
            start_s: 0.0,
            duration_s: 1.0,
        });
        w.set_time(1.0);
        // the plate now stands in the x–z plane, its normal along −y
        let g = w
            .contact(Vec3::new(0.0, -0.0009, 0.005), 1e-3, 0.0)
            .unwrap();
        assert!(
            (g.n.y + 1.0).abs() < 1e-12 && (g.delta - 1e-4).abs() < 1e-12,
            "{g:?}"
        );
        w.set_time(0.5);
        let v = w.velocity_at(Vec3::new(0.0, 0.0, 0.01));
        // a velocity change keeps the wall where it is
        let mut m = rect();
        m.velocity = Vec3::new(0.0, 0.0, 1.0);
        m.set_time(2.0);
        let here = m.pose().to_world(Vec3::ZERO);
        m.set_velocity(Vec3::new(0.0, 0.0, -0.5));
        assert!((m.pose().to_world(Vec3::ZERO) - here).norm() < 1e-15);
        m.set_time(3.0);
        assert!((m.pose().to_world(Vec3::ZERO).z - 1.5).abs() < 1e-12);
        // ω = π/2 rad/s about x; at (0, 0, 0.01): ω × r = −0.01·π/2 ŷ
        assert!(
            (v.y + 0.01 * std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "{v:?}"
        );
    }

    #[test]
    fn a_mesh_walls_near_triangles_give_the_listed_triangles_contacts() {
        // a wavy mesh turning about x while a sphere wanders over it: its
        // contacts through the near-triangle cache equal, bit for bit and in
        // order, those of the whole list made at the last "rebuild"
        let m = mesh::height_field(-0.01, 0.01, -0.01, 0.01, 40, 40, |x, y| {
            1e-3 * (700.0 * x).sin() * (400.0 * y).cos()
        })
        .with_smooth_folds(20.0);
        let mut w = WallState::new(&Wall::mesh(&m, "x"), 0).unwrap();
        w.rotation = Some(Rotation {
            axis: [1.0, 0.0, 0.0],
            pivot: [0.0; 3],
            angle_deg: 30.0,
            start_s: 0.0,
            duration_s: 1.0,
        });
        let mut seed = 11u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (r, reach, skin) = (1e-3, 2e-5, 2.5e-4);
        let margin = skin / 8.0;
        let (mut p, mut list_at) = (Vec3::new(-0.008, 0.0, 9e-4), Vec3::ZERO);
        let (mut listed, mut near) = (Vec::new(), NearTris::NONE);
        let (mut touching, mut refreshed) = (0, 0);
        for step in 0..4000 {
            w.set_time(step as f64 / 4000.0);
            let pb = w.pose().to_body(p);
            if step == 0 || (pb - list_at).norm() > 0.5 * skin {
                list_at = pb;
                listed.clear();
                w.triangles_near(p, r + reach + skin, &mut listed);
                near = NearTris::NONE;
            }
            let mut a = [WallContactGeom::default(); MAX_WALL_CONTACTS];
            let mut b = a;
            let ka = w.contacts_among(p, r, reach, Some(&listed), &mut a);
            let before = near.at;
            let kb = w.contacts_near(p, r, reach, &listed, margin, &mut near, &mut b);
            refreshed += usize::from(near.at != before);
            // what the cache must hold: every listed triangle within the cutoff
            let mut need = [0u32; 64];
            let k = m.near_among(pb, r + reach, &listed, &mut need).unwrap();
            if near.len != NearTris::OVERFLOW {
                let held = &near.tris[..near.len as usize];
                assert!(need[..k].iter().all(|t| held.contains(t)), "step {step}");
            }
            assert_eq!(ka, kb, "step {step}");
            for (x, y) in a.iter().zip(&b).take(ka) {
                assert!(
                    x.delta.to_bits() == y.delta.to_bits() && x.n == y.n && x.key == y.key,
                    "step {step}: {x:?} vs {y:?}"
                );
            }
            touching += usize::from(ka > 0);
            // across the mesh in steps of about a hundredth of the skin,
            // wandering, its centre a little less than r above the surface
            let mut q = pb + Vec3::new(0.01 * skin + 0.02 * skin * rnd(), 0.02 * skin * rnd(), 0.0);
            q.z = 1e-3 * (700.0 * q.x).sin() * (400.0 * q.y).cos()
                + r * (0.93 + 0.05 * (step as f64 / 60.0).sin());
            p = w.pose().to_world(q);
        }
        assert!(touching > 2000, "{touching}");
        // made afresh every few steps, not at every one
        assert!(refreshed > 100 && refreshed < 1000, "{refreshed}");
    }
}
