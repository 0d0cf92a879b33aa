//! Saved simulation states: a [`Checkpoint`] is a [`State`] with what it was
//! made under (materials, step settings, the scenario spec and the stage it
//! was taken at), as bytes: an 8-byte magic, then CBOR (a compact,
//! self-describing binary form that keeps every `f64` exactly). A scenario
//! saves its settled bed this way and a later run continues from it
//! (`remora simulate SPEC --save-state FILE` / `--from-state FILE`), so one
//! settle serves many branches. Pure: bytes in, bytes out; files are the
//! caller's.

use super::materials::MaterialSet;
use super::world::{SimConfig, SimError, Simulation, State};
use serde::{Deserialize, Serialize};

/// The first bytes of a saved state.
pub const MAGIC: &[u8; 8] = b"RMRSTATE";
/// The layout version; a file of another version is refused with both named.
pub const FORMAT: u32 = 1;

/// The stage a scenario saves: the paste placed and settled under gravity,
/// before the protocol (press, turn, pull, measurement) goes on.
pub const SETTLED: &str = "settled";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub format: u32,
    pub engine_version: String,
    /// The scenario kind (`rib_drop`, ...); empty for a bare simulation.
    pub kind: String,
    /// The stage it was taken at ([`SETTLED`]).
    pub stage: String,
    /// The spec as run, defaults filled in.
    pub spec: serde_json::Value,
    pub materials: MaterialSet,
    pub config: SimConfig,
    pub state: State,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("not a Remora state file (it does not start with {:?})", std::str::from_utf8(MAGIC).unwrap_or(""))]
    NotAState,
    #[error("state file format {found}, this build reads format {FORMAT}")]
    Format { found: u32 },
    #[error("damaged state file: {0}")]
    Damaged(String),
    #[error("cannot encode the state: {0}")]
    Encode(String),
}

impl Checkpoint {
    /// The state of `sim` now, with what it runs under.
    pub fn of(sim: &Simulation, kind: &str, stage: &str, spec: serde_json::Value) -> Self {
        Checkpoint {
            format: FORMAT,
            engine_version: super::ENGINE_VERSION.to_string(),
            kind: kind.to_string(),
            stage: stage.to_string(),
            spec,
            materials: sim.materials.clone(),
            config: sim.config.clone(),
            state: sim.snapshot(),
        }
    }

    /// Continues the saved state under its own materials and settings: bit
    /// for bit the run it was taken from (with the same thread count).
    pub fn resume(&self) -> Result<Simulation, SimError> {
        Simulation::from_state(
            self.materials.clone(),
            self.config.clone(),
            self.state.clone(),
        )
    }

    pub fn to_bytes(&self) -> Result<Vec<u8>, CheckpointError> {
        let mut out = MAGIC.to_vec();
        ciborium::into_writer(self, &mut out)
            .map_err(|e| CheckpointError::Encode(e.to_string()))?;
        Ok(out)
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointError> {
        let body = bytes
            .strip_prefix(MAGIC.as_slice())
            .ok_or(CheckpointError::NotAState)?;
        // the version first, so an old file says so rather than "damaged"
        #[derive(Deserialize)]
        struct Head {
            format: u32,
        }
        let head: Head =
            ciborium::from_reader(body).map_err(|e| CheckpointError::Damaged(e.to_string()))?;
        if head.format != FORMAT {
            return Err(CheckpointError::Format { found: head.format });
        }
        ciborium::from_reader(body).map_err(|e| CheckpointError::Damaged(e.to_string()))
    }
}

/// The first place where `a` and `b` differ, as a dotted path, ignoring the
/// paths in `free` (and everything under them); `None` when they agree.
pub fn first_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    free: &[&str],
) -> Option<String> {
    fn walk(
        a: &serde_json::Value,
        b: &serde_json::Value,
        path: &str,
        free: &[&str],
    ) -> Option<String> {
        use serde_json::Value;
        if free.contains(&path) {
            return None;
        }
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                keys.into_iter().find_map(|k| {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    let null = Value::Null;
                    walk(
                        x.get(k).unwrap_or(&null),
                        y.get(k).unwrap_or(&null),
                        &p,
                        free,
                    )
                })
            }
            _ if a == b => None,
            _ => Some(if path.is_empty() {
                "(the whole spec)".into()
            } else {
                path.to_string()
            }),
        }
    }
    walk(a, b, "", free)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn differences_are_named_by_path_and_free_paths_are_ignored() {
        let a = json!({"seed": 1, "press": {"to_mm": 3.0, "speed_m_s": 0.02}, "tilt_deg": 90});
        let b = json!({"seed": 1, "press": {"to_mm": 4.0, "speed_m_s": 0.02}, "tilt_deg": 45});
        assert_eq!(
            first_difference(&a, &b, &["tilt_deg"]).as_deref(),
            Some("press.to_mm")
        );
        assert_eq!(first_difference(&a, &b, &["tilt_deg", "press.to_mm"]), None);
        assert_eq!(first_difference(&a, &b, &["tilt_deg", "press"]), None);
        let c = json!({"seed": 2});
        assert_eq!(
            first_difference(&json!({"seed": 1}), &c, &[]).as_deref(),
            Some("seed")
        );
        // a key only one side has differs too
        assert_eq!(
            first_difference(&json!({}), &json!({"press": null, "x": 1}), &[]).as_deref(),
            Some("x")
        );
    }

    #[test]
    fn a_foreign_or_damaged_file_is_refused_with_what_is_wrong() {
        assert!(matches!(
            Checkpoint::from_bytes(b"{\"kind\": 1}"),
            Err(CheckpointError::NotAState)
        ));
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&[0xff, 0x00, 0x13]);
        assert!(matches!(
            Checkpoint::from_bytes(&b),
            Err(CheckpointError::Damaged(_))
        ));
        let mut b = MAGIC.to_vec();
        #[derive(Serialize)]
        struct Head {
            format: u32,
        }
        ciborium::into_writer(&Head { format: 99 }, &mut b).unwrap();
        let e = Checkpoint::from_bytes(&b).unwrap_err().to_string();
        assert_eq!(e, "state file format 99, this build reads format 1");
    }
}
