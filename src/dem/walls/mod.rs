//! Walls (geometry the particles touch). At this stage: the infinite plane and
//! the sphere; meshes, finite plates, cylinders and the ribbed tape plug in as
//! further variants. Each wall carries a material and a prescribed rigid motion
//! (translation velocity; rotation about an axis comes with the scenarios), and
//! reports the wall velocity at the contact point for damping and friction.

pub mod cylinder;
pub mod mesh;
pub mod plate;
pub mod ribbed;
pub mod stl;

use super::vec3::Vec3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal` pointing to the particle side.
    Plane { point: [f64; 3], normal: [f64; 3] },
    /// A rigid sphere of `radius` (particles outside it).
    Sphere { center: [f64; 3], radius: f64 },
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
}

/// The geometric contact of a particle with a wall.
#[derive(Debug, Clone, Copy)]
pub struct WallContactGeom {
    /// Unit normal from the wall to the particle.
    pub n: Vec3,
    /// Overlap δ (negative = gap).
    pub delta: f64,
    /// Curvature radius of the wall at the contact (∞ for a plane).
    pub wall_radius: f64,
}

/// A wall prepared for the step loop.
#[derive(Debug, Clone)]
pub struct WallState {
    pub shape: WallShape,
    pub material: u16,
    pub velocity: Vec3,
    origin: Vec3,
    normal: Vec3,
    radius: f64,
}

impl WallState {
    pub fn new(w: &Wall, material: u16) -> Result<Self, String> {
        let (origin, normal, radius) = match &w.shape {
            WallShape::Plane { point, normal } => {
                let n = Vec3::from_array(*normal);
                if !(n.is_finite() && n.norm() > 0.0) {
                    return Err("shape.normal: must be a non-zero finite vector".into());
                }
                (Vec3::from_array(*point), n.normalized(), f64::INFINITY)
            }
            WallShape::Sphere { center, radius } => {
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err("shape.radius: must be a finite number > 0".into());
                }
                (Vec3::from_array(*center), Vec3::ZERO, *radius)
            }
        };
        Ok(WallState {
            shape: w.shape.clone(),
            material,
            velocity: Vec3::from_array(w.velocity),
            origin,
            normal,
            radius,
        })
    }

    /// Contact geometry with a sphere at `p` of radius `r`; `None` when farther than `reach`.
    #[inline(always)]
    pub fn contact(&self, p: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        if self.radius.is_infinite() {
            let d = (p - self.origin).dot(self.normal);
            let delta = r - d;
            (delta > -reach).then_some(WallContactGeom {
                n: self.normal,
                delta,
                wall_radius: f64::INFINITY,
            })
        } else {
            let dv = p - self.origin;
            let d = dv.norm();
            let delta = r + self.radius - d;
            if delta <= -reach || d == 0.0 {
                return None;
            }
            Some(WallContactGeom {
                n: dv * (1.0 / d),
                delta,
                wall_radius: self.radius,
            })
        }
    }

    /// Velocity of the wall surface at point `x`.
    #[inline(always)]
    pub fn velocity_at(&self, _x: Vec3) -> Vec3 {
        self.velocity
    }

    /// Reference point of the wall (moves with its prescribed motion).
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// Advances the prescribed motion by `dt`.
    pub fn advance(&mut self, dt: f64) {
        self.origin += self.velocity * dt;
    }
}
