//! Structure-of-arrays particle store: one `Vec` per quantity, indexed by slot.
//! Slots are reordered by cell (locality) when the neighbour list is rebuilt;
//! `id` is the stable identity of a particle.

use super::vec3::Vec3;
use std::f64::consts::PI;

/// How a particle moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Motion {
    /// Newton–Euler under gravity and contact forces.
    #[default]
    Free,
    /// Prescribed velocity (translation only, no rotation): the force on it is still
    /// computed and can be read (a tensile tester's grip).
    Prescribed,
}

#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    pub id: Vec<u32>,
    pub pos: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub omega: Vec<Vec3>,
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inv_mass: Vec<f64>,
    pub inertia: Vec<f64>,
    pub inv_inertia: Vec<f64>,
    pub material: Vec<u16>,
    pub motion: Vec<Motion>,
    next_id: u32,
}

/// A particle to add.
#[derive(Debug, Clone, Copy)]
pub struct ParticleInit {
    pub pos: Vec3,
    pub vel: Vec3,
    pub omega: Vec3,
    pub radius: f64,
    pub density: f64,
    pub material: u16,
    pub motion: Motion,
}

impl ParticleInit {
    pub fn at(pos: Vec3, radius: f64, density: f64, material: u16) -> Self {
        ParticleInit {
            pos,
            vel: Vec3::ZERO,
            omega: Vec3::ZERO,
            radius,
            density,
            material,
            motion: Motion::Free,
        }
    }
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The id the next particle pushed gets (ids only grow).
    pub fn next_id(&self) -> u32 {
        self.next_id
    }

    pub fn push(&mut self, p: ParticleInit) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        let mass = 4.0 / 3.0 * PI * p.radius.powi(3) * p.density;
        let inertia = 0.4 * mass * p.radius * p.radius;
        self.id.push(id);
        self.pos.push(p.pos);
        self.vel.push(p.vel);
        self.omega.push(p.omega);
        self.force.push(Vec3::ZERO);
        self.torque.push(Vec3::ZERO);
        self.radius.push(p.radius);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inertia.push(inertia);
        self.inv_inertia.push(1.0 / inertia);
        self.material.push(p.material);
        self.motion.push(p.motion);
        id
    }

    /// Applies a permutation: new slot `k` takes old slot `perm[k]`.
    pub fn permute(&mut self, perm: &[u32], scratch: &mut PermuteScratch) {
        fn apply<T: Copy>(v: &mut Vec<T>, perm: &[u32], tmp: &mut Vec<T>) {
            tmp.clear();
            tmp.extend(perm.iter().map(|&k| v[k as usize]));
            std::mem::swap(v, tmp);
        }
        let s = scratch;
        apply(&mut self.id, perm, &mut s.u32s);
        apply(&mut self.pos, perm, &mut s.vecs);
        apply(&mut self.vel, perm, &mut s.vecs);
        apply(&mut self.omega, perm, &mut s.vecs);
        apply(&mut self.force, perm, &mut s.vecs);
        apply(&mut self.torque, perm, &mut s.vecs);
        apply(&mut self.radius, perm, &mut s.f64s);
        apply(&mut self.mass, perm, &mut s.f64s);
        apply(&mut self.inv_mass, perm, &mut s.f64s);
        apply(&mut self.inertia, perm, &mut s.f64s);
        apply(&mut self.inv_inertia, perm, &mut s.f64s);
        apply(&mut self.material, perm, &mut s.u16s);
        apply(&mut self.motion, perm, &mut s.motions);
    }

    /// Kinetic energy (translational + rotational) of the free particles.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .filter(|&i| self.motion[i] == Motion::Free)
            .map(|i| {
                0.5 * self.mass[i] * self.vel[i].norm2()
                    + 0.5 * self.inertia[i] * self.omega[i].norm2()
            })
            .sum()
    }

    /// Slot of the particle with stable id `id` (linear search; for measurements).
    pub fn slot_of(&self, id: u32) -> Option<usize> {
        self.id.iter().position(|&k| k == id)
    }

    /// Every column has one entry per particle and the ids are below `next_id`
    /// (what a loaded state must satisfy before it is stepped).
    pub fn is_consistent(&self) -> bool {
        let n = self.len();
        [
            self.id.len(),
            self.vel.len(),
            self.omega.len(),
            self.force.len(),
            self.torque.len(),
            self.radius.len(),
            self.mass.len(),
            self.inv_mass.len(),
            self.inertia.len(),
            self.inv_inertia.len(),
            self.material.len(),
            self.motion.len(),
        ]
        .iter()
        .all(|&l| l == n)
            && self.id.iter().all(|&k| k < self.next_id)
    }

    /// Bytes held per particle by the store.
    pub fn bytes_per_particle() -> usize {
        4 + 5 * std::mem::size_of::<Vec3>() + 5 * 8 + 2 + std::mem::size_of::<Motion>()
    }
}

/// Reused buffers for [`Particles::permute`] (no allocation after warm-up).
#[derive(Debug, Default)]
pub struct PermuteScratch {
    pub u32s: Vec<u32>,
    pub u16s: Vec<u16>,
    pub f64s: Vec<f64>,
    pub vecs: Vec<Vec3>,
    pub motions: Vec<Motion>,
}
