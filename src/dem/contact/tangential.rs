//! Tangential sub-models: Mindlin spring with history and a Coulomb cap, and
//! the same spring in series with a dashpot (`maxwell_creep`, the example
//! family of `docs/contact-models.md`).
//!
//! The history (the elastic tangential force) is carried in the tangent plane
//! (rotated with the contact normal, magnitude kept) and grows by −k_t·v_t·dt
//! each step, k_t = S_t = 8G*a; F_t = F_s − c_t v_t. When |F_t| > μ F_crit the
//! force is cut to the cap and the spring is reset so that it holds exactly the
//! capped force (sliding).

use super::super::vec3::Vec3;
use super::relaxation::RelaxationRepr;
use super::ContactInput;
use serde::{Deserialize, Serialize};

/// Written as a name (`"mindlin"`, `"none"`) or, for a family with
/// parameters, as `{"type": "maxwell_creep", "relaxation_time_s": 0.5}`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "RelaxationRepr", into = "RelaxationRepr")]
pub enum TangentialModel {
    /// Mindlin (no-slip) spring k_t = 8G*a with history, Coulomb cap.
    #[default]
    Mindlin,
    /// The Mindlin spring in series with a dashpot (a Maxwell element): a held
    /// tangential load relaxes as exp(−t/τ), so a paste under a steady shear
    /// creeps at F/(k_t τ) instead of standing still. Rate-dependent: at rest
    /// its force still changes, so a run's early stop is switched off.
    MaxwellCreep {
        /// τ (s), > 0.
        relaxation_time_s: f64,
    },
    /// Frictionless.
    None,
}

impl schemars::JsonSchema for TangentialModel {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "TangentialModel".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        RelaxationRepr::schema(&["mindlin", "none"], "maxwell_creep")
    }
}

impl TryFrom<RelaxationRepr> for TangentialModel {
    type Error = String;
    fn try_from(r: RelaxationRepr) -> Result<Self, String> {
        let all = "mindlin | maxwell_creep | none";
        Ok(
            match r.read("tangential", &["mindlin", "none"], "maxwell_creep", all)? {
                (_, Some(t)) => TangentialModel::MaxwellCreep {
                    relaxation_time_s: t,
                },
                (k, None) if k == "none" => TangentialModel::None,
                _ => TangentialModel::Mindlin,
            },
        )
    }
}

impl From<TangentialModel> for RelaxationRepr {
    fn from(m: TangentialModel) -> Self {
        match m {
            TangentialModel::Mindlin => RelaxationRepr::name("mindlin"),
            TangentialModel::None => RelaxationRepr::name("none"),
            TangentialModel::MaxwellCreep { relaxation_time_s } => {
                RelaxationRepr::timed("maxwell_creep", relaxation_time_s)
            }
        }
    }
}

impl TangentialModel {
    /// Whether a contact at rest keeps its force: true for the Mindlin spring
    /// (its force changes only with motion), false for `maxwell_creep`.
    pub fn rate_independent(&self) -> bool {
        !matches!(self, TangentialModel::MaxwellCreep { .. })
    }

    /// The family's name and the convention it follows (for manifests).
    pub fn convention(&self) -> (&'static str, &'static str) {
        match self {
            TangentialModel::Mindlin => (
                "mindlin",
                "incremental spring F_s <- rot(F_s) - k_t v_t dt, k_t = 8G*a, F_t = F_s - c_t v_t, |F_t| <= mu F_crit (LAMMPS mindlin/force)",
            ),
            TangentialModel::MaxwellCreep { .. } => (
                "maxwell_creep",
                "the mindlin spring in series with a dashpot: F_s <- F_s exp(-dt/tau) before each increment; held load relaxes as exp(-t/tau), steady sliding at v gives F = k_t v tau (1 - exp(-t/tau))",
            ),
            TangentialModel::None => ("none", "frictionless"),
        }
    }

    /// One step of the spring at stiffness `k_t`, dashpot `c_t` and Coulomb
    /// cap `cap`: the tangential force on `i`, with this family's history (the
    /// spring force `history`); `None` for a frictionless contact.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        history: &mut Vec3,
        n: Vec3,
        v_t: Vec3,
        dt: f64,
        creep_dt: f64,
        k_t: f64,
        c_t: f64,
        cap: f64,
    ) -> Option<Vec3> {
        match self {
            TangentialModel::None => None,
            TangentialModel::Mindlin => Some(mindlin(history, n, v_t, dt, k_t, c_t, cap)),
            TangentialModel::MaxwellCreep { relaxation_time_s } => {
                // the dashpot in series relaxes the spring over the step (exact
                // for a held spring), then the spring takes the step's motion
                *history = *history * (-creep_dt / relaxation_time_s).exp();
                Some(mindlin(history, n, v_t, dt, k_t, c_t, cap))
            }
        }
    }
}

/// The tangential family of one material pair: its model, the mixed shear
/// modulus G* (the Mindlin stiffness k_t = 8G*a) and the static friction μ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialCoeffs {
    pub model: TangentialModel,
    pub g_star: f64,
    pub mu: f64,
}

impl TangentialCoeffs {
    pub fn new(model: TangentialModel, g_star: f64, static_friction: f64) -> Self {
        TangentialCoeffs {
            model,
            g_star,
            mu: match model {
                TangentialModel::Mindlin | TangentialModel::MaxwellCreep { .. } => static_friction,
                TangentialModel::None => 0.0,
            },
        }
    }

    /// The Mindlin stiffness k_t = 8G*a of a contact of radius `a` (N/m).
    #[inline(always)]
    pub fn stiffness(&self, a: f64) -> f64 {
        8.0 * self.g_star * a
    }

    /// The tangential force on `i` of a contact of radius `a` whose relative
    /// normal speed is `v_n`, under the dashpot `c_t` and the critical load
    /// `f_crit` (the cap is μ·F_crit), with this family's history (the spring
    /// force); `None` for a frictionless contact.
    #[inline(always)]
    pub fn apply(
        &self,
        inp: &ContactInput,
        a: f64,
        v_n: f64,
        c_t: f64,
        f_crit: f64,
        history: &mut Vec3,
    ) -> Option<Vec3> {
        if self.model == TangentialModel::None {
            return None;
        }
        let v_t = inp.v_rel - inp.n * v_n;
        let k_t = self.stiffness(a);
        self.model.step(
            history,
            inp.n,
            v_t,
            inp.dt,
            inp.creep_dt,
            k_t,
            c_t,
            self.mu * f_crit,
        )
    }
}

/// The normal load F_crit that caps friction (and rolling resistance).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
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
    fn maxwell_creep_relaxes_a_held_spring_and_slides_at_the_maxwell_force() {
        let n = Vec3::new(0.0, 0.0, 1.0);
        let (dt, k, tau) = (1e-5, 1000.0, 2e-3);
        let m = TangentialModel::MaxwellCreep {
            relaxation_time_s: tau,
        };
        assert!(!m.rate_independent() && TangentialModel::Mindlin.rate_independent());
        // load the spring, then hold: F(t) = F0 exp(-t/tau)
        let mut h = Vec3::ZERO;
        let f0 = m
            .step(&mut h, n, Vec3::new(0.1, 0.0, 0.0), dt, dt, k, 0.0, 10.0)
            .unwrap();
        let steps = 300;
        let mut f = f0;
        for _ in 0..steps {
            f = m.step(&mut h, n, Vec3::ZERO, dt, dt, k, 0.0, 10.0).unwrap();
        }
        let theory = f0.x * (-(steps as f64) * dt / tau).exp();
        assert!(
            (f.x - theory).abs() < 1e-12 * f0.x.abs(),
            "{} vs {theory}",
            f.x
        );
        // steady sliding at v: the force tends to k v tau (the Maxwell element),
        // where the plain Mindlin spring would grow without bound to the cap
        let v = Vec3::new(1e-3, 0.0, 0.0);
        let mut h = Vec3::ZERO;
        let mut f = Vec3::ZERO;
        let steps = (10.0 * tau / dt) as i32;
        for _ in 0..steps {
            f = m.step(&mut h, n, v, dt, dt, k, 0.0, 10.0).unwrap();
        }
        let steady = k * v.x * tau;
        // the recursion F <- q F - k v dt (q = exp(-dt/tau)) from 0 gives
        // -k v dt (1 - q^n)/(1 - q); its fixed point k v dt/(1 - q) is k v tau + O(dt)
        let q = (-dt / tau).exp();
        let discrete = k * v.x * dt / (1.0 - q);
        let exact = -discrete * (1.0 - q.powi(steps));
        assert!((f.x - exact).abs() < 1e-9 * steady, "{} vs {exact}", f.x);
        assert!(
            (f.x + steady).abs() < dt / tau * steady,
            "{} vs -{steady}",
            f.x
        );
        assert!(
            (discrete / steady - 1.0).abs() < dt / tau,
            "within O(dt/tau) of k v tau"
        );
    }

    #[test]
    fn families_are_written_as_names_or_tagged_objects_and_bad_ones_are_named() {
        let m: TangentialModel = serde_json::from_str("\"mindlin\"").unwrap();
        assert_eq!(m, TangentialModel::Mindlin);
        let c: TangentialModel =
            serde_json::from_str(r#"{"type": "maxwell_creep", "relaxation_time_s": 0.5}"#).unwrap();
        assert_eq!(
            c,
            TangentialModel::MaxwellCreep {
                relaxation_time_s: 0.5
            }
        );
        assert_eq!(
            serde_json::to_string(&c).unwrap(),
            r#"{"type":"maxwell_creep","relaxation_time_s":0.5}"#
        );
        assert_eq!(serde_json::to_string(&m).unwrap(), "\"mindlin\"");
        for (bad, needle) in [
            (r#"{"type": "maxwell_creep"}"#, "needs relaxation_time_s"),
            (
                r#"{"type": "maxwell_creep", "relaxation_time_s": -1}"#,
                "relaxation_time_s: must be",
            ),
            ("\"coulomb\"", "unknown model `coulomb`"),
        ] {
            let e = serde_json::from_str::<TangentialModel>(bad)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{bad}: {e}");
        }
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
