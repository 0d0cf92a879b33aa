//! Tangential sub-models: Mindlin spring with history and a Coulomb cap.
//!
//! The history (the elastic tangential force) is carried in the tangent plane
//! (rotated with the contact normal, magnitude kept) and grows by −k_t·v_t·dt
//! each step, k_t = S_t = 8G*a; F_t = F_s − c_t v_t. When |F_t| > μ F_crit the
//! force is cut to the cap and the spring is reset so that it holds exactly the
//! capped force (sliding).

use super::super::vec3::Vec3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TangentialModel {
    /// Mindlin (no-slip) spring k_t = 8G*a with history, Coulomb cap.
    #[default]
    Mindlin,
    /// Frictionless.
    None,
}

/// The normal load F_crit that caps friction (and rolling resistance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionLoad {
    /// |F_n|, the total normal force (EDEM's Hertz–Mindlin).
    NormalForce,
    /// |F_n,elastic + 2F_pulloff| with F_pulloff = 3πγR* (LAMMPS granular `jkr`):
    /// an adhesive contact at zero net load still resists sliding.
    #[default]
    NormalPlus2Pulloff,
}

impl FrictionLoad {
    #[inline(always)]
    pub fn critical(self, f_total: f64, f_elastic: f64, f_pulloff: f64) -> f64 {
        match self {
            FrictionLoad::NormalForce => f_total.abs(),
            FrictionLoad::NormalPlus2Pulloff => (f_elastic + 2.0 * f_pulloff).abs(),
        }
    }
}

/// Rotates a history vector into the plane normal to `n`, keeping its length.
/// The normal turns little per step: when the out-of-plane part is below 1e-8
/// of the length, the length lost by projecting (relative (h·n)²/2|h|² < 1e-16)
/// is under rounding and the rescale (a square root) is skipped.
#[inline(always)]
pub fn rotate_into_plane(h: Vec3, n: Vec3) -> Vec3 {
    let m2 = h.norm2();
    if m2 == 0.0 {
        return h;
    }
    let hn = h.dot(n);
    let p = h - n * hn;
    if hn * hn <= 1e-16 * m2 {
        return p;
    }
    let p2 = p.norm2();
    if p2 > 0.0 {
        p * (m2 / p2).sqrt()
    } else {
        Vec3::ZERO
    }
}

/// Mindlin spring with history; returns the tangential force on `i`.
///
/// The history is the spring force itself, built incrementally,
/// F_s ← rot(F_s) − k_t(a)·v_t·dt (LAMMPS's `mindlin/force`, EDEM's incremental
/// form). With a total-displacement spring F = −k_t(a)·ξ the stiffness rises with
/// the contact radius while ξ is held, which does work on the contact: a JKR
/// contact whose radius oscillates pumps energy into a rattling particle. The
/// incremental spring only ever changes by k_t·Δξ, so loading and unloading the
/// normal direction cannot.
#[inline(always)]
pub fn mindlin(
    history: &mut Vec3,
    n: Vec3,
    v_t: Vec3,
    dt: f64,
    k_t: f64,
    c_t: f64,
    cap: f64,
) -> Vec3 {
    let fs = rotate_into_plane(*history, n) - v_t * (k_t * dt);
    let mut f = fs - v_t * c_t;
    let f2 = f.norm2();
    if f2 > cap * cap {
        f = f * (cap / f2.sqrt());
        // the spring holds what the cap leaves after damping
        *history = f + v_t * c_t;
    } else {
        *history = fs;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spring_then_slip() {
        let n = Vec3::new(0.0, 0.0, 1.0);
        let mut h = Vec3::ZERO;
        let v = Vec3::new(1e-3, 0.0, 0.0);
        let f = mindlin(&mut h, n, v, 1e-3, 1000.0, 0.0, 10.0);
        assert!((f.x + 1e-3).abs() < 1e-15);
        // large displacement: force capped at μF_crit, spring reset to the cap
        for _ in 0..100000 {
            mindlin(&mut h, n, v, 1e-3, 1000.0, 0.0, 0.05);
        }
        let f = mindlin(&mut h, n, Vec3::ZERO, 1e-3, 1000.0, 0.0, 0.05);
        assert!((f.x + 0.05).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn a_stiffening_contact_does_no_work_on_a_held_spring() {
        // displace, then stiffen (the contact radius grows) without moving
        let n = Vec3::new(0.0, 0.0, 1.0);
        let mut h = Vec3::ZERO;
        let f0 = mindlin(
            &mut h,
            n,
            Vec3::new(1e-3, 0.0, 0.0),
            1e-3,
            1000.0,
            0.0,
            10.0,
        );
        let f1 = mindlin(&mut h, n, Vec3::ZERO, 1e-3, 4000.0, 0.0, 10.0);
        assert_eq!(f0, f1, "the held force does not grow with the stiffness");
    }

    #[test]
    fn rotation_keeps_magnitude() {
        let h = Vec3::new(1.0, 0.0, 0.0);
        let n = Vec3::new(0.6, 0.0, 0.8);
        let r = rotate_into_plane(h, n);
        assert!((r.norm() - 1.0).abs() < 1e-15);
        assert!(r.dot(n).abs() < 1e-15);
    }

    #[test]
    fn critical_loads() {
        assert_eq!(FrictionLoad::NormalForce.critical(-0.01, 0.0, 0.0172), 0.01);
        let c = FrictionLoad::NormalPlus2Pulloff.critical(-0.01, -0.0172, 0.0172);
        assert!((c - 0.0172).abs() < 1e-15);
    }
}
