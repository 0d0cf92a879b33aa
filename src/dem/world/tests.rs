//! Save, resume and branch: a run split anywhere and continued from its
//! saved state is the unbroken run, bit for bit; a branch leaves its parent
//! alone.

use super::*;
use crate::dem::checkpoint::Checkpoint;
use crate::dem::materials::{GALVANIZED_STEEL, PASTE};
use crate::dem::particles::ParticleInit;
use crate::dem::timestep::TimeStep;
use crate::dem::walls::{Rotation, WallShape};

const R: f64 = 1e-3;

/// Uniform numbers in [-0.5, 0.5) from an xorshift of `seed`.
fn uniform(mut s: u64) -> impl FnMut() -> f64 {
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// A steel plate facing down at height `z`, `half` wide each way about the z axis.
fn ceiling(z: f64, half: f64) -> Wall {
    Wall::fixed(
        WallShape::Rectangle {
            center: [0.0, 0.0, z],
            normal: [0.0, 0.0, -1.0],
            u_axis: [1.0, 0.0, 0.0],
            half_extents: [half, half],
        },
        GALVANIZED_STEEL,
    )
}

/// A few hundred Table 1 paste particles thrown at random onto a plate, in
/// a tube, under a plate turning about x: pairs and walls in and out of
/// contact, rebuilds, reordering and a moving wall all happen in 400 steps.
fn bed(materials: MaterialSet) -> Simulation {
    let paste = materials.material(PASTE).unwrap().clone();
    let idx = materials.material_index(PASTE).unwrap() as u16;
    let mut rnd = uniform(0x9E37_79B9_7F4A_7C15);
    let mut particles = Particles::default();
    let pitch = 2.1 * R;
    for k in 0..6 {
        for j in 0..8 {
            for i in 0..8 {
                let pos = Vec3::new(
                    (i as f64 - 3.5) * pitch,
                    (j as f64 - 3.5) * pitch,
                    1.2 * R + k as f64 * pitch,
                );
                particles.push(ParticleInit {
                    vel: Vec3::new(rnd(), rnd(), rnd() - 0.3) * 0.2,
                    omega: Vec3::new(rnd(), rnd(), rnd()) * 50.0,
                    ..ParticleInit::at(pos, R * (1.0 + 0.2 * rnd()), paste.density_kg_m3, idx)
                });
            }
        }
    }
    let walls = [
        Wall::fixed(
            WallShape::Plane {
                point: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
            },
            GALVANIZED_STEEL,
        ),
        Wall::fixed(
            WallShape::Tube {
                base: [0.0; 3],
                axis: [0.0, 0.0, 1.0],
                radius: 9.5 * R,
                height: 20.0 * R,
            },
            GALVANIZED_STEEL,
        ),
        Wall {
            rotation: Some(Rotation {
                axis: [1.0, 0.0, 0.0],
                pivot: [0.0, 0.0, 14.0 * R],
                angle_deg: 30.0,
                start_s: 0.0,
                duration_s: 0.002,
            }),
            velocity: [0.0, 0.0, -0.3],
            ..ceiling(14.0 * R, 8.0 * R)
        },
    ];
    let ts = TimeStep::rayleigh([(&paste, 0.8 * R)], 0.2).unwrap();
    let config = SimConfig {
        dt: ts.dt_s,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.25 * R,
        reorder: true,
        damping_integration: DampingIntegration::Implicit,
    };
    Simulation::new(materials, particles, &walls, config).unwrap()
}

fn table1() -> MaterialSet {
    MaterialSet::builtin("paper-table-1").unwrap()
}

/// Steps `from..to` of the protocol: plain steps, and at step 150 the
/// particles of odd id above the middle are taken out (histories carried).
fn advance(sim: &mut Simulation, from: u64, to: u64) {
    for k in from..to {
        if k == 150 {
            sim.remove_particles(|p, i| p.id[i] % 2 == 1 && p.pos[i].z > 5.0 * R);
        }
        sim.step();
    }
}

/// The state as bytes, the wall-clock time left out (the only thing a
/// rerun may change).
fn fingerprint(sim: &Simulation) -> Vec<u8> {
    let mut st = sim.snapshot();
    st.counters.wall_s = 0.0;
    let mut out = Vec::new();
    ciborium::into_writer(&st, &mut out).unwrap();
    out
}

fn unbroken(threads: usize, steps: u64) -> Vec<u8> {
    with_threads(threads, || {
        let mut sim = bed(table1());
        advance(&mut sim, 0, steps);
        fingerprint(&sim)
    })
    .unwrap()
}

#[test]
fn a_run_saved_anywhere_and_resumed_is_the_unbroken_run_bit_for_bit() {
    const N: u64 = 400;
    for threads in [1, 2] {
        let whole = unbroken(threads, N);
        for split in [0, 1, 37, 150, 151, 299] {
            let resumed = with_threads(threads, || {
                let mut sim = bed(table1());
                advance(&mut sim, 0, split);
                let bytes = Checkpoint::of(&sim, "", "step", serde_json::Value::Null)
                    .to_bytes()
                    .unwrap();
                drop(sim);
                let mut sim = Checkpoint::from_bytes(&bytes).unwrap().resume().unwrap();
                advance(&mut sim, split, N);
                fingerprint(&sim)
            })
            .unwrap();
            assert!(
                resumed == whole,
                "{threads} thread(s), split at step {split}: the resumed run differs"
            );
        }
    }
    // the system is busy enough to mean something: contacts, rebuilds, a moved wall
    with_threads(1, || {
        let mut sim = bed(table1());
        advance(&mut sim, 0, N);
        let c = sim.contact_stats();
        assert!(c.particle_contacts > 50 && c.wall_contacts > 10, "{c:?}");
        assert!(sim.neighbor_builds() > 3, "{}", sim.neighbor_builds());
        assert!(sim.state.particles.len() < 384);
        assert!(!sim.state.walls[2].pose().is_identity());
    })
    .unwrap();
}

#[test]
fn a_branch_leaves_its_parent_as_it_was() {
    with_threads(2, || {
        let mut parent = bed(table1());
        advance(&mut parent, 0, 120);
        let before = fingerprint(&parent);
        let mut child = parent.branch();
        // the child goes another way: the plate stops, everything else runs on
        child.state.walls[2].set_velocity(Vec3::ZERO);
        advance(&mut child, 120, 300);
        assert_eq!(fingerprint(&parent), before, "the parent was touched");
        assert_ne!(fingerprint(&child), before);
        // and the parent continues exactly as if it had never been branched
        advance(&mut parent, 120, 400);
        assert!(fingerprint(&parent) == unbroken(2, 400));
    })
    .unwrap();
}

#[test]
fn a_state_continues_under_its_materials_by_name_and_under_new_physics() {
    with_threads(1, || {
        let mut sim = bed(table1());
        advance(&mut sim, 0, 200);
        let state = sim.snapshot();
        let cfg = sim.config.clone();
        // the same materials listed the other way round: the same run
        let mut reversed = table1();
        reversed.materials.reverse();
        let mut a = Simulation::from_state(reversed, cfg.clone(), state.clone()).unwrap();
        let mut b = Simulation::from_state(table1(), cfg.clone(), state.clone()).unwrap();
        advance(&mut a, 200, 300);
        advance(&mut b, 200, 300);
        assert_eq!(a.state.particles.pos, b.state.particles.pos);
        // a stickier candidate from the same bed: it runs, and differently
        let mut sticky = table1();
        for p in &mut sticky.interactions {
            p.jkr_surface_energy_j_m2 *= 4.0;
        }
        let mut c = Simulation::from_state(sticky, cfg.clone(), state.clone()).unwrap();
        advance(&mut c, 200, 300);
        assert_ne!(c.state.particles.pos, b.state.particles.pos);
        // a set without the paste cannot carry it
        let mut missing = table1();
        missing.materials.retain(|m| m.name != PASTE);
        missing
            .interactions
            .retain(|p| !p.materials.iter().any(|m| m == PASTE));
        let e = Simulation::from_state(missing, cfg, state).err().unwrap();
        assert!(
            e.to_string()
                .contains("`polymer` is not in the material set"),
            "{e}"
        );
    })
    .unwrap();
}

#[test]
fn a_damaged_state_is_refused_before_it_is_stepped() {
    let sim = bed(table1());
    let mut st = sim.snapshot();
    st.particles.pos.pop();
    let e = Simulation::from_state(table1(), sim.config.clone(), st)
        .err()
        .unwrap();
    assert!(e.to_string().contains("do not match"), "{e}");
}

/// Every pair contact's history by the pair's particle ids.
fn histories(sim: &Simulation) -> std::collections::BTreeMap<(u32, u32), String> {
    let st = &sim.state;
    (0..st.nl.len())
        .filter(|&k| st.pair_hist[k].touching)
        .map(|k| {
            let (i, j) = (st.nl.pair_i[k] as usize, st.nl.pair_j[k] as usize);
            let (a, b) = (st.particles.id[i], st.particles.id[j]);
            let h = if a < b {
                st.pair_hist[k]
            } else {
                st.pair_hist[k].swapped()
            };
            ((a.min(b), a.max(b)), format!("{h:?}"))
        })
        .collect()
}

#[test]
fn particles_added_mid_run_leave_the_contacts_history_and_fall_in() {
    with_threads(1, || {
        let mut sim = bed(table1());
        advance(&mut sim, 0, 200);
        let before = histories(&sim);
        assert!(before.len() > 50, "a bed with contacts: {}", before.len());
        let n = sim.state.particles.len();
        let idx = sim.materials.material_index(PASTE).unwrap() as u16;
        let rho = sim.materials.material(PASTE).unwrap().density_kg_m3;
        // two new particles high in the tube, one larger than any before
        let added = sim
            .add_particles([
                ParticleInit::at(Vec3::new(0.0, 0.0, 18.0 * R), R, rho, idx),
                ParticleInit::at(Vec3::new(4.0 * R, 0.0, 18.0 * R), 1.5 * R, rho, idx),
            ])
            .unwrap();
        assert_eq!((added, sim.state.particles.len()), (2, n + 2));
        assert_eq!(
            histories(&sim),
            before,
            "the bed's contacts keep their history"
        );
        let newest = *sim.state.particles.id.iter().max().unwrap();
        let new_ids = [newest - 1, newest];
        let z = |s: &Simulation| {
            s.state
                .particles
                .id
                .iter()
                .zip(&s.state.particles.pos)
                .filter(|(k, _)| new_ids.contains(k))
                .map(|(_, p)| p.z)
                .sum::<f64>()
        };
        let z0 = z(&sim);
        for _ in 0..300 {
            sim.step();
        }
        assert!(z(&sim) < z0, "the new particles fall");
        assert!(sim.state.particles.pos.iter().all(|p| p.is_finite()));
        // a material outside the set is refused, naming the particle
        let e = sim
            .add_particles([ParticleInit::at(Vec3::ZERO, R, rho, 99)])
            .unwrap_err();
        assert!(e.to_string().contains("material"), "{e}");
        assert_eq!(sim.state.particles.len(), n + 2, "nothing added");
    })
    .unwrap();
}

/// Paste carried by a turning plate (moving rigidly with it, each particle
/// also wandering a little in the plate's frame, a few falling off in the
/// world's for a while and then removed), past a fixed floor it sweeps down to and a plate far away: at
/// every step the lists are rebuilt only when `lists_stale` says so, and
/// then every pair within reach is listed and every particle within reach
/// of a wall is its candidate; the rebuilds are far fewer than the plain
/// displacement test makes.
#[test]
fn rebuilds_counted_in_a_turning_frame_miss_no_contact() {
    let set = table1();
    let paste = set.material(PASTE).unwrap().clone();
    let idx = set.material_index(PASTE).unwrap() as u16;
    let mut rnd = uniform(0x2545_F491_4F6C_DD1D);
    // the plate's underside at z = 10 R, turning half a turn about x through
    // the origin; the paste hangs under it in the plate's frame
    let mut body = Vec::new();
    let mut particles = Particles::default();
    for j in 0..6 {
        for i in 0..6 {
            let b = Vec3::new(
                (i as f64 - 2.5) * 2.05 * R,
                (j as f64 - 2.5) * 2.05 * R,
                8.95 * R,
            );
            body.push(b);
            particles.push(ParticleInit::at(b, R, paste.density_kg_m3, idx));
        }
    }
    let walls = [
        Wall {
            rotation: Some(Rotation {
                axis: [1.0, 0.0, 0.0],
                pivot: [0.0; 3],
                angle_deg: 180.0,
                start_s: 0.0,
                duration_s: 1.0,
            }),
            ..ceiling(10.0 * R, 7.0 * R)
        },
        // turned half way the paste's tips pass 1.05 R from this floor, and
        // at the end they sit on it
        Wall::fixed(
            WallShape::Plane {
                point: [0.0, 0.0, -10.0 * R],
                normal: [0.0, 0.0, 1.0],
            },
            GALVANIZED_STEEL,
        ),
        ceiling(200.0 * R, 20.0 * R),
    ];
    let config = SimConfig {
        dt: 1e-3,
        gravity: Vec3::ZERO,
        skin: 0.25 * R,
        reorder: true,
        damping_integration: DampingIntegration::Implicit,
    };
    let mut sim = Simulation::new(set, particles, &walls, config).unwrap();
    let reach = sim.reach;
    let (mut builds, mut plain) = (0, 0);
    let steps = 1000;
    for k in 1..=steps {
        let t = k as f64 / steps as f64;
        for w in &mut sim.state.walls {
            w.set_time(t);
        }
        let pose = *sim.state.walls[0].pose();
        let p = &mut sim.state.particles;
        for i in 0..p.len() {
            let id = p.id[i] as usize;
            body[id] += Vec3::new(rnd(), rnd(), rnd()) * (0.004 * R);
            // the last few fall straight down in the world for a while
            p.pos[i] = if id >= 33 && t > 0.2 {
                p.pos[i] - Vec3::new(0.0, 0.0, 0.02 * R)
            } else {
                pose.to_world(body[id])
            };
        }
        if k == 300 {
            // and are gone (dropped, as a protocol removes them)
            sim.remove_particles(|p, i| p.id[i] >= 33);
        }
        if sim.state.nl.needs_rebuild(&sim.state.particles.pos) || sim.walls_moved() {
            plain += 1;
        }
        if sim.lists_stale() {
            sim.rebuild();
            builds += 1;
        }
        let p = &sim.state.particles;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if (p.pos[i] - p.pos[j]).norm() < p.radius[i] + p.radius[j] + reach {
                    assert!(
                        sim.state.nl.find(i as u32, j as u32).is_some(),
                        "step {k}: pair {i} {j} not listed"
                    );
                }
            }
            let (a, b) = (
                sim.state.wc_start[i] as usize,
                sim.state.wc_start[i + 1] as usize,
            );
            for (w, wall) in sim.state.walls.iter().enumerate() {
                if wall.contact(p.pos[i], p.radius[i], reach).is_some() {
                    assert!(
                        sim.state.wc_wall[a..b].contains(&(w as u16)),
                        "step {k}: particle {i} within reach of wall {w} is not its candidate"
                    );
                }
            }
        }
    }
    // the floor was reached: its contacts were listed in time
    let p = &sim.state.particles;
    let on_floor = (0..p.len())
        .filter(|&i| {
            sim.state.walls[1]
                .contact(p.pos[i], p.radius[i], reach)
                .is_some()
        })
        .count();
    assert!(on_floor > 0, "the paste never reached the floor");
    assert!(
        builds * 4 < plain,
        "{builds} rebuilds, the plain test {plain}"
    );
}
