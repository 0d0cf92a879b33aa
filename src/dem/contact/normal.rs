//! Normal sub-models: Hertz and JKR in EDEM's form.
//!
//! JKR (seed paper eq. 6–7, γ = surface energy per surface, work of adhesion 2γ):
//!   F = 4E*a³/(3R*) − 4√(πγE*a³),   δ = a²/R* − 2√(πγa/E*).
//! The contact radius `a` is solved exactly from the overlap δ (closed-form root of
//! the quartic in s = √a), not approximated as in sJKR. The contact forms at zero
//! overlap on approach and holds in tension until the separation reaches the break
//! point (see [`JkrBreak`]). Pull-off force |F| = 3πγR*.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum NormalModel {
    /// F = 4E*a³/(3R*), a = √(R*δ); touching only while δ > 0.
    Hertz,
    /// EDEM's JKR (eq. 6–7), contact radius from the exact quartic root.
    #[default]
    Jkr,
}

impl NormalModel {
    /// The elastic (and adhesive) force depends on the overlap only.
    pub fn rate_independent(&self) -> bool {
        true
    }

    pub fn convention(&self) -> (&'static str, &'static str) {
        match self {
            NormalModel::Hertz => ("hertz", "F = 4E*a^3/(3R*), a = sqrt(R* delta)"),
            NormalModel::Jkr => (
                "jkr",
                "EDEM's JKR (seed eq. 6): F = 4E*a^3/(3R*) - 4 sqrt(pi gamma E* a^3), a the exact root of delta = a^2/R* - 2 sqrt(pi gamma a/E*); work of adhesion 2 gamma, pull-off 3 pi gamma R*",
            ),
        }
    }
}

/// Where a JKR contact that is pulled apart lets go.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum JkrBreak {
    /// At the separation of the force minimum (load-controlled pull-off,
    /// a³ = 9πγR*²/(4E*)): 13.28 µm for Table 1's paste pair. LAMMPS's `jkr`.
    #[default]
    ForceMinimum,
    /// EDEM's eq. 3, α_f = (3F_nc²/(16R*E*²))^(1/3) with F_nc = 3πγR*: the
    /// displacement-controlled limit (dδ/da = 0), 27.6 µm for the paste pair.
    EdemEq3,
}

/// Constants of the break separation: |δ_break| = C·(γ²R*/E*²)^(1/3).
fn break_constant(b: JkrBreak) -> f64 {
    match b {
        JkrBreak::ForceMinimum => {
            let k1 = (9.0 * PI / 4.0).cbrt();
            -(k1 * k1 - 2.0 * (PI * k1).sqrt())
        }
        JkrBreak::EdemEq3 => 0.75 * (4.0 * PI * PI).cbrt(),
    }
}

/// Precomputed per-pair normal coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalCoeffs {
    pub model: NormalModel,
    pub e_star: f64,
    /// Surface energy γ (EDEM convention).
    pub gamma: f64,
    /// c = 2√(πγ/E*), the adhesive term of δ(a) = a²/R* − c√a.
    pub c: f64,
    /// C of |δ_break| = C·(γ²/E*²)^(1/3)·R*^(1/3), premultiplied by (γ²/E*²)^(1/3).
    pub break_scale: f64,
}

impl NormalCoeffs {
    pub fn new(model: NormalModel, e_star: f64, gamma: f64, brk: JkrBreak) -> Self {
        let adhesive = model == NormalModel::Jkr && gamma > 0.0;
        let gamma = if adhesive { gamma } else { 0.0 };
        NormalCoeffs {
            model: if adhesive {
                NormalModel::Jkr
            } else {
                NormalModel::Hertz
            },
            e_star,
            gamma,
            c: 2.0 * (PI * gamma / e_star).sqrt(),
            break_scale: break_constant(brk) * (gamma * gamma / (e_star * e_star)).cbrt(),
        }
    }

    /// Separation (> 0, metres) at which a touching contact breaks.
    #[inline]
    pub fn break_separation(&self, r_star: f64) -> f64 {
        match self.model {
            NormalModel::Hertz => 0.0,
            NormalModel::Jkr => self.break_scale * fast_cbrt(r_star),
        }
    }

    /// Whether the contact is (still) touching at overlap δ, given whether it was.
    #[inline(always)]
    pub fn touching(&self, delta: f64, r_star: f64, was_touching: bool) -> bool {
        if delta > 0.0 {
            return true;
        }
        match self.model {
            NormalModel::Hertz => false,
            NormalModel::Jkr => {
                if delta == 0.0 {
                    true
                } else {
                    was_touching && -delta < self.break_separation(r_star)
                }
            }
        }
    }

    /// Contact radius `a` at overlap δ (touching contacts only).
    #[inline(always)]
    pub fn contact_radius(&self, delta: f64, r_star: f64) -> f64 {
        match self.model {
            NormalModel::Hertz => (r_star * delta.max(0.0)).sqrt(),
            NormalModel::Jkr => jkr_contact_radius(delta, r_star, self.c),
        }
    }

    /// Contact radius, warm-started from the previous step's √a: Halley steps on
    /// s⁴ − cR*s − R*δ = 0 from the last root, accepted once the residual is at
    /// rounding level (one step from a relative change ≪ 1e-3 per step); a new
    /// contact, a large change, or the ill-conditioned branch near dδ/da = 0
    /// takes the closed form. `sqrt_a` is updated (√a for Hertz too).
    #[inline(always)]
    pub fn contact_radius_warm(&self, delta: f64, r_star: f64, sqrt_a: &mut f64) -> f64 {
        if self.model == NormalModel::Hertz {
            let a = (r_star * delta.max(0.0)).sqrt();
            *sqrt_a = a.sqrt();
            return a;
        }
        let cr = self.c * r_star;
        let rd = r_star * delta;
        let mut s = *sqrt_a;
        // g(s) = s⁴ − cR*s − R*δ; g'(s) = 4s³ − cR* must stay well away from
        // zero (a > a_c); one Halley step (cubic convergence) from last step's root
        if s > 0.0 && s * s * s > 0.5 * cr {
            for _ in 0..2 {
                let s2 = s * s;
                let s3 = s2 * s;
                let g = s3 * s - cr * s - rd;
                let g1 = 4.0 * s3 - cr;
                let g2 = 12.0 * s2;
                s -= 2.0 * g * g1 / (2.0 * g1 * g1 - g * g2);
                let s3 = s * s * s;
                let resid = s3 * s - cr * s - rd;
                // accept when the residual is at the rounding level of its terms
                if resid.abs() <= 1e-14 * (s3 * s + cr * s) {
                    *sqrt_a = s;
                    return s * s;
                }
            }
        }
        let a = jkr_contact_radius(delta, r_star, self.c);
        *sqrt_a = a.sqrt();
        a
    }

    /// Elastic (+ adhesive) normal force at contact radius `a`; positive repels.
    #[inline(always)]
    pub fn force(&self, a: f64, r_star: f64) -> f64 {
        self.force_with_sqrt(a, a.sqrt(), r_star)
    }

    /// [`force`](Self::force) given √a as well.
    #[inline(always)]
    pub fn force_with_sqrt(&self, a: f64, sqrt_a: f64, r_star: f64) -> f64 {
        let a3 = a * a * a;
        let hertz = 4.0 * self.e_star * a3 / (3.0 * r_star);
        match self.model {
            NormalModel::Hertz => hertz,
            // 4√(πγE*a³) = 2cE*a^{3/2}
            NormalModel::Jkr => hertz - 2.0 * self.c * self.e_star * a * sqrt_a,
        }
    }

    /// Pull-off force magnitude 3πγR* (zero without adhesion).
    #[inline(always)]
    pub fn pulloff_force(&self, r_star: f64) -> f64 {
        3.0 * PI * self.gamma * r_star
    }
}

/// What the normal family hands to the others for one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalForce {
    /// Contact radius a (m).
    pub a: f64,
    /// Elastic (+ adhesive) normal force along n on `i` (N; positive repels).
    pub elastic: f64,
    /// Pull-off force magnitude 3πγR* (N; 0 without adhesion).
    pub pulloff: f64,
}

impl NormalCoeffs {
    /// The normal force of a touching contact at overlap δ, with this
    /// family's history (`sqrt_a`, the JKR warm start).
    #[inline(always)]
    pub fn apply(&self, delta: f64, r_star: f64, sqrt_a: &mut f64) -> NormalForce {
        let a = self.contact_radius_warm(delta, r_star, sqrt_a);
        NormalForce {
            a,
            elastic: self.force_with_sqrt(a, *sqrt_a, r_star),
            pulloff: self.pulloff_force(r_star),
        }
    }
}

/// Cube root to full double precision without libm's slow path: an exponent
/// bit-trick seed (≈3 % error) refined by two Halley steps (cubic convergence,
/// error below 1e-15 relative), for positive finite `x`; other inputs go to libm.
#[inline(always)]
pub fn fast_cbrt(x: f64) -> f64 {
    if !(x > 1e-290 && x < 1e290) {
        return x.cbrt();
    }
    // seed: divide the biased exponent by three
    let bits = x.to_bits();
    let mut y = f64::from_bits(bits / 3 + 0x2A9F_7893_782D_A1CE);
    for _ in 0..2 {
        let y3 = y * y * y;
        y *= (y3 + 2.0 * x) / (2.0 * y3 + x);
    }
    // one Newton step polishes the last ulp
    y - (y * y * y - x) / (3.0 * y * y)
}

/// Exact JKR contact radius: the largest real root `a = s²` of
/// s⁴ − cR*·s − R*δ = 0 (δ = a²/R* − c√a), by Ferrari's resolvent cubic
/// m³ + R*δ·m − c²R*²/8 = 0 (Cardano for one real root, the trigonometric form for three).
#[inline(always)]
pub fn jkr_contact_radius(delta: f64, r_star: f64, c: f64) -> f64 {
    let p = r_star * delta;
    let cr = c * r_star;
    let half_q = cr * cr / 16.0; // −Q/2 with Q = −c²R²/8
    let disc = half_q * half_q + p * p * p / 27.0;
    let m = if disc >= 0.0 {
        let t1 = fast_cbrt(half_q + disc.sqrt());
        t1 - p / (3.0 * t1)
    } else {
        // p < 0 here: three real roots; the largest is the positive one.
        let r = (-p / 3.0).sqrt();
        let arg = (half_q / (r * r * r)).clamp(-1.0, 1.0);
        2.0 * r * (arg.acos() / 3.0).cos()
    };
    let w = (2.0 * m).sqrt();
    let s = 0.5 * (w + (2.0 * cr / w - w * w).max(0.0).sqrt());
    s * s
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: f64 = 2.569565e6;

    fn delta_of_a(a: f64, r: f64, c: f64) -> f64 {
        a * a / r - c * a.sqrt()
    }

    #[test]
    fn contact_radius_inverts_overlap_exactly() {
        for &(gamma, r) in &[(4.57, 4e-4), (2.11, 8e-4), (0.01, 1e-3), (40.0, 5e-5)] {
            let c = 2.0 * (PI * gamma / E).sqrt();
            // from beyond the force minimum up to large compression
            let a_c = (PI * gamma * r * r / (4.0 * E)).cbrt();
            for k in 0..400 {
                let a = a_c * (1.0 + 1e-3) * (1.0 + 0.02 * k as f64);
                let d = delta_of_a(a, r, c);
                let got = jkr_contact_radius(d, r, c);
                assert!(
                    (got - a).abs() / a < 1e-9,
                    "gamma {gamma} r {r} a {a} got {got}"
                );
            }
        }
    }

    #[test]
    fn paper_pair_zero_load_overlap_and_break() {
        let n = NormalCoeffs::new(NormalModel::Jkr, E, 4.57, JkrBreak::ForceMinimum);
        let r = 4e-4;
        // zero load: a0³ = 9πγR²/E*
        let a0 = (9.0 * PI * 4.57 * r * r / E).cbrt();
        assert!((a0 - 0.2004e-3).abs() < 1e-7);
        assert!(n.force(a0, r).abs() < 1e-12);
        let d0 = delta_of_a(a0, r, n.c);
        assert!((d0 - 33.46e-6).abs() < 0.01e-6, "{d0}");
        assert!(
            (n.break_separation(r) - 13.28e-6).abs() < 0.01e-6,
            "{}",
            n.break_separation(r)
        );
        let edem = NormalCoeffs::new(NormalModel::Jkr, E, 4.57, JkrBreak::EdemEq3);
        let f_nc = n.pulloff_force(r);
        let alpha_f = (3.0 * f_nc * f_nc / (16.0 * r * E * E)).cbrt();
        assert!((edem.break_separation(r) - alpha_f).abs() / alpha_f < 1e-12);
        // the force minimum is −3πγR*
        let a_po = (9.0 * PI * 4.57 * r * r / (4.0 * E)).cbrt();
        assert!((n.force(a_po, r) + f_nc).abs() / f_nc < 1e-12);
        assert!((f_nc - 0.0172285).abs() < 1e-7);
    }

    #[test]
    fn warm_start_equals_closed_form() {
        let n = NormalCoeffs::new(NormalModel::Jkr, E, 4.57, JkrBreak::ForceMinimum);
        let r = 4e-4;
        let mut s = 0.0;
        // a slow approach then retraction, as a contact sees it step by step
        let mut d = 0.0;
        for k in 0..20000 {
            d += if k < 10000 { 4e-9 } else { -5.3e-9 };
            let warm = n.contact_radius_warm(d, r, &mut s);
            let cold = jkr_contact_radius(d, r, n.c);
            assert!((warm - cold).abs() <= 1e-12 * cold, "{d}: {warm} vs {cold}");
        }
    }

    #[test]
    fn fast_cbrt_is_exact() {
        let mut x = 1e-250;
        while x < 1e250 {
            for f in [1.0, 1.37, 2.9, 7.77] {
                let v = x * f;
                let (a, b) = (fast_cbrt(v), v.cbrt());
                assert!((a - b).abs() <= 2.0 * f64::EPSILON * b, "{v}: {a} vs {b}");
            }
            x *= 10.0;
        }
        assert_eq!(fast_cbrt(0.0), 0.0);
        assert_eq!(fast_cbrt(-8.0), -2.0);
    }

    #[test]
    fn touching_hysteresis() {
        let n = NormalCoeffs::new(NormalModel::Jkr, E, 4.57, JkrBreak::ForceMinimum);
        let r = 4e-4;
        assert!(
            !n.touching(-1e-6, r, false),
            "no contact before zero overlap on approach"
        );
        assert!(n.touching(0.0, r, false));
        assert!(n.touching(-13.0e-6, r, true));
        assert!(!n.touching(-13.5e-6, r, true));
        let h = NormalCoeffs::new(NormalModel::Jkr, E, 0.0, JkrBreak::ForceMinimum);
        assert_eq!(h.model, NormalModel::Hertz, "γ = 0 is Hertz");
    }
}
