//! Damping sub-models: EDEM's restitution-based Hertz–Mindlin damping.
//!
//! β = ln e / √(ln²e + π²);  F_n^d = −2√(5/6)·|β|·√(S_n m*)·v_n,  S_n = 2E*a;
//! F_t^d = −2√(5/6)·|β|·√(S_t m*)·v_t,  S_t = 8G*a.
//! The stiffnesses use the contact radius `a` (S_n = 2E*√(R*δ) for Hertz), which
//! stays real while a JKR contact holds at negative overlap (the NaN of LAMMPS
//! issue 4180 came from a damping stiffness built from the total force).

use super::ContactInput;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum DampingModel {
    /// EDEM's Hertz–Mindlin restitution damping, normal and tangential.
    #[default]
    EdemRestitution,
    /// No dissipation in the normal or tangential spring (energy tests).
    None,
}

impl DampingModel {
    /// A dashpot's force vanishes at rest: rate-independent in the sense the
    /// early stop needs (a bed at rest stays at rest).
    pub fn rate_independent(&self) -> bool {
        true
    }

    pub fn convention(&self) -> (&'static str, &'static str) {
        match self {
            DampingModel::EdemRestitution => (
                "edem_restitution",
                "EDEM Hertz-Mindlin: beta = ln e/sqrt(ln^2 e + pi^2), c = 2 sqrt(5/6) |beta| sqrt(S m*), S_n = 2E*a, S_t = 8G*a",
            ),
            DampingModel::None => ("none", "no dashpots"),
        }
    }
}

/// The damping family of one material pair: η, the mixed modulus E* of the
/// normal stiffness S_n = 2E*a, and √(S_t/S_n) = √(4G*/E*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampingCoeffs {
    pub model: DampingModel,
    /// η = 2√(5/6)|β| (0 when damping is off).
    pub eta: f64,
    pub e_star: f64,
    /// √(S_t/S_n) = √(4G*/E*).
    pub tangential_ratio: f64,
}

/// The dashpots of one contact for this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dashpots {
    /// The normal dashpot's force along n on `i`, −c_n·v_n.
    pub normal_force: f64,
    /// The tangential dashpot coefficient c_t (implicit when asked).
    pub c_t: f64,
}

impl DampingCoeffs {
    pub fn new(model: DampingModel, restitution: f64, e_star: f64, g_star: f64) -> Self {
        DampingCoeffs {
            model,
            eta: match model {
                DampingModel::EdemRestitution => eta_from_restitution(restitution),
                DampingModel::None => 0.0,
            },
            e_star,
            tangential_ratio: (4.0 * g_star / e_star).sqrt(),
        }
    }

    /// The dashpots of a contact of radius `a` closing at relative normal
    /// speed `v_n`. One square root serves both: c_t = c_n·√(S_t/S_n). The
    /// normal dashpot stays explicit (EDEM's restitution exactly); the
    /// tangential one, which acts on the small rotational inertia and bounds
    /// the explicit step, is integrated implicitly when `inp.damp_dt > 0`.
    #[inline(always)]
    pub fn apply(&self, inp: &ContactInput, a: f64, v_n: f64) -> Dashpots {
        let c_n = coefficient(self.eta, 2.0 * self.e_star * a, inp.m_star);
        Dashpots {
            normal_force: -(c_n * v_n),
            c_t: implicit(
                c_n * self.tangential_ratio,
                inp.damp_dt * inp.inv_m_tangential,
            ),
        }
    }
}

/// η = 2√(5/6)·|β| for restitution `e` (0 for `e = 1`).
pub fn eta_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    2.0 * (5.0f64 / 6.0).sqrt() * (-l) / (l * l + PI * PI).sqrt()
}

/// Damping coefficient c = η√(S m*) of a spring of stiffness `s`.
#[inline(always)]
pub fn coefficient(eta: f64, stiffness: f64, m_star: f64) -> f64 {
    eta * (stiffness * m_star).sqrt()
}

/// The damping coefficient integrated implicitly (backward Euler) over one step
/// for the relative motion of effective mass m: c/(1 + c·dt/m). With
/// `dt_over_m = 0` this is the explicit coefficient `c`; as dt → 0 it tends to
/// `c` (first order), and it never removes more than the relative momentum in
/// one step, so the stiff dashpots of Table 1's e = 0.03 contacts (acting on the
/// small rotational inertia) no longer bound the time step.
#[inline(always)]
pub fn implicit(c: f64, dt_over_m: f64) -> f64 {
    c / (1.0 + c * dt_over_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_matches_edem() {
        let e: f64 = 0.03;
        let beta = e.ln() / (e.ln().powi(2) + PI * PI).sqrt();
        assert!((eta_from_restitution(e) + 2.0 * (5.0f64 / 6.0).sqrt() * beta).abs() < 1e-15);
        assert_eq!(eta_from_restitution(1.0), 0.0);
    }
}
