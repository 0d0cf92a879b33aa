//! Recordings and calibration: a pure library (no I/O, no async), driven by
//! the CLI and the service.
//!
//! - [`recordings`]: lab recordings in the `remora.recording/1` format (JSON,
//!   or a CSV series with its scenario beside it), validated field by field;
//! - [`params`]: parameters by name (`pair.A/B.FIELD`, `material.M.FIELD`, a
//!   dotted scenario key), the one path syntax shared with study factors and
//!   `simulate --sweep`;
//! - [`flows`]: the radius and contacts flows (replicates compared with
//!   Welch intervals, the radius chosen, a verdict per substrate);
//! - [`compare`]: a recording against a simulation of its scenario, on the
//!   recorded axis, with the time-origin offset and the residuals' noise;
//! - [`noise`]: a channel's noise (white + AR(1), tare, drift) by maximum
//!   likelihood, its exact likelihood and whitened residuals;
//! - [`diagnose`]: the discrepancy engine: where recordings depart from the
//!   base model, which left-out physics explains it, the fit with it;
//! - [`session`]: one ask/tell loop over every flow, its runs keyed (the
//!   service links each to a job);
//! - [`jsonpos`]: the line each value of a JSON text starts on, so errors
//!   found on a parsed value name the line of the file.

pub mod calibrate;
pub mod compare;
pub mod diagnose;
pub mod flows;
pub mod gp;
pub mod jsonpos;
pub mod noise;
pub mod params;
pub mod recordings;
pub mod session;

/// Why a calibration or a flow cannot be set up: the request key at fault
/// (`recordings`, `free`, `priors`, `budget_runs`, `beds`, `radii_mm`,
/// `replicates`, `tolerance_pct`, `set`: the service's problem names it) and
/// the reason, written for the CLI (its flag in it, where one is at fault).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct SetupError {
    pub field: &'static str,
    pub message: String,
}

impl SetupError {
    pub fn new(field: &'static str, message: impl Into<String>) -> SetupError {
        SetupError {
            field,
            message: message.into(),
        }
    }
}
