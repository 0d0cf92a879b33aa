//! Physics verification of the DEM engine: each test asserts a law or a figure
//! measured with LAMMPS (see benches/data and the README's "Physics checks").

use remora::dem::contact::{
    ContactModelSpec, DampingModel, NormalModel, RollingModel, TangentialModel, TwistingModel,
};
use remora::dem::lammps_data;
use remora::dem::materials::{MaterialSet, PASTE};
use remora::dem::particles::{ParticleInit, Particles};
use remora::dem::scenarios::{bed, PulloffGeometry, PulloffSpec, ScenarioSpec, SimResult};
use remora::dem::walls::{Wall, WallShape};
use remora::dem::world::{with_threads, Flow, RunControl, RunOutcome, SimConfig, Simulation};
use remora::dem::Vec3;
use std::sync::atomic::AtomicBool;

const R: f64 = 0.0008;
const RHO: f64 = 1677.0;

fn run_pulloff(spec: PulloffSpec) -> SimResult {
    ScenarioSpec::Pulloff(spec)
        .run(1, &mut RunControl::default())
        .expect("pulloff runs")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn pulloff_sphere_pair_matches_theory_and_lammps() {
    let r = run_pulloff(PulloffSpec {
        speed_m_s: 1e-5,
        ..PulloffSpec::default()
    });
    let s = &r.scalars;
    // 3πγR* with γ = 4.57, R* = 0.4 mm
    assert!(
        rel(s["peak_force_n"], 0.0172285) < 0.005,
        "peak {}",
        s["peak_force_n"]
    );
    assert!(
        rel(s["peak_force_n"], 0.0172285) < 1e-4,
        "damping at 1e-5 m/s is negligible"
    );
    // zero-load overlap 33.46 µm and break at 13.28 µm separation (LAMMPS README)
    assert!(
        (s["zero_load_overlap_m"] - 33.46e-6).abs() < 0.02e-6,
        "{}",
        s["zero_load_overlap_m"]
    );
    assert!(
        (s["break_separation_m"] - 13.28e-6).abs() < 0.02e-6,
        "{}",
        s["break_separation_m"]
    );
    assert_eq!(
        r.manifest.outcome, "stopped",
        "the protocol ends once the contact has broken"
    );
    assert!(r.manifest.conventions["jkr_surface_energy"].contains("3 pi gamma R*"));
    let f = &r.series["force_n"];
    assert!(f.values.iter().any(|&v| v > 0.0) && f.values.iter().any(|&v| v < 0.0));
}

#[test]
fn pulloff_sphere_on_tape_matches_theory() {
    let r = run_pulloff(PulloffSpec {
        geometry: PulloffGeometry::SphereWall,
        substrate: "fiberboard_tape".into(),
        speed_m_s: 1e-5,
        ..PulloffSpec::default()
    });
    // 3πγR* with γ = 2.11, R* = 0.8 mm
    assert!(
        rel(r.scalars["peak_force_n"], 0.0159090) < 0.005,
        "{}",
        r.scalars["peak_force_n"]
    );
}

#[test]
fn sphere_wall_with_paste_moduli_matches_lammps_wall_figures() {
    // LAMMPS's wall run gave the plate the paste's E*: zero-load overlap 25.18 µm, break 9.99 µm
    let mut set = MaterialSet::paper_table_1();
    let paste = set.material(PASTE).unwrap().clone();
    for m in &mut set.materials {
        if m.name == "fiberboard_tape" {
            m.poisson_ratio = paste.poisson_ratio;
            m.shear_modulus_pa = paste.shear_modulus_pa;
        }
    }
    let r = run_pulloff(PulloffSpec {
        geometry: PulloffGeometry::SphereWall,
        speed_m_s: 1e-5,
        material_set: remora::dem::scenarios::MaterialSetRef::Inline(Box::new(set)),
        ..PulloffSpec::default()
    });
    let s = &r.scalars;
    assert!(
        (s["zero_load_overlap_m"] - 25.18e-6).abs() < 0.02e-6,
        "{}",
        s["zero_load_overlap_m"]
    );
    assert!(
        (s["break_separation_m"] - 9.99e-6).abs() < 0.02e-6,
        "{}",
        s["break_separation_m"]
    );
    assert!(rel(s["peak_force_n"], 0.0159090) < 0.005);
}

/// A material set without adhesion, with chosen restitution, friction and models.
fn plain_set(e: f64, mu: f64, mu_r: f64, model: ContactModelSpec) -> MaterialSet {
    let mut set = MaterialSet::paper_table_1();
    set.default_model = model;
    for p in &mut set.interactions {
        p.restitution = e;
        p.static_friction = mu;
        p.rolling_friction = mu_r;
        p.jkr_surface_energy_j_m2 = 0.0;
    }
    set
}

fn floor() -> Vec<Wall> {
    vec![Wall {
        shape: WallShape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        material: "galvanized_steel".into(),
        velocity: [0.0; 3],
        rotation: None,
    }]
}

fn sim(set: MaterialSet, particles: Particles, walls: &[Wall], dt: f64, g: Vec3) -> Simulation {
    let cfg = SimConfig {
        dt,
        gravity: g,
        skin: 0.25 * R,
        reorder: true,
        damping_integration: Default::default(),
    };
    Simulation::new(set, particles, walls, cfg).expect("valid simulation")
}

fn one(pos: Vec3, vel: Vec3, omega: Vec3) -> Particles {
    let mut p = Particles::default();
    p.push(ParticleInit {
        vel,
        omega,
        ..ParticleInit::at(pos, R, RHO, 0)
    });
    p
}

#[test]
fn rebound_has_the_set_restitution() {
    let model = ContactModelSpec {
        normal: NormalModel::Hertz,
        tangential: TangentialModel::None,
        rolling: RollingModel::None,
        ..ContactModelSpec::default()
    };
    for e in [0.1, 0.3, 0.5, 0.7, 0.9] {
        for v0 in [0.05, 0.5] {
            let p = one(
                Vec3::new(0.0, 0.0, R + 1e-6),
                Vec3::new(0.0, 0.0, -v0),
                Vec3::ZERO,
            );
            let mut s = sim(
                plain_set(e, 0.0, 0.0, model),
                p,
                &floor(),
                8.3e-7,
                Vec3::ZERO,
            );
            let out = s.run(1_000_000, 1, &mut RunControl::default(), |s| {
                if s.state.particles.pos[0].z > R + 5e-5 {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            });
            assert_eq!(out, RunOutcome::Stopped);
            let got = s.state.particles.vel[0].z / v0;
            assert!(
                rel(got, e) < 0.02,
                "e = {e}, v0 = {v0}: rebound ratio {got}"
            );
        }
    }
}

#[test]
fn undamped_frictionless_collisions_conserve_energy() {
    let model = ContactModelSpec {
        normal: NormalModel::Hertz,
        damping: DampingModel::None,
        tangential: TangentialModel::None,
        rolling: RollingModel::None,
        ..ContactModelSpec::default()
    };
    // oblique pair collision plus a wall bounce
    let mut p = Particles::default();
    p.push(ParticleInit {
        vel: Vec3::new(0.5, 0.0, -0.2),
        ..ParticleInit::at(Vec3::new(-0.002, 0.0, 0.0015), R, RHO, 0)
    });
    p.push(ParticleInit {
        vel: Vec3::new(-0.5, 0.0, 0.0),
        ..ParticleInit::at(Vec3::new(0.002, 0.0004, 0.0015), R, RHO, 0)
    });
    let mut s = sim(
        plain_set(1.0, 0.0, 0.0, model),
        p,
        &floor(),
        2e-6,
        Vec3::ZERO,
    );
    let e0 = s.state.particles.kinetic_energy();
    s.run(15_000, 1000, &mut RunControl::default(), |_| Flow::Continue);
    let e1 = s.state.particles.kinetic_energy();
    // the collision happened: the velocities changed direction
    assert!(
        s.state.particles.vel[0].x < 0.45,
        "{:?}",
        s.state.particles.vel[0]
    );
    assert!(
        s.state.particles.vel[0].z > 0.0,
        "bounced off the floor: {:?}",
        s.state.particles.vel[0]
    );
    assert!(rel(e1, e0) < 1e-3, "energy {e0} -> {e1}");
}

/// Sphere on a plane with gravity tilted by θ; returns the x displacement, the
/// x velocity and ω_y after `t` s, and the x velocity at t/2.
fn incline_run(
    theta_deg: f64,
    mu: f64,
    mu_r: f64,
    rolling: RollingModel,
    t: f64,
) -> (f64, f64, f64, f64) {
    let th = theta_deg.to_radians();
    let model = ContactModelSpec {
        normal: NormalModel::Hertz,
        rolling,
        ..ContactModelSpec::default()
    };
    let p = one(Vec3::new(0.0, 0.0, R), Vec3::ZERO, Vec3::ZERO);
    let g = Vec3::new(9.81 * th.sin(), 0.0, -9.81 * th.cos());
    let dt = 4e-6;
    let mut s = sim(plain_set(0.5, mu, mu_r, model), p, &floor(), dt, g);
    let half = (0.5 * t / dt) as u64;
    s.run(half, 1000, &mut RunControl::default(), |_| Flow::Continue);
    let v_half = s.state.particles.vel[0].x;
    s.run(half, 1000, &mut RunControl::default(), |_| Flow::Continue);
    (
        s.state.particles.pos[0].x,
        s.state.particles.vel[0].x,
        s.state.particles.omega[0].y,
        v_half,
    )
}

#[test]
fn sphere_on_incline_starts_to_slide_at_tan_theta_mu() {
    let mu: f64 = 0.3;
    let crit = mu.atan().to_degrees(); // 16.70°
    let t = 0.06;
    // rolling resistance stronger than friction, as a spring that can hold a
    // static torque (type A's constant torque lets a loaded sphere creep):
    // the sphere can only slide
    let (x_below, v_below, _, _) =
        incline_run(crit - 1.0, mu, 0.6, RollingModel::spring_dashpot(), t);
    assert!(
        x_below.abs() < 2e-6 && v_below.abs() < 1e-5,
        "held below the friction angle: x = {x_below}"
    );
    let th = (crit + 1.0).to_radians();
    let (_, v, w, v_half) = incline_run(crit + 1.0, mu, 0.6, RollingModel::spring_dashpot(), t);
    // after the first contact transient, it accelerates at g(sin θ − μ cos θ)
    let a = 9.81 * (th.sin() - mu * th.cos());
    let got = (v - v_half) / (0.5 * t);
    assert!(
        rel(got, a) < 0.01,
        "slides with g(sin - mu cos): {got} vs {a}"
    );
    assert!(w.abs() * R < 0.02 * v, "slides without rolling: omega {w}");
}

#[test]
fn sphere_rolls_down_incline_at_five_sevenths_g_sin_theta() {
    let th: f64 = 10f64.to_radians();
    let t = 0.05;
    let (x, v, w, _) = incline_run(10.0, 0.9, 0.0, RollingModel::None, t);
    let a = 5.0 / 7.0 * 9.81 * th.sin();
    assert!(rel(x, 0.5 * a * t * t) < 0.01, "{x} vs {}", 0.5 * a * t * t);
    assert!(
        rel(w * R, v) < 0.01,
        "rolls without slipping: {} vs {v}",
        w * R
    );
}

#[test]
fn rolling_resistance_stops_a_rolling_sphere_where_theory_puts_it() {
    // EDEM type A: torque μ_r F_n R opposes rolling; pure rolling decelerates at
    // μ_r g / (1 + I/(mR²)) = μ_r g / 1.4, so it stops after 0.7 v0²/(μ_r g).
    for mu_r in [0.05, 0.2] {
        let v0 = 0.1;
        let model = ContactModelSpec {
            normal: NormalModel::Hertz,
            rolling: RollingModel::ConstantTorque,
            ..ContactModelSpec::default()
        };
        let p = one(
            Vec3::new(0.0, 0.0, R),
            Vec3::new(v0, 0.0, 0.0),
            Vec3::new(0.0, v0 / R, 0.0),
        );
        let dt = 4e-6;
        let mut s = sim(
            plain_set(0.5, 0.9, mu_r, model),
            p,
            &floor(),
            dt,
            Vec3::new(0.0, 0.0, -9.81),
        );
        let t_stop = 1.4 * v0 / (mu_r * 9.81);
        s.run(
            (1.5 * t_stop / dt) as u64,
            1000,
            &mut RunControl::default(),
            |_| Flow::Continue,
        );
        let x = s.state.particles.pos[0].x;
        let theory = 0.7 * v0 * v0 / (mu_r * 9.81);
        assert!(
            rel(x, theory) < 0.02,
            "mu_r {mu_r}: stopped at {x}, theory {theory}"
        );
        assert!(
            s.state.particles.vel[0].norm() < 1e-4 && s.state.particles.omega[0].norm() * R < 1e-4,
            "at rest"
        );
    }
}

fn bed556() -> Simulation {
    let data = lammps_data::parse(include_str!("../benches/data/bed556.data")).unwrap();
    let spec = bed::BedSpec {
        time_step_fraction: 0.05,
        keep_velocities: true,
        damping_integration: Default::default(),
    };
    bed::build(&data, &spec).unwrap().0
}

#[test]
fn bed556_rests_like_lammps() {
    let data = lammps_data::parse(include_str!("../benches/data/bed556.data")).unwrap();
    let pos: Vec<Vec3> = data.atoms.iter().map(|a| a.pos).collect();
    let rad: Vec<f64> = data.atoms.iter().map(|a| 0.5 * a.diameter).collect();
    let lammps = bed::bed_stats(&pos, &rad);
    let mut s = bed556();
    // 0.025 s of rest (6000 steps): the bed must keep its structure
    s.run(6000, 1000, &mut RunControl::default(), |_| Flow::Continue);
    let ours = bed::bed_stats(&s.state.particles.pos, &s.state.particles.radius);
    assert!(
        rel(ours.coordination_number, lammps.coordination_number) < 0.02,
        "{ours:?} vs {lammps:?}"
    );
    assert!(
        rel(ours.height_m, lammps.height_m) < 0.02,
        "{ours:?} vs {lammps:?}"
    );
    assert!(
        rel(ours.mean_z_m, lammps.mean_z_m) < 0.02,
        "{ours:?} vs {lammps:?}"
    );
    let touching = s.contact_stats();
    assert!(
        rel(touching.coordination_number, lammps.coordination_number) < 0.02,
        "{touching:?}"
    );
    // at rest: kinetic energy far below the potential energy of one layer
    let pe_layer = 556.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) * RHO * 9.81 * 2.0 * R;
    assert!(
        s.state.particles.kinetic_energy() < 1e-5 * pe_layer,
        "ke {}",
        s.state.particles.kinetic_energy()
    );
}

#[test]
fn same_thread_count_gives_bitwise_identical_runs() {
    let runs: Vec<Vec<[f64; 3]>> = (0..2)
        .map(|_| {
            with_threads(2, || {
                let mut s = bed556();
                // stir it so contacts change
                for v in &mut s.state.particles.vel {
                    v.z += 0.05;
                }
                s.run(400, 1000, &mut RunControl::default(), |_| Flow::Continue);
                s.state.particles.pos.iter().map(|p| p.to_array()).collect()
            })
            .unwrap()
        })
        .collect();
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn cancel_flag_stops_and_progress_reports() {
    let mut s = bed556();
    let cancel = AtomicBool::new(false);
    let mut seen: Vec<(f64, f64)> = Vec::new();
    {
        let mut progress = |t: f64, planned: f64| seen.push((t, planned));
        let mut ctl = RunControl {
            cancel: Some(&cancel),
            progress: Some(&mut progress),
            progress_every: 100,
            ..Default::default()
        };
        assert_eq!(
            s.run(300, 1000, &mut ctl, |_| Flow::Continue),
            RunOutcome::Completed
        );
    }
    assert_eq!(seen.len(), 3);
    assert!(seen[0].0 < seen[2].0 && (seen[2].0 - seen[2].1).abs() < 1e-12);
    cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    let mut ctl = RunControl {
        cancel: Some(&cancel),
        progress: None,
        progress_every: 100,
        ..Default::default()
    };
    let t0 = s.state.time;
    assert_eq!(
        s.run(1_000_000, 1000, &mut ctl, |_| Flow::Continue),
        RunOutcome::Cancelled
    );
    assert!(s.state.time - t0 < 101.0 * s.config.dt);
}

#[test]
fn a_moving_wall_carries_a_resting_particle() {
    // a plate rising at 10 mm/s lifts the particle resting on it by far more
    // than the neighbour skin: the wall-contact candidates must follow the wall
    let model = ContactModelSpec {
        normal: NormalModel::Hertz,
        ..ContactModelSpec::default()
    };
    let p = one(Vec3::new(0.0, 0.0, R), Vec3::ZERO, Vec3::ZERO);
    let mut walls = floor();
    walls[0].velocity = [0.0, 0.0, 0.01];
    let mut s = sim(
        plain_set(0.5, 0.5, 0.1, model),
        p,
        &walls,
        4e-6,
        Vec3::new(0.0, 0.0, -9.81),
    );
    s.run(50_000, 1000, &mut RunControl::default(), |_| Flow::Continue);
    let plate_z = 0.01 * s.state.time;
    let gap = s.state.particles.pos[0].z - R - plate_z;
    assert!(plate_z > 10.0 * s.config.skin);
    assert!(gap < 0.0 && gap > -1e-5, "rides on the plate: gap {gap}");
    assert!(
        (s.state.particles.vel[0].z - 0.01).abs() < 1e-4,
        "{:?}",
        s.state.particles.vel[0]
    );
    assert!(
        s.wall_reaction(0).z < 0.0,
        "the particle presses on the plate"
    );
}

/// A sphere resting on a plate, spinning about the plate's normal at 10 rad/s,
/// for 0.5 s; returns the largest |ω_z| over the last 0.1 s and how far the
/// centre moved sideways. Only the twisting family can stop it (the tangential spring sees no slip at
/// the contact's centre, rolling resistance acts on the rolling part only).
fn spin_on_plate(twisting: TwistingModel) -> (f64, f64) {
    let model = ContactModelSpec {
        normal: NormalModel::Hertz,
        twisting,
        ..ContactModelSpec::default()
    };
    let p = one(
        Vec3::new(0.0, 0.0, R),
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, 10.0),
    );
    let dt = 4e-6;
    let mut s = sim(
        plain_set(0.5, 0.5, 0.1, model),
        p,
        &floor(),
        dt,
        Vec3::new(0.0, 0.0, -9.81),
    );
    let mut trace = Vec::new();
    s.run((0.5 / dt) as u64, 2500, &mut RunControl::default(), |s| {
        trace.push(s.state.particles.omega[0].z);
        Flow::Continue
    });
    // after the slip, the twist spring rings down (its dashpot has the
    // contact's damping ratio): no reversal left at the end
    let tail = &trace[trace.len() - 10..];
    let x = s.state.particles.pos[0];
    (
        tail.iter().fold(0.0f64, |m, w| m.max(w.abs())),
        (x.x * x.x + x.y * x.y).sqrt(),
    )
}

#[test]
fn twisting_marshall_stops_a_spin_about_the_contact_normal() {
    let (w_free, _) = spin_on_plate(TwistingModel::None);
    assert!(
        (w_free - 10.0).abs() < 0.1,
        "without twisting the spin is not resisted: {w_free}"
    );
    let (w, drift) = spin_on_plate(TwistingModel::Marshall);
    assert!(w < 0.05, "marshall stops the spin: {w} rad/s left");
    assert!(drift < 1e-6, "and the sphere stays where it was: {drift} m");
}
