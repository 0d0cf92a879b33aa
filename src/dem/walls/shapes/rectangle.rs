//! The finite rectangular plate: faces, edges and corners are contact
//! features (a particle past an edge touches the edge line, past a corner the
//! corner point), each with the plane's contact law, as LIGGGHTS does for
//! mesh edges.

use super::super::super::vec3::Vec3;
use super::super::WallContactGeom;
use super::{finite, unit, Surface};
use crate::error::FieldError;

#[derive(Debug, Clone)]
pub struct Rectangle {
    pub center: Vec3,
    pub n: Vec3,
    pub u: Vec3,
    pub v: Vec3,
    pub hu: f64,
    pub hv: f64,
}

impl Rectangle {
    pub fn new(
        center: [f64; 3],
        normal: [f64; 3],
        u_axis: [f64; 3],
        half_extents: [f64; 2],
    ) -> Result<Self, FieldError> {
        let n = unit(normal, "shape.normal")?;
        let u0 = unit(u_axis, "shape.u_axis")?;
        let u = (u0 - n * u0.dot(n)).normalized();
        if u.norm() == 0.0 {
            return Err(FieldError::new(
                "shape.u_axis",
                "must not be parallel to the normal",
            ));
        }
        let [hu, hv] = half_extents;
        if !(hu.is_finite() && hv.is_finite() && hu > 0.0 && hv > 0.0) {
            return Err(FieldError::new(
                "shape.half_extents",
                "must be finite numbers > 0",
            ));
        }
        Ok(Rectangle {
            center: finite(center, "shape.center")?,
            n,
            u,
            v: n.cross(u),
            hu,
            hv,
        })
    }

    /// Contact with a sphere at `pb` (body frame) of radius `r` within `reach`.
    #[inline(always)]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        let Rectangle {
            center,
            n,
            u,
            v,
            hu,
            hv,
        } = self;
        let d = pb - *center;
        let (a, b, h) = (d.dot(*u), d.dot(*v), d.dot(*n));
        if h.abs() >= r + reach {
            return None;
        }
        let (ca, cb) = (a.clamp(-hu, *hu), b.clamp(-hv, *hv));
        let inside = ca == a && cb == b;
        if inside {
            // a face: the side the particle is on
            let (nn, dist) = if h >= 0.0 { (*n, h) } else { (-*n, -h) };
            if dist == 0.0 {
                return None;
            }
            Some(WallContactGeom {
                n: nn,
                delta: r - dist,
                wall_radius: f64::INFINITY,
                key: 0,
            })
        } else {
            // an edge or a corner: the closest point of the rectangle
            let cp = *u * ca + *v * cb;
            let dv = d - cp;
            let dist = dv.norm();
            let delta = r - dist;
            if delta <= -reach || dist == 0.0 {
                return None;
            }
            // as LIGGGHTS does for mesh edges: the contact law of a plane
            // (R* = r) along the normal to the closest point
            Some(WallContactGeom {
                n: dv * (1.0 / dist),
                delta,
                wall_radius: f64::INFINITY,
                key: 0,
            })
        }
    }

    /// The plate as two triangles.
    pub fn surface(&self) -> Surface {
        let p = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(x, y)| self.center + self.u * (self.hu * x) + self.v * (self.hv * y))
            .collect();
        (p, vec![[0, 1, 2], [0, 2, 3]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Face, edge and corner of a 3 cm plate, from both sides.
    #[test]
    fn face_edge_corner() {
        let p = Rectangle::new([0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.015, 0.015]).unwrap();
        let r = 1e-3;
        let c = p.contact(Vec3::new(0.0, 0.0, 0.0009), r, 0.0).unwrap();
        assert!((c.delta - 1e-4).abs() < 1e-15 && (c.n.z - 1.0).abs() < 1e-15);
        // under the plate: the other face
        let c = p.contact(Vec3::new(0.001, 0.0, -0.0009), r, 0.0).unwrap();
        assert!((c.delta - 1e-4).abs() < 1e-15 && (c.n.z + 1.0).abs() < 1e-15);
        // past an edge: along the normal to the edge line
        let c = p.contact(Vec3::new(0.0155, 0.0, 0.0), r, 0.0).unwrap();
        assert!((c.n - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((c.delta - 5e-4).abs() < 1e-15);
        // past a corner: towards the corner point
        let c = p.contact(Vec3::new(-0.0153, -0.0153, 0.0), r, 0.0).unwrap();
        let d = 0.0003 * std::f64::consts::SQRT_2;
        assert!((c.delta - (r - d)).abs() < 1e-15);
        assert!((c.n - Vec3::new(-1.0, -1.0, 0.0).normalized()).norm() < 1e-12);
        assert!(p.contact(Vec3::new(0.0, 0.0, 0.0011), r, 0.0).is_none());
        // the checks name the field
        let e = Rectangle::new([0.0; 3], [0.0; 3], [1.0, 0.0, 0.0], [1.0, 1.0]).unwrap_err();
        assert_eq!(e.path, "shape.normal");
        let e = Rectangle::new([0.0; 3], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [1.0, 1.0]).unwrap_err();
        assert_eq!(e.path, "shape.u_axis");
        let e = Rectangle::new([0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0]).unwrap_err();
        assert_eq!(e.path, "shape.half_extents");
    }
}
