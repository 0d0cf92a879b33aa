//! A scenario as a LAMMPS input deck (`remora export lammps`) and a LAMMPS
//! run read back (`remora import lammps`). Pure: takes an [`ExportCase`] and
//! returns the files' text; takes the dump's and the log's text and returns
//! an [`ImportedRun`]. The CLI does the reading and writing.
//!
//! The deck is written for LAMMPS's GRANULAR package as Debian ships it
//! (29 Sep 2021): `pair_style granular` and `fix wall/gran granular`, one
//! `run` (this build's `fix wall/gran` maps the tsuji restitution to its
//! damping again at every `run`, so a second run damps the walls wrongly),
//! the paste placed by Remora in a data file (no `fix pour`: it inserts
//! top-biased layers and inserts again at every run), the moduli passed so
//! that both LAMMPS's pair mixing and its wall mixing give Remora's E*
//! (ν = 0 and E = 2E*: E/(2(1 − ν²)) for pairs and the wall's E/(2(1 − ν)),
//! the bug of LAMMPS issue 4141, are then the same), the tangential
//! stiffness 8G* given explicitly, and Remora's incremental tangential
//! spring (`mindlin/force`).

use super::contact::{
    DampingModel, FrictionLoad, JkrBreak, NormalModel, PairCoeffs, RollingModel, TangentialModel,
    TwistingModel,
};
use super::scenarios::{ExportCase, ExportProtocol, ImportedRun, ScenarioError, Series};
use super::vec3::Vec3;
use super::walls::{Rotation, WallShape};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write;

/// The file names of an export.
pub const DECK_FILE: &str = "in.remora";
pub const DATA_FILE: &str = "particles.data";
pub const MANIFEST_FILE: &str = "remora-export.json";
pub const DUMP_FILE: &str = "final.dump";
pub const LOG_FILE: &str = "log.lammps";
/// The press plate's force over time, written by a deck with a press.
pub const PRESS_FILE: &str = "press_force.txt";
/// A pull-off's trace (time, force, separation at every step).
pub const PULL_FILE: &str = "pulloff_trace.txt";
/// The format tag of [`MANIFEST_FILE`].
pub const FORMAT: &str = "remora.lammps-export/1";

/// The largest time step LAMMPS runs these soft, sticky contacts at
/// (fraction of the Rayleigh time; the peer's README: unstable at 0.2, clean
/// at 0.05, explicit dashpots).
pub const LAMMPS_MAX_FRACTION: f64 = 0.05;

/// How often the deck samples the paste mass and removes dropped particles (s),
/// as the engine's turn tests do.
const SAMPLE_S: f64 = 0.002;

/// The files of an exported deck, and what it does differently from Remora.
#[derive(Debug, Clone)]
pub struct Deck {
    /// (file name, contents).
    pub files: Vec<(String, String)>,
    pub time_step_s: f64,
    pub steps: u64,
    /// Paste particles, and the frozen spheres standing for a wall (0 without).
    pub atoms: usize,
    pub layer_atoms: usize,
    /// Where LAMMPS's families compute something other than Remora's.
    pub approximations: Vec<String>,
    /// Where the protocol differs from the engine's run of the spec.
    pub differences: Vec<String>,
}

/// Something in a LAMMPS run's files that cannot be read back.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{file}: {why}")]
    File { file: String, why: String },
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}

fn file_err(file: &str, why: impl std::fmt::Display) -> ImportError {
    ImportError::File {
        file: file.into(),
        why: why.to_string(),
    }
}

fn refuse(field: &str, why: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::field(field, why)
}

/// `pair_coeff`/`fix wall/gran` model words for one material pair: LAMMPS's
/// families with Remora's parameters, or a refusal naming the family it
/// lacks. `what` names the pair in messages; `restitution` is the pair's.
fn model_words(c: &PairCoeffs, restitution: f64, what: &str) -> Result<String, ScenarioError> {
    let spec = &c.spec;
    let field = |f: &str| format!("contact_model.{f}");
    let e_arg = 2.0 * c.normal.e_star;
    let mut w = match c.normal.model {
        NormalModel::Jkr => {
            if spec.jkr_break == JkrBreak::EdemEq3 {
                return Err(refuse(
                    &field("jkr_break"),
                    format!(
                        "{what}: LAMMPS's jkr lets go at the force minimum; use `force_minimum`"
                    ),
                ));
            }
            format!("jkr {e_arg:e} {restitution} 0.0 {:e}", c.normal.gamma)
        }
        NormalModel::Hertz => format!("hertz/material {e_arg:e} {restitution} 0.0"),
    };
    match spec.damping {
        DampingModel::EdemRestitution => w.push_str(" damping tsuji"),
        DampingModel::None => {
            return Err(refuse(
                &field("damping"),
                format!("{what}: undamped contacts are not exported"),
            ))
        }
    }
    if !spec.neck.is_none() {
        return Err(refuse(
            &field("neck"),
            format!("{what}: LAMMPS has no flowing-neck (viscous_creep) normal family"),
        ));
    }
    if c.normal.model == NormalModel::Jkr && spec.friction_load == FrictionLoad::NormalForce {
        return Err(refuse(
            &field("friction_load"),
            format!("{what}: LAMMPS caps JKR friction with |F_n,el + 2F_pulloff|; use `normal_plus2_pulloff`"),
        ));
    }
    match spec.tangential {
        TangentialModel::Mindlin => {
            let ratio = c.damping.tangential_ratio;
            write!(
                w,
                " tangential mindlin/force {:e} {ratio} {}",
                8.0 * c.tangential.g_star,
                c.tangential.mu
            )
            .ok();
        }
        TangentialModel::None => w.push_str(" tangential linear_nohistory 0.0 0.0"),
        TangentialModel::MaxwellCreep { .. } => {
            return Err(refuse(
                &field("tangential"),
                format!("{what}: LAMMPS has no Maxwell-creep tangential family"),
            ))
        }
    }
    match spec.rolling {
        RollingModel::SpringDashpot {
            stiffness_n_m,
            damping_n_s_m,
        } => {
            write!(
                w,
                " rolling sds {stiffness_n_m} {damping_n_s_m} {}",
                c.rolling.mu_r
            )
            .ok();
        }
        RollingModel::None => {}
        RollingModel::ConstantTorque => {
            return Err(refuse(
                &field("rolling"),
                format!("{what}: LAMMPS has no constant-torque (EDEM type A) rolling family; use `spring_dashpot` (LAMMPS sds) or `none`"),
            ))
        }
    }
    if spec.twisting == TwistingModel::Marshall {
        w.push_str(" twisting marshall");
    }
    Ok(w)
}

/// `pair_coeff` words for paste of mean radius `paste_r` against a layer
/// sphere of radius `layer_r` standing for a wall (see [`ParticleLayer`]):
/// the wall pair's coefficients scaled so that one such contact is the
/// sphere–plane contact. With f = R*/R = r/(R + r), E* → E*/√f and γ → γ/f
/// leave JKR's whole force–overlap curve unchanged (δ is the same at a
/// contact radius √f·a, and the force with it), k_t → k_t/√f and the tsuji
/// dashpot (∝ √(m*·E*a)) follow, and the rolling spring and dashpot
/// (torque ∝ k R*²) and its limit (∝ μ_r R*) take 1/f² and 1/f.
///
/// [`ParticleLayer`]: super::scenarios::ParticleLayer
fn layer_words(
    c: &PairCoeffs,
    restitution: f64,
    what: &str,
    paste_r: f64,
    layer_r: f64,
) -> Result<String, ScenarioError> {
    let f = layer_r / (paste_r + layer_r);
    let mut s = *c;
    s.normal.e_star /= f.sqrt();
    s.normal.gamma /= f;
    s.tangential.g_star /= f.sqrt();
    s.rolling.mu_r /= f;
    if let RollingModel::SpringDashpot {
        stiffness_n_m,
        damping_n_s_m,
    } = &mut s.spec.rolling
    {
        *stiffness_n_m /= f * f;
        *damping_n_s_m /= f * f;
    }
    model_words(&s, restitution, what)
}

/// One contact's geometry for [`as_sds`]: the distance from the first
/// body's centre to the contact (m), the effective radius R* (m) and the
/// reduced rotational inertia (kg·m²).
#[derive(Debug, Clone, Copy)]
struct RollGeometry {
    l_i: f64,
    r_star: f64,
    i_red: f64,
}

/// `c` with a `constant_torque` rolling family put as LAMMPS's `sds` that
/// gives the same torques on a contact of geometry `g` at the engine's time
/// step `dt`: rolling, EDEM type A's μ_r F_crit l_i is sds's cap
/// μ_r' F_crit R* with μ_r' = μ_r l_i/R*; at rest, the engine's stick stage
/// (rotational stiffness k_θ and dashpot c_θ, [`constant_torque_stick`]) is
/// sds's spring and dashpot on the rolling displacement R*θ: k_r = k_θ/R*²,
/// γ_r = c_θ/R*². Other families are returned as they are.
///
/// [`constant_torque_stick`]: super::contact::rolling::constant_torque_stick
fn as_sds(c: &PairCoeffs, g: RollGeometry, dt: f64) -> PairCoeffs {
    let mut s = *c;
    if s.spec.rolling == RollingModel::ConstantTorque {
        let (k, damp) = super::contact::rolling::constant_torque_stick(g.i_red, dt);
        let r2 = g.r_star * g.r_star;
        s.spec.rolling = RollingModel::SpringDashpot {
            stiffness_n_m: k / r2,
            damping_n_s_m: damp / r2,
        };
        s.rolling.mu_r *= g.l_i / g.r_star;
    }
    s
}

/// The `fix move` that turns the frozen layer (group `tape`) by `rot` at
/// its constant rate: LAMMPS's own rotation (positions, velocities and the
/// spheres' spin), for a run of exactly the turn's duration.
fn layer_turn_fix(rot: &Rotation) -> String {
    let a = rot.angle_deg.to_radians();
    let k = Vec3::from_array(rot.axis).normalized() * a.signum();
    let period = 2.0 * PI * rot.duration_s / a.abs();
    let p = rot.pivot;
    format!(
        "fix turn_tape tape move rotate {:e} {:e} {:e} {:e} {:e} {:e} {period:e} units box\n",
        p[0], p[1], p[2], k.x, k.y, k.z
    )
}

/// The height of body point `c` turned by `rot` through θ is
/// a + b cos θ + s sin θ: returns (a, b, s). Rodrigues about the unit axis k
/// through the pivot p, d = c − p: p + d cos θ + (k × d) sin θ + k (k·d)(1 − cos θ).
fn turned_z(c: [f64; 3], rot: &Rotation) -> (f64, f64, f64) {
    let k = Vec3::from_array(rot.axis).normalized();
    let p = Vec3::from_array(rot.pivot);
    let d = Vec3::from_array(c) - p;
    (p.z + k.z * k.dot(d), d.z - k.z * k.dot(d), k.cross(d).z)
}

/// LAMMPS variables for the lowest z (m) of `corners` (body frame) turned
/// by `rot` at the angle held in the LAMMPS variable `theta`: one per corner,
/// then their running minimum; the last one defined is `name`.
fn lowest_z_vars(corners: &[[f64; 3]], rot: &Rotation, theta: &str, name: &str) -> String {
    let mut out = String::new();
    let mut last = String::new();
    for (i, &c) in corners.iter().enumerate() {
        let (a, b, s) = turned_z(c, rot);
        writeln!(
            out,
            "variable {name}_c{i} equal \"{a:e}+({b:e})*cos({theta})+({s:e})*sin({theta})\""
        )
        .ok();
        let this = format!("v_{name}_c{i}");
        if last.is_empty() {
            last = this;
        } else {
            // min(x, y) = (x + y − |x − y|)/2: this LAMMPS has no min()
            writeln!(
                out,
                "variable {name}_m{i} equal \"0.5*({last}+{this}-abs({last}-{this}))\""
            )
            .ok();
            last = format!("v_{name}_m{i}");
        }
    }
    writeln!(out, "variable {name} equal \"{last}\"").ok();
    out
}

/// LAMMPS's `time` past `start` (s), held at `dur` once that is over and
/// 0 before: the distance a ramp of unit speed has gone.
fn ramp_expr(start: f64, dur: f64) -> String {
    let end = start + dur;
    format!("((time>={end:e})*{dur:e}+(time>{start:e})*(time<{end:e})*(time-{start:e}))")
}

/// A rotation's angle (rad) at LAMMPS's `time`, starting at `t0` (s).
fn angle_expr(rot: &Rotation, t0: f64) -> String {
    let a = rot.angle_deg.to_radians();
    let (s, e) = (t0 + rot.start_s, t0 + rot.start_s + rot.duration_s);
    format!(
        "{a:e}*((time>={e:e})+(time>{s:e})*(time<{e:e})*(time-{s:e})/{:e})",
        rot.duration_s
    )
}

/// Writes the deck for `case`.
pub fn write_deck(case: &ExportCase) -> Result<Deck, ScenarioError> {
    let sim = &case.sim;
    let set = &sim.materials;
    let p = &sim.state.particles;
    if p.is_empty() {
        return Err(refuse("paste_mass_g", "no particles to export"));
    }
    let mut approximations = vec![
        "damping: LAMMPS's tsuji law c = α(e)·√(m*·(4/3)E*a) in place of EDEM's 2√(5/6)|β(e)|·√(m*·2E*a) for the same restitution e; both are fitted to a Hertzian impact of that restitution, and their coefficients differ by √5|β|/α (1.44 at e = 0.03)".to_string(),
        "the dashpots are integrated explicitly (LAMMPS); Remora's default integrates the tangential and rolling dashpots implicitly per contact".to_string(),
    ];
    // atom types: one per particle material, in the order they appear
    let mut types: Vec<u16> = Vec::new();
    for &m in &p.material {
        if !types.contains(&m) {
            types.push(m);
        }
    }
    let name = |m: u16| set.materials[m as usize].name.clone();
    let restitution = |a: u16, b: u16| -> Result<f64, ScenarioError> {
        set.interaction(&name(a), &name(b))
            .map(|i| i.restitution)
            .map_err(|e| refuse("material_set", e))
    };
    // the time step: the spec's, at most LAMMPS's stable fraction
    let max_dt = LAMMPS_MAX_FRACTION * case.ts.rayleigh_time_s;
    let dt = case.ts.dt_s.min(max_dt);
    if dt < case.ts.dt_s {
        approximations.push(format!(
            "time step {dt:.4e} s ({LAMMPS_MAX_FRACTION} of the Rayleigh time) in place of the spec's {:.4e} s ({}): LAMMPS's explicit dashpots are unstable here at larger steps",
            case.ts.dt_s, case.ts.fraction
        ));
    }
    let duration = case.protocol.duration_s();
    let steps = (duration / dt).ceil() as u64;
    let every = ((SAMPLE_S / dt).round() as u64).max(1);
    let r_max = p.radius.iter().copied().fold(0.0, f64::max);

    // the box: everything the run can reach, with a margin
    let margin = 4.0 * r_max;
    let (lo, hi) = match &case.protocol {
        ExportProtocol::TurnHold {
            rotation, corners, ..
        } => {
            let piv = Vec3::from_array(rotation.pivot);
            let reach = p
                .pos
                .iter()
                .zip(&p.radius)
                .map(|(x, r)| (*x - piv).norm() + r)
                .chain(corners.iter().map(|&c| (Vec3::from_array(c) - piv).norm()))
                .chain(
                    case.layer
                        .iter()
                        .flat_map(|l| l.centers.iter().map(|c| (*c - piv).norm() + l.radius)),
                )
                .fold(0.0, f64::max)
                + margin;
            let l = Vec3::new(reach, reach, reach);
            (piv - l, piv + l)
        }
        ExportProtocol::Settle { .. } | ExportProtocol::Pull { .. } => {
            let mut lo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
            let mut hi = -lo;
            for (x, r) in p.pos.iter().zip(&p.radius) {
                lo = Vec3::new(lo.x.min(x.x - r), lo.y.min(x.y - r), lo.z.min(x.z - r));
                hi = Vec3::new(hi.x.max(x.x + r), hi.y.max(x.y + r), hi.z.max(x.z + r));
            }
            for w in &case.walls {
                if let WallShape::Tube { base, radius, .. } = &w.shape {
                    lo = Vec3::new(
                        lo.x.min(base[0] - radius),
                        lo.y.min(base[1] - radius),
                        lo.z.min(base[2]),
                    );
                    hi = Vec3::new(hi.x.max(base[0] + radius), hi.y.max(base[1] + radius), hi.z);
                }
                if let WallShape::Plane { point, .. } = &w.shape {
                    lo = Vec3::new(lo.x, lo.y, lo.z.min(point[2]));
                }
            }
            let m = Vec3::new(margin, margin, margin);
            (lo - m, hi + m)
        }
    };

    // the data file: Remora's particles as placed, ids by Particles::id + 1
    let mut data = String::new();
    writeln!(
        data,
        "LAMMPS data file written by remora export lammps ({} seed {}); SI units",
        case.kind, case.seed
    )
    .ok();
    writeln!(data).ok();
    let layer = case.layer.as_ref();
    let layer_n = layer.map_or(0, |l| l.centers.len());
    // the layer's type comes after the paste's
    let layer_type = types.len() + 1;
    writeln!(data, "{} atoms", p.len() + layer_n).ok();
    writeln!(
        data,
        "{} atom types",
        types.len() + usize::from(layer.is_some())
    )
    .ok();
    writeln!(data).ok();
    writeln!(data, "{:.12e} {:.12e} xlo xhi", lo.x, hi.x).ok();
    writeln!(data, "{:.12e} {:.12e} ylo yhi", lo.y, hi.y).ok();
    writeln!(data, "{:.12e} {:.12e} zlo zhi", lo.z, hi.z).ok();
    writeln!(data).ok();
    writeln!(data, "Atoms # sphere").ok();
    writeln!(data).ok();
    for i in 0..p.len() {
        let t = types.iter().position(|&m| m == p.material[i]).unwrap_or(0) + 1;
        let r = p.radius[i];
        let density = p.mass[i] / (4.0 / 3.0 * PI * r * r * r);
        let x = p.pos[i];
        writeln!(
            data,
            "{} {t} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            p.id[i] + 1,
            2.0 * r,
            density,
            x.x,
            x.y,
            x.z
        )
        .ok();
    }
    // the layer: ids after the paste's, so a dump of the paste never names one
    let first_layer_id = p.id.iter().copied().max().unwrap_or(0) as usize + 2;
    if let Some(l) = layer {
        // heavy, so that a contact's reduced mass is the paste particle's, as at a wall
        let density = 1e3
            * p.mass
                .iter()
                .zip(&p.radius)
                .map(|(m, r)| m / (4.0 / 3.0 * PI * r * r * r))
                .fold(0.0, f64::max);
        for (k, c) in l.centers.iter().enumerate() {
            writeln!(
                data,
                "{} {layer_type} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
                first_layer_id + k,
                2.0 * l.radius,
                density,
                c.x,
                c.y,
                c.z
            )
            .ok();
        }
    }
    writeln!(data).ok();
    writeln!(data, "Velocities").ok();
    writeln!(data).ok();
    for i in 0..p.len() {
        let (v, w) = (p.vel[i], p.omega[i]);
        writeln!(
            data,
            "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            p.id[i] + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        )
        .ok();
    }
    for k in 0..layer_n {
        writeln!(data, "{} 0 0 0 0 0 0", first_layer_id + k).ok();
    }

    if let Some(l) = layer {
        let w = &case.walls[l.wall];
        approximations.push(format!(
            "the {} wall is {} frozen spheres of radius {:.3} mm, {:.3} mm apart, centred their radius under its surface and moved with it: their union's surface rises at most {:.3} mm above the wall's and dips at most {:.3} mm below it between spheres",
            w.material,
            l.centers.len(),
            1e3 * l.radius,
            1e3 * l.spacing,
            1e3 * l.rise_m,
            1e3 * l.dip_m
        ));
        approximations.push(format!(
            "each paste–layer contact is scaled to a sphere–plane contact of the paste's mean radius {:.3} mm (E*, γ, k_t and the rolling terms; exact at that radius), but a particle seated between layer spheres touches two to four of them at oblique normals, so near the adhesion at which paste starts to fall the two codes part (README, \"LAMMPS export\")",
            1e3 * l.paste_radius
        ));
    }
    // the deck
    let mut d = String::new();
    writeln!(
        d,
        "# {} (seed {}) exported by remora export lammps ({})",
        case.kind,
        case.seed,
        super::ENGINE_VERSION
    )
    .ok();
    writeln!(
        d,
        "# Run: lmp -in {DECK_FILE}   or   mpirun -np P lmp -in {DECK_FILE}"
    )
    .ok();
    writeln!(d, "# then: remora import lammps THIS_FOLDER").ok();
    writeln!(
        d,
        "# {} particles, dt {dt:e} s, {steps} steps ({duration} s simulated)",
        p.len()
    )
    .ok();
    for a in approximations.iter().chain(&case.differences) {
        writeln!(d, "# differs from Remora: {a}").ok();
    }
    d.push_str(
        "units si\natom_style sphere\natom_modify map array\nboundary f f f\nnewton off\ncomm_modify vel yes\n",
    );
    writeln!(d, "read_data {DATA_FILE}").ok();
    d.push_str("# moduli: E = 2E* with nu = 0, so that the pair mixing E/(2(1-nu^2)) and the wall's\n# E/(2(1-nu)) (LAMMPS issue 4141) both give Remora's E*; k_t = 8G* given explicitly\n");
    d.push_str("pair_style granular\n");
    // each type's mean radius and rotational inertia, for constant_torque as sds
    let mean_of = |m: u16| {
        let (mut r, mut i, mut n) = (0.0, 0.0, 0.0);
        for k in 0..p.len() {
            if p.material[k] == m {
                r += p.radius[k];
                i += p.inertia[k];
                n += 1.0;
            }
        }
        (r / n, i / n)
    };
    let wall_roll = |m: u16| {
        let (r, i) = mean_of(m);
        RollGeometry {
            l_i: r,
            r_star: r,
            i_red: i,
        }
    };
    let stick_dt = case.ts.dt_s;
    let constant_torque = p
        .material
        .first()
        .and_then(|&m| sim.pair_coeffs(m, m))
        .is_some_and(|c| c.spec.rolling == RollingModel::ConstantTorque);
    if constant_torque {
        approximations.push(format!(
            "rolling: constant_torque (EDEM type A) as LAMMPS's sds with the same torques at each type's mean radius: rolling, the cap μ_r F_crit R is sds's μ_r' F_crit R* (μ_r' = μ_r R/R*); at rest, the engine's stick stage (stiffness 0.02 I_red/dt², damping ratio 0.5, at the engine's dt {stick_dt:.4e} s) is sds's spring and dashpot; exact for equal spheres and a sphere on a wall but for the engine's lever arm r − δ/2, a few per cent shorter under load"
        ));
    }
    for (a, &ma) in types.iter().enumerate() {
        for (b, &mb) in types.iter().enumerate().skip(a) {
            let c = sim.pair_coeffs(ma, mb).ok_or_else(|| {
                refuse(
                    "material_set",
                    format!("no interaction {}/{}", name(ma), name(mb)),
                )
            })?;
            let ((ra, ia), (rb, ib)) = (mean_of(ma), mean_of(mb));
            let g = RollGeometry {
                l_i: ra,
                r_star: ra * rb / (ra + rb),
                i_red: ia * ib / (ia + ib),
            };
            let words = model_words(
                &as_sds(c, g, stick_dt),
                restitution(ma, mb)?,
                &format!("{}/{}", name(ma), name(mb)),
            )?;
            writeln!(d, "pair_coeff {} {} {words}", a + 1, b + 1).ok();
        }
    }
    if let Some(l) = layer {
        let w = &case.walls[l.wall];
        let wm = set
            .material_index(&w.material)
            .map_err(|e| refuse("material_set", e))? as u16;
        let mut first = String::new();
        for (k, &m) in types.iter().enumerate() {
            let c = sim.wall_pair_coeffs(l.wall, m).ok_or_else(|| {
                refuse(
                    "material_set",
                    format!("no interaction {}/{}", name(m), w.material),
                )
            })?;
            let words = layer_words(
                &as_sds(c, wall_roll(m), stick_dt),
                restitution(m, wm)?,
                &format!("{}/{}", name(m), w.material),
                l.paste_radius,
                l.radius,
            )?;
            writeln!(d, "pair_coeff {} {layer_type} {words}", k + 1).ok();
            if first.is_empty() {
                first = words;
            }
        }
        // never computed (excluded below), but LAMMPS wants every pair set
        writeln!(d, "pair_coeff {layer_type} {layer_type} {first}").ok();
    }
    writeln!(d, "timestep {dt:e}").ok();
    writeln!(d, "neighbor {:e} bin", 0.25 * r_max).ok();
    d.push_str("neigh_modify delay 0 every 1 check yes\n");
    for (k, _) in types.iter().enumerate() {
        writeln!(d, "group t{} type {}", k + 1, k + 1).ok();
    }
    writeln!(
        d,
        "group paste type {}",
        (1..=types.len())
            .map(|t| t.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    )
    .ok();
    if layer.is_some() {
        writeln!(d, "group tape type {layer_type}").ok();
        writeln!(d, "neigh_modify exclude type {layer_type} {layer_type}").ok();
    }
    if let ExportProtocol::Pull {
        approach_s,
        retract_s,
        velocities,
        ..
    } = &case.protocol
    {
        // displacement control: each sphere moves at its velocity, then back
        for (i, v) in velocities.iter().enumerate() {
            let id = p.id[i] + 1;
            writeln!(d, "group d{id} id {id}").ok();
            let (mut disp, mut vel) = (Vec::new(), Vec::new());
            for (c, &vc) in v.iter().enumerate() {
                if vc == 0.0 {
                    disp.push("NULL".to_string());
                    vel.push("NULL".to_string());
                    continue;
                }
                let axis = ["x", "y", "z"][c];
                writeln!(
                    d,
                    "variable d{axis}{id} equal \"({vc:e})*{}-({vc:e})*{}\"",
                    ramp_expr(0.0, *approach_s),
                    ramp_expr(*approach_s, *retract_s)
                )
                .ok();
                writeln!(
                    d,
                    "variable v{axis}{id} equal \"({vc:e})*((time<={approach_s:e})-(time>{approach_s:e}))\""
                )
                .ok();
                disp.push(format!("v_d{axis}{id}"));
                vel.push(format!("v_v{axis}{id}"));
            }
            writeln!(
                d,
                "fix move{id} d{id} move variable {} {}",
                disp.join(" "),
                vel.join(" ")
            )
            .ok();
        }
    } else {
        d.push_str("fix integ paste nve/sphere\n");
    }
    let g = sim.config.gravity;
    let gn = g.norm();
    if gn > 0.0 {
        writeln!(
            d,
            "fix grav paste gravity {gn} vector {:e} {:e} {:e}",
            g.x / gn,
            g.y / gn,
            g.z / gn
        )
        .ok();
    }
    // walls
    let (turn_wall, turn, press) = match &case.protocol {
        ExportProtocol::TurnHold {
            wall,
            rotation,
            press,
            ..
        } => (
            Some(*wall),
            Some((rotation, case.protocol.turn_start_s())),
            press.as_ref(),
        ),
        ExportProtocol::Settle { .. } | ExportProtocol::Pull { .. } => (None, None, None),
    };
    // the press plate's fixes (one per paste type), gone once it is up
    let mut press_fixes: Vec<String> = Vec::new();
    let mut layer_turn: Option<(&Rotation, f64)> = None;
    let mut gran_walls = false;
    for (wi, w) in case.walls.iter().enumerate() {
        let wm = set
            .material_index(&w.material)
            .map_err(|e| refuse("material_set", e))? as u16;
        let turning = turn_wall == Some(wi);
        let pressing = press.filter(|pr| pr.wall == wi);
        if let Some(pr) = pressing {
            let [down, hold, _] = pr.phases_s();
            let t0 = case.protocol.turn_start_s() - pr.duration_s();
            writeln!(
                d,
                "variable dz{wi} equal \"-{:e}*{}+{:e}*{}\"",
                pr.speed_m_s,
                ramp_expr(t0, down),
                pr.lift_speed_m_s,
                ramp_expr(t0 + down + hold, pr.phases_s()[2])
            )
            .ok();
        }
        if turning {
            let (rot, t0) = turn.expect("a turn");
            writeln!(d, "variable theta{wi} equal \"{}\"", angle_expr(rot, t0)).ok();
        }
        if layer.is_some_and(|l| l.wall == wi) {
            // the wall is the frozen layer: still, or turned by fix move
            // during a run of its own (see the runs below)
            if turning {
                layer_turn = turn;
            }
            continue;
        }
        let rotate = |rot: &Rotation| {
            format!(
                " rotate v_theta{wi} {:e} {:e} {:e} {:e} {:e} {:e}",
                rot.pivot[0], rot.pivot[1], rot.pivot[2], rot.axis[0], rot.axis[1], rot.axis[2]
            )
        };
        let style = match &w.shape {
            WallShape::Plane { point, normal } if !turning => {
                let n = Vec3::from_array(*normal).normalized();
                let axis = [(n.x, "xplane", point[0]), (n.y, "yplane", point[1]), (n.z, "zplane", point[2])];
                match axis.iter().find(|(c, _, _)| (c.abs() - 1.0).abs() < 1e-12) {
                    Some((c, s, at)) if *c > 0.0 => format!("{s} {at:e} NULL"),
                    Some((_, s, at)) => format!("{s} NULL {at:e}"),
                    None => {
                        writeln!(
                            d,
                            "region wall{wi} plane {:e} {:e} {:e} {:e} {:e} {:e} side in units box",
                            point[0], point[1], point[2], n.x, n.y, n.z
                        )
                        .ok();
                        format!("region wall{wi}")
                    }
                }
            }
            WallShape::Tube { base, axis, radius, .. } if !turning => {
                let a = Vec3::from_array(*axis).normalized();
                if base[0] != 0.0 || base[1] != 0.0 || (a.z - 1.0).abs() > 1e-12 {
                    return Err(refuse(
                        "walls",
                        "a tube is exported only on the z axis (LAMMPS's zcylinder)",
                    ));
                }
                format!("zcylinder {radius:e}")
            }
            WallShape::Rectangle {
                center,
                normal,
                u_axis,
                half_extents: [hx, hy],
            } => {
                if (normal[2].abs() - 1.0).abs() > 1e-12 || (u_axis[0] - 1.0).abs() > 1e-12 {
                    return Err(refuse(
                        "walls",
                        "a rectangle is exported only lying in the x-y plane, facing +z or -z",
                    ));
                }
                if pressing.is_some() && (turning || normal[2] > 0.0) {
                    return Err(refuse("press", "the press plate must face down and not turn"));
                }
                // a slab one particle radius thick behind the plate
                let t = r_max;
                let (z_lo, z_hi) = if normal[2] > 0.0 {
                    (center[2] - t, center[2])
                } else {
                    (center[2], center[2] + t)
                };
                let motion = if turning {
                    rotate(turn.expect("a turn").0)
                } else if pressing.is_some() {
                    format!(" move NULL NULL v_dz{wi}")
                } else {
                    String::new()
                };
                writeln!(
                    d,
                    "region wall{wi} block {:e} {:e} {:e} {:e} {:e} {:e} side out units box{motion}",
                    center[0] - hx,
                    center[0] + hx,
                    center[1] - hy,
                    center[1] + hy,
                    z_lo,
                    z_hi,
                )
                .ok();
                format!("region wall{wi}")
            }
            other => {
                return Err(refuse(
                    "walls",
                    format!(
                        "a {} wall is not exported yet (exported: planes, a tube on the z axis, a plate)",
                        match other {
                            WallShape::Sphere { .. } => "sphere",
                            WallShape::Ribbed { .. } => "ribbed tape",
                            WallShape::Mesh { .. } => "mesh",
                            _ => "turning plane or tube",
                        }
                    ),
                ))
            }
        };
        for (k, &m) in types.iter().enumerate() {
            let c = sim.wall_pair_coeffs(wi, m).ok_or_else(|| {
                refuse(
                    "material_set",
                    format!("no interaction {}/{}", name(m), w.material),
                )
            })?;
            let words = model_words(
                &as_sds(c, wall_roll(m), stick_dt),
                restitution(m, wm)?,
                &format!("{}/{}", name(m), w.material),
            )?;
            let fix = if style.starts_with("region") {
                "wall/gran/region"
            } else {
                "wall/gran"
            };
            let id = format!("wall{wi}_t{}", k + 1);
            // the press's contact forces on each particle, to sum
            let contacts = if pressing.is_some() {
                press_fixes.push(id.clone());
                " contacts"
            } else {
                gran_walls = true;
                ""
            };
            writeln!(
                d,
                "fix {id} t{} {fix} granular {words} {style}{contacts}",
                k + 1
            )
            .ok();
        }
    }
    // the force the paste puts on the press plate (minus the plate's on the
    // paste, column 4 of each fix's contacts), every 10 steps as the engine
    // samples it, into a file of its own
    if !press_fixes.is_empty() {
        let mut sum = Vec::new();
        for id in &press_fixes {
            writeln!(d, "compute f_{id} paste reduce sum f_{id}[4]").ok();
            sum.push(format!("c_f_{id}"));
        }
        writeln!(
            d,
            "variable press_force equal \"-({})\"\nfix press_force all ave/time 10 1 10 v_press_force file {PRESS_FILE}",
            sum.join("+")
        )
        .ok();
    }
    // dropped particles: removed once below the turning wall's lowest corner less the margin
    if let ExportProtocol::TurnHold {
        rotation,
        corners,
        drop_margin_m,
        wall,
        ..
    } = &case.protocol
    {
        d.push_str(&lowest_z_vars(
            corners,
            rotation,
            &format!("v_theta{wall}"),
            "zlow",
        ));
        writeln!(d, "variable zcut equal \"v_zlow-{drop_margin_m:e}\"").ok();
        d.push_str("region dropped plane 0 0 0 0 0 -1 side in units box move NULL NULL v_zcut\n");
        writeln!(
            d,
            "fix drop paste evaporate {every} {} dropped {}",
            p.len().max(1),
            case.seed.max(1)
        )
        .ok();
    }
    if let ExportProtocol::Pull { probe, pair, .. } = &case.protocol {
        // the probe's force along x and the surfaces' separation, every step
        let id = p.id[*probe] + 1;
        let sep = if *pair {
            let (a, b) = (p.id[0] + 1, p.id[1] + 1);
            format!("x[{b}]-x[{a}]-{:e}", p.radius[0] + p.radius[1])
        } else {
            format!("x[{id}]-{:e}", p.radius[*probe])
        };
        writeln!(
            d,
            "variable pull_t equal time\nvariable pull_f equal fx[{id}]\nvariable pull_d equal \"{sep}\"\nfix pull_trace all ave/time 1 1 1 v_pull_t v_pull_f v_pull_d file {PULL_FILE} format \" %.17g\""
        )
        .ok();
    }
    d.push_str("variable mres equal mass(paste)\ncompute ke paste ke\n");
    d.push_str("thermo_style custom step time atoms v_mres c_ke cpu\nthermo_modify lost ignore norm no flush yes\n");
    writeln!(d, "thermo {every}").ok();
    match layer_turn {
        // LAMMPS turns the layer at a constant rate from when the fix is
        // made: the settle, the turn and the hold are runs of their own (no
        // `fix wall/gran` here, whose damping a second run would re-map)
        Some((rot, t0)) if !gran_walls => {
            let n1 = (((t0 + rot.start_s) / dt).round() as u64).min(steps);
            let n2 = ((rot.duration_s / dt).round() as u64)
                .max(1)
                .min(steps - n1);
            let n3 = steps - n1 - n2;
            writeln!(d, "run {n1}").ok();
            // the press is up: its fixes go before the next run (whose
            // set-up would re-map their damping)
            if !press_fixes.is_empty() {
                d.push_str("unfix press_force\n");
                for id in &press_fixes {
                    writeln!(d, "uncompute f_{id}\nunfix {id}").ok();
                }
            }
            d.push_str(&layer_turn_fix(rot));
            writeln!(d, "run {n2}").ok();
            d.push_str(
                "unfix turn_tape\nvelocity tape set 0 0 0 units box\nset group tape omega 0 0 0\n",
            );
            if n3 > 0 {
                writeln!(d, "run {n3}").ok();
            }
        }
        Some(_) => {
            return Err(refuse(
                "walls",
                "a turning wall of frozen spheres beside other granular walls is not exported yet",
            ))
        }
        None => {
            writeln!(d, "run {steps}").ok();
        }
    }
    writeln!(
        d,
        "write_dump paste custom {DUMP_FILE} id type x y z vx vy vz radius mass modify sort id"
    )
    .ok();
    Ok(Deck {
        files: vec![(DECK_FILE.into(), d), (DATA_FILE.into(), data)],
        time_step_s: dt,
        steps,
        atoms: p.len(),
        layer_atoms: layer_n,
        approximations,
        differences: case.differences.clone(),
    })
}

/// Reads a `write_dump ... custom` file: every atom's id (LAMMPS's, from 1)
/// with its position and velocity, by Remora's particle id (LAMMPS id − 1).
pub fn parse_dump(text: &str) -> Result<HashMap<u32, (Vec3, Vec3)>, ImportError> {
    let f = DUMP_FILE;
    let mut lines = text.lines().enumerate();
    let mut out = HashMap::new();
    while let Some((k, l)) = lines.next() {
        let Some(cols) = l.strip_prefix("ITEM: ATOMS") else {
            continue;
        };
        let cols: Vec<&str> = cols.split_whitespace().collect();
        let at = |c: &str| cols.iter().position(|x| *x == c);
        let (Some(id), Some(x), Some(y), Some(z)) = (at("id"), at("x"), at("y"), at("z")) else {
            return Err(file_err(
                f,
                format!("line {}: the atoms need columns id x y z", k + 1),
            ));
        };
        let v = (at("vx"), at("vy"), at("vz"));
        for (k, l) in lines.by_ref() {
            if l.starts_with("ITEM:") {
                break;
            }
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.is_empty() {
                continue;
            }
            let num = |i: usize| -> Result<f64, ImportError> {
                w.get(i).and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| {
                    file_err(
                        f,
                        format!("line {}: column {} is not a number", k + 1, i + 1),
                    )
                })
            };
            let idv = w
                .get(id)
                .and_then(|s| s.parse::<u32>().ok())
                .filter(|&i| i >= 1)
                .ok_or_else(|| {
                    file_err(
                        f,
                        format!("line {}: the id is not a positive integer", k + 1),
                    )
                })?;
            let pos = Vec3::new(num(x)?, num(y)?, num(z)?);
            let vel = match v {
                (Some(a), Some(b), Some(c)) => Vec3::new(num(a)?, num(b)?, num(c)?),
                _ => Vec3::ZERO,
            };
            if !pos.is_finite() {
                return Err(file_err(
                    f,
                    format!("line {}: atom {idv} has a non-finite position", k + 1),
                ));
            }
            if out.insert(idv - 1, (pos, vel)).is_some() {
                return Err(file_err(f, format!("line {}: atom {idv} twice", k + 1)));
            }
        }
        return Ok(out);
    }
    Err(file_err(
        f,
        "no `ITEM: ATOMS` section (was the run finished? the deck writes it last)",
    ))
}

/// What a LAMMPS log says about the run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LogInfo {
    /// The version line, e.g. `LAMMPS (29 Sep 2021 - Update 2)`.
    pub version: String,
    /// Simulated time at the last thermo row (s).
    pub time_s: f64,
    pub steps: u64,
    /// The run's loop time (s).
    pub loop_s: f64,
    /// `v_mres` over `Time`: the paste mass left (kg).
    pub mass: Series,
}

/// Reads a LAMMPS log of the deck's runs: the thermo rows (`Step Time
/// Atoms v_mres ...`) and the loop time.
pub fn parse_log(text: &str) -> Result<LogInfo, ImportError> {
    let f = LOG_FILE;
    let mut info = LogInfo::default();
    let mut header: Option<Vec<String>> = None;
    let mut finished = false;
    for (k, l) in text.lines().enumerate() {
        let t = l.trim();
        if info.version.is_empty() && t.starts_with("LAMMPS (") {
            info.version = t.to_string();
        }
        if t.starts_with("Step ") && t.contains("Time") {
            // a run begins (a deck may hold several, one after the other)
            header = Some(t.split_whitespace().map(String::from).collect());
            finished = false;
            continue;
        }
        if let Some(rest) = t.strip_prefix("Loop time of ") {
            info.loop_s += rest
                .split_whitespace()
                .next()
                .and_then(|s| s.parse::<f64>().ok())
                .unwrap_or(0.0);
            finished = true;
            header = None;
            continue;
        }
        if let Some(h) = &header {
            let w: Vec<&str> = t.split_whitespace().collect();
            if w.len() != h.len() || !w[0].chars().all(|c| c.is_ascii_digit()) {
                if t.starts_with("ERROR") {
                    return Err(file_err(f, format!("line {}: LAMMPS stopped: {t}", k + 1)));
                }
                continue;
            }
            let col = |name: &str| {
                h.iter()
                    .position(|c| c == name)
                    .and_then(|i| w[i].parse::<f64>().ok())
            };
            let step: u64 = w[0].parse().unwrap_or(info.steps);
            // the next run repeats the last row of the one before
            if step == info.steps && !info.mass.t_s.is_empty() {
                continue;
            }
            info.steps = step;
            if let Some(time) = col("Time") {
                info.time_s = time;
                if let Some(m) = col("v_mres") {
                    info.mass.push(time, m);
                }
            }
        }
        if t.starts_with("ERROR") {
            return Err(file_err(f, format!("line {}: LAMMPS stopped: {t}", k + 1)));
        }
    }
    if !finished {
        return Err(file_err(f, "the run did not finish (no `Loop time` line)"));
    }
    Ok(info)
}

/// The rows of a `fix ave/time` file named `file` (`#` comments, then a
/// step and `values` numbers a line, C's `nan` and `-nan` read as NaN): each
/// row's line number, step and values; a line of another shape is named.
fn ave_time_rows(
    text: &str,
    file: &str,
    values: usize,
    what: &str,
) -> Result<Vec<(usize, u64, Vec<f64>)>, ImportError> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let mut w = t.split_whitespace();
        let step = w.next().and_then(|x| x.parse::<u64>().ok());
        let x: Option<Vec<f64>> = w.map(|x| x.parse::<f64>().ok()).collect();
        match (step, x) {
            (Some(step), Some(x)) if x.len() == values => rows.push((k + 1, step, x)),
            _ => {
                return Err(file_err(
                    file,
                    format!("line {}: expected {what}, got `{t}`", k + 1),
                ))
            }
        }
    }
    Ok(rows)
}

/// The largest press force (N) in a deck's [`PRESS_FILE`] (a step and a
/// force a line); 0 when the plate never pressed.
pub fn parse_press(text: &str) -> Result<f64, ImportError> {
    let rows = ave_time_rows(text, PRESS_FILE, 1, "a step and a force")?;
    if rows.is_empty() {
        return Err(file_err(
            PRESS_FILE,
            "no forces (did the run reach the press?)",
        ));
    }
    let mut peak = 0.0f64;
    for (line, _, x) in rows {
        if !x[0].is_finite() {
            return Err(file_err(
                PRESS_FILE,
                format!("line {line}: the force is not a number"),
            ));
        }
        peak = peak.max(x[0]);
    }
    Ok(peak)
}

/// A pull-off deck's [`PULL_FILE`] (the step, the time, the probe's force
/// and the separation a line), without step 0 (the engine traces the steps
/// it takes), up to the first force that is not finite (this LAMMPS's JKR
/// wall goes NaN after the sphere has let go): the rows before it, and the
/// time and separation where it went.
#[allow(clippy::type_complexity)]
pub fn parse_pull(text: &str) -> Result<(Vec<[f64; 3]>, Option<(f64, f64)>), ImportError> {
    let what = "a step, a time, a force and a separation";
    let mut out = Vec::new();
    for (line, step, x) in ave_time_rows(text, PULL_FILE, 3, what)? {
        if !(x[0].is_finite() && x[2].is_finite()) {
            return Err(file_err(
                PULL_FILE,
                format!("line {line}: the time or the separation is not a number"),
            ));
        }
        if !x[1].is_finite() {
            return Ok((out, Some((x[0], x[2]))));
        }
        if step > 0 {
            out.push([x[0], x[1], x[2]]);
        }
    }
    if out.is_empty() {
        return Err(file_err(PULL_FILE, "no steps traced"));
    }
    Ok((out, None))
}

/// A run that only its `log` describes (a pull-off's bodies move as
/// prescribed; its result is its trace, [`parse_pull`]).
pub fn imported_log(log: &str) -> Result<(ImportedRun, String), ImportError> {
    let info = parse_log(log)?;
    let engine = if info.version.is_empty() {
        "LAMMPS".to_string()
    } else {
        info.version.clone()
    };
    Ok((
        ImportedRun {
            time_s: info.time_s,
            steps: info.steps,
            wall_s: info.loop_s,
            mass: info.mass,
            ..ImportedRun::default()
        },
        engine,
    ))
}

/// The run `dump` and `log` describe, for [`super::scenarios::ScenarioSpec::import_result`].
pub fn imported_run(dump: &str, log: &str) -> Result<(ImportedRun, String), ImportError> {
    let particles = parse_dump(dump)?;
    let (run, engine) = imported_log(log)?;
    Ok((ImportedRun { particles, ..run }, engine))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::lammps_data;
    use crate::dem::scenarios::ScenarioSpec;
    use crate::dem::walls::Pose;

    fn spec(json: serde_json::Value) -> ScenarioSpec {
        ScenarioSpec::from_json(&json.to_string()).unwrap()
    }

    fn beaker() -> ScenarioSpec {
        spec(serde_json::json!({
            "kind": "bulk_density", "particle_radius_mm": 1.5, "paste_mass_g": 5, "settle_s": 0.2,
            "fill": {"type": "loose_column", "solid_fraction": 0.25},
            "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}
        }))
    }

    fn drip() -> ScenarioSpec {
        spec(serde_json::json!({
            "kind": "drip_droop", "hold_s": 1.0, "tilt_duration_s": 0.5, "settle_s": 0.3,
            "fill": {"type": "lattice"},
            "contact_model": {"rolling": "spring_dashpot", "twisting": "none"}
        }))
    }

    /// A small window of the quick ribbed tape (its 14 mm pleats), a lattice bed.
    fn ribs() -> ScenarioSpec {
        spec(serde_json::json!({
            "kind": "rib_drop", "window_mm": [30, 40], "hold_s": 1.0, "settle_s": 0.3,
            "fill": {"type": "lattice"},
            "contact_model": {"rolling": "spring_dashpot", "twisting": "marshall"}
        }))
    }

    /// The ribbed tape goes to LAMMPS as a layer of frozen spheres (its own
    /// type, after the paste's ids, excluded from its own pairs, never
    /// integrated), each paste–layer contact scaled to the sphere–plane one:
    /// E·√f and γ·f with f = r/(R + r) give back the tape pair's figures.
    /// The settle, the turn (LAMMPS's `fix move rotate`, half a turn in the
    /// turn's duration) and the hold are three runs covering the deck's steps;
    /// only the paste is weighed, removed and dumped.
    #[test]
    fn the_rib_drop_deck_freezes_the_tape_as_a_layer_of_spheres() {
        let case = ribs().export_case().unwrap();
        let layer = case.layer.as_ref().expect("the tape as a layer");
        assert_eq!(layer.wall, 0);
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        let data = lammps_data::parse(&deck.files[1].1).unwrap();
        let p = &case.sim.state.particles;
        assert_eq!(deck.atoms, p.len());
        assert_eq!(deck.layer_atoms, layer.centers.len());
        assert_eq!(data.atoms.len(), p.len() + layer.centers.len());
        let max_paste = p.id.iter().copied().max().unwrap() as u64 + 1;
        let layered: Vec<_> = data.atoms.iter().filter(|a| a.id > max_paste).collect();
        assert_eq!(layered.len(), layer.centers.len());
        assert!(layered.iter().all(|a| 0.5 * a.diameter == layer.radius));
        let type_of = |id: u64| {
            let prefix = format!("{id} ");
            deck.files[1]
                .1
                .lines()
                .find(|l| l.starts_with(&prefix))
                .and_then(|l| l.split_whitespace().nth(1))
                .map(String::from)
        };
        assert_eq!(type_of(max_paste).as_deref(), Some("1"));
        assert_eq!(type_of(layered[0].id).as_deref(), Some("2"));
        // the tape pair, scaled
        let c = case.sim.wall_pair_coeffs(0, p.material[0]).unwrap();
        let f = layer.radius / (layer.radius + layer.paste_radius);
        let w: Vec<f64> = line(d, "pair_coeff 1 2 jkr")
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        assert!((w[2] * f.sqrt() / (2.0 * c.normal.e_star) - 1.0).abs() < 1e-12);
        assert!((w[5] * f / c.normal.gamma - 1.0).abs() < 1e-12);
        assert!((w[6] * f.sqrt() / (8.0 * c.tangential.g_star) - 1.0).abs() < 1e-12);
        assert!(d.contains("\npair_coeff 2 2 jkr"));
        assert!(d.contains("\nneigh_modify exclude type 2 2\n"));
        assert!(d.contains("\nfix integ paste nve/sphere\n"));
        assert!(d.contains("\nfix grav paste gravity"));
        assert!(d.contains("\nvariable mres equal mass(paste)\n"));
        assert!(d.contains("\nwrite_dump paste custom"));
        assert!(!d.contains("wall/gran"));
        // settle, turn, hold
        let runs: Vec<u64> = d
            .lines()
            .filter_map(|l| l.strip_prefix("run "))
            .map(|n| n.parse().unwrap())
            .collect();
        assert_eq!(runs.len(), 3);
        assert_eq!(runs.iter().sum::<u64>(), deck.steps);
        assert_eq!(runs[0], (0.3 / deck.time_step_s).round() as u64);
        assert_eq!(runs[1], (1.0 / deck.time_step_s).round() as u64);
        let turn = line(d, "fix turn_tape tape move rotate");
        assert_eq!(
            turn,
            "fix turn_tape tape move rotate 0e0 0e0 0e0 1e0 0e0 0e0 2e0 units box"
        );
        let after = d.split(turn).nth(1).unwrap();
        assert!(after.contains(
            "unfix turn_tape\nvelocity tape set 0 0 0 units box\nset group tape omega 0 0 0\n"
        ));
        assert!(deck
            .approximations
            .iter()
            .any(|a| a.contains("frozen spheres")));
    }

    /// A log of several runs (the rib_drop deck's settle, turn and hold):
    /// one series without the row each run repeats, the loop times summed,
    /// and a last run cut short is not finished.
    #[test]
    fn a_log_of_several_runs_reads_as_one() {
        let run = |from: u64, to: u64, m: f64| {
            format!(
                "Step Time Atoms v_mres c_ke CPU \n{:8} {:e} 12 {m} 0 0\n{:8} {:e} 12 {m} 0 0\nLoop time of 0.5 on 1 procs for {} steps with 12 atoms\n",
                from,
                from as f64 * 1e-5,
                to,
                to as f64 * 1e-5,
                to - from
            )
        };
        let log = format!(
            "LAMMPS (29 Sep 2021)\n{}{}{}",
            run(0, 100, 0.5),
            run(100, 300, 0.5),
            run(300, 400, 0.4)
        );
        let info = parse_log(&log).unwrap();
        assert_eq!(info.steps, 400);
        assert_eq!(info.mass.t_s.len(), 4);
        assert_eq!(info.loop_s, 1.5);
        assert_eq!(info.mass.values.last(), Some(&0.4));
        let cut = format!(
            "LAMMPS (29 Sep 2021)\n{}Step Time Atoms v_mres c_ke CPU \n     100 0.001 12 0.5 0 0\n",
            run(0, 100, 0.5)
        );
        assert!(parse_log(&cut).is_err());
    }

    fn line<'a>(deck: &'a str, start: &str) -> &'a str {
        deck.lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no `{start}` line in\n{deck}"))
    }

    /// The paste pair in LAMMPS's words with Remora's figures: E = 2E* at
    /// ν = 0 (so LAMMPS's E/(2(1 − ν²)) is E*), k_t = 8G*, the tangential
    /// dashpot at √(4G*/E*) of the normal one, Table 1's e, γ, μ, μ_r and the
    /// spring–dashpot's k_r, γ_r; the walls the same with the steel pair's.
    #[test]
    fn the_deck_carries_the_pairs_figures_in_lammps_conventions() {
        let case = beaker().export_case().unwrap();
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        let c = case.sim.pair_coeffs(0, 0).unwrap();
        let w: Vec<f64> = line(d, "pair_coeff 1 1 jkr")
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        // 1 1 E e nu gamma kt xgt mu kr gr mur
        assert_eq!(w[2], 2.0 * c.normal.e_star);
        assert!((w[2] / 2.0 - 2.569565e6).abs() < 1.0, "E* {}", w[2] / 2.0);
        assert_eq!(w[3], 0.03);
        assert_eq!(w[4], 0.0);
        assert_eq!(w[5], 4.57);
        assert_eq!(w[6], 8.0 * c.tangential.g_star);
        assert!((w[7] - (4.0 * c.tangential.g_star / c.normal.e_star).sqrt()).abs() < 1e-12);
        assert_eq!(&w[8..], &[0.947, 1000.0, 0.08, 0.477]);
        assert!(d.contains("damping tsuji tangential mindlin/force"));
        assert!(d.contains("twisting marshall"));
        let wall = line(d, "fix wall0_t1 t1 wall/gran granular jkr");
        assert!(wall.ends_with("zplane 0e0 NULL"), "{wall}");
        let side = line(d, "fix wall1_t1 t1 wall/gran granular jkr");
        assert!(side.contains(" 3.81e0 "), "steel's γ: {side}");
        assert!(
            side.ends_with(&format!("zcylinder {:e}", beaker_radius())),
            "{side}"
        );
        // one run, its steps covering the settle at the deck's time step
        assert_eq!(d.matches("\nrun ").count(), 1);
        assert_eq!(deck.steps, (0.2 / deck.time_step_s).ceil() as u64);
        assert!(deck.time_step_s <= LAMMPS_MAX_FRACTION * case.ts.rayleigh_time_s);
    }

    fn beaker_radius() -> f64 {
        (50e-6 / (2.0 * PI)).cbrt()
    }

    /// The data file holds the placed paste exactly: LAMMPS starts from
    /// Remora's particles (ids, radii, densities, positions to the last bit).
    #[test]
    fn the_data_file_is_the_placed_paste() {
        let case = beaker().export_case().unwrap();
        let deck = write_deck(&case).unwrap();
        let data = lammps_data::parse(&deck.files[1].1).unwrap();
        let p = &case.sim.state.particles;
        assert_eq!(data.atoms.len(), p.len());
        assert_eq!(deck.atoms, p.len());
        for a in &data.atoms {
            let i = p.id.iter().position(|&id| id as u64 + 1 == a.id).unwrap();
            assert_eq!(a.pos, p.pos[i]);
            assert_eq!(0.5 * a.diameter, p.radius[i]);
            let m = a.density * 4.0 / 3.0 * PI * (0.5 * a.diameter).powi(3);
            assert!((m - p.mass[i]).abs() < 1e-15 * p.mass[i].max(1.0));
        }
        // the box holds every particle
        for a in &data.atoms {
            for k in 0..3 {
                let (x, lo, hi) = match k {
                    0 => (a.pos.x, data.lo.x, data.hi.x),
                    1 => (a.pos.y, data.lo.y, data.hi.y),
                    _ => (a.pos.z, data.lo.z, data.hi.z),
                };
                assert!(lo < x && x < hi);
            }
        }
    }

    /// The turning plate: a slab region turned by a `rotate` variable that
    /// follows Remora's linear turn, and the drop line that follows the
    /// plate's lowest corner; the corner heights the deck evaluates equal the
    /// engine's pose of the turned plate.
    #[test]
    fn the_drip_deck_turns_the_plate_as_the_vice_does() {
        let case = drip().export_case().unwrap();
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        assert!(line(d, "region wall0 block").contains("side out units box rotate v_theta0"));
        assert!(line(d, "fix wall0_t1 t1 wall/gran/region granular jkr").ends_with("region wall0"));
        assert!(d.contains("fix drop paste evaporate"));
        let ExportProtocol::TurnHold {
            rotation,
            corners,
            settle_s,
            ..
        } = &case.protocol
        else {
            panic!("a turn")
        };
        assert_eq!(*settle_s, 0.3);
        for t in [0.0, 0.2, 0.31, 0.55, 0.79, 1.0] {
            let mut rot = rotation.clone();
            rot.start_s += settle_s;
            let pose = Pose::at(Vec3::ZERO, Some(&rot), t);
            let theta = rot.angle_at(t);
            for &c in corners {
                let (a, b, s) = turned_z(c, &rot);
                let z = a + b * theta.cos() + s * theta.sin();
                let want = pose.to_world(Vec3::from_array(c)).z;
                assert!((z - want).abs() < 1e-15, "t {t}: {z} vs {want}");
            }
        }
        // the angle variable is the linear turn of Rotation::angle_at
        assert!(line(d, "variable theta0 equal")
            .contains("(time>=8e-1)+(time>3e-1)*(time<8e-1)*(time-3e-1)/5e-1"));
    }

    fn field_of(spec: ScenarioSpec) -> String {
        match spec.export_case().and_then(|c| write_deck(&c)) {
            Err(ScenarioError::Invalid(f)) => f.path,
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("exported"),
        }
    }

    /// What LAMMPS cannot express is refused, naming the field.
    #[test]
    fn what_the_deck_cannot_express_is_refused_by_name() {
        let mut v = serde_json::to_value(beaker()).unwrap();
        v["fill"] = serde_json::json!({"type": "factory"});
        assert_eq!(field_of(spec(v)), "fill");
        let mut v = serde_json::to_value(beaker()).unwrap();
        v["contact_model"]["jkr_break"] = "edem_eq3".into();
        assert_eq!(field_of(spec(v)), "contact_model.jkr_break");
        let mut v = serde_json::to_value(beaker()).unwrap();
        v["contact_model"]["tangential"] =
            serde_json::json!({"type": "maxwell_creep", "relaxation_time_s": 0.5});
        assert_eq!(field_of(spec(v)), "contact_model.tangential");
        let mut v = serde_json::to_value(beaker()).unwrap();
        v["contact_model"]["neck"] =
            serde_json::json!({"type": "viscous_creep", "relaxation_time_s": 1.0});
        assert_eq!(field_of(spec(v)), "contact_model.neck");
        // the example's factory fill
        assert_eq!(field_of(ScenarioSpec::example("rib_drop").unwrap()), "fill");
        let mut v = serde_json::to_value(ScenarioSpec::example("pulloff").unwrap()).unwrap();
        v["geometry"] = "plates".into();
        assert_eq!(field_of(spec(v)), "geometry");
    }

    /// EDEM type A rolling goes to LAMMPS as sds with the same torques:
    /// the cap μ_r F R of a sphere (on a wall, R* = R) and of a pair of equal
    /// spheres (R* = R/2, so μ_r doubles), the stick stage's stiffness and
    /// dashpot on the rolling displacement R*θ.
    #[test]
    fn constant_torque_goes_to_lammps_as_sds_with_the_same_torques() {
        let mut v = serde_json::to_value(beaker()).unwrap();
        v["contact_model"]["rolling"] = "constant_torque".into();
        let case = spec(v).export_case().unwrap();
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        let p = &case.sim.state.particles;
        let (r, inertia, dt) = (p.radius[0], p.inertia[0], case.ts.dt_s);
        let words = |l: &str| -> Vec<f64> {
            let w: Vec<&str> = l.split_whitespace().collect();
            let at = w.iter().position(|&x| x == "sds").unwrap();
            w[at + 1..at + 4]
                .iter()
                .map(|x| x.parse().unwrap())
                .collect()
        };
        let m = case.sim.pair_coeffs(p.material[0], p.material[0]).unwrap();
        let pair = words(line(d, "pair_coeff 1 1"));
        let (k, c) = crate::dem::contact::rolling::constant_torque_stick(0.5 * inertia, dt);
        let rs = 0.5 * r;
        assert!((pair[0] - k / (rs * rs)).abs() < 1e-9 * pair[0], "{pair:?}");
        assert!((pair[1] - c / (rs * rs)).abs() < 1e-9 * pair[1]);
        assert!((pair[2] - 2.0 * m.rolling.mu_r).abs() < 1e-12);
        let w = case.sim.wall_pair_coeffs(0, p.material[0]).unwrap();
        let wall = words(line(d, "fix wall0_t1"));
        let (k, c) = crate::dem::contact::rolling::constant_torque_stick(inertia, dt);
        assert!((wall[0] - k / (r * r)).abs() < 1e-9 * wall[0]);
        assert!((wall[1] - c / (r * r)).abs() < 1e-9 * wall[1]);
        assert!((wall[2] - w.rolling.mu_r).abs() < 1e-12);
        assert!(deck
            .approximations
            .iter()
            .any(|a| a.contains("constant_torque")));
    }

    fn pull(geometry: &str) -> ScenarioSpec {
        spec(serde_json::json!({
            "kind": "pulloff", "geometry": geometry, "contact_model": {"rolling": "spring_dashpot"}
        }))
    }

    /// A pull-off deck drives its spheres by displacement (no integration,
    /// no gravity) in and out in one run, and traces the probe's force and
    /// the separation at every step into its own file.
    #[test]
    fn the_pulloff_deck_drives_the_spheres_and_traces_the_probe() {
        let case = pull("sphere_pair").export_case().unwrap();
        let ExportProtocol::Pull {
            approach_s,
            retract_s,
            velocities,
            probe,
            pair: true,
        } = &case.protocol
        else {
            panic!("a pair's pull")
        };
        assert_eq!(*probe, 1);
        assert_eq!(velocities[0][0], -velocities[1][0]);
        assert!((approach_s - 42e-6 / 1e-4).abs() < 1e-12, "{approach_s}");
        assert!(*retract_s > *approach_s);
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        assert!(!d.contains("nve/sphere") && !d.contains("gravity"));
        assert_eq!(d.matches("\nrun ").count(), 1);
        assert!(
            line(
                d,
                "fix move2 d2 move variable v_dx2 NULL NULL v_vx2 NULL NULL"
            )
            .len()
                > 10
        );
        let dx = line(d, "variable dx2 equal");
        assert!(
            dx.contains(&ramp_expr(0.0, *approach_s))
                && dx.contains(&ramp_expr(*approach_s, *retract_s)),
            "{dx}"
        );
        assert!(line(d, "variable pull_f equal").ends_with("fx[2]"));
        assert!(line(d, "variable pull_d equal").contains("x[2]-x[1]-1.6e-3"));
        assert!(line(d, "fix pull_trace all ave/time 1 1 1").contains(PULL_FILE));
        let wall = write_deck(&pull("sphere_wall").export_case().unwrap()).unwrap();
        let d = &wall.files[0].1;
        assert!(line(d, "fix wall0_t1 t1 wall/gran granular jkr").ends_with("xplane 0e0 NULL"));
        assert!(line(d, "variable pull_d equal").contains("x[1]-8e-4"));
    }

    /// The trace is read without step 0 and up to a force that is not a
    /// number; the import measures it as the engine measures its own.
    #[test]
    fn a_pulloff_trace_is_measured_as_the_engines() {
        let text = "# Time-averaged data for fix pull_trace\n# TimeStep v_pull_t v_pull_f v_pull_d\n0 0 0 2e-6\n1 0.1 0.5 -1e-6\n2 0.2 -0.25 1e-6\n3 0.3 -0.75 2e-6\n4 0.4 -nan 3e-6\n5 0.5 0 4e-6\n";
        let (trace, cut) = parse_pull(text).unwrap();
        assert_eq!(
            trace,
            vec![[0.1, 0.5, -1e-6], [0.2, -0.25, 1e-6], [0.3, -0.75, 2e-6]]
        );
        assert_eq!(cut, Some((0.4, 3e-6)));
        assert!(parse_pull("# x\n1 0.1 abc 0\n")
            .unwrap_err()
            .to_string()
            .contains("line 2"));
        // a real trace: the engine's own run, fed back as another engine's
        let s = pull("sphere_pair");
        let ours = s
            .run(1, &mut crate::dem::world::RunControl::default())
            .unwrap();
        let f = &ours.series["force_n"];
        let d = &ours.series["separation_m"];
        let case = s.export_case().unwrap();
        let run = ImportedRun {
            trace: f
                .t_s
                .iter()
                .zip(&f.values)
                .zip(&d.values)
                .map(|((&t, &f), &d)| [t, f, d])
                .collect(),
            time_s: 1.0,
            steps: f.t_s.len() as u64,
            ..ImportedRun::default()
        };
        let res = s.import_result(case, &run, "LAMMPS (test)").unwrap();
        let (a, b) = (res.scalars["peak_force_n"], ours.scalars["peak_force_n"]);
        assert!((a - b).abs() < 1e-3 * b, "{a} vs {b}");
        assert!(res.scalars.contains_key("break_separation_m"));
        assert_eq!(res.manifest.conventions["computed_by"], "LAMMPS (test)");
    }

    fn pressed(base: ScenarioSpec, press: serde_json::Value) -> ExportCase {
        let mut v = serde_json::to_value(base).unwrap();
        v["press"] = press;
        spec(v).export_case().unwrap()
    }

    /// A pressed drip test: the non-stick plate (a slab over it, facing
    /// down, from where the engine starts it) comes down from the settle's
    /// end at the press speed, holds, goes up at the lift speed, and the
    /// vice turns once it is up; the force on it goes to its own file.
    #[test]
    fn the_press_plate_comes_down_holds_and_lifts_before_the_turn() {
        let case = pressed(
            drip(),
            serde_json::json!({"to_mm": 2.5, "speed_m_s": 0.02, "hold_s": 0.05, "lift_speed_m_s": 0.5}),
        );
        let ExportProtocol::TurnHold {
            press: Some(pr),
            settle_s,
            ..
        } = &case.protocol
        else {
            panic!("a pressed turn")
        };
        assert_eq!((pr.wall, pr.to_z, pr.speed_m_s), (1, 2.5e-3, 0.02));
        assert_eq!(case.walls.len(), 2);
        let [down, hold, lift] = pr.phases_s();
        assert!((down - (pr.z0 - 2.5e-3) / 0.02).abs() < 1e-12);
        assert_eq!(hold, 0.05);
        assert!((lift - (pr.lift_z - 2.5e-3) / 0.5).abs() < 1e-12);
        let start = case.protocol.turn_start_s();
        assert!((start - (settle_s + down + hold + lift)).abs() < 1e-12);
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        let region = line(d, "region wall1 block");
        assert!(
            region.ends_with("side out units box move NULL NULL v_dz1"),
            "{region}"
        );
        let z: Vec<f64> = region
            .split_whitespace()
            .skip(7)
            .take(2)
            .map(|w| w.parse().unwrap())
            .collect();
        assert_eq!(z[0], pr.z0, "the plate's face where the engine starts it");
        assert!(z[1] > z[0], "the slab is over the face");
        let dz = line(d, "variable dz1 equal");
        let t0 = start - pr.duration_s();
        assert!(
            dz.contains(&format!("-2e-2*{}", ramp_expr(t0, down))),
            "{dz}"
        );
        assert!(
            dz.contains(&format!("+5e-1*{}", ramp_expr(t0 + down + hold, lift))),
            "{dz}"
        );
        assert!(
            line(d, "fix wall1_t1 t1 wall/gran/region granular").ends_with("region wall1 contacts")
        );
        assert!(line(d, "compute f_wall1_t1 paste reduce sum").ends_with("f_wall1_t1[4]"));
        assert!(line(d, "fix press_force all ave/time 10 1 10").ends_with(PRESS_FILE));
        // the vice turns from when the plate is up
        let theta = line(d, "variable theta0 equal");
        assert!(theta.contains(&format!("(time>{start:e})")), "{theta}");
        assert_eq!(
            deck.steps,
            (case.protocol.duration_s() / deck.time_step_s).ceil() as u64
        );
    }

    /// On the ribbed tape (frozen spheres turned in runs of their own) the
    /// press is done in the first run and its fixes are gone before the next.
    #[test]
    fn the_rib_deck_drops_the_press_before_the_turn() {
        let case = pressed(ribs(), serde_json::json!({"to_mm": 20.0}));
        let deck = write_deck(&case).unwrap();
        let d = &deck.files[0].1;
        let first = d.find("\nrun ").unwrap();
        let unfix = d.find("unfix wall1_t1").expect("the press goes");
        let turn = d.find("fix turn_tape").unwrap();
        assert!(first < unfix && unfix < turn);
        assert!(d.find("unfix press_force").unwrap() < d.find("uncompute f_wall1_t1").unwrap());
        let n1: u64 = line(d, "run ")
            .split_whitespace()
            .nth(1)
            .unwrap()
            .parse()
            .unwrap();
        let start = case.protocol.turn_start_s();
        assert_eq!(n1, (start / deck.time_step_s).round() as u64);
        assert!(start > 0.3 + 0.5, "the press's time is in the first run");
    }

    /// The press file's largest force is the run's; a broken one is named.
    #[test]
    fn the_press_force_is_the_files_largest() {
        let text = "# Time-averaged data for fix press_force\n# TimeStep v_press_force\n10 0\n20 1.5\n30 138.8\n40 -0.2\n";
        assert_eq!(parse_press(text).unwrap(), 138.8);
        let e = parse_press("# x\n10 0\n20 abc\n").unwrap_err().to_string();
        assert!(e.contains(PRESS_FILE) && e.contains("line 3"), "{e}");
        assert!(parse_press("# nothing\n").is_err());
    }

    fn dump_of(case: &ExportCase, keep: impl Fn(usize) -> bool) -> String {
        let p = &case.sim.state.particles;
        let mut s = format!(
            "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n-1 1\n-1 1\n-1 1\nITEM: ATOMS id type x y z vx vy vz radius mass\n",
            p.len()
        );
        for i in (0..p.len()).filter(|&i| keep(i)) {
            let x = p.pos[i];
            writeln!(
                s,
                "{} 1 {:e} {:e} {:e} 0 0 0 {} {}",
                p.id[i] + 1,
                x.x,
                x.y,
                x.z,
                p.radius[i],
                p.mass[i]
            )
            .ok();
        }
        s
    }

    const LOG: &str = "LAMMPS (29 Sep 2021 - Update 2)\nStep Time Atoms v_mres c_ke CPU \n       0            0      12 0.5 0 0\n     100        0.001      10 0.4 0 0.1\nLoop time of 0.25 on 1 procs for 100 steps with 10 atoms\n";

    /// The dump and log of a run read back: positions by Remora's id, the
    /// paste mass over time, the loop time and the version; what is missing
    /// or broken is named.
    #[test]
    fn dumps_and_logs_are_read_back_and_broken_ones_named() {
        let case = beaker().export_case().unwrap();
        let dump = dump_of(&case, |_| true);
        let (run, engine) = imported_run(&dump, LOG).unwrap();
        assert_eq!(engine, "LAMMPS (29 Sep 2021 - Update 2)");
        assert_eq!(run.particles.len(), case.sim.state.particles.len());
        let p = &case.sim.state.particles;
        assert_eq!(run.particles[&p.id[3]].0, p.pos[3]);
        assert_eq!((run.steps, run.time_s, run.wall_s), (100, 0.001, 0.25));
        assert_eq!(run.mass.values, vec![0.5, 0.4]);
        let e = parse_dump("ITEM: TIMESTEP\n1\n").unwrap_err().to_string();
        assert!(e.contains("no `ITEM: ATOMS`"), "{e}");
        let e = parse_dump("ITEM: ATOMS id type x y z\n1 1 0 0 nan\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("non-finite"), "{e}");
        let e = parse_log(&LOG.replace("Loop time", "Lost time"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("did not finish"), "{e}");
        let e = parse_log("LAMMPS (x)\nERROR: Lost atoms: original 10 current 9\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("Lost atoms"), "{e}");
    }

    /// A bed read back is measured by the scenario's own code: the placed
    /// paste handed back as if LAMMPS had computed it gives the same
    /// figures as measuring the placed state directly; a particle gone from
    /// the dump counts as dropped; a dump of another export is refused.
    #[test]
    fn an_imported_bed_is_measured_by_the_scenarios_own_code() {
        let s = beaker();
        let case = s.export_case().unwrap();
        let ScenarioSpec::BulkDensity(b) = &s else {
            unreachable!()
        };
        let pst = b.paste().unwrap();
        let direct = crate::dem::scenarios::bulk_density::measure(
            &case.sim,
            b.beaker(),
            (case.radius, case.r_max),
            case.particle_mass,
            pst.material.density_kg_m3,
            case.count,
        );
        let (run, engine) = imported_run(&dump_of(&case, |_| true), LOG).unwrap();
        let res = s
            .import_result(s.export_case().unwrap(), &run, &engine)
            .unwrap();
        for (k, v) in &direct {
            if k != "simulated_s" {
                assert_eq!(res.scalars[k], *v, "{k}");
            }
        }
        assert_eq!(res.scalars["simulated_s"], 0.001);
        assert!(res.manifest.integrator.starts_with("LAMMPS (29 Sep 2021"));
        assert_eq!(res.performance.steps, 100);

        let d = drip();
        let case = d.export_case().unwrap();
        let n = case.count;
        let (run, engine) = imported_run(&dump_of(&case, |i| i >= 3), LOG).unwrap();
        let res = d
            .import_result(d.export_case().unwrap(), &run, &engine)
            .unwrap();
        assert_eq!(res.scalars["dropped_particles"], 3.0);
        assert_eq!(res.scalars["particles"], n as f64);
        let m = case.particle_mass * 1e3;
        assert!((res.scalars["residual_mass_g"] - m * (n - 3) as f64).abs() < 1e-9);
        assert_eq!(res.series["residual_mass_g"].values, vec![500.0, 400.0]);

        let mut far = run.clone();
        far.particles.insert(1_000_000, (Vec3::ZERO, Vec3::ZERO));
        let e = d
            .import_result(d.export_case().unwrap(), &far, &engine)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not one of the"), "{e}");

        // a pressed run's press force is the file's, and it must be there
        let mut v = serde_json::to_value(drip()).unwrap();
        v["press"] = serde_json::json!({"to_mm": 2.5});
        let d = spec(v);
        let case = d.export_case().unwrap();
        let (mut run, engine) = imported_run(&dump_of(&case, |_| true), LOG).unwrap();
        let e = d
            .import_result(d.export_case().unwrap(), &run, &engine)
            .unwrap_err()
            .to_string();
        assert!(e.contains("press"), "{e}");
        run.press_force_n = Some(12.5);
        let res = d
            .import_result(d.export_case().unwrap(), &run, &engine)
            .unwrap();
        assert_eq!(res.scalars["press_force_n"], 12.5);
        let start = case.protocol.turn_start_s();
        assert_eq!(res.scalars["turn_start_s"], start);
        assert!(start > 0.3);
    }
}
