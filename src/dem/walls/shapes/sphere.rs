//! A spherical wall: contact with its surface (curvature radius `radius`).

use super::super::super::vec3::Vec3;
use super::super::WallContactGeom;
use super::{finite, positive, Surface};
use crate::error::FieldError;

#[derive(Debug, Clone)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f64,
}

impl Sphere {
    pub fn new(center: [f64; 3], radius: f64) -> Result<Self, FieldError> {
        let radius = positive(radius, "shape.radius")?;
        Ok(Sphere {
            center: finite(center, "shape.center")?,
            radius,
        })
    }

    /// Contact with a sphere at `pb` (body frame) of radius `r` within `reach`.
    #[inline(always)]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        let dv = pb - self.center;
        let d = dv.norm();
        let delta = r + self.radius - d;
        if delta <= -reach || d == 0.0 {
            return None;
        }
        Some(WallContactGeom {
            n: dv * (1.0 / d),
            delta,
            wall_radius: self.radius,
            key: 0,
        })
    }

    /// A UV sphere of 32 × 16 facets.
    pub fn surface(&self) -> Surface {
        let (center, radius) = (self.center, self.radius);
        let (nu, nv) = (32u32, 16u32);
        let mut v = vec![center + Vec3::new(0.0, 0.0, radius)];
        for j in 1..nv {
            let th = std::f64::consts::PI * j as f64 / nv as f64;
            for i in 0..nu {
                let ph = std::f64::consts::TAU * i as f64 / nu as f64;
                v.push(
                    center + Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * radius,
                );
            }
        }
        v.push(center - Vec3::new(0.0, 0.0, radius));
        let last = v.len() as u32 - 1;
        let ring = |j: u32, i: u32| 1 + (j - 1) * nu + i % nu;
        let mut t = Vec::new();
        for i in 0..nu {
            t.push([0, ring(1, i), ring(1, i + 1)]);
            t.push([last, ring(nv - 1, i + 1), ring(nv - 1, i)]);
        }
        for j in 1..nv - 1 {
            for i in 0..nu {
                let (a, b, c, d) = (
                    ring(j, i),
                    ring(j, i + 1),
                    ring(j + 1, i + 1),
                    ring(j + 1, i),
                );
                t.push([a, d, c]);
                t.push([a, c, b]);
            }
        }
        (v, t)
    }
}
