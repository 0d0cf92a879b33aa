//! Prescribed rigid motion of walls: a constant translation plus an optional
//! turn about an axis through a pivot at a constant rate between `start_s` and
//! `start_s + duration_s` (the rotating vice of the seed's drip and rib tests).

use super::super::vec3::Vec3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotation {
    /// Rotation axis (right-hand rule), any length.
    pub axis: [f64; 3],
    /// A point on the axis at t = 0 (it moves with the wall's translation).
    pub pivot: [f64; 3],
    pub angle_deg: f64,
    pub start_s: f64,
    pub duration_s: f64,
}

impl Rotation {
    pub fn validate(&self) -> Result<(), crate::error::FieldError> {
        let a = Vec3::from_array(self.axis);
        if !(a.is_finite() && a.norm() > 0.0) {
            return Err(crate::error::FieldError::new(
                "axis",
                "must be a non-zero finite vector",
            ));
        }
        if !Vec3::from_array(self.pivot).is_finite() {
            return Err(crate::error::FieldError::new("pivot", "must be finite"));
        }
        if !self.angle_deg.is_finite() {
            return Err(crate::error::FieldError::new("angle_deg", "must be finite"));
        }
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            return Err(crate::error::FieldError::new(
                "start_s",
                "must be a finite number >= 0",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(crate::error::FieldError::new(
                "duration_s",
                "must be a finite number > 0",
            ));
        }
        Ok(())
    }

    /// Angle turned by time `t` (rad).
    pub fn angle_at(&self, t: f64) -> f64 {
        let f = ((t - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        f * self.angle_deg.to_radians()
    }

    /// Angular velocity at time `t` (rad/s).
    pub fn angular_velocity(&self, t: f64) -> Vec3 {
        if t < self.start_s || t > self.start_s + self.duration_s {
            return Vec3::ZERO;
        }
        Vec3::from_array(self.axis).normalized() * (self.angle_deg.to_radians() / self.duration_s)
    }
}

/// A 3×3 rotation matrix (rows).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mat3(pub [Vec3; 3]);

impl Mat3 {
    pub const IDENTITY: Mat3 = Mat3([
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
    ]);

    /// Rodrigues: rotation by `angle` about unit `k`.
    pub fn axis_angle(k: Vec3, angle: f64) -> Mat3 {
        let (s, c) = angle.sin_cos();
        let t = 1.0 - c;
        Mat3([
            Vec3::new(
                t * k.x * k.x + c,
                t * k.x * k.y - s * k.z,
                t * k.x * k.z + s * k.y,
            ),
            Vec3::new(
                t * k.x * k.y + s * k.z,
                t * k.y * k.y + c,
                t * k.y * k.z - s * k.x,
            ),
            Vec3::new(
                t * k.x * k.z - s * k.y,
                t * k.y * k.z + s * k.x,
                t * k.z * k.z + c,
            ),
        ])
    }

    #[inline(always)]
    pub fn mul(&self, v: Vec3) -> Vec3 {
        Vec3::new(self.0[0].dot(v), self.0[1].dot(v), self.0[2].dot(v))
    }

    /// Transpose times v (the inverse rotation).
    #[inline(always)]
    pub fn mul_t(&self, v: Vec3) -> Vec3 {
        self.0[0] * v.x + self.0[1] * v.y + self.0[2] * v.z
    }
}

/// Body → world: x_w = rot · x_b + trans.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub rot: Mat3,
    pub trans: Vec3,
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        rot: Mat3::IDENTITY,
        trans: Vec3::ZERO,
    };

    pub fn is_identity(&self) -> bool {
        *self == Pose::IDENTITY
    }

    /// The pose of a wall translating at `v` and turning per `rot` at time `t`:
    /// x_w = pivot + v t + R(θ)(x_b − pivot).
    pub fn at(v: Vec3, rot: Option<&Rotation>, t: f64) -> Pose {
        match rot {
            None => Pose {
                rot: Mat3::IDENTITY,
                trans: v * t,
            },
            Some(r) => {
                let m = Mat3::axis_angle(Vec3::from_array(r.axis).normalized(), r.angle_at(t));
                let pivot = Vec3::from_array(r.pivot);
                Pose {
                    rot: m,
                    trans: pivot + v * t - m.mul(pivot),
                }
            }
        }
    }

    #[inline(always)]
    pub fn to_world(&self, xb: Vec3) -> Vec3 {
        self.rot.mul(xb) + self.trans
    }

    #[inline(always)]
    pub fn to_body(&self, xw: Vec3) -> Vec3 {
        self.rot.mul_t(xw - self.trans)
    }
}
