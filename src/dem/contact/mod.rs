//! Contact laws as composable sub-models, one family per file, chosen per
//! material pair by name (LAMMPS GRANULAR's shape): [`normal`], [`damping`],
//! [`tangential`], [`rolling`], [`twisting`]. Coefficients are mixed once per material pair
//! ([`PairCoeffs`]); [`interact`] composes the families for one contact. The
//! families are enums, so the hot loop pays a predictable branch, not a
//! virtual call.

pub mod damping;
pub mod neck;
pub mod normal;
mod relaxation;
pub mod rolling;
pub mod tangential;
pub mod twisting;

use super::vec3::Vec3;
pub use damping::{DampingCoeffs, DampingModel};
pub use neck::NeckModel;
pub use normal::{JkrBreak, NormalCoeffs, NormalForce, NormalModel};
pub use rolling::{RollingCoeffs, RollingModel};
use serde::{Deserialize, Serialize};
pub use tangential::{FrictionLoad, TangentialCoeffs, TangentialModel};
pub use twisting::TwistingModel;

/// The sub-models of one material pair, by name; a family with parameters
/// carries them in its variant (`{"type": "spring_dashpot", "stiffness_n_m":
/// 1000}`). Recorded in every manifest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ContactModelSpecRepr")]
pub struct ContactModelSpec {
    pub normal: NormalModel,
    pub damping: DampingModel,
    pub tangential: TangentialModel,
    pub rolling: RollingModel,
    /// The torque about the contact normal.
    pub twisting: TwistingModel,
    /// How an adhesive contact's neck flows under a sustained pull
    /// (`viscous_creep`); written only when not `none`.
    #[serde(skip_serializing_if = "NeckModel::is_none")]
    pub neck: NeckModel,
    /// The normal load that caps friction and rolling resistance.
    pub friction_load: FrictionLoad,
    pub jkr_break: JkrBreak,
    /// Set when the spec was read with the deprecated flat keys
    /// `rolling_stiffness_n_m` / `rolling_damping_n_s_m` (see
    /// [`deprecations`](Self::deprecations)); never written.
    #[serde(skip)]
    pub read_flat_rolling_keys: bool,
}

impl Default for ContactModelSpec {
    fn default() -> Self {
        ContactModelSpec {
            normal: NormalModel::Jkr,
            damping: DampingModel::EdemRestitution,
            tangential: TangentialModel::Mindlin,
            rolling: RollingModel::ConstantTorque,
            twisting: TwistingModel::Marshall,
            neck: NeckModel::None,
            friction_load: FrictionLoad::NormalPlus2Pulloff,
            jkr_break: JkrBreak::ForceMinimum,
            read_flat_rolling_keys: false,
        }
    }
}

/// How a [`ContactModelSpec`] is read: every family optional, and the flat
/// `rolling_*` keys of the first releases still accepted.
#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(
    rename = "ContactModelSpec",
    description = "The sub-models of one material pair, by name; a family with parameters carries them in its variant. Recorded in every manifest."
)]
struct ContactModelSpecRepr {
    #[serde(default)]
    #[schemars(default = "default_normal")]
    normal: NormalModel,
    #[serde(default)]
    #[schemars(default = "default_damping")]
    damping: DampingModel,
    #[serde(default)]
    #[schemars(default = "default_tangential")]
    tangential: TangentialModel,
    #[serde(default)]
    #[schemars(with = "RollingModel", default = "default_rolling")]
    rolling: Option<rolling::RollingRepr>,
    /// The torque about the contact normal.
    #[serde(default)]
    #[schemars(default = "default_twisting")]
    twisting: TwistingModel,
    /// How an adhesive contact's neck flows under a sustained pull.
    #[serde(default)]
    #[schemars(default = "default_neck")]
    neck: NeckModel,
    /// The normal load that caps friction and rolling resistance.
    #[serde(default)]
    #[schemars(default = "default_friction_load")]
    friction_load: FrictionLoad,
    #[serde(default)]
    #[schemars(default = "default_jkr_break")]
    jkr_break: JkrBreak,
    /// Deprecated: write `rolling: {"type": "spring_dashpot", "stiffness_n_m": ...}`.
    #[serde(default)]
    #[schemars(extend("deprecated" = true))]
    rolling_stiffness_n_m: Option<f64>,
    /// Deprecated: write `rolling: {"type": "spring_dashpot", "damping_n_s_m": ...}`.
    #[serde(default)]
    #[schemars(extend("deprecated" = true))]
    rolling_damping_n_s_m: Option<f64>,
}

fn default_normal() -> NormalModel {
    ContactModelSpec::default().normal
}
fn default_damping() -> DampingModel {
    ContactModelSpec::default().damping
}
fn default_tangential() -> TangentialModel {
    ContactModelSpec::default().tangential
}
fn default_rolling() -> RollingModel {
    ContactModelSpec::default().rolling
}
fn default_twisting() -> TwistingModel {
    ContactModelSpec::default().twisting
}
fn default_neck() -> NeckModel {
    NeckModel::None
}
fn default_friction_load() -> FrictionLoad {
    ContactModelSpec::default().friction_load
}
fn default_jkr_break() -> JkrBreak {
    ContactModelSpec::default().jkr_break
}

impl schemars::JsonSchema for ContactModelSpec {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "ContactModelSpec".into()
    }
    fn json_schema(g: &mut schemars::SchemaGenerator) -> schemars::Schema {
        ContactModelSpecRepr::json_schema(g)
    }
}

impl TryFrom<ContactModelSpecRepr> for ContactModelSpec {
    type Error = String;
    fn try_from(r: ContactModelSpecRepr) -> Result<Self, String> {
        let flat = r.rolling_stiffness_n_m.is_some() || r.rolling_damping_n_s_m.is_some();
        let rolling = match r.rolling {
            None => ContactModelSpec::default().rolling,
            Some(repr) => {
                let (k, g) = repr.params();
                for (key, inner, outer) in [
                    ("stiffness_n_m", k, r.rolling_stiffness_n_m),
                    ("damping_n_s_m", g, r.rolling_damping_n_s_m),
                ] {
                    if inner.is_some() && outer.is_some() {
                        return Err(format!(
                            "rolling_{key}: given twice, here and as rolling.{key}; keep rolling.{key} (the flat key is deprecated)"
                        ));
                    }
                }
                let mut m = RollingModel::try_from(repr)?;
                // the deprecated flat keys set spring_dashpot's parameters
                if let RollingModel::SpringDashpot {
                    stiffness_n_m,
                    damping_n_s_m,
                } = &mut m
                {
                    if let Some(v) = r.rolling_stiffness_n_m {
                        *stiffness_n_m = v;
                    }
                    if let Some(v) = r.rolling_damping_n_s_m {
                        *damping_n_s_m = v;
                    }
                }
                m
            }
        };
        let spec = ContactModelSpec {
            normal: r.normal,
            damping: r.damping,
            tangential: r.tangential,
            rolling,
            twisting: r.twisting,
            neck: r.neck,
            friction_load: r.friction_load,
            jkr_break: r.jkr_break,
            read_flat_rolling_keys: flat,
        };
        spec.validate().map_err(|(f, why)| format!("{f}: {why}"))?;
        Ok(spec)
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

    /// Each family in use: (family, name, convention, rate-independent); the
    /// neck only when it is not `none`.
    pub fn families(&self) -> Vec<(&'static str, &'static str, &'static str, bool)> {
        let (nn, nc) = self.normal.convention();
        let (dn, dc) = self.damping.convention();
        let (tn, tc) = self.tangential.convention();
        let (rn, rc) = self.rolling.convention();
        let (wn, wc) = self.twisting.convention();
        let mut out = vec![
            ("normal", nn, nc, self.normal.rate_independent()),
            ("damping", dn, dc, self.damping.rate_independent()),
            ("tangential", tn, tc, self.tangential.rate_independent()),
            ("rolling", rn, rc, self.rolling.rate_independent()),
            ("twisting", wn, wc, self.twisting.rate_independent()),
        ];
        if !self.neck.is_none() {
            let (kn, kc) = self.neck.convention();
            out.push(("neck", kn, kc, self.neck.rate_independent()));
        }
        out
    }

    /// Err((field, reason)) for a non-physical value.
    pub fn validate(&self) -> Result<(), (String, String)> {
        self.rolling.validate()
    }

    /// One line per deprecated key this spec was read with, saying what to
    /// write instead (the CLI prints them; manifests list them).
    pub fn deprecations(&self) -> Vec<String> {
        if !self.read_flat_rolling_keys {
            return Vec::new();
        }
        let line = match self.rolling {
            RollingModel::SpringDashpot {
                stiffness_n_m,
                damping_n_s_m,
            } => format!(
                "contact model: rolling_stiffness_n_m / rolling_damping_n_s_m are deprecated; write \
                 \"rolling\": {{\"type\": \"spring_dashpot\", \"stiffness_n_m\": {stiffness_n_m:?}, \"damping_n_s_m\": {damping_n_s_m:?}}}"
            ),
            _ => format!(
                "contact model: rolling_stiffness_n_m / rolling_damping_n_s_m are deprecated and ignored: they are parameters of spring_dashpot, and the rolling model is {}",
                self.rolling.convention().0
            ),
        };
        vec![line]
    }
}

/// The mixed properties of one material pair that the families need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairProperties {
    /// E* = 1/((1−ν₁²)/E₁ + (1−ν₂²)/E₂).
    pub e_star: f64,
    /// G* = 1/((2−ν₁)/G₁ + (2−ν₂)/G₂).
    pub g_star: f64,
    pub restitution: f64,
    pub static_friction: f64,
    pub rolling_friction: f64,
    /// JKR surface energy γ (J/m², EDEM's convention).
    pub surface_energy_j_m2: f64,
}

/// Coefficients of one material pair, mixed once at set-up: each family's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoeffs {
    pub spec: ContactModelSpec,
    pub normal: NormalCoeffs,
    pub damping: DampingCoeffs,
    pub tangential: TangentialCoeffs,
    pub rolling: RollingCoeffs,
}

impl PairCoeffs {
    pub fn new(p: &PairProperties, spec: ContactModelSpec) -> Self {
        PairCoeffs {
            spec,
            normal: NormalCoeffs::new(spec.normal, p.e_star, p.surface_energy_j_m2, spec.jkr_break),
            damping: DampingCoeffs::new(spec.damping, p.restitution, p.e_star, p.g_star),
            tangential: TangentialCoeffs::new(spec.tangential, p.g_star, p.static_friction),
            rolling: RollingCoeffs {
                model: spec.rolling,
                mu_r: p.rolling_friction,
            },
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
    /// The step of the slow relaxations (the neck's creep, `maxwell_creep`'s
    /// shear): `dt`, or `dt` × the hold's creep speedup (time rescaling).
    pub creep_dt: f64,
}

/// History carried by a contact between steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactHistory {
    pub touching: bool,
    /// The tangential family's history: the elastic spring force on i (N),
    /// built incrementally (`xi_t` in states saved before 0.x).
    #[serde(alias = "xi_t")]
    pub spring_t: Vec3,
    /// Rolling history: the spring displacement ψ (m) of `spring_dashpot`, or
    /// the stick-stage tilt θ (rad) of `constant_torque`.
    pub xi_r: Vec3,
    /// √a of the last step (JKR warm start; 0 = none).
    pub sqrt_a: f64,
    /// The twisting family's history: the twist angle (rad) of `marshall`,
    /// measured about the normal from `j` to `i` (the same seen from either
    /// body: both the angle and the normal change sign).
    #[serde(default)]
    pub twist: f64,
    /// The neck family's history: the plastic overlap δ_p ≤ 0 (m) of
    /// `viscous_creep` (0 otherwise).
    #[serde(default)]
    pub neck: f64,
}

impl ContactHistory {
    /// The same contact seen from the other body.
    #[inline]
    pub fn swapped(self) -> Self {
        ContactHistory {
            spring_t: -self.spring_t,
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

/// Composes the families for one contact and updates the history: the normal
/// force and contact radius, the dashpots, the critical load that caps
/// friction and rolling, then the tangential force (and its torques) and the
/// rolling torques. Returns `None` when the bodies do not touch (history reset).
#[inline(always)]
pub fn interact(
    c: &PairCoeffs,
    inp: &ContactInput,
    h: &mut ContactHistory,
) -> Option<ContactOutput> {
    // the normal family sees the elastic overlap: less the neck's stretch
    let (delta_e, creep_tau) = match c.spec.neck {
        NeckModel::None => (inp.delta, None),
        NeckModel::ViscousCreep { relaxation_time_s } => {
            (inp.delta - h.neck, Some(relaxation_time_s))
        }
    };
    if !c.normal.touching(delta_e, inp.r_star, h.touching)
        || (creep_tau.is_some() && -inp.delta >= c.normal.break_separation(inp.r_star))
    {
        *h = ContactHistory::default();
        return None;
    }
    h.touching = true;
    let n = inp.n;
    let nf = c.normal.apply(delta_e, inp.r_star, &mut h.sqrt_a);
    if let Some(tau) = creep_tau {
        let d0 = neck::zero_force_overlap(&c.normal, inp.r_star);
        h.neck = neck::creep(tau, d0, inp.delta, h.neck, inp.creep_dt);
    }
    let v_n = inp.v_rel.dot(n);
    let dash = c.damping.apply(inp, nf.a, v_n);
    let f_n = nf.elastic + dash.normal_force;
    let mut force = n * f_n;
    let f_crit = c.spec.friction_load.critical(f_n, nf.elastic, nf.pulloff);
    let mut torque_i = Vec3::ZERO;
    let mut torque_j = Vec3::ZERO;
    if let Some(f_t) = c
        .tangential
        .apply(inp, nf.a, v_n, dash.c_t, f_crit, &mut h.spring_t)
    {
        force += f_t;
        let nxf = n.cross(f_t);
        torque_i = nxf * (-inp.l_i);
        torque_j = nxf * (-inp.l_j);
    }
    if let Some((ti, tj)) = c.rolling.apply(inp, f_crit, &mut h.xi_r) {
        torque_i += ti;
        torque_j += tj;
    }
    if let Some(t) = c.spec.twisting.apply(
        inp,
        nf.a,
        c.tangential.stiffness(nf.a),
        c.damping.eta,
        c.tangential.mu * f_crit,
        &mut h.twist,
    ) {
        torque_i += n * t;
        torque_j -= n * t;
    }
    Some(ContactOutput {
        force,
        torque_i,
        torque_j,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(json: &str) -> Result<ContactModelSpec, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn variant_parameters_live_in_their_variant() {
        let s = read(r#"{"rolling": {"type": "spring_dashpot", "stiffness_n_m": 500}}"#).unwrap();
        assert_eq!(
            s.rolling,
            RollingModel::SpringDashpot {
                stiffness_n_m: 500.0,
                damping_n_s_m: rolling::SPRING_DASHPOT_DAMPING_N_S_M
            }
        );
        assert!(s.deprecations().is_empty());
        // a bare name takes the defaults; written back, the parameters are explicit
        let s = read(r#"{"rolling": "spring_dashpot"}"#).unwrap();
        assert_eq!(s.rolling, RollingModel::spring_dashpot());
        let v = serde_json::to_value(s).unwrap();
        assert_eq!(
            v["rolling"],
            serde_json::json!({"type": "spring_dashpot", "stiffness_n_m": 1000.0, "damping_n_s_m": 0.08})
        );
        assert!(v.get("rolling_stiffness_n_m").is_none());
        assert_eq!(read(&v.to_string()).unwrap(), s, "round trip");
        // parameters of another variant are refused with the family named
        let e =
            read(r#"{"rolling": {"type": "constant_torque", "stiffness_n_m": 5}}"#).unwrap_err();
        assert!(
            e.contains("rolling: `constant_torque` takes no parameters"),
            "{e}"
        );
        let e =
            read(r#"{"rolling": {"type": "spring_dashpot", "damping_n_s_m": -1}}"#).unwrap_err();
        assert!(
            e.contains("rolling.damping_n_s_m: must be a finite number >= 0"),
            "{e}"
        );
        let e = read(r#"{"rolling": "sds"}"#).unwrap_err();
        assert!(e.contains("unknown model `sds`"), "{e}");
    }

    #[test]
    fn the_old_flat_keys_are_read_with_a_deprecation_line() {
        let s =
            read(r#"{"rolling": "spring_dashpot", "rolling_stiffness_n_m": 250, "rolling_damping_n_s_m": 0.5}"#)
                .unwrap();
        assert_eq!(
            s.rolling,
            RollingModel::SpringDashpot {
                stiffness_n_m: 250.0,
                damping_n_s_m: 0.5
            }
        );
        let d = s.deprecations();
        assert_eq!(d.len(), 1);
        assert!(
            d[0].contains("deprecated") && d[0].contains(r#""stiffness_n_m": 250.0"#),
            "{d:?}"
        );
        // written back in the new form only
        let v = serde_json::to_value(s).unwrap();
        assert!(v.get("rolling_stiffness_n_m").is_none(), "{v}");
        // under another rolling model they were ignored before and still are, said so
        let s = read(r#"{"rolling_stiffness_n_m": 250}"#).unwrap();
        assert_eq!(s.rolling, RollingModel::ConstantTorque);
        assert!(
            s.deprecations()[0].contains("ignored"),
            "{:?}",
            s.deprecations()
        );
        // the same parameter twice is refused, naming both places
        let e = read(r#"{"rolling": {"type": "spring_dashpot", "stiffness_n_m": 5}, "rolling_stiffness_n_m": 5}"#)
            .unwrap_err();
        assert!(e.contains("rolling_stiffness_n_m: given twice"), "{e}");
        let e = read(r#"{"rolling_stiffnes_n_m": 5}"#).unwrap_err();
        assert!(e.contains("unknown field `rolling_stiffnes_n_m`"), "{e}");
    }

    #[test]
    fn the_composer_adds_the_families_forces() {
        // a Hertz contact sliding at constant speed: the normal force is the
        // Hertz spring less the dashpot, the tangential one the capped Mindlin
        // spring, and each family contributes only through its own apply
        let props = PairProperties {
            e_star: 2.0e6,
            g_star: 0.8e6,
            restitution: 0.5,
            static_friction: 0.3,
            rolling_friction: 0.1,
            surface_energy_j_m2: 0.0,
        };
        let spec = ContactModelSpec {
            normal: NormalModel::Hertz,
            rolling: RollingModel::None,
            ..ContactModelSpec::default()
        };
        let c = PairCoeffs::new(&props, spec);
        let n = Vec3::new(0.0, 0.0, 1.0);
        let inp = ContactInput {
            n,
            delta: 1e-5,
            r_star: 5e-4,
            m_star: 1e-6,
            inv_m_tangential: 3e6,
            damp_dt: 0.0,
            i_red: 1e-13,
            l_i: 1e-3,
            l_j: 1e-3,
            v_rel: Vec3::new(0.01, 0.0, -0.001),
            w_rel: Vec3::ZERO,
            dt: 1e-6,
            creep_dt: 1e-6,
        };
        let mut h = ContactHistory::default();
        let out = interact(&c, &inp, &mut h).unwrap();
        let a = (inp.r_star * inp.delta).sqrt();
        let f_el = 4.0 * props.e_star * a.powi(3) / (3.0 * inp.r_star);
        let c_n = damping::eta_from_restitution(0.5) * (2.0 * props.e_star * a * inp.m_star).sqrt();
        let f_n = f_el + c_n * 0.001;
        assert!(
            (out.force.z - f_n).abs() < 1e-12 * f_n,
            "{} vs {f_n}",
            out.force.z
        );
        // first step: spring −k_t v_t dt with k_t = 8G*a, plus the dashpot
        let k_t = 8.0 * props.g_star * a;
        let c_t = c_n * (4.0 * props.g_star / props.e_star).sqrt();
        let f_t = -(k_t * 0.01 * inp.dt) - c_t * 0.01;
        let f_t = f_t.max(-0.3 * f_n);
        assert!(
            (out.force.x - f_t).abs() < 1e-12 * f_t.abs(),
            "{} vs {f_t}",
            out.force.x
        );
        // the tangential force's torque on i is −l_i n × F_t
        assert!(
            (out.torque_i.y + inp.l_i * f_t).abs() < 1e-18,
            "{:?}",
            out.torque_i
        );
        let spring = -(k_t * 0.01 * inp.dt);
        assert!((h.spring_t.x - spring).abs() < 1e-12 * spring.abs());
    }
}
