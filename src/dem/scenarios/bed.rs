//! A dense resting bed read from a LAMMPS data file (the peer's settled beds),
//! on a JKR plate between frictionless side walls, set up exactly as the peer
//! decks (`benches/data/params.lmp`, `in.bench`) do: paste–plate γ = 2.11 with the
//! plate's elastic constants equal to the paste's, spring–dashpot rolling
//! (k_r = 1000 N/m, γ_r = 0.08 N·s/m), no gravity on the walls. Used by the
//! engine benchmark and the LAMMPS comparison tests.

use super::super::contact::{
    ContactModelSpec, DampingModel, NormalModel, RollingModel, TangentialModel, TwistingModel,
};
use super::super::lammps_data::DataFile;
use super::super::materials::{Material, MaterialSet, PairInteraction, PASTE};
use super::super::particles::{ParticleInit, Particles};
use super::super::timestep::TimeStep;
use super::super::vec3::Vec3;
use super::super::walls::{Wall, WallShape};
use super::super::world::{DampingIntegration, SimConfig, SimError, Simulation};
use serde::Serialize;

/// How to set up a bed.
#[derive(Debug, Clone)]
pub struct BedSpec {
    pub time_step_fraction: f64,
    /// Keep the velocities stored in the data file.
    pub keep_velocities: bool,
    pub damping_integration: DampingIntegration,
}

/// The peer's material set: paste, a plate with the paste's elastic constants, side walls.
pub fn peer_material_set() -> MaterialSet {
    let mut set = MaterialSet::paper_table_1();
    let paste = set.material(PASTE).expect("paste").clone();
    let like_paste = |name: &str| Material {
        name: name.into(),
        ..paste.clone()
    };
    set.name = "lammps-peer-bed".into();
    set.materials = vec![paste.clone(), like_paste("plate"), like_paste("side_wall")];
    // the deck's pair_style: sds rolling, no twisting family
    let spring = ContactModelSpec {
        rolling: RollingModel::spring_dashpot(),
        twisting: TwistingModel::None,
        ..ContactModelSpec::default()
    };
    set.default_model = spring;
    let pp = set.interactions[0].clone();
    set.interactions = vec![
        pp.clone(),
        PairInteraction {
            materials: [PASTE.into(), "plate".into()],
            jkr_surface_energy_j_m2: 2.11,
            ..pp.clone()
        },
        PairInteraction {
            materials: [PASTE.into(), "side_wall".into()],
            static_friction: 0.0,
            rolling_friction: 0.0,
            jkr_surface_energy_j_m2: 0.0,
            model: Some(ContactModelSpec {
                normal: NormalModel::Hertz,
                damping: DampingModel::EdemRestitution,
                tangential: TangentialModel::None,
                rolling: RollingModel::None,
                ..spring
            }),
            ..pp
        },
    ];
    set
}

/// Builds the resting-bed simulation from a parsed data file; the plate is z = 0,
/// side walls bound x and y to the data file's box.
pub fn build(data: &DataFile, spec: &BedSpec) -> Result<(Simulation, TimeStep), SimError> {
    let set = peer_material_set();
    let paste = set.material(PASTE)?.clone();
    let mut particles = Particles::default();
    let mut rmin = f64::INFINITY;
    for a in &data.atoms {
        let r = 0.5 * a.diameter;
        rmin = rmin.min(r);
        let mut p = ParticleInit::at(a.pos, r, a.density, 0);
        if spec.keep_velocities {
            p.vel = a.vel;
            p.omega = a.omega;
        }
        particles.push(p);
    }
    let ts = TimeStep::rayleigh([(&paste, rmin)], spec.time_step_fraction).ok_or_else(|| {
        SimError::Invalid(crate::error::FieldError::new(
            "time_step_fraction",
            "gives no time step",
        ))
    })?;
    let plane = |point: [f64; 3], normal: [f64; 3], material: &str| Wall {
        shape: WallShape::Plane { point, normal },
        material: material.into(),
        velocity: [0.0; 3],
        rotation: None,
    };
    let (lo, hi) = (data.lo, data.hi);
    let walls = vec![
        plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "plate"),
        plane([lo.x, 0.0, 0.0], [1.0, 0.0, 0.0], "side_wall"),
        plane([hi.x, 0.0, 0.0], [-1.0, 0.0, 0.0], "side_wall"),
        plane([0.0, lo.y, 0.0], [0.0, 1.0, 0.0], "side_wall"),
        plane([0.0, hi.y, 0.0], [0.0, -1.0, 0.0], "side_wall"),
    ];
    let config = SimConfig {
        dt: ts.dt_s,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.25 * rmin,
        reorder: true,
        damping_integration: spec.damping_integration,
    };
    Ok((Simulation::new(set, particles, &walls, config)?, ts))
}

/// Structure of a bed: what the LAMMPS comparison checks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BedStats {
    pub particles: usize,
    /// Particle–particle pairs with geometric overlap, ×2/N.
    pub coordination_number: f64,
    /// Particles touching the plate (geometric overlap) per particle.
    pub plate_contacts_per_particle: f64,
    /// Bed height: the 95th percentile of z + r (m).
    pub height_m: f64,
    /// Highest particle top (m).
    pub max_height_m: f64,
    pub mean_z_m: f64,
}

/// Geometric statistics of a bed given positions and radii (plate at z = 0).
pub fn bed_stats(pos: &[Vec3], radius: &[f64]) -> BedStats {
    let n = pos.len();
    let mut nl = super::super::neighbors::NeighborList::new(0.0);
    nl.build(pos, radius, 0.0);
    let pairs = (0..nl.len())
        .filter(|&k| {
            let (i, j) = (nl.pair_i[k] as usize, nl.pair_j[k] as usize);
            (pos[i] - pos[j]).norm() < radius[i] + radius[j]
        })
        .count();
    let plate = (0..n).filter(|&i| pos[i].z < radius[i]).count();
    let mut tops: Vec<f64> = (0..n).map(|i| pos[i].z + radius[i]).collect();
    tops.sort_by(f64::total_cmp);
    let q = |f: f64| tops[((n as f64 - 1.0) * f).round() as usize];
    BedStats {
        particles: n,
        coordination_number: 2.0 * pairs as f64 / n as f64,
        plate_contacts_per_particle: plate as f64 / n as f64,
        height_m: q(0.95),
        max_height_m: q(1.0),
        mean_z_m: pos.iter().map(|p| p.z).sum::<f64>() / n as f64,
    }
}
