//! The discrete-element engine: a pure library (no I/O, no async).
