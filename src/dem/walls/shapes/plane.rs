//! The infinite plane: contact along its normal.

use super::super::super::vec3::Vec3;
use super::super::WallContactGeom;
use super::{finite, tangent_axes, unit, Surface};
use crate::error::FieldError;

#[derive(Debug, Clone)]
pub struct Plane {
    pub point: Vec3,
    pub normal: Vec3,
}

impl Plane {
    pub fn new(point: [f64; 3], normal: [f64; 3]) -> Result<Self, FieldError> {
        Ok(Plane {
            point: finite(point, "shape.point")?,
            normal: unit(normal, "shape.normal")?,
        })
    }

    /// Contact with a sphere at `pb` (body frame) of radius `r` within `reach`.
    #[inline(always)]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        let delta = r - (pb - self.point).dot(self.normal);
        if delta <= -reach {
            return None;
        }
        Some(WallContactGeom {
            n: self.normal,
            delta,
            wall_radius: f64::INFINITY,
            key: 0,
        })
    }

    /// A square of half side `extent` on the plane under `around` (body frame).
    pub fn surface(&self, around: Vec3, extent: f64) -> Surface {
        let a = around;
        let c = a - self.normal * (a - self.point).dot(self.normal);
        let (u, w) = tangent_axes(self.normal);
        let e = extent.max(1e-6);
        let v = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(x, y)| c + u * (e * x) + w * (e * y))
            .collect();
        (v, vec![[0, 1, 2], [0, 2, 3]])
    }
}
