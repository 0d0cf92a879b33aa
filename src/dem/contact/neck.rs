//! Neck sub-models: how an adhesive contact's neck flows under a sustained
//! pull (`viscous_creep`), or not at all (`none`, the default).
//!
//! A paste bridge between two particles (or a particle and a wall) is not an
//! elastic solid for ever: under a steady tension it thins and lengthens,
//! and the pull that JKR holds at rest is then let go over minutes, so paste
//! that held on a turned plate drips later. `viscous_creep` puts the normal
//! family's spring in series with a dashpot acting on the overlap (a
//! nonlinear Maxwell element): the contact keeps a plastic overlap δ_p ≤ 0
//! (the neck's stretch), the normal family sees the elastic overlap
//! δ_e = δ − δ_p, and each step, while the contact pulls (δ_e below the
//! zero-force overlap δ₀), δ_e relaxes towards δ₀ over the time τ:
//!
//!   δ_e ← δ₀ + (δ_e − δ₀)·e^(−dt/τ),   δ_p = δ − δ_e.
//!
//! At a fixed overlap the adhesive pull thus decays to zero; under a steady
//! load W < the pull-off (elastic overlap δ_W, F(δ_W) = −W) the contact
//! creeps apart at v = (δ₀ − δ_W)·(1 − e^(−dt/τ))/dt → (δ₀ − δ_W)/τ; the neck
//! ruptures once the surfaces are the normal family's break separation
//! apart (the reach the neighbour lists cover). Under compression the neck
//! is not pressed into the particles: a stretched neck shortens back
//! (δ_p → 0) with the same τ, and a fresh one stays elastic (δ_p = 0).
//! JKR's δ₀: a₀³ = 9πγR*²/E*, δ₀ = a₀²/R* − c√a₀; Hertz's δ₀ = 0.

use super::normal::{NormalCoeffs, NormalModel};
use super::relaxation::RelaxationRepr;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Written as `"none"` or `{"type": "viscous_creep", "relaxation_time_s": 1.0}`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "RelaxationRepr", into = "RelaxationRepr")]
pub enum NeckModel {
    /// The contact is the normal family's spring alone.
    #[default]
    None,
    /// The normal spring in series with a dashpot on the overlap under
    /// tension (the neck flows; module docs). Rate-dependent.
    ViscousCreep {
        /// τ (s), > 0.
        relaxation_time_s: f64,
    },
}

impl schemars::JsonSchema for NeckModel {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "NeckModel".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        RelaxationRepr::schema(&["none"], "viscous_creep")
    }
}

impl TryFrom<RelaxationRepr> for NeckModel {
    type Error = String;
    fn try_from(r: RelaxationRepr) -> Result<Self, String> {
        Ok(
            match r.read("neck", &["none"], "viscous_creep", "none | viscous_creep")? {
                (_, Some(t)) => NeckModel::ViscousCreep {
                    relaxation_time_s: t,
                },
                _ => NeckModel::None,
            },
        )
    }
}

impl From<NeckModel> for RelaxationRepr {
    fn from(m: NeckModel) -> Self {
        match m {
            NeckModel::None => RelaxationRepr::name("none"),
            NeckModel::ViscousCreep { relaxation_time_s } => {
                RelaxationRepr::timed("viscous_creep", relaxation_time_s)
            }
        }
    }
}

impl NeckModel {
    pub fn is_none(&self) -> bool {
        matches!(self, NeckModel::None)
    }

    /// False for `viscous_creep`: a held contact's force keeps changing.
    pub fn rate_independent(&self) -> bool {
        matches!(self, NeckModel::None)
    }

    pub fn convention(&self) -> (&'static str, &'static str) {
        match self {
            NeckModel::None => ("none", "the normal family's spring alone"),
            NeckModel::ViscousCreep { .. } => (
                "viscous_creep",
                "the normal spring in series with a dashpot on the overlap: the normal family sees delta_e = delta - delta_p; while delta_e < delta_0 (the zero-force overlap) or the neck is stretched, delta_e <- delta_0 + (delta_e - delta_0) exp(-dt/tau), delta_p = min(0, delta - delta_e); the neck ruptures at the break separation; steady load W creeps at (delta_0 - delta_W)/tau",
            ),
        }
    }
}

/// The overlap at which the normal family's force is zero (δ₀ > 0 for JKR).
#[inline]
pub fn zero_force_overlap(n: &NormalCoeffs, r_star: f64) -> f64 {
    match n.model {
        NormalModel::Hertz => 0.0,
        NormalModel::Jkr => {
            let a0 = (9.0 * PI * n.gamma * r_star * r_star / n.e_star).cbrt();
            a0 * a0 / r_star - n.c * a0.sqrt()
        }
    }
}

/// One step of the neck: the new plastic overlap δ_p (≤ 0) of a contact at
/// overlap `delta` whose plastic overlap was `neck`, over `dt`.
#[inline]
pub fn creep(tau: f64, delta0: f64, delta: f64, neck: f64, dt: f64) -> f64 {
    let de = delta - neck;
    if de >= delta0 && neck == 0.0 {
        // pressed, never stretched: elastic
        return 0.0;
    }
    let de = delta0 + (de - delta0) * (-dt / tau).exp();
    (delta - de).min(0.0)
}

#[cfg(test)]
mod tests {
    use super::super::normal::JkrBreak;
    use super::*;

    const E: f64 = 2.569565e6;
    const R: f64 = 7.5e-4;

    fn jkr() -> NormalCoeffs {
        NormalCoeffs::new(NormalModel::Jkr, E, 4.57, JkrBreak::ForceMinimum)
    }

    #[test]
    fn the_zero_force_overlap_is_where_jkr_pushes_nothing() {
        let n = jkr();
        let d0 = zero_force_overlap(&n, R);
        let a = n.contact_radius(d0, R);
        assert!(n.force(a, R).abs() < 1e-12 * n.pulloff_force(R), "{d0}");
        let h = NormalCoeffs::new(NormalModel::Hertz, E, 0.0, JkrBreak::ForceMinimum);
        assert_eq!(zero_force_overlap(&h, R), 0.0);
    }

    #[test]
    fn a_held_pull_relaxes_in_overlap_as_exp_minus_t_over_tau() {
        // held at a fixed overlap below δ₀, the elastic overlap returns to δ₀
        // as a Maxwell element does: δ_e − δ₀ = (δ − δ₀)·e^(−t/τ)
        let n = jkr();
        let (tau, dt): (f64, f64) = (0.05, 1e-5);
        let d0 = zero_force_overlap(&n, R);
        let delta = 0.5 * d0;
        let mut neck = 0.0;
        for k in 1..=20_000 {
            neck = creep(tau, d0, delta, neck, dt);
            let t = k as f64 * dt;
            let want = d0 + (delta - d0) * (-t / tau).exp();
            assert!(((delta - neck) - want).abs() < 1e-12 * d0, "{t}");
        }
        // and the pull with it: after 4τ (e^-4 = 1.8 % of the overlap) under 5 %
        let f = |de: f64| n.force(n.contact_radius(de, R), R);
        let ratio = f(delta - neck).abs() / f(delta).abs();
        assert!(ratio < 0.05, "{ratio}");
    }

    #[test]
    fn a_steady_load_creeps_at_the_maxwell_speed_and_a_press_never_creeps() {
        // the force held at −W (the elastic overlap at δ_W), the contact opens
        // by (δ₀ − δ_W)(1 − e^(−dt/τ)) per step, exactly
        let n = jkr();
        let (tau, dt): (f64, f64) = (0.2, 1e-5);
        let d0 = zero_force_overlap(&n, R);
        let w = 0.3 * n.pulloff_force(R);
        // δ_W by bisection on the stable branch (δ_W between the pull-off's
        // overlap and δ₀)
        let f = |de: f64| n.force(n.contact_radius(de, R), R);
        let (mut lo, mut hi) = (-n.break_separation(R), d0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < -w {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let dw = 0.5 * (lo + hi);
        assert!(dw < d0 && dw > 0.0, "{dw}");
        let step = (d0 - dw) * (1.0 - (-dt / tau).exp());
        let mut neck = 0.0;
        for k in 1..=1000 {
            let delta = dw + neck; // the load keeps δ_e at δ_W
            neck = creep(tau, d0, delta, neck, dt);
            assert!((neck + k as f64 * step).abs() < 1e-9 * d0, "{k}");
        }
        assert!((step / dt - (d0 - dw) / tau).abs() < 1e-4 * (d0 - dw) / tau);
        // pressed beyond δ₀ a fresh contact stays elastic
        assert_eq!(creep(tau, d0, 3.0 * d0, 0.0, dt), 0.0);
        // a stretched neck pressed back shortens towards zero, never past it
        let mut neck = -0.5 * d0;
        let mut last = neck;
        for _ in 0..100_000 {
            neck = creep(tau, d0, 2.0 * d0, neck, dt);
            assert!(neck >= last && neck <= 0.0);
            last = neck;
        }
        assert_eq!(neck, 0.0);
    }

    #[test]
    fn it_reads_and_writes_as_its_family_and_refuses_bad_values_by_path() {
        let m: NeckModel =
            serde_json::from_str(r#"{"type": "viscous_creep", "relaxation_time_s": 2}"#).unwrap();
        assert_eq!(
            m,
            NeckModel::ViscousCreep {
                relaxation_time_s: 2.0
            }
        );
        assert!(!m.rate_independent() && NeckModel::None.rate_independent());
        let v = serde_json::to_value(m).unwrap();
        assert_eq!(serde_json::from_value::<NeckModel>(v).unwrap(), m);
        for (text, want) in [
            (
                r#"{"type": "viscous_creep", "relaxation_time_s": 0}"#,
                "neck.relaxation_time_s: must be a finite number > 0",
            ),
            (r#""viscous_creep""#, "needs relaxation_time_s"),
            (r#""glue""#, "unknown model `glue`"),
        ] {
            let e = serde_json::from_str::<NeckModel>(text)
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{e}");
        }
    }
}
