//! The tube: a cylinder's side (a beaker's wall), open at both ends: a
//! particle inside it touches the inner face along the radius, one outside it
//! the outer face, and one beyond an end (a heap spilling over the rim) the
//! rim's circle.

use super::super::super::vec3::Vec3;
use super::super::mesh::cylinder_mesh;
use super::super::WallContactGeom;
use super::{finite, positive, tangent_axes, unit, Surface};
use crate::error::FieldError;

#[derive(Debug, Clone)]
pub struct Tube {
    pub base: Vec3,
    pub axis: Vec3,
    pub radius: f64,
    pub height: f64,
}

impl Tube {
    pub fn new(
        base: [f64; 3],
        axis: [f64; 3],
        radius: f64,
        height: f64,
    ) -> Result<Self, FieldError> {
        let radius = positive(radius, "shape.radius")?;
        let height = positive(height, "shape.height")?;
        Ok(Tube {
            base: finite(base, "shape.base")?,
            axis: unit(axis, "shape.axis")?,
            radius,
            height,
        })
    }

    /// Contact with a sphere at `pb` (body frame) of radius `r` within `reach`.
    /// The history key tells the features apart: 0 the inner face, 1 the
    /// outer face, 2 the top rim, 3 the bottom rim.
    #[inline(always)]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        let d = pb - self.base;
        let h = d.dot(self.axis);
        if h < -(r + reach) || h > self.height + r + reach {
            return None;
        }
        let radial = d - self.axis * h;
        let rho = radial.norm();
        if rho == 0.0 {
            return None;
        }
        let out = radial * (1.0 / rho);
        if (0.0..=self.height).contains(&h) {
            let (n, gap, key) = if rho <= self.radius {
                (-out, self.radius - rho, 0)
            } else {
                (out, rho - self.radius, 1)
            };
            let delta = r - gap;
            return (delta > -reach).then_some(WallContactGeom {
                n,
                delta,
                wall_radius: f64::INFINITY,
                key,
            });
        }
        // beyond an end: the nearest point of that end's rim circle
        let (end, key) = if h > self.height {
            (self.height, 2)
        } else {
            (0.0, 3)
        };
        let v = d - (self.axis * end + out * self.radius);
        let dist = v.norm();
        let delta = r - dist;
        if delta <= -reach || dist == 0.0 {
            return None;
        }
        Some(WallContactGeom {
            n: v * (1.0 / dist),
            delta,
            // an edge takes the plane's contact law, as a mesh's edges do
            wall_radius: f64::INFINITY,
            key,
        })
    }

    /// The side as 64 facets around.
    pub fn surface(&self) -> Surface {
        match cylinder_mesh(self.radius, self.height, 64, false) {
            Ok(m) => {
                let (u, w) = tangent_axes(self.axis);
                let v = m
                    .vertices()
                    .iter()
                    .map(|p| self.base + u * p.x + w * p.y + self.axis * p.z)
                    .collect();
                (v, m.triangles().to_vec())
            }
            Err(_) => (Vec::new(), Vec::new()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beaker() -> Tube {
        Tube::new([0.0; 3], [0.0, 0.0, 1.0], 0.02, 0.04).unwrap()
    }

    #[test]
    fn a_sphere_inside_touches_the_inner_face_along_the_radius() {
        let c = beaker()
            .contact(Vec3::new(0.0195, 0.0, 0.01), 1e-3, 1e-4)
            .unwrap();
        assert!((c.delta - 0.5e-3).abs() < 1e-12);
        assert!((c.n - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(c.key, 0);
    }

    #[test]
    fn a_sphere_outside_touches_the_outer_face_not_the_inner_one() {
        // before 2026-12-18 it was pushed in through the wall by r + its gap:
        // a heap spilling over a beaker's rim blew up
        let c = beaker()
            .contact(Vec3::new(0.0205, 0.0, 0.01), 1e-3, 1e-4)
            .unwrap();
        assert!((c.delta - 0.5e-3).abs() < 1e-12, "{}", c.delta);
        assert!((c.n - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(c.key, 1);
        assert!(beaker()
            .contact(Vec3::new(0.03, 0.0, 0.01), 1e-3, 1e-4)
            .is_none());
    }

    #[test]
    fn a_sphere_over_the_rim_touches_the_rim_circle() {
        // centre 0.6 mm over the rim, right above it: overlap 0.4 mm, pushed up
        let c = beaker()
            .contact(Vec3::new(0.0, 0.02, 0.0406), 1e-3, 1e-4)
            .unwrap();
        assert!((c.delta - 0.4e-3).abs() < 1e-12, "{}", c.delta);
        assert!((c.n - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-9);
        assert_eq!(c.key, 2);
        // over the middle of the opening: nothing
        assert!(beaker()
            .contact(Vec3::new(0.0, 0.0, 0.0406), 1e-3, 1e-4)
            .is_none());
    }
}
