//! Remora: DEM experiments for coating pastes on bionic (remora-inspired) tapes.
//!
//! Layout (see `ARCHITECTURE.md` in the shared folder):
//! - [`dem`]: the discrete-element engine, a pure library (no I/O, no async);
//! - [`doe`]: design and analysis of experiments, a pure library that knows nothing of DEM;
//! - [`cli`]: the command-line front end (the only place here that does I/O).

pub mod cli;
pub mod dem;
pub mod doe;
