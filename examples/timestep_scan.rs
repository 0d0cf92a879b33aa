//! Stable time step of the engine on the peer's resting beds: for each fraction
//! of the Rayleigh time, rest the bed for `T` seconds and report the largest
//! kinetic energy seen, the final coordination number and bed height against the
//! LAMMPS-settled state. A fraction is "stable" when the bed keeps its structure
//! (coordination and height within 2 %) and the kinetic energy stays far below
//! the bed's potential energy of one particle layer.
//!
//! `ke2/pe_layer` is the largest kinetic energy over the second half of the run.
//!
//! `cargo run --release --example timestep_scan -- [556|14000] [T_seconds] [f1,f2,...]`

use remora::dem::lammps_data;
use remora::dem::scenarios::bed;
use remora::dem::world::{DampingIntegration, Flow, RunControl};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(556);
    let t_end: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.05);
    let fractions: Vec<f64> = match args.get(3) {
        Some(list) => list
            .split(',')
            .map(|f| f.parse().expect("fraction"))
            .collect(),
        None => vec![0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3],
    };
    let text = if n == 14000 {
        include_str!("../benches/data/bed14000_L60.data")
    } else {
        include_str!("../benches/data/bed556.data")
    };
    let data = lammps_data::parse(text).expect("embedded bed");
    let pos: Vec<_> = data.atoms.iter().map(|a| a.pos).collect();
    let rad: Vec<_> = data.atoms.iter().map(|a| 0.5 * a.diameter).collect();
    let peer = bed::bed_stats(&pos, &rad);
    let m: f64 = data
        .atoms
        .iter()
        .map(|a| a.density * std::f64::consts::PI / 6.0 * a.diameter.powi(3))
        .sum();
    let pe_layer = m * 9.81 * data.atoms[0].diameter;
    println!(
        "LAMMPS bed: N={} coordination={:.4} height={:.3} mm",
        peer.particles,
        peer.coordination_number,
        peer.height_m * 1e3
    );
    println!("damping  fraction  dt_s       ke2/pe_layer     coordination  height_mm  verdict");
    for (damping_integration, frac) in [DampingIntegration::Explicit, DampingIntegration::Implicit]
        .into_iter()
        .flat_map(|d| fractions.iter().map(move |&f| (d, f)))
    {
        let spec = bed::BedSpec {
            time_step_fraction: frac,
            keep_velocities: true,
            damping_integration,
        };
        let (mut sim, ts) = bed::build(&data, &spec).expect("bed");
        let steps = (t_end / ts.dt_s).ceil() as u64;
        // the first half lets the contact springs (which start unloaded) settle
        let mut max_ke: f64 = 0.0;
        let half = sim.state.time + 0.5 * t_end;
        sim.run(steps, 50, &mut RunControl::default(), |s| {
            let ke = s.state.particles.kinetic_energy();
            if s.state.time > half {
                max_ke = max_ke.max(ke);
            }
            if ke > pe_layer {
                Flow::Stop
            } else {
                Flow::Continue
            }
        });
        let st = bed::bed_stats(&sim.state.particles.pos, &sim.state.particles.radius);
        let ok = (st.coordination_number / peer.coordination_number - 1.0).abs() < 0.02
            && (st.height_m / peer.height_m - 1.0).abs() < 0.02
            && max_ke < 1e-4 * pe_layer;
        println!(
            "{damping_integration:?} {frac:<8}  {:.3e}  {:<15.3e}  {:<12.4}  {:<9.3}  {}",
            ts.dt_s,
            max_ke / pe_layer,
            st.coordination_number,
            st.height_m * 1e3,
            if ok { "stable" } else { "UNSTABLE" }
        );
    }
}
