//! The ribbed tape as an analytic surface (see [`super::super::ribbed`]):
//! the closest point by projection on the local tangent plane.

use super::super::super::vec3::Vec3;
use super::super::ribbed;
use super::super::WallContactGeom;
use super::{finite, Surface};
use crate::error::FieldError;

#[derive(Debug, Clone)]
pub struct Tape {
    pub tape: Box<ribbed::RibSpec>,
    pub center: Vec3,
    /// Half extents of the simulated window (m).
    pub half: [f64; 2],
    /// The highest point above the groove bottom (m).
    pub max_h: f64,
}

impl Tape {
    pub fn new(
        tape: &ribbed::RibSpec,
        center: [f64; 3],
        window_mm: Option<[f64; 2]>,
    ) -> Result<Self, FieldError> {
        let center = finite(center, "shape.center")?;
        tape.validate()
            .map_err(|e| FieldError::from_text(&e.to_string()).under("shape.tape"))?;
        let [l, wd] = match window_mm {
            Some([a, b]) if a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0 => {
                [a.min(tape.tape_mm[0]), b.min(tape.tape_mm[1])]
            }
            Some(_) => {
                return Err(FieldError::new(
                    "shape.window_mm",
                    "must be finite numbers > 0",
                ))
            }
            None => tape.tape_mm,
        };
        let max_h = tape.strip_depth_mm + tape.rib_height_mm + tape.rounding_mm;
        Ok(Tape {
            tape: Box::new(tape.clone()),
            center,
            half: [0.5e-3 * l, 0.5e-3 * wd],
            max_h: 1e-3 * max_h,
        })
    }

    /// Closest point on the ribbed tape's surface by projection on the local
    /// tangent plane (three refinements), for a sphere at `pb` (body frame).
    #[inline]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        let (tape, half) = (&*self.tape, self.half);
        let d = pb - self.center;
        if d.z > self.max_h + r + reach || d.x.abs() > half[0] || d.y.abs() > half[1] {
            return None;
        }
        let (mut x, mut y) = (d.x, d.y);
        let mut n = Vec3::new(0.0, 0.0, 1.0);
        let mut dist = 0.0;
        for _ in 0..3 {
            // height and slopes in one evaluation (the central-difference
            // normal took four more heights: three quarters of a rib_drop run)
            let (h, hx, hy) = ribbed::height_slope_mm(tape, 1e3 * x, 1e3 * y);
            let h = 1e-3 * h;
            n = Vec3::new(-hx, -hy, 1.0).normalized();
            dist = (d - Vec3::new(x, y, h)).dot(n);
            let c = d - n * dist;
            x = c.x.clamp(-half[0], half[0]);
            y = c.y.clamp(-half[1], half[1]);
        }
        let delta = r - dist;
        if dist < 0.0 || delta <= -reach {
            return None;
        }
        Some(WallContactGeom {
            n,
            delta,
            wall_radius: f64::INFINITY,
            key: 0,
        })
    }

    /// The window as the triangulated tape.
    pub fn surface(&self) -> Surface {
        match ribbed::ribbed_window(&self.tape, [2e3 * self.half[0], 2e3 * self.half[1]]) {
            Ok(m) => (
                m.vertices().iter().map(|&x| x + self.center).collect(),
                m.triangles().to_vec(),
            ),
            Err(_) => (Vec::new(), Vec::new()),
        }
    }
}
