//! Twisting-resistance sub-models: the torque about the contact normal.
//!
//! - `marshall` (Marshall 2009, LAMMPS granular `twisting marshall`'s spring
//!   and cap): the twist angle θ_tw (history) grows by ω_tw dt,
//!   ω_tw = (ω_i − ω_j)·n; the torque τ = −k_tw θ_tw − γ_tw ω_tw with
//!   k_tw = ½k_t a² (k_t = 8G*a), capped at μ_tw F_crit with μ_tw = ⅔ a μ (the
//!   sliding friction over a contact disc of radius a); τ_i = τ n, τ_j = −τ n.
//!   The dashpot is EDEM's form for the other springs, γ_tw = η√(k_tw I_red)
//!   (η = 2√(5/6)|β| from the restitution), not LAMMPS's ½γ_t a²: that one
//!   gives the twist a damping ratio of about 0.6 a/R of the tangential one
//!   (the twist acts on the inertia ~mR², the dashpot on a²), so a sphere
//!   stopped from spinning rang at ±1.3 rad/s with no visible decay.
//! - `none`: the spin about the normal is free, as in EDEM's Hertz–Mindlin
//!   without rolling friction on the body's own spin. A cluster hanging from one
//!   contact then turns about that contact for ever (nothing damps that motion):
//!   a pour of cohesive paste makes such clusters, and a bed with one never
//!   comes to rest.

use super::damping::implicit;
use super::ContactInput;
use serde::{Deserialize, Serialize};

#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TwistingModel {
    /// Marshall's twisting spring–dashpot–slider (LAMMPS `twisting marshall`),
    /// its coefficients from the tangential family.
    #[default]
    Marshall,
    /// No twisting resistance.
    None,
}

impl TwistingModel {
    pub fn rate_independent(&self) -> bool {
        true
    }

    pub fn convention(&self) -> (&'static str, &'static str) {
        match self {
            TwistingModel::Marshall => (
                "marshall",
                "Marshall (LAMMPS twisting marshall's spring and cap): tau = -k_tw theta_tw - gamma_tw omega_tw about n, k_tw = k_t a^2/2, |tau| <= (2/3) a mu F_crit; dashpot gamma_tw = eta sqrt(k_tw I_red) as EDEM's other dashpots (LAMMPS: c_t a^2/2, nearly undamped)",
            ),
            TwistingModel::None => ("none", "no twisting resistance"),
        }
    }

    /// The twisting torque on `i` (along `inp.n`; `j` takes its negative) of
    /// a contact of radius `a` with Mindlin stiffness `k_t`, damping factor
    /// `eta` (η = 2√(5/6)|β|) and friction cap `mu_f_crit` (μ F_crit), with
    /// this family's history (the twist angle, rad); `None` for `none`.
    #[inline(always)]
    pub fn apply(
        &self,
        inp: &ContactInput,
        a: f64,
        k_t: f64,
        eta: f64,
        mu_f_crit: f64,
        history: &mut f64,
    ) -> Option<f64> {
        match self {
            TwistingModel::None => None,
            TwistingModel::Marshall => {
                let w = inp.w_rel.dot(inp.n);
                let k = 0.5 * k_t * a * a;
                // the dashpot acts on the twist of reduced inertia I_red:
                // integrated implicitly, as the other dashpots
                let c = implicit(eta * (k * inp.i_red).sqrt(), inp.damp_dt / inp.i_red);
                let cap = (2.0 / 3.0) * a * mu_f_crit;
                Some(marshall(history, w, k, c, cap, inp.dt))
            }
        }
    }
}

/// One step of the twisting spring `k`, dashpot `c` and cap `cap` at twist
/// rate `w`: the torque, with the angle `history` updated (reset to hold
/// exactly the capped torque while slipping).
#[inline(always)]
pub fn marshall(history: &mut f64, w: f64, k: f64, c: f64, cap: f64, dt: f64) -> f64 {
    let theta = *history + w * dt;
    let t = -k * theta - c * w;
    if t.abs() > cap {
        let t = cap.copysign(t);
        *history = if k > 0.0 { -(t + c * w) / k } else { 0.0 };
        t
    } else {
        *history = theta;
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marshall_holds_below_its_cap_and_slips_at_it() {
        // held twist: the spring builds up linearly with the angle
        let mut h = 0.0;
        let t = marshall(&mut h, 1.0, 2.0, 0.0, 10.0, 0.1);
        assert!((t + 0.2).abs() < 1e-15 && (h - 0.1).abs() < 1e-15);
        // a steady twist rate: the torque opposes it and stops at the cap
        let mut h = 0.0;
        let mut t = 0.0;
        for _ in 0..1000 {
            t = marshall(&mut h, 1.0, 2.0, 0.5, 1.0, 0.01);
        }
        assert_eq!(t, -1.0);
        // the history then holds exactly the capped torque: reversing gives
        // a spring unloading from the cap, not a jump
        assert!((-2.0 * h - 0.5 - t).abs() < 1e-12);
        let back = marshall(&mut h, 0.0, 2.0, 0.5, 1.0, 0.01);
        assert!((back - (-1.0 + 0.5)).abs() < 1e-12, "{back}");
    }

    #[test]
    fn twisting_is_named_in_json() {
        let m: TwistingModel = serde_json::from_str(r#""marshall""#).unwrap();
        assert_eq!(m, TwistingModel::Marshall);
        let m: TwistingModel = serde_json::from_str(r#""none""#).unwrap();
        assert_eq!(m, TwistingModel::None);
        assert!(serde_json::from_str::<TwistingModel>(r#""sds""#).is_err());
    }
}
