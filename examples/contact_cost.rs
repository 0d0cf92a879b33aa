//! Cost of each contact sub-model on the 14,000-particle resting bed: switches
//! one family off at a time and reports particle-steps/s (a profiling aid).
//! `cargo run --release --example contact_cost -- [steps]`
use remora::dem::contact::{RollingModel, TangentialModel};
use remora::dem::lammps_data;
use remora::dem::scenarios::bed;
use remora::dem::world::{Flow, RunControl};

fn main() {
    let steps: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let data = lammps_data::parse(lammps_data::BED_14000).unwrap();
    for variant in ["full", "no_rolling", "no_tangential", "neither"] {
        let spec = bed::BedSpec {
            time_step_fraction: 0.05,
            threads: 1,
            keep_velocities: true,
            damping_integration: Default::default(),
        };
        let (mut sim, _) = bed::build(&data, &spec).unwrap();
        let mut set = sim.materials.clone();
        for p in set.interactions.iter_mut() {
            let mut m = p.model.unwrap_or(set.default_model);
            if variant == "no_rolling" || variant == "neither" {
                m.rolling = RollingModel::None;
            }
            if variant == "no_tangential" || variant == "neither" {
                m.tangential = TangentialModel::None;
            }
            p.model = Some(m);
        }
        let (pos, walls) = (sim.particles.clone(), ());
        let _ = walls;
        let cfg = sim.config.clone();
        let w: Vec<_> = bed_walls(&data);
        sim = remora::dem::world::Simulation::new(set, pos, &w, cfg).unwrap();
        sim.run(50, u64::MAX, &mut RunControl::default(), |_| Flow::Continue);
        let w0 = sim.counters.wall_s;
        sim.run(steps, u64::MAX, &mut RunControl::default(), |_| {
            Flow::Continue
        });
        let ps = sim.particles.len() as f64 * steps as f64 / (sim.counters.wall_s - w0);
        println!("{variant:<14} {ps:.3e} particle-steps/s");
    }
}

fn bed_walls(data: &lammps_data::DataFile) -> Vec<remora::dem::walls::Wall> {
    use remora::dem::walls::{Wall, WallShape};
    let plane = |point: [f64; 3], normal: [f64; 3], material: &str| Wall {
        shape: WallShape::Plane { point, normal },
        material: material.into(),
        velocity: [0.0; 3],
    };
    let (lo, hi) = (data.lo, data.hi);
    vec![
        plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "plate"),
        plane([lo.x, 0.0, 0.0], [1.0, 0.0, 0.0], "side_wall"),
        plane([hi.x, 0.0, 0.0], [-1.0, 0.0, 0.0], "side_wall"),
        plane([0.0, lo.y, 0.0], [0.0, 1.0, 0.0], "side_wall"),
        plane([0.0, hi.y, 0.0], [0.0, -1.0, 0.0], "side_wall"),
    ]
}
