use remora::dem::lammps_data;
use remora::dem::scenarios::bed;
use remora::dem::world::{Flow, RunControl};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frac: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(0.05);
    let steps: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let big = args.get(3).is_some();
    let data = lammps_data::parse(if big {
        lammps_data::BED_14000
    } else {
        lammps_data::BED_556
    })
    .unwrap();
    let s0 = bed::bed_stats(
        &data.atoms.iter().map(|a| a.pos).collect::<Vec<_>>(),
        &data
            .atoms
            .iter()
            .map(|a| 0.5 * a.diameter)
            .collect::<Vec<_>>(),
    );
    println!("data: {s0:?}");
    let spec = bed::BedSpec {
        time_step_fraction: frac,
        threads: 1,
        keep_velocities: true,
    };
    let (mut sim, _ts) = bed::build(&data, &spec).unwrap();
    if std::env::var("NOREORDER").is_ok() {
        sim.config.reorder = false;
    }
    if std::env::var("NOWALLS").is_ok() {
        sim.walls.truncate(1);
    }
    let mut ctl = RunControl::default();
    for _ in 0..10 {
        sim.run(steps / 10, u64::MAX, &mut ctl, |_| Flow::Continue);
        let st = sim.contact_stats();
        let bs = bed::bed_stats(&sim.particles.pos, &sim.particles.radius);
        println!(
            "t={:.4} ke={:.3e} cn={:.3} wall={} geo_cn={:.3} h={:.5} builds={}",
            sim.time,
            sim.particles.kinetic_energy(),
            st.coordination_number,
            st.wall_contacts,
            bs.coordination_number,
            bs.height_m,
            sim.neighbor_builds()
        );
    }
}
