//! The analytic wall shapes, one file each: the body-frame geometry a
//! [`super::WallShape`] is prepared into, its checks (naming the field), its
//! contact with a sphere (in the wall's body frame) and its surface for
//! frames. Meshes are [`super::mesh`]; `WallState` dispatches over them.

pub mod plane;
pub mod rectangle;
pub mod sphere;
pub mod tape;
pub mod tube;

use super::super::vec3::Vec3;
use crate::error::FieldError;

/// A unit vector from a finite non-zero one.
pub(crate) fn unit(a: [f64; 3], field: &str) -> Result<Vec3, FieldError> {
    let n = Vec3::from_array(a);
    if !(n.is_finite() && n.norm() > 0.0) {
        return Err(FieldError::new(field, "must be a non-zero finite vector"));
    }
    Ok(n.normalized())
}

/// A finite point.
pub(crate) fn finite(a: [f64; 3], field: &str) -> Result<Vec3, FieldError> {
    let v = Vec3::from_array(a);
    if !v.is_finite() {
        return Err(FieldError::new(field, "must be finite"));
    }
    Ok(v)
}

/// A finite number > 0.
pub(crate) fn positive(x: f64, field: &str) -> Result<f64, FieldError> {
    if !(x.is_finite() && x > 0.0) {
        return Err(FieldError::new(field, "must be a finite number > 0"));
    }
    Ok(x)
}

/// Two unit vectors completing `n` to a right-handed orthonormal frame.
pub(crate) fn tangent_axes(n: Vec3) -> (Vec3, Vec3) {
    let a = if n.x.abs() < 0.9 {
        Vec3::new(1.0, 0.0, 0.0)
    } else {
        Vec3::new(0.0, 1.0, 0.0)
    };
    let u = (a - n * a.dot(n)).normalized();
    (u, n.cross(u))
}

/// A surface as vertices and triangles (body frame).
pub(crate) type Surface = (Vec<Vec3>, Vec<[u32; 3]>);
