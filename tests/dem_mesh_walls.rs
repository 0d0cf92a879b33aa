//! Triangle meshes as engine walls: a particle on a mesh must behave as on the
//! analytic surface the mesh represents (faces, shared edges and vertices alike),
//! keep its contact history from facet to facet, feel each face of a concave
//! corner, turn with the rotating vice like the analytic plate, and a mesh read
//! from STL must be the same wall.

use remora::dem::materials::{MaterialSet, GALVANIZED_STEEL, PASTE};
use remora::dem::particles::{ParticleInit, Particles};
use remora::dem::walls::mesh::{cylinder_mesh, grid_plane, TriMesh};
use remora::dem::walls::{Rotation, Wall, WallShape};
use remora::dem::world::{Flow, RunControl, SimConfig, Simulation};
use remora::dem::Vec3;

const R: f64 = 0.0008;
const RHO: f64 = 1677.0;
const G: Vec3 = Vec3 {
    x: 0.0,
    y: 0.0,
    z: -9.81,
};

fn set() -> MaterialSet {
    MaterialSet::paper_table_1()
}

/// Table 1 without adhesion (so a thrown sphere rolls on instead of sticking).
fn dry() -> MaterialSet {
    let mut s = set();
    for p in &mut s.interactions {
        p.jkr_surface_energy_j_m2 = 0.0;
        p.rolling_friction = 0.01;
    }
    s
}

fn sim(particles: &[ParticleInit], walls: &[Wall], g: Vec3) -> Simulation {
    sim_with(set(), particles, walls, g)
}

fn sim_with(set: MaterialSet, particles: &[ParticleInit], walls: &[Wall], g: Vec3) -> Simulation {
    let m = set.material_index(PASTE).unwrap() as u16;
    let mut p = Particles::default();
    for q in particles {
        p.push(ParticleInit { material: m, ..*q });
    }
    let cfg = SimConfig {
        dt: 2e-6,
        gravity: g,
        skin: 0.25 * R,
        reorder: false,
        damping_integration: Default::default(),
    };
    Simulation::new(set, p, walls, cfg).expect("valid simulation")
}

fn at(x: f64, y: f64, z: f64) -> ParticleInit {
    ParticleInit::at(Vec3::new(x, y, z), R, RHO, 0)
}

fn run(s: &mut Simulation, seconds: f64) {
    let steps = (seconds / s.config.dt).round() as u64;
    s.run(steps, u64::MAX, &mut RunControl::default(), |_| {
        Flow::Continue
    });
}

fn floor() -> Wall {
    Wall::fixed(
        WallShape::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        },
        GALVANIZED_STEEL,
    )
}

/// A flat mesh over ±5 mm with 1 mm squares: vertices on whole millimetres.
fn mesh_floor() -> Wall {
    Wall::mesh(
        &grid_plane(-0.005, 0.005, -0.005, 0.005, 0.0, 10, 10),
        GALVANIZED_STEEL,
    )
}

#[test]
fn resting_on_a_mesh_equals_resting_on_the_plane_on_faces_edges_and_vertices() {
    // adhesive (Table 1 JKR): the sphere settles to its zero-load overlap
    for (x, y, what) in [
        (0.00025, 0.0006, "face"),
        (0.0, 0.0005, "shared edge"),
        (0.0, 0.0, "shared vertex"),
    ] {
        let p = [at(x, y, R + 5e-6)];
        let mut a = sim(&p, &[floor()], G);
        let mut b = sim(&p, &[mesh_floor()], G);
        run(&mut a, 0.02);
        run(&mut b, 0.02);
        let (za, zb) = (a.state.particles.pos[0].z, b.state.particles.pos[0].z);
        assert!((za - zb).abs() < 1e-12, "{what}: plane {za}, mesh {zb}");
        assert!(
            R - za > 10e-6,
            "{what}: settled into adhesion, overlap {}",
            R - za
        );
        assert_eq!(b.contact_stats().wall_contacts, 1, "{what}: one contact");
        let (fa, fb) = (a.wall_reaction(0), b.wall_reaction(0));
        assert!((fa - fb).norm() < 1e-12 * fa.norm().max(1e-9), "{what}");
    }
}

#[test]
fn sliding_across_facets_keeps_the_tangential_history() {
    // a sphere thrown along a flat mesh (many coplanar facets, one patch) and
    // along the plane: friction and rolling resistance must act identically; a
    // reset history at each facet would change the stick–slip transition
    let throw = ParticleInit {
        vel: Vec3::new(0.25, 0.08, 0.0),
        ..at(-0.003, -0.002, R - 1e-6)
    };
    let mut a = sim_with(dry(), &[throw], &[floor()], G);
    let mut b = sim_with(dry(), &[throw], &[mesh_floor()], G);
    run(&mut a, 0.02);
    run(&mut b, 0.02);
    let (pa, pb) = (a.state.particles.pos[0], b.state.particles.pos[0]);
    let travelled = (pa - throw.pos).norm();
    assert!(
        travelled > 1e-3,
        "it moved over several facets: {travelled}"
    );
    assert!((pa - pb).norm() < 1e-9, "plane {pa:?}, mesh {pb:?}");
    assert!((a.state.particles.omega[0] - b.state.particles.omega[0]).norm() < 1e-6);
}

#[test]
fn rolling_over_a_convex_edge_keeps_one_contact() {
    // a flat face (x < 0) and one sloping 4° down (x > 0) meeting at an edge along y
    let s = 4f64.to_radians().tan() * 0.005;
    let v = vec![
        Vec3::new(-0.005, -0.005, 0.0),
        Vec3::new(0.0, -0.005, 0.0),
        Vec3::new(0.005, -0.005, -s),
        Vec3::new(-0.005, 0.005, 0.0),
        Vec3::new(0.0, 0.005, 0.0),
        Vec3::new(0.005, 0.005, -s),
    ];
    let t = vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
    let ridge = Wall::mesh(&TriMesh::new(v, t).unwrap(), GALVANIZED_STEEL);
    let throw = ParticleInit {
        vel: Vec3::new(0.04, 0.0, 0.0),
        omega: Vec3::new(0.0, 0.04 / R, 0.0),
        ..at(-0.001, 0.0, R - 1e-6)
    };
    let mut b = sim_with(dry(), &[throw], &[ridge], G);
    let dt = b.config.dt;
    let mut lost = 0;
    let mut most = 0;
    b.run((0.05 / dt) as u64, 10, &mut RunControl::default(), |s| {
        let c = s.contact_stats().wall_contacts;
        if c == 0 {
            lost += 1;
        }
        most = most.max(c);
        Flow::Continue
    });
    let p = b.state.particles.pos[0];
    assert!(p.x > 0.001, "it rolled over the edge: {p:?}");
    assert_eq!(lost, 0, "the contact was never lost");
    assert_eq!(most, 1, "one contact on a convex surface, also on the edge");
    // on the slope it rests on the sloping face
    let n = Vec3::new(4f64.to_radians().sin(), 0.0, 4f64.to_radians().cos());
    let d = (p - Vec3::new(0.0, 0.0, 0.0)).dot(n);
    assert!((d - R).abs() < 5e-6, "on the face: distance {d}");
}

#[test]
fn a_concave_mesh_corner_gives_one_contact_per_face_as_two_planes_do() {
    // an L: floor z = 0 for x > 0 and a wall x = 0 for z > 0, one mesh
    let v = vec![
        Vec3::new(0.0, -0.005, 0.0),
        Vec3::new(0.005, -0.005, 0.0),
        Vec3::new(0.005, 0.005, 0.0),
        Vec3::new(0.0, 0.005, 0.0),
        Vec3::new(0.0, -0.005, 0.005),
        Vec3::new(0.0, 0.005, 0.005),
    ];
    let t = vec![[0, 1, 2], [0, 2, 3], [0, 3, 5], [0, 5, 4]];
    let corner = Wall::mesh(&TriMesh::new(v, t).unwrap(), GALVANIZED_STEEL);
    let side = Wall::fixed(
        WallShape::Plane {
            point: [0.0; 3],
            normal: [1.0, 0.0, 0.0],
        },
        GALVANIZED_STEEL,
    );
    // gravity pushes it into the corner
    let g = Vec3::new(-5.0, 0.0, -9.81);
    let p = [at(R - 1e-6, 0.001, R - 1e-6)];
    let mut a = sim(&p, &[floor(), side], g);
    let mut b = sim(&p, &[corner], g);
    run(&mut a, 0.02);
    run(&mut b, 0.02);
    let (pa, pb) = (a.state.particles.pos[0], b.state.particles.pos[0]);
    assert!((pa - pb).norm() < 1e-12, "planes {pa:?}, mesh {pb:?}");
    assert_eq!(a.contact_stats().wall_contacts, 2);
    assert_eq!(b.contact_stats().wall_contacts, 2, "floor and wall");
}

#[test]
fn a_turned_mesh_plate_carries_its_paste_like_the_analytic_plate() {
    let rect = Wall::fixed(
        WallShape::Rectangle {
            center: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            u_axis: [1.0, 0.0, 0.0],
            half_extents: [0.005, 0.005],
        },
        GALVANIZED_STEEL,
    );
    let mesh = Wall::mesh(
        &grid_plane(-0.005, 0.005, -0.005, 0.005, 0.0, 1, 1),
        GALVANIZED_STEEL,
    );
    let turn = Rotation {
        axis: [1.0, 0.0, 0.0],
        pivot: [0.0; 3],
        angle_deg: 120.0,
        start_s: 0.01,
        duration_s: 0.05,
    };
    let p = [
        at(-0.002, 0.0, R - 20e-6),
        at(0.0, 0.001, R - 20e-6),
        // near the edge, over the diagonal of the two triangles
        at(0.0042, 0.0042, R - 20e-6),
    ];
    let mut ends = Vec::new();
    for w in [rect, mesh] {
        let w = Wall {
            rotation: Some(turn.clone()),
            ..w
        };
        let mut s = sim(&p, &[w], G);
        run(&mut s, 0.1);
        assert_eq!(s.state.particles.len(), 3);
        ends.push(s);
    }
    for k in 0..3 {
        let (a, b) = (
            ends[0].state.particles.pos[k],
            ends[1].state.particles.pos[k],
        );
        assert!(
            (a - b).norm() < 1e-9,
            "particle {k}: plate {a:?}, mesh {b:?}"
        );
        // past 90° the paste hangs under the plate, still stuck to its face
        let n = Vec3::new(0.0, -120f64.to_radians().sin(), 120f64.to_radians().cos());
        let d = a.dot(n);
        assert!(
            d > 0.5 * R && d < R,
            "particle {k} turned with the plate: {a:?}"
        );
    }
}

#[test]
fn a_triangulated_beaker_wall_holds_a_particle_like_the_analytic_tube() {
    let (radius, height) = (0.01, 0.01);
    let tube = Wall::fixed(
        WallShape::Tube {
            base: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
            radius,
            height,
        },
        GALVANIZED_STEEL,
    );
    let segments = 256;
    let sag = radius * (1.0 - (std::f64::consts::PI / segments as f64).cos());
    let mesh = Wall::mesh(
        &cylinder_mesh(radius, height, segments, false).unwrap(),
        GALVANIZED_STEEL,
    );
    // pushed sideways against the wall (gravity along x), at a facet's middle
    // and on a vertical edge between two facets
    let g = Vec3::new(9.81, 0.0, 0.0);
    let half = std::f64::consts::PI / segments as f64;
    for (angle, what) in [(half, "facet"), (0.0, "edge")] {
        let d = radius - R + 5e-6;
        let p = [at(d * angle.cos(), d * angle.sin(), 0.005)];
        let mut a = sim(&p, std::slice::from_ref(&tube), g);
        let mut b = sim(&p, std::slice::from_ref(&mesh), g);
        run(&mut a, 0.02);
        run(&mut b, 0.02);
        let ra = a.state.particles.pos[0].x.hypot(a.state.particles.pos[0].y);
        let rb = b.state.particles.pos[0].x.hypot(b.state.particles.pos[0].y);
        assert!(
            (ra - rb).abs() <= sag + 1e-9,
            "{what}: tube {ra}, mesh {rb}, sag {sag}"
        );
        assert_eq!(b.contact_stats().wall_contacts, 1, "{what}");
    }
}

#[test]
fn a_mesh_read_from_stl_in_millimetres_is_the_same_wall() {
    let m = grid_plane(-0.005, 0.005, -0.005, 0.005, 0.0, 10, 10);
    let stl = m.to_stl_binary_scaled(1e3);
    let back = TriMesh::from_stl(&stl, 1e-3).unwrap();
    let p = [at(0.0, 0.0005, R + 5e-6)];
    let mut a = sim(&p, &[mesh_floor()], G);
    let mut b = sim(&p, &[Wall::mesh(&back, GALVANIZED_STEEL)], G);
    run(&mut a, 0.01);
    run(&mut b, 0.01);
    // STL stores 32-bit floats: the surface is where it was to ~1e-9 m
    assert!((a.state.particles.pos[0].z - b.state.particles.pos[0].z).abs() < 1e-8);
}

#[test]
fn a_bad_mesh_is_refused_naming_the_field() {
    let w = Wall::fixed(
        WallShape::Mesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0]],
            triangles: vec![[0, 1, 2]],
            smooth_fold_deg: 0.0,
        },
        GALVANIZED_STEEL,
    );
    let set = set();
    let err = Simulation::new(
        set,
        Particles::default(),
        &[w],
        SimConfig {
            dt: 1e-6,
            gravity: G,
            skin: 1e-4,
            reorder: false,
            damping_integration: Default::default(),
        },
    )
    .err()
    .expect("refused")
    .to_string();
    assert!(err.starts_with("walls[0].shape."), "{err}");
    assert!(err.contains("vertex 2"), "{err}");
}
