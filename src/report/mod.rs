//! Reports: the text views of fits and studies, shared by the CLI and the
//! service (and the JSON views are the types' own). Pure: strings out.

pub mod calibration;
pub mod diagnosis;
pub mod fit;
mod plot;
pub mod study;
