//! Remora: DEM experiments for coating pastes on bionic (remora-inspired) tapes.
//!
//! Layout (see `ARCHITECTURE.md` in the shared folder):
//! - [`dem`]: the discrete-element engine, a pure library (no I/O, no async);
//! - [`doe`]: design and analysis of experiments, a pure library that knows nothing of DEM;
//! - [`calib`]: recordings and calibration, a pure library (parameters by name shared with study factors);
//! - [`study`]: a study (scenario template + factors + design) as design points, and their analysis; pure;
//! - [`store`]: SQLite storage (sqlx); [`jobs`]: the durable job queue and service layer;
//!   [`api`]: the HTTP API (axum); [`web`]: the dashboard's page and assets, embedded;
//! - [`cli`]: the command-line front end; [`rng`]: the one seeded generator (`dem` and `doe`).

pub mod api;
pub mod calib;
pub mod cli;
pub mod dem;
pub mod doe;
pub mod error;
pub mod jobs;
pub mod report;
pub mod rng;
pub mod status;
pub mod store;
pub mod study;
pub mod web;
