//! A finite rectangular plate (zero thickness, two-sided): a plane with real
//! edges and corners, for the drip-droop plates. The closest point on a
//! rectangle is unique, so a sphere feels exactly one contact: on the face, on
//! one of the four edges or at one of the four corners.

use super::super::vec3::Vec3;
use super::cylinder::{check, ShapeError};
use super::mesh::TriMesh;
use super::motion::Mat3;

/// Where on the plate a contact is. Edges: 0 is +u, 1 is +v, 2 is −u, 3 is −v;
/// corners: 0 (+u,+v), 1 (−u,+v), 2 (−u,−v), 3 (+u,−v).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlatePart {
    Face,
    Edge(u8),
    Corner(u8),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateContact {
    /// Unit normal from the plate to the sphere centre.
    pub n: Vec3,
    /// Overlap δ = r − distance.
    pub delta: f64,
    /// Closest point on the plate.
    pub point: Vec3,
    pub part: PlatePart,
}

/// A rectangle centred at `center` with unit `normal`, spanning
/// ±`half_extents[0]` along `u_axis` and ±`half_extents[1]` along `normal × u_axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plate {
    center: Vec3,
    n: Vec3,
    u: Vec3,
    v: Vec3,
    half: [f64; 2],
}

impl Plate {
    /// `u_axis` need not be perpendicular to `normal` (its in-plane part is used).
    pub fn new(
        center: Vec3,
        normal: Vec3,
        u_axis: Vec3,
        half_extents: [f64; 2],
    ) -> Result<Plate, ShapeError> {
        check(
            "plate",
            "center",
            center.norm(),
            center.is_finite(),
            "must be finite",
        )?;
        check(
            "plate",
            "normal",
            normal.norm(),
            normal.is_finite() && normal.norm() > 0.0,
            "must be a non-zero finite vector",
        )?;
        let n = normal.normalized();
        let u_in = u_axis - n * u_axis.dot(n);
        check(
            "plate",
            "u_axis",
            u_in.norm(),
            u_axis.is_finite() && u_in.norm() > 1e-9 * u_axis.norm(),
            "must be finite and not parallel to the normal",
        )?;
        for (k, field) in ["half_extents[0]", "half_extents[1]"]
            .into_iter()
            .enumerate()
        {
            check(
                "plate",
                field,
                half_extents[k],
                half_extents[k] > 0.0,
                "must be a finite length > 0",
            )?;
        }
        let u = u_in.normalized();
        Ok(Plate {
            center,
            n,
            u,
            v: n.cross(u),
            half: half_extents,
        })
    }

    /// A horizontal plate `size_m[0] × size_m[1]` with its top face at `center`.
    pub fn horizontal(center: Vec3, size_m: [f64; 2]) -> Result<Plate, ShapeError> {
        Plate::new(
            center,
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 0.0),
            [0.5 * size_m[0], 0.5 * size_m[1]],
        )
    }

    pub fn center(&self) -> Vec3 {
        self.center
    }
    pub fn normal(&self) -> Vec3 {
        self.n
    }
    /// The in-plane axes (u, v = n × u).
    pub fn axes(&self) -> (Vec3, Vec3) {
        (self.u, self.v)
    }
    pub fn half_extents(&self) -> [f64; 2] {
        self.half
    }
    /// The plate moved rigidly: `x' = R x + t` (orthonormal `R`).
    pub fn transformed(&self, rotation: &Mat3, translation: Vec3) -> Plate {
        Plate {
            center: rotation.mul(self.center) + translation,
            n: rotation.mul(self.n),
            u: rotation.mul(self.u),
            v: rotation.mul(self.v),
            half: self.half,
        }
    }
    pub fn area(&self) -> f64 {
        4.0 * self.half[0] * self.half[1]
    }
    /// The four corners, counter-clockwise about the normal from (−u, −v).
    pub fn corners(&self) -> [Vec3; 4] {
        let (a, b) = (self.u * self.half[0], self.v * self.half[1]);
        [
            self.center - a - b,
            self.center + a - b,
            self.center + a + b,
            self.center - a + b,
        ]
    }

    /// The contact of the sphere (`center`, `radius`) if δ > −`reach`.
    #[inline]
    pub fn contact(&self, center: Vec3, radius: f64, reach: f64) -> Option<PlateContact> {
        let w = center - self.center;
        let (a, b) = (w.dot(self.u), w.dot(self.v));
        let (ca, cb) = (
            a.clamp(-self.half[0], self.half[0]),
            b.clamp(-self.half[1], self.half[1]),
        );
        let p = self.center + self.u * ca + self.v * cb;
        let d = center - p;
        let dist = d.norm();
        let delta = radius - dist;
        if delta <= -reach {
            return None;
        }
        let (out_a, out_b) = (ca != a, cb != b);
        let part = match (out_a, out_b) {
            (false, false) => PlatePart::Face,
            (true, false) => PlatePart::Edge(if a > 0.0 { 0 } else { 2 }),
            (false, true) => PlatePart::Edge(if b > 0.0 { 1 } else { 3 }),
            (true, true) => PlatePart::Corner(match (a > 0.0, b > 0.0) {
                (true, true) => 0,
                (false, true) => 1,
                (false, false) => 2,
                (true, false) => 3,
            }),
        };
        Some(PlateContact {
            n: if dist > 0.0 { d * (1.0 / dist) } else { self.n },
            delta,
            point: p,
            part,
        })
    }

    /// The plate as two triangles (normals along the plate's normal).
    pub fn mesh(&self) -> TriMesh {
        TriMesh::new(self.corners().to_vec(), vec![[0, 1, 2], [0, 2, 3]])
            .expect("a valid plate is a valid mesh")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_edge_corner() {
        let p = Plate::horizontal(Vec3::ZERO, [0.03, 0.03]).unwrap();
        let r = 1e-3;
        let c = p.contact(Vec3::new(0.0, 0.0, 0.0009), r, 0.0).unwrap();
        assert_eq!(c.part, PlatePart::Face);
        assert!((c.delta - 1e-4).abs() < 1e-15);
        let c = p.contact(Vec3::new(0.0155, 0.0, 0.0), r, 0.0).unwrap();
        assert_eq!(c.part, PlatePart::Edge(0));
        assert!((c.n - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        let c = p.contact(Vec3::new(-0.0153, -0.0153, 0.0), r, 0.0).unwrap();
        assert_eq!(c.part, PlatePart::Corner(2));
        assert!(p.contact(Vec3::new(0.0, 0.0, 0.0011), r, 0.0).is_none());
        // turned upside down (the drip-droop plate at 180°): the paste side faces down
        let rot = Mat3::axis_angle(Vec3::new(1.0, 0.0, 0.0).normalized(), std::f64::consts::PI);
        let q = p.transformed(&rot, Vec3::ZERO);
        let c = q.contact(Vec3::new(0.0, 0.0, -0.0009), r, 0.0).unwrap();
        assert_eq!(c.part, PlatePart::Face);
        assert!((c.n.z + 1.0).abs() < 1e-12 && (q.normal().z + 1.0).abs() < 1e-12);
        assert!(Plate::new(Vec3::ZERO, Vec3::ZERO, Vec3::new(1.0, 0.0, 0.0), [1.0, 1.0]).is_err());
        assert!(matches!(
            Plate::new(
                Vec3::ZERO,
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(0.0, 0.0, 2.0),
                [1.0, 1.0]
            ),
            Err(ShapeError::Invalid {
                field: "u_axis",
                ..
            })
        ));
    }
}
