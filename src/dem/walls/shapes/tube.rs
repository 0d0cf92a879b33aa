//! The tube: the inside of a cylinder's side (a beaker's wall), open at both
//! ends, contact along the radius.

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
    #[inline(always)]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        let d = pb - self.base;
        let h = d.dot(self.axis);
        if h < -reach || h > self.height + reach {
            return None;
        }
        let radial = d - self.axis * h;
        let rho = radial.norm();
        let delta = r - (self.radius - rho);
        if delta <= -reach || rho == 0.0 {
            return None;
        }
        Some(WallContactGeom {
            n: radial * (-1.0 / rho),
            delta,
            wall_radius: f64::INFINITY,
            key: 0,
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
