//! The discrete-element engine: a pure library (no I/O, no async).
//!
//! Soft spheres in SI units, velocity Verlet with rotation, contact laws composed
//! from named sub-models ([`contact`]), materials and the pair table
//! ([`materials`], Table 1 built in), walls ([`walls`]), cell-list neighbour
//! search ([`neighbors`]) and the step loop ([`world`]). Scenarios
//! ([`scenarios`]) build a simulation from a JSON spec, run its protocol and
//! measure it into a [`scenarios::SimResult`] with a manifest.

pub mod checkpoint;
pub mod contact;
pub mod frame;
pub mod lammps_data;
pub mod lammps_deck;
pub mod materials;
pub mod neighbors;
pub mod particles;
pub mod scenarios;
pub mod timestep;
pub mod vec3;
pub mod vtk;
pub mod walls;
pub mod world;

pub use vec3::Vec3;

/// Engine version recorded in manifests.
pub const ENGINE_VERSION: &str = concat!("remora-dem ", env!("CARGO_PKG_VERSION"));
