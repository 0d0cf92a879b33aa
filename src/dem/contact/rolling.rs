//! Rolling-resistance sub-models.
//!
//! - `constant_torque` (EDEM type A): τ_i = −μ_r F_crit l_i ω̂_r while rolling,
//!   opposing the relative rolling velocity ω_r (ω_i − ω_j without its twist
//!   part); at rest a stiff stick stage holds loads below that torque (see
//!   [`constant_torque`]) instead of letting the sphere creep.
//! - `spring_dashpot` (elastic–plastic spring–dashpot, the "sds" of LAMMPS):
//!   rolling displacement ψ (history) grows by v_r dt, v_r = R*(ω_i − ω_j) × n;
//!   F_r = −k_r ψ − γ_r v_r capped at μ_r F_crit (plastic); τ_i = R* n × F_r, τ_j = −τ_i.

use super::super::vec3::Vec3;
use super::damping::implicit;
use super::tangential::rotate_into_plane;
use super::ContactInput;
use serde::{Deserialize, Serialize};

/// Written as a name (`"constant_torque"`, `"spring_dashpot"`, `"none"`) or,
/// with parameters, as `{"type": "spring_dashpot", "stiffness_n_m": 1000,
/// "damping_n_s_m": 0.08}` (a parameter left out takes its default).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "RollingRepr", into = "RollingRepr")]
pub enum RollingModel {
    /// EDEM's constant directional torque (type A).
    #[default]
    ConstantTorque,
    /// Elastic–plastic spring–dashpot (LAMMPS `sds`).
    SpringDashpot {
        /// k_r (N/m on the rolling displacement), >= 0.
        stiffness_n_m: f64,
        /// γ_r (N·s/m), >= 0.
        damping_n_s_m: f64,
    },
    /// No rolling resistance.
    None,
}

/// `spring_dashpot`'s defaults: the LAMMPS peer deck's values (params.lmp),
/// about 2E*a at zero load, and a light dashpot.
pub const SPRING_DASHPOT_STIFFNESS_N_M: f64 = 1000.0;
pub const SPRING_DASHPOT_DAMPING_N_S_M: f64 = 0.08;

impl RollingModel {
    /// `spring_dashpot` with its default parameters.
    pub const fn spring_dashpot() -> Self {
        RollingModel::SpringDashpot {
            stiffness_n_m: SPRING_DASHPOT_STIFFNESS_N_M,
            damping_n_s_m: SPRING_DASHPOT_DAMPING_N_S_M,
        }
    }

    /// Both resist rolling with a torque set by the rolling history and the
    /// load; neither changes at rest.
    pub fn rate_independent(&self) -> bool {
        true
    }

    pub fn convention(&self) -> (&'static str, &'static str) {
        match self {
            RollingModel::ConstantTorque => (
                "constant_torque",
                "EDEM type A: tau = -mu_r F_crit l omega_r/|omega_r| while rolling, a stiff stick stage below it",
            ),
            RollingModel::SpringDashpot { .. } => (
                "spring_dashpot",
                "LAMMPS sds: F_r = -k_r psi - gamma_r v_r capped at mu_r F_crit, tau_i = R* n x F_r",
            ),
            RollingModel::None => ("none", "no rolling resistance"),
        }
    }

    /// Err((field, reason)) for a non-physical parameter.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if let RollingModel::SpringDashpot {
            stiffness_n_m,
            damping_n_s_m,
        } = *self
        {
            for (name, v) in [
                ("stiffness_n_m", stiffness_n_m),
                ("damping_n_s_m", damping_n_s_m),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err((
                        format!("rolling.{name}"),
                        format!("must be a finite number >= 0 (got {v})"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// How a [`RollingModel`] is written in JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub(crate) enum RollingRepr {
    Name(String),
    Tagged {
        #[serde(rename = "type")]
        kind: String,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        stiffness_n_m: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        damping_n_s_m: Option<f64>,
    },
}

impl RollingRepr {
    /// The parameters written in the variant itself: (stiffness, damping).
    pub(crate) fn params(&self) -> (Option<f64>, Option<f64>) {
        match self {
            RollingRepr::Name(_) => (None, None),
            RollingRepr::Tagged {
                stiffness_n_m,
                damping_n_s_m,
                ..
            } => (*stiffness_n_m, *damping_n_s_m),
        }
    }
}

impl schemars::JsonSchema for RollingModel {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "RollingModel".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "oneOf": [
                {"type": "string", "enum": ["constant_torque", "spring_dashpot", "none"]},
                {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["type"],
                    "properties": {"type": {"type": "string", "enum": ["constant_torque", "none"]}}
                },
                {
                    "type": "object",
                    "additionalProperties": false,
                    "required": ["type"],
                    "properties": {
                        "type": {"const": "spring_dashpot"},
                        "stiffness_n_m": {"type": "number", "minimum": 0, "default": SPRING_DASHPOT_STIFFNESS_N_M},
                        "damping_n_s_m": {"type": "number", "minimum": 0, "default": SPRING_DASHPOT_DAMPING_N_S_M}
                    }
                }
            ]
        })
    }
}

impl TryFrom<RollingRepr> for RollingModel {
    type Error = String;
    fn try_from(r: RollingRepr) -> Result<Self, String> {
        let (k, g) = r.params();
        let kind = match r {
            RollingRepr::Name(k) | RollingRepr::Tagged { kind: k, .. } => k,
        };
        let m = match kind.as_str() {
            "constant_torque" | "none" if k.is_some() || g.is_some() => {
                return Err(format!(
                    "rolling: `{kind}` takes no parameters (stiffness_n_m and damping_n_s_m belong to spring_dashpot)"
                ))
            }
            "constant_torque" => RollingModel::ConstantTorque,
            "none" => RollingModel::None,
            "spring_dashpot" => RollingModel::SpringDashpot {
                stiffness_n_m: k.unwrap_or(SPRING_DASHPOT_STIFFNESS_N_M),
                damping_n_s_m: g.unwrap_or(SPRING_DASHPOT_DAMPING_N_S_M),
            },
            _ => {
                return Err(format!(
                    "rolling: unknown model `{kind}` (constant_torque | spring_dashpot | none)"
                ))
            }
        };
        m.validate().map_err(|(f, r)| format!("{f}: {r}"))?;
        Ok(m)
    }
}

impl From<RollingModel> for RollingRepr {
    fn from(m: RollingModel) -> Self {
        match m {
            RollingModel::ConstantTorque => RollingRepr::Name("constant_torque".into()),
            RollingModel::None => RollingRepr::Name("none".into()),
            RollingModel::SpringDashpot {
                stiffness_n_m,
                damping_n_s_m,
            } => RollingRepr::Tagged {
                kind: "spring_dashpot".into(),
                stiffness_n_m: Some(stiffness_n_m),
                damping_n_s_m: Some(damping_n_s_m),
            },
        }
    }
}

/// The rolling family of one material pair: its model and the mixed rolling
/// friction μ_r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingCoeffs {
    pub model: RollingModel,
    pub mu_r: f64,
}

impl RollingCoeffs {
    /// The rolling torques (τ_i, τ_j) of one contact under the critical load
    /// `f_crit`, with this family's history (`xi_r`); `None` for `none`.
    #[inline(always)]
    pub fn apply(
        &self,
        inp: &ContactInput,
        f_crit: f64,
        history: &mut Vec3,
    ) -> Option<(Vec3, Vec3)> {
        Some(match self.model {
            RollingModel::None => return None,
            RollingModel::ConstantTorque => constant_torque(
                history, inp.n, inp.w_rel, self.mu_r, f_crit, inp.l_i, inp.l_j, inp.i_red, inp.dt,
            ),
            RollingModel::SpringDashpot {
                stiffness_n_m,
                damping_n_s_m,
            } => spring_dashpot(
                history,
                inp.n,
                inp.w_rel,
                inp.r_star,
                stiffness_n_m,
                // the rolling dashpot acts on the rolling displacement R*θ of
                // inertia I_red/R*²: integrated implicitly like the others
                implicit(
                    damping_n_s_m,
                    inp.damp_dt * inp.r_star * inp.r_star / inp.i_red,
                ),
                self.mu_r * f_crit,
                inp.dt,
            ),
        })
    }
}

/// Stiffness of the stick stage of `constant_torque`, as κ·I_red/dt²
/// (ω_n·dt = √κ per contact), and its damping ratio. A particle shares its
/// rotation among ~6–12 contacts, so each contact's stage must be soft enough
/// that their sum stays well inside the explicit limits (Σκ < 1, Σ c·dt/I < 2).
const STICK_KAPPA: f64 = 0.02;
/// The damping ratio ζ; the code uses 2ζ√κ ([`STICK_C_DT`]), which a test
/// checks against it.
#[cfg(test)]
const STICK_ZETA: f64 = 0.5;

/// The stick stage of `constant_torque` for a contact of reduced rotational
/// inertia `i_red` at time step `dt`: its rotational stiffness (N·m/rad)
/// and dashpot (N·m·s/rad), as [`constant_torque`] uses them.
#[inline(always)]
pub fn constant_torque_stick(i_red: f64, dt: f64) -> (f64, f64) {
    let k = STICK_KAPPA * i_red / (dt * dt);
    // c = 2ζ√(k·I_red) = 2ζ√κ·I_red/dt
    (k, STICK_C_DT * i_red / dt)
}

/// 2ζ√κ (ζ = 0.5): the stick dashpot c times dt / I_red (a constant, so no
/// square root per contact); checked against the formula in the tests.
const STICK_C_DT: f64 = 0.141_421_356_237_309_5;

/// The stick stage's implicit dashpot c / (1 + c·dt/I_red) over I_red/dt.
const STICK_C_IMPLICIT: f64 = STICK_C_DT / (1.0 + STICK_C_DT);

/// Type A: torques on i and j. `w_rel` is ω_i − ω_j; only its rolling part
/// (normal to `n`) is resisted. Rolling, the torque is the constant
/// μ_r F_crit l opposing ω_r, as EDEM's type A. At rest, a bare constant torque
/// cannot hold a sustained load: it flips sign each step and a loaded sphere
/// creeps at a rate set by dt. Here the static regime is a stiff, damped rotational spring (stiffness κ·I_red/dt², a numerical penalty, not a
/// material constant; the elastic tilt it allows is ~μ_r g dt²/(κ·0.4R), below
/// 1e-4 rad for the paste) capped at the same torque, so below the cap the
/// sphere holds and above it rolls with exactly type A's torque.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn constant_torque(
    history: &mut Vec3,
    n: Vec3,
    w_rel: Vec3,
    mu_r: f64,
    f_crit: f64,
    l_i: f64,
    l_j: f64,
    i_red: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    let w_roll = w_rel - n * w_rel.dot(n);
    let cap = mu_r * f_crit * l_i;
    if cap <= 0.0 {
        *history = Vec3::ZERO;
        return (Vec3::ZERO, Vec3::ZERO);
    }
    // the stick stage (constant_torque_stick) with its dashpot implicit:
    // c0 / (1 + c0·dt/I_red), c0·dt/I_red being the constant 2ζ√κ
    let inv_dt = 1.0 / dt;
    let k = STICK_KAPPA * i_red * inv_dt * inv_dt;
    let c = STICK_C_IMPLICIT * i_red * inv_dt;
    // the history holds ψ = θ × n, which (unlike θ) is the same seen from
    // either body (θ → −θ, n → −n), so swapping the pair keeps it
    let theta = n.cross(rotate_into_plane(*history, n)) + w_roll * dt;
    let mut t = theta * (-k) - w_roll * c;
    let t2 = t.norm2();
    let theta = if t2 > cap * cap {
        t = t * (cap / t2.sqrt());
        (t + w_roll * c) * (-1.0 / k)
    } else {
        theta
    };
    *history = theta.cross(n);
    (t, t * (-l_j / l_i))
}

/// Spring–dashpot–slider: returns (τ_i, τ_j).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn spring_dashpot(
    history: &mut Vec3,
    n: Vec3,
    w_rel: Vec3,
    r_star: f64,
    k_r: f64,
    gamma_r: f64,
    cap: f64,
    dt: f64,
) -> (Vec3, Vec3) {
    let v_r = w_rel.cross(n) * r_star;
    let h = rotate_into_plane(*history, n) + v_r * dt;
    let mut f = h * (-k_r) - v_r * gamma_r;
    let f2 = f.norm2();
    if f2 > cap * cap {
        f = f * (cap / f2.sqrt());
        *history = if k_r > 0.0 {
            (f + v_r * gamma_r) * (-1.0 / k_r)
        } else {
            Vec3::ZERO
        };
    } else {
        *history = h;
    }
    let t = n.cross(f) * r_star;
    (t, -t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stick_stage_constants_are_their_formulas() {
        // 2ζ√κ, and the engine's stiffness and implicit dashpot those of
        // constant_torque_stick (to rounding)
        assert!((STICK_C_DT - 2.0 * STICK_ZETA * STICK_KAPPA.sqrt()).abs() < 1e-16);
        let (i_red, dt) = (3.7e-11, 1.3e-5);
        let (k, c0) = constant_torque_stick(i_red, dt);
        assert!((c0 - 2.0 * STICK_ZETA * (k * i_red).sqrt()).abs() < 1e-14 * c0);
        // a tilt held still: the torque is −k·θ; a roll from rest: −(k·dt + c)·ω
        let n = Vec3::new(0.0, 0.0, 1.0);
        let w = Vec3::new(0.3, 0.0, 0.0);
        let mut h = Vec3::ZERO;
        let (t, _) = constant_torque(&mut h, n, w, 1.0, 1e9, 1e-3, 1e-3, i_red, dt);
        let c = c0 / (1.0 + c0 * dt / i_red);
        let want = -(k * dt + c) * 0.3;
        assert!((t.x - want).abs() < 1e-12 * want.abs(), "{} vs {want}", t.x);
    }

    #[test]
    fn constant_torque_opposes_rolling_and_holds_at_rest() {
        let n = Vec3::new(0.0, 0.0, 1.0);
        let mut h = Vec3::ZERO;
        // rolling on: within a few steps the full type A torque μ_r F l, opposing ω
        let mut t = (Vec3::ZERO, Vec3::ZERO);
        for _ in 0..10 {
            t = constant_torque(
                &mut h,
                n,
                Vec3::new(0.0, 2.0, 0.0),
                0.5,
                1.0,
                1e-3,
                1e-3,
                1e-9,
                1e-6,
            );
        }
        let (ti, tj) = t;
        assert!(
            (ti.y + 0.5e-3).abs() < 1e-15 && (tj.y - 0.5e-3).abs() < 1e-15,
            "{ti:?}"
        );
        // the twist part is not resisted
        let mut h = Vec3::ZERO;
        let (ti, _) = constant_torque(
            &mut h,
            n,
            Vec3::new(0.0, 0.0, 5.0),
            0.5,
            1.0,
            1e-3,
            1e-3,
            1e-9,
            1e-6,
        );
        assert_eq!(ti, Vec3::ZERO);
        // at rest with a stored tilt: a restoring torque below the cap
        let mut h = Vec3::new(0.0, 1e-9, 0.0).cross(n);
        let (ti, _) = constant_torque(&mut h, n, Vec3::ZERO, 0.5, 1.0, 1e-3, 1e-3, 1e-9, 1e-6);
        assert!(ti.y < 0.0 && ti.y > -0.5e-3, "{ti:?}");
        // the same contact seen from the other body gives the opposite torque
        let mut hs = Vec3::new(0.0, 1e-9, 0.0).cross(n);
        let (ts, _) = constant_torque(&mut hs, -n, Vec3::ZERO, 0.5, 1.0, 1e-3, 1e-3, 1e-9, 1e-6);
        assert!((ts + ti).norm() < 1e-18, "{ts:?} vs {ti:?}");
    }

    #[test]
    fn spring_dashpot_opposes_rolling() {
        let mut h = Vec3::ZERO;
        let n = Vec3::new(0.0, 0.0, 1.0);
        let (ti, tj) = spring_dashpot(
            &mut h,
            n,
            Vec3::new(0.0, 1.0, 0.0),
            1e-3,
            1000.0,
            0.1,
            1.0,
            1e-6,
        );
        assert!(ti.y < 0.0 && (ti + tj).norm() == 0.0);
    }
}
