//! The ribbed tape as an analytic surface (see [`super::super::ribbed`]):
//! the closest point by projection on the local tangent plane.

use super::super::super::vec3::Vec3;
use super::super::ribbed;
use super::super::WallContactGeom;
use super::{finite, Surface};
use crate::error::FieldError;

/// Stop refining a warm-started foot point once a refinement moves it by less
/// than this fraction of the particle radius: the normal is then within
/// ~κ·1e-3 r of the converged one and the overlap within ~κ·(1e-3 r)²
/// (κ the surface curvature; nanometres on the paper's ribs).
pub const FOOT_TOL: f64 = 1e-3;

/// At most this many refinements from a warm start (a fast particle, or one
/// crossing a crest, needs more than the usual none or one).
const MAX_FOOT_TRIES: usize = 4;

/// At most this many refinements from the point below the sphere.
const COLD_FOOT_TRIES: usize = 8;

/// Where the last closest-point search on an analytic surface ended (body
/// frame, m), kept per particle–wall candidate between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Foot {
    pub xy: [f64; 2],
    /// False until a search has run (then `xy` is its result).
    pub warm: bool,
    /// The surface's height (m) and unit normal at `xy`, when `cached`: a
    /// particle whose foot point stays put (one resting or sliding slowly on
    /// the tape) needs no evaluation of the surface at all, the same numbers
    /// as evaluating it again.
    #[serde(default)]
    pub z: f64,
    #[serde(default)]
    pub n: Vec3,
    #[serde(default)]
    pub cached: bool,
}

#[derive(Debug, Clone)]
pub struct Tape {
    pub tape: Box<ribbed::RibSpec>,
    /// The spec's surface, ready to evaluate at every step.
    surface: Box<ribbed::RibSurface>,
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
            surface: Box::new(ribbed::RibSurface::new(tape)),
            center,
            half: [0.5e-3 * l, 0.5e-3 * wd],
            max_h: 1e-3 * max_h,
        })
    }

    /// Closest point on the ribbed tape's surface by projection on the local
    /// tangent plane (refined from the point below the sphere), for a sphere
    /// at `pb` (body frame).
    #[inline]
    pub fn contact(&self, pb: Vec3, r: f64, reach: f64) -> Option<WallContactGeom> {
        self.contact_from(pb, r, reach, &mut Foot::default())
    }

    /// [`contact`](Self::contact) continued from the foot point of the step
    /// before (`foot`, updated): the projection starts where the last one
    /// ended and stops once it would move the point by less than [`FOOT_TOL`]
    /// of the radius, so a particle resting on the tape costs one evaluation
    /// of the surface per step, and its foot point converges.
    #[inline]
    pub fn contact_from(
        &self,
        pb: Vec3,
        r: f64,
        reach: f64,
        foot: &mut Foot,
    ) -> Option<WallContactGeom> {
        let (surface, half) = (&*self.surface, self.half);
        let d = pb - self.center;
        if d.z > self.max_h + r + reach || d.x.abs() > half[0] || d.y.abs() > half[1] {
            foot.warm = false;
            return None;
        }
        // The foot point is refined by projecting the centre on the tangent
        // plane at the current point; a step that does not bring the surface
        // point nearer the centre is halved (where the surface curves more
        // tightly than the sphere, in the fold at a pleat's foot, the bare
        // projection overshoots and a warm start would walk away with it).
        let (start, tries) = if foot.warm {
            (foot.xy, MAX_FOOT_TRIES)
        } else {
            ([d.x, d.y], COLD_FOOT_TRIES)
        };
        let to = |x: f64, y: f64, z: f64, n: Vec3| {
            let s = d - Vec3::new(x, y, z);
            (n, s.dot(n), s.norm2(), z)
        };
        let at = |x: f64, y: f64| {
            let (h, hx, hy) = surface.height_slope_mm(1e3 * x, 1e3 * y);
            to(x, y, 1e-3 * h, Vec3::new(-hx, -hy, 1.0).normalized())
        };
        let tol2 = (FOOT_TOL * r) * (FOOT_TOL * r);
        let [mut x, mut y] = start;
        let (mut n, mut dist, mut far2, mut z) = if foot.warm && foot.cached {
            to(x, y, foot.z, foot.n)
        } else {
            at(x, y)
        };
        for _ in 0..tries {
            let c = d - n * dist;
            let (cx, cy) = (c.x.clamp(-half[0], half[0]), c.y.clamp(-half[1], half[1]));
            let (sx, sy) = (cx - x, cy - y);
            if sx * sx + sy * sy < tol2 {
                break;
            }
            let mut step = 1.0;
            loop {
                let (tx, ty) = (x + step * sx, y + step * sy);
                let e = at(tx, ty);
                if e.2 <= far2 || step < 0.1 {
                    (x, y) = (tx, ty);
                    (n, dist, far2, z) = e;
                    break;
                }
                step *= 0.5;
            }
        }
        *foot = Foot {
            xy: [x, y],
            warm: true,
            z,
            n,
            cached: true,
        };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The paper's tape at A = 3, B = 14 mm, C = 6 (the tightest design
    /// point): 0.52 mm fold radius at each pleat's foot, under the 1.5 mm
    /// particle's radius.
    fn tape() -> Tape {
        let spec = ribbed::RibSpec {
            longitudinal_frequency: 3.0,
            strip_depth_mm: 14.0,
            transverse_frequency: 6.0,
            ..ribbed::RibSpec::default()
        };
        Tape::new(&spec, [0.0; 3], Some([50.0, 200.0])).unwrap()
    }

    fn surface_point(t: &Tape, x: f64, y: f64) -> Vec3 {
        Vec3::new(x, y, 1e-3 * ribbed::height_mm(&t.tape, 1e3 * x, 1e3 * y))
    }

    /// The distance from `d` to the surface by brute force: a 10 µm grid over
    /// ±2.5 mm, then a 0.25 µm grid around its best point.
    fn brute_distance(t: &Tape, d: Vec3) -> f64 {
        let mut best = (f64::INFINITY, d.x, d.y);
        for (h, n, cx, cy) in [(10e-6, 250, d.x, d.y)] {
            for i in -n..=n {
                for j in -n..=n {
                    let (x, y) = (cx + h * i as f64, cy + h * j as f64);
                    let e = (d - surface_point(t, x, y)).norm();
                    if e < best.0 {
                        best = (e, x, y);
                    }
                }
            }
        }
        let (_, cx, cy) = best;
        for i in -40..=40 {
            for j in -40..=40 {
                let (x, y) = (cx + 0.25e-6 * i as f64, cy + 0.25e-6 * j as f64);
                best.0 = best.0.min((d - surface_point(t, x, y)).norm());
            }
        }
        best.0
    }

    #[test]
    fn the_foot_point_search_finds_the_nearest_surface_point() {
        let t = tape();
        let r = 1.5e-3;
        let mut rng = Rng::new(7);
        let mut worst: f64 = 0.0;
        for _ in 0..60 {
            // centres at 0.5-1.2 r along the normal of a random point near a
            // pleat (its flanks and the folds at its feet)
            let (x, y) = (rng.range(-0.02, 0.02), rng.range(0.0297, 0.0370));
            let n = ribbed::normal(&t.tape, 1e3 * x, 1e3 * y);
            let d = surface_point(&t, x, y) + n * (r * rng.range(0.5, 1.2));
            let g = t.contact(d, r, r).expect("within reach");
            worst = worst.max(((r - g.delta) - brute_distance(&t, d)).abs());
        }
        assert!(worst < 1e-6 * r, "worst distance error {worst:e} m");
    }

    #[test]
    fn a_warm_started_foot_point_follows_a_sliding_particle_as_a_fresh_search_does() {
        let t = tape();
        let r = 1.5e-3;
        let mut foot = Foot::default();
        let mut worst: f64 = 0.0;
        // slide at 1.1 r above the surface across a pleat and its two folds,
        // 2 µm per step (a particle at 13 cm/s in the quick scenario's step)
        let (y0, y1) = (0.0290, 0.0377);
        let steps = ((y1 - y0) / 2e-6) as usize;
        for k in 0..=steps {
            let y = y0 + (y1 - y0) * k as f64 / steps as f64;
            let x = 0.004 + 0.2 * (y - y0);
            let n = ribbed::normal(&t.tape, 1e3 * x, 1e3 * y);
            let d = surface_point(&t, x, y) + n * (1.1 * r);
            let warm = t.contact_from(d, r, r, &mut foot).expect("within reach");
            if k % 97 == 0 {
                let cold = t.contact(d, r, r).unwrap();
                let truth = brute_distance(&t, d);
                worst = worst.max(((r - warm.delta) - truth).abs());
                assert!(
                    warm.n.dot(cold.n) > 0.999 || ((r - cold.delta) - truth).abs() > 1e-3 * r,
                    "warm and cold normals differ at y = {y}"
                );
            }
        }
        assert!(worst < 1e-6 * r, "worst distance error {worst:e} m");
    }
}
