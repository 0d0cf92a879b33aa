//! Contact laws as composable sub-models, one family per file, chosen per
//! material pair by name (LAMMPS GRANULAR's shape): [`normal`], [`damping`],
//! [`tangential`], [`rolling`]. Coefficients are mixed once per material pair
//! ([`PairCoeffs`]); [`interact`] composes the families for one contact. The
//! families are enums, so the hot loop pays a predictable branch, not a
//! virtual call.

pub mod damping;
pub mod normal;
pub mod rolling;
pub mod tangential;

use super::materials::{EffectiveElastic, Material, MaterialError, MaterialSet, PairInteraction};
use super::vec3::Vec3;
pub use damping::DampingModel;
pub use normal::{JkrBreak, NormalCoeffs, NormalModel};
pub use rolling::RollingModel;
use serde::{Deserialize, Serialize};
pub use tangential::{FrictionLoad, TangentialModel};

/// The sub-models of one material pair, by name. Recorded in every manifest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ContactModelSpec {
    pub normal: NormalModel,
    pub damping: DampingModel,
    pub tangential: TangentialModel,
    pub rolling: RollingModel,
    /// The normal load that caps friction and rolling resistance.
    pub friction_load: FrictionLoad,
    pub jkr_break: JkrBreak,
    /// `spring_dashpot` rolling stiffness k_r (N/m on the rolling displacement).
    pub rolling_stiffness_n_m: f64,
    /// `spring_dashpot` rolling dashpot γ_r (N·s/m).
    pub rolling_damping_n_s_m: f64,
}

impl Default for ContactModelSpec {
    fn default() -> Self {
        ContactModelSpec {
            normal: NormalModel::Jkr,
            damping: DampingModel::EdemRestitution,
            tangential: TangentialModel::Mindlin,
            rolling: RollingModel::ConstantTorque,
            friction_load: FrictionLoad::NormalPlus2Pulloff,
            jkr_break: JkrBreak::ForceMinimum,
            // LAMMPS peer deck values (params.lmp): ~ 2E*a at zero load, light dashpot
            rolling_stiffness_n_m: 1000.0,
            rolling_damping_n_s_m: 0.08,
        }
    }
}

impl ContactModelSpec {
    /// Whether a contact at rest keeps its forces under every family in use:
    /// then a bed that stopped moving cannot change any more, and a run may
    /// stop early once it is at rest. The normal (Hertz, JKR), damping
    /// (vanishes at rest), rolling and Mindlin families are; `maxwell_creep`
    /// is not.
    pub fn rate_independent(&self) -> bool {
        self.rate_dependent_families().is_empty()
    }

    /// The families that are not rate-independent, as `family name`.
    pub fn rate_dependent_families(&self) -> Vec<String> {
        self.families()
            .into_iter()
            .filter(|(_, _, _, ri)| !ri)
            .map(|(family, name, _, _)| format!("{family} {name}"))
            .collect()
    }

    /// Each family in use: (family, name, convention, rate-independent).
    pub fn families(&self) -> [(&'static str, &'static str, &'static str, bool); 4] {
        let (nn, nc) = self.normal.convention();
        let (dn, dc) = self.damping.convention();
        let (tn, tc) = self.tangential.convention();
        let (rn, rc) = self.rolling.convention();
        [
            ("normal", nn, nc, self.normal.rate_independent()),
            ("damping", dn, dc, self.damping.rate_independent()),
            ("tangential", tn, tc, self.tangential.rate_independent()),
            ("rolling", rn, rc, self.rolling.rate_independent()),
        ]
    }

    /// Err((field, reason)) for a non-physical value.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !(self.rolling_stiffness_n_m.is_finite() && self.rolling_stiffness_n_m >= 0.0) {
            return Err((
                "rolling_stiffness_n_m".into(),
                "must be a finite number >= 0".into(),
            ));
        }
        if !(self.rolling_damping_n_s_m.is_finite() && self.rolling_damping_n_s_m >= 0.0) {
            return Err((
                "rolling_damping_n_s_m".into(),
                "must be a finite number >= 0".into(),
            ));
        }
        Ok(())
    }
}

/// Coefficients of one material pair, mixed once at set-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoeffs {
    pub spec: ContactModelSpec,
    pub normal: NormalCoeffs,
    pub g_star: f64,
    /// η = 2√(5/6)|β| (0 when damping is off).
    pub eta: f64,
    pub mu: f64,
    pub mu_r: f64,
    /// √(S_t/S_n) = √(4G*/E*).
    pub tangential_damping_ratio: f64,
}

impl PairCoeffs {
    /// The coefficients of materials `a` and `b` (indices into `set`): their
    /// interaction, with its own sub-models or else the set's default.
    pub fn of_set(set: &MaterialSet, a: usize, b: usize) -> Result<Self, MaterialError> {
        let (ma, mb) = (&set.materials[a], &set.materials[b]);
        let p = set.interaction(&ma.name, &mb.name)?;
        Ok(PairCoeffs::new(
            ma,
            mb,
            p,
            p.model.unwrap_or(set.default_model),
        ))
    }

    pub fn new(a: &Material, b: &Material, p: &PairInteraction, spec: ContactModelSpec) -> Self {
        let eff = EffectiveElastic::mix(a, b);
        let eta = match spec.damping {
            DampingModel::EdemRestitution => damping::eta_from_restitution(p.restitution),
            DampingModel::None => 0.0,
        };
        PairCoeffs {
            spec,
            normal: NormalCoeffs::new(
                spec.normal,
                eff.e_star,
                p.jkr_surface_energy_j_m2,
                spec.jkr_break,
            ),
            g_star: eff.g_star,
            eta,
            mu: match spec.tangential {
                TangentialModel::Mindlin | TangentialModel::MaxwellCreep { .. } => {
                    p.static_friction
                }
                TangentialModel::None => 0.0,
            },
            mu_r: p.rolling_friction,
            tangential_damping_ratio: (4.0 * eff.g_star / eff.e_star).sqrt(),
        }
    }

    /// Extra reach beyond touching that the neighbour search must cover.
    pub fn max_break_separation(&self, r_star_max: f64) -> f64 {
        self.normal.break_separation(r_star_max)
    }
}

/// Geometry and kinematics of one contact, as seen from body `i`.
#[derive(Debug, Clone, Copy)]
pub struct ContactInput {
    /// Unit normal pointing from `j` (or the wall) to `i`.
    pub n: Vec3,
    /// Overlap δ (negative = separated).
    pub delta: f64,
    pub r_star: f64,
    pub m_star: f64,
    /// 1/m of the relative tangential motion at the contact point, rotation
    /// included: 1/m_i + 1/m_j + l_i²/I_i + l_j²/I_j.
    pub inv_m_tangential: f64,
    /// Time step used by the implicit damping (0 = explicit EDEM damping).
    pub damp_dt: f64,
    /// Reduced moment of inertia for the rolling regularisation.
    pub i_red: f64,
    /// Lever arms from the centres to the contact point.
    pub l_i: f64,
    pub l_j: f64,
    /// Velocity of i's contact point minus j's.
    pub v_rel: Vec3,
    /// ω_i − ω_j.
    pub w_rel: Vec3,
    pub dt: f64,
}

/// History carried by a contact between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactHistory {
    pub touching: bool,
    /// Elastic tangential spring force on i (N), built incrementally.
    pub xi_t: Vec3,
    /// Rolling history: the spring displacement ψ (m) of `spring_dashpot`, or
    /// the stick-stage tilt θ (rad) of `constant_torque`.
    pub xi_r: Vec3,
    /// √a of the last step (JKR warm start; 0 = none).
    pub sqrt_a: f64,
}

impl ContactHistory {
    /// The same contact seen from the other body.
    #[inline]
    pub fn swapped(self) -> Self {
        ContactHistory {
            xi_t: -self.xi_t,
            ..self
        }
    }
}

/// Forces and torques of one contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOutput {
    /// Force on `i` (the force on `j` is its negative).
    pub force: Vec3,
    pub torque_i: Vec3,
    pub torque_j: Vec3,
}

/// Composes the sub-models for one contact; updates the history.
/// Returns `None` when the bodies do not touch (history reset).
#[inline(always)]
pub fn interact(
    c: &PairCoeffs,
    inp: &ContactInput,
    h: &mut ContactHistory,
) -> Option<ContactOutput> {
    let nc = &c.normal;
    if !nc.touching(inp.delta, inp.r_star, h.touching) {
        *h = ContactHistory::default();
        return None;
    }
    h.touching = true;
    let n = inp.n;
    let a = nc.contact_radius_warm(inp.delta, inp.r_star, &mut h.sqrt_a);
    let f_el = nc.force_with_sqrt(a, h.sqrt_a, inp.r_star);
    let v_n = inp.v_rel.dot(n);
    // one square root serves both dampers: c_t = c_n·√(S_t/S_n) = c_n·√(4G*/E*)
    // the normal dashpot stays explicit (EDEM's restitution exactly); the
    // tangential and rolling ones, which act on the small rotational inertia
    // and bound the explicit step, may be integrated implicitly
    let c_n = damping::coefficient(c.eta, 2.0 * nc.e_star * a, inp.m_star);
    let f_n = f_el - c_n * v_n;
    let mut force = n * f_n;
    let f_po = nc.pulloff_force(inp.r_star);
    let f_crit = c.spec.friction_load.critical(f_n, f_el, f_po);
    let mut torque_i = Vec3::ZERO;
    let mut torque_j = Vec3::ZERO;
    if c.spec.tangential != TangentialModel::None {
        let v_t = inp.v_rel - n * v_n;
        let k_t = 8.0 * c.g_star * a;
        let c_t = damping::implicit(
            c_n * c.tangential_damping_ratio,
            inp.damp_dt * inp.inv_m_tangential,
        );
        let f_t = c
            .spec
            .tangential
            .apply(&mut h.xi_t, n, v_t, inp.dt, k_t, c_t, c.mu * f_crit)
            .unwrap_or_default();
        force += f_t;
        let nxf = n.cross(f_t);
        torque_i = nxf * (-inp.l_i);
        torque_j = nxf * (-inp.l_j);
    }
    match c.spec.rolling {
        RollingModel::None => {}
        RollingModel::ConstantTorque => {
            let (ti, tj) = rolling::constant_torque(
                &mut h.xi_r,
                n,
                inp.w_rel,
                c.mu_r,
                f_crit,
                inp.l_i,
                inp.l_j,
                inp.i_red,
                inp.dt,
            );
            torque_i += ti;
            torque_j += tj;
        }
        RollingModel::SpringDashpot => {
            let (ti, tj) = rolling::spring_dashpot(
                &mut h.xi_r,
                n,
                inp.w_rel,
                inp.r_star,
                c.spec.rolling_stiffness_n_m,
                // the rolling dashpot acts on the rolling displacement R*θ of
                // inertia I_red/R*²: integrated implicitly like the others
                damping::implicit(
                    c.spec.rolling_damping_n_s_m,
                    inp.damp_dt * inp.r_star * inp.r_star / inp.i_red,
                ),
                c.mu_r * f_crit,
                inp.dt,
            );
            torque_i += ti;
            torque_j += tj;
        }
    }
    Some(ContactOutput {
        force,
        torque_i,
        torque_j,
    })
}
