use remora::dem::materials::MaterialSet;
use remora::dem::particles::{ParticleInit, Particles};
use remora::dem::walls::{Wall, WallShape};
use remora::dem::world::{Flow, RunControl, SimConfig, Simulation};
use remora::dem::Vec3;

fn main() {
    let set = MaterialSet::paper_table_1();
    let mut p = Particles::default();
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1);
    for k in 0..n {
        p.push(ParticleInit::at(
            Vec3::new(0.0, 0.0, 0.0008 + k as f64 * 0.0016),
            0.0008,
            1677.0,
            0,
        ));
    }
    let walls = vec![Wall {
        shape: WallShape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        material: "fiberboard_tape".into(),
        velocity: [0.0; 3],
    }];
    let cfg = SimConfig {
        dt: 4.17e-6,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.0002,
        threads: 1,
        reorder: true,
    };
    let mut sim = Simulation::new(set, p, &walls, cfg).unwrap();
    let mut ctl = RunControl::default();
    for _ in 0..10 {
        sim.run(200, u64::MAX, &mut ctl, |_| Flow::Continue);
        println!(
            "t={:.4} z={:?} vz={:?} ke={:.3e} {:?}",
            sim.time,
            sim.particles.pos.iter().map(|p| p.z).collect::<Vec<_>>(),
            sim.particles.vel.iter().map(|p| p.z).collect::<Vec<_>>(),
            sim.particles.kinetic_energy(),
            sim.contact_stats()
        );
    }
}
