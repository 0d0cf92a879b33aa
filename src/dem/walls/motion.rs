//! Prescribed rigid motion of walls: a constant translation plus an optional
//! turn about an axis through a pivot at a constant rate between `start_s` and
//! `start_s + duration_s` (the rotating vice of the seed's drip and rib tests).

use super::super::vec3::Vec3;
use nalgebra::{Matrix3, Vector3};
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

/// A 3×3 rotation matrix: nalgebra's `Matrix3`, saved as its three rows
/// (the form saved states have always used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "[Vec3; 3]", into = "[Vec3; 3]")]
pub struct Mat3(pub Matrix3<f64>);

impl From<[Vec3; 3]> for Mat3 {
    fn from(rows: [Vec3; 3]) -> Mat3 {
        let [a, b, c] = rows;
        Mat3(Matrix3::new(a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z))
    }
}

impl From<Mat3> for [Vec3; 3] {
    fn from(m: Mat3) -> [Vec3; 3] {
        let r = |i: usize| Vec3::new(m.0[(i, 0)], m.0[(i, 1)], m.0[(i, 2)]);
        [r(0), r(1), r(2)]
    }
}

#[inline(always)]
fn na(v: Vec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

#[inline(always)]
fn vec3(v: Vector3<f64>) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

impl Mat3 {
    pub const IDENTITY: Mat3 = Mat3(Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0));

    /// Rodrigues: rotation by `angle` about unit `k`,
    /// R = cos θ I + sin θ \[k\]ₓ + (1 − cos θ) k kᵀ, each entry summed in
    /// this order. Saved runs and their branches depend on these exact
    /// roundings, so this is kept rather than nalgebra's
    /// `Rotation3::from_axis_angle`, which rounds differently.
    pub fn axis_angle(k: Vec3, angle: f64) -> Mat3 {
        let (s, c) = angle.sin_cos();
        let t = 1.0 - c;
        Mat3(Matrix3::new(
            t * k.x * k.x + c,
            t * k.x * k.y - s * k.z,
            t * k.x * k.z + s * k.y,
            t * k.x * k.y + s * k.z,
            t * k.y * k.y + c,
            t * k.y * k.z - s * k.x,
            t * k.x * k.z - s * k.y,
            t * k.y * k.z + s * k.x,
            t * k.z * k.z + c,
        ))
    }

    /// R · v.
    #[inline(always)]
    pub fn mul(&self, v: Vec3) -> Vec3 {
        vec3(self.0 * na(v))
    }

    /// Rᵀ · v (the inverse rotation).
    #[inline(always)]
    pub fn mul_t(&self, v: Vec3) -> Vec3 {
        vec3(self.0.tr_mul(&na(v)))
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
