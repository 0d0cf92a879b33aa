//! A compact picture of a simulation's state for viewers: every particle's
//! centre and radius and every wall's surface as triangles, in millimetres.
//! The job runner attaches the last one to a run's result (`final_state`),
//! which the dashboard draws in 3D; ParaView output is [`super::vtk`].

use super::vec3::Vec3;
use super::world::Simulation;
use serde::{Deserialize, Serialize};

/// Most particles a frame lists; beyond it every k-th particle is kept
/// (`particles_every` says which k) so a result stays a few MB at most.
pub const FRAME_MAX_PARTICLES: usize = 60_000;

/// The particles and walls at one instant (coordinates in mm, rounded to f32).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Simulated time of the frame (s).
    pub time_s: f64,
    /// Particles in the simulation at that time.
    pub particle_count: usize,
    /// Every `particles_every`-th particle is listed (1: all of them).
    pub particles_every: usize,
    pub x_mm: Vec<f32>,
    pub y_mm: Vec<f32>,
    pub z_mm: Vec<f32>,
    pub radius_mm: Vec<f32>,
    /// Index into `materials`.
    pub material: Vec<u16>,
    /// Material names, by index.
    pub materials: Vec<String>,
    pub walls: Vec<FrameWall>,
}

/// One wall's surface at its pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameWall {
    /// The wall's shape type (`plane`, `ribbed`, `tube`, `mesh`, ...).
    pub shape: String,
    pub material: String,
    /// Vertices (mm).
    pub vertices_mm: Vec<[f32; 3]>,
    /// Triangles as indices into `vertices_mm`.
    pub triangles: Vec<[u32; 3]>,
}

impl Frame {
    /// The state of `sim` now. Infinite planes are drawn as squares twice the
    /// particles' extent around them.
    pub fn of(sim: &Simulation) -> Frame {
        let p = &sim.state.particles;
        let n = p.len();
        let every = n.div_ceil(FRAME_MAX_PARTICLES).max(1);
        let mm = |v: f64| (v * 1e3) as f32;
        let idx = (0..n).step_by(every);
        let (mut lo, mut hi) = (
            Vec3::new(f64::MAX, f64::MAX, f64::MAX),
            -Vec3::new(f64::MAX, f64::MAX, f64::MAX),
        );
        for &x in &p.pos {
            lo = Vec3::new(lo.x.min(x.x), lo.y.min(x.y), lo.z.min(x.z));
            hi = Vec3::new(hi.x.max(x.x), hi.y.max(x.y), hi.z.max(x.z));
        }
        let (around, extent) = if n == 0 {
            (Vec3::ZERO, 1e-3)
        } else {
            ((lo + hi) * 0.5, (hi - lo).norm().max(1e-3))
        };
        let names: Vec<String> = sim
            .materials
            .materials
            .iter()
            .map(|m| m.name.clone())
            .collect();
        let walls = sim
            .state
            .walls
            .iter()
            .map(|w| {
                let (v, t) = w.surface(around, extent);
                FrameWall {
                    shape: w.shape.type_name().to_string(),
                    material: names.get(w.material as usize).cloned().unwrap_or_default(),
                    vertices_mm: v.iter().map(|x| [mm(x.x), mm(x.y), mm(x.z)]).collect(),
                    triangles: t,
                }
            })
            .collect();
        Frame {
            time_s: sim.state.time,
            particle_count: n,
            particles_every: every,
            x_mm: idx.clone().map(|i| mm(p.pos[i].x)).collect(),
            y_mm: idx.clone().map(|i| mm(p.pos[i].y)).collect(),
            z_mm: idx.clone().map(|i| mm(p.pos[i].z)).collect(),
            radius_mm: idx.clone().map(|i| mm(p.radius[i])).collect(),
            material: idx.map(|i| p.material[i]).collect(),
            materials: names,
            walls,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::scenarios::ScenarioSpec;
    use crate::dem::world::RunControl;

    #[test]
    fn a_frame_lists_every_particle_and_the_walls_at_the_end() {
        let spec =
            ScenarioSpec::from_json(r#"{"kind":"pulloff","geometry":"sphere_wall"}"#).unwrap();
        let mut frames: Vec<Frame> = Vec::new();
        let r = {
            let mut hook = |s: &Simulation| frames.push(Frame::of(s));
            spec.run(1, &mut RunControl::final_state_only(&mut hook))
                .unwrap()
        };
        assert_eq!(frames.len(), 1, "only the final state is handed over");
        let f = frames.pop().unwrap();
        assert_eq!(f.particle_count, r.performance.particles);
        assert_eq!(f.particles_every, 1);
        assert_eq!(f.x_mm.len(), f.particle_count);
        assert_eq!(f.radius_mm.len(), f.particle_count);
        assert!(
            f.radius_mm.iter().all(|&r| r > 0.0 && r < 10.0),
            "mm, not m"
        );
        assert!(!f.walls.is_empty(), "the plate is drawn");
        for w in &f.walls {
            assert!(!w.triangles.is_empty(), "{}", w.shape);
            let nv = w.vertices_mm.len() as u32;
            assert!(w.triangles.iter().flatten().all(|&k| k < nv));
        }
        assert!(f.time_s > 0.0);
    }
}
