//! Lab recordings in the `remora.recording/1` format (the contract is
//! `formats/recordings.md` in the shared folder): one repetition of one test,
//! the scenario it was measured under (the keys of a simulation scenario of
//! that kind, defaults for the rest), optional conditions, time or
//! displacement series (`channels`) and end values (`scalars`).
//!
//! Reading validates every field and names where a bad one stands: the
//! source, the line and the JSON path (`drip.json:14: channels.residual_mass_g.t_s[3]: ...`).
//! CSV holds one series (`t_s,residual_mass_g` or `displacement_mm,force_n`)
//! with the scenario in a JSON file beside it. Pure: the caller reads files.

use super::jsonpos::{line_of, value_lines};
use crate::dem::scenarios::{json_error, ScenarioError, ScenarioSpec};
use crate::error::FieldError;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

/// The format tag every recording carries.
pub const FORMAT: &str = "remora.recording/1";

/// Top-level keys a recording may hold.
const TOP_KEYS: [&str; 7] = [
    "format",
    "id",
    "scenario",
    "conditions",
    "channels",
    "scalars",
    "notes",
];

/// The scenario kinds a recording may be measured under.
pub const KINDS: [&str; 4] = ["bulk_density", "drip_droop", "rib_drop", "pulloff"];

/// Scalars the format names that no scenario simulates (kept, compared with
/// nothing, and listed in the recording's `unsimulated`).
const UNSIMULATED_SCALARS: [&str; 1] = ["peel_strength_mpa"];

/// The axis a channel is recorded against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// `t_s`: time in seconds (t = 0 at the start of the turn in a turn test).
    Time,
    /// `displacement_mm`: the plates' travel in a pull-off / peel test.
    Displacement,
}

impl Axis {
    pub fn key(self) -> &'static str {
        match self {
            Axis::Time => "t_s",
            Axis::Displacement => "displacement_mm",
        }
    }
}

/// A channel name the tool can simulate: its axis and the kinds whose
/// simulation gives it as a series.
const CHANNELS: [(&str, Axis, &[&str]); 3] = [
    ("residual_mass_g", Axis::Time, &["drip_droop", "rib_drop"]),
    ("force_n", Axis::Displacement, &["pulloff"]),
    ("fill_height_mm", Axis::Time, &["bulk_density"]),
];

/// The channel names a kind's recording may carry.
pub fn channel_names(kind: &str) -> Vec<&'static str> {
    CHANNELS
        .iter()
        .filter(|(_, _, k)| k.contains(&kind))
        .map(|(n, _, _)| *n)
        .collect()
}

/// An instrument's stated standard deviation: one for the channel or one per point.
#[derive(Debug, Clone, PartialEq)]
pub enum Sigma {
    Constant(f64),
    PerPoint(Vec<f64>),
}

/// One recorded series.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub axis: Axis,
    /// The axis values (`t_s` or `displacement_mm`).
    pub x: Vec<f64>,
    pub values: Vec<f64>,
    pub sigma: Option<Sigma>,
}

/// One recording, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub id: String,
    /// The scenario as written (keys left out take the simulation defaults).
    pub scenario: Value,
    /// Conditions (covariates): the known keys validated, unknown ones kept.
    pub conditions: Map<String, Value>,
    pub channels: BTreeMap<String, Channel>,
    pub scalars: BTreeMap<String, f64>,
    pub notes: Option<String>,
}

/// Condition keys the format names.
const CONDITION_KEYS: [&str; 4] = [
    "temperature_c",
    "relative_humidity",
    "open_time_min",
    "batch",
];

/// Where a recording is wrong: the source (a file name, `body`), the line
/// when known, the JSON path and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingError {
    pub source: String,
    pub line: Option<usize>,
    pub path: String,
    pub reason: String,
}

impl std::fmt::Display for RecordingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.source)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if !self.path.is_empty() {
            write!(f, ": {}", self.path)?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for RecordingError {}

impl RecordingError {
    fn at(source: &str, line: Option<usize>, e: FieldError) -> Self {
        RecordingError {
            source: source.to_string(),
            line,
            path: e.path,
            reason: e.reason,
        }
    }
}

fn err(path: impl Into<String>, reason: impl Into<String>) -> FieldError {
    FieldError::new(path, reason)
}

fn finite_number(v: &Value, path: &str) -> Result<f64, FieldError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(err(
            path,
            format!("must be a finite number, not {}", show(v)),
        )),
    }
}

fn show(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 40 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(40).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s
    }
}

fn numbers(v: &Value, path: &str) -> Result<Vec<f64>, FieldError> {
    let a = v.as_array().ok_or_else(|| {
        err(
            path,
            format!("must be an array of numbers, not {}", show(v)),
        )
    })?;
    a.iter()
        .enumerate()
        .map(|(k, x)| finite_number(x, &format!("{path}[{k}]")))
        .collect()
}

/// The error a scenario's own validation gives, as a field under `scenario`.
fn scenario_error(e: &ScenarioError) -> FieldError {
    if let Some(f) = e.field_error() {
        let mut f = f.clone();
        if f.path.is_empty() {
            if let Some(name) = f
                .reason
                .split("unknown field `")
                .nth(1)
                .and_then(|r| r.split('`').next())
            {
                f.path = name.to_string();
            }
        }
        return f.under("scenario");
    }
    err("scenario", e.to_string())
}

impl Recording {
    /// Reads and validates one recording from its JSON value; the error's
    /// path is relative to the recording.
    pub fn from_value(v: &Value) -> Result<Recording, FieldError> {
        let obj = v
            .as_object()
            .ok_or_else(|| err("", format!("a recording is a JSON object, not {}", show(v))))?;
        for k in obj.keys() {
            if !TOP_KEYS.contains(&k.as_str()) {
                return Err(err(
                    k.as_str(),
                    format!("unknown key; a recording has: {}", TOP_KEYS.join(", ")),
                ));
            }
        }
        match obj.get("format") {
            Some(Value::String(f)) if f == FORMAT => {}
            Some(Value::String(f)) => {
                return Err(err(
                    "format",
                    format!("`{f}` is not a format this build reads ({FORMAT})"),
                ))
            }
            Some(other) => {
                return Err(err(
                    "format",
                    format!("must be \"{FORMAT}\", not {}", show(other)),
                ))
            }
            None => {
                return Err(err(
                    "format",
                    format!("missing; every recording says \"format\": \"{FORMAT}\""),
                ))
            }
        }
        let id = match obj.get("id") {
            Some(Value::String(s)) => s.clone(),
            Some(other) => return Err(err("id", format!("must be a string, not {}", show(other)))),
            None => return Err(err("id", "missing; every recording has an id")),
        };
        check_id(&id).map_err(|r| err("id", r))?;
        let scenario = obj.get("scenario").ok_or_else(|| {
            err(
                "scenario",
                "missing: the scenario the test was measured under",
            )
        })?;
        let sobj = scenario.as_object().ok_or_else(|| {
            err(
                "scenario",
                format!("must be an object with a kind, not {}", show(scenario)),
            )
        })?;
        let kind = match sobj.get("kind") {
            Some(Value::String(k)) if KINDS.contains(&k.as_str()) => k.clone(),
            Some(Value::String(k)) => {
                return Err(err(
                    "scenario.kind",
                    format!("`{k}` is not a recorded test; kinds: {}", KINDS.join(", ")),
                ))
            }
            Some(other) => {
                return Err(err(
                    "scenario.kind",
                    format!("must be a string, not {}", show(other)),
                ))
            }
            None => {
                return Err(err(
                    "scenario.kind",
                    format!("missing; one of {}", KINDS.join(", ")),
                ))
            }
        };
        let spec = ScenarioSpec::from_value(scenario.clone()).map_err(|e| scenario_error(&e))?;

        let conditions = match obj.get("conditions") {
            None | Some(Value::Null) => Map::new(),
            Some(Value::Object(m)) => {
                check_conditions(m)?;
                m.clone()
            }
            Some(other) => {
                return Err(err(
                    "conditions",
                    format!("must be an object, not {}", show(other)),
                ))
            }
        };

        let mut channels = BTreeMap::new();
        match obj.get("channels") {
            None | Some(Value::Null) => {}
            Some(Value::Object(m)) => {
                for (name, c) in m {
                    let path = format!("channels.{name}");
                    channels.insert(name.clone(), read_channel(&kind, name, c, &path)?);
                }
            }
            Some(other) => {
                return Err(err(
                    "channels",
                    format!("must be an object of series, not {}", show(other)),
                ))
            }
        }

        let mut scalars = BTreeMap::new();
        match obj.get("scalars") {
            None | Some(Value::Null) => {}
            Some(Value::Object(m)) => {
                let simulated = spec.scalar_names();
                for (name, x) in m {
                    let path = format!("scalars.{name}");
                    if !simulated.contains(&name.as_str())
                        && !UNSIMULATED_SCALARS.contains(&name.as_str())
                    {
                        let mut valid: Vec<&str> = simulated.clone();
                        valid.extend(UNSIMULATED_SCALARS);
                        valid.sort_unstable();
                        return Err(err(
                            path,
                            format!(
                                "not a scalar of a {kind} test; it may carry: {}",
                                valid.join(", ")
                            ),
                        ));
                    }
                    let x = finite_number(x, &path)?;
                    if x < 0.0 && non_negative(name) {
                        return Err(err(path, format!("must be >= 0, not {x}")));
                    }
                    scalars.insert(name.clone(), x);
                }
            }
            Some(other) => {
                return Err(err(
                    "scalars",
                    format!("must be an object of numbers, not {}", show(other)),
                ))
            }
        }
        if channels.is_empty() && scalars.is_empty() {
            return Err(err(
                "",
                "the recording carries no channel and no scalar: nothing was measured",
            ));
        }
        let notes = match obj.get("notes") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) => Some(s.clone()),
            Some(other) => {
                return Err(err(
                    "notes",
                    format!("must be a string, not {}", show(other)),
                ))
            }
        };
        Ok(Recording {
            id,
            scenario: scenario.clone(),
            conditions,
            channels,
            scalars,
            notes,
        })
    }

    /// The recording in its file format (reads back equal).
    pub fn to_value(&self) -> Value {
        let mut o = Map::new();
        o.insert("format".into(), FORMAT.into());
        o.insert("id".into(), self.id.clone().into());
        o.insert("scenario".into(), self.scenario.clone());
        if !self.conditions.is_empty() {
            o.insert("conditions".into(), Value::Object(self.conditions.clone()));
        }
        if !self.channels.is_empty() {
            let mut cs = Map::new();
            for (name, c) in &self.channels {
                let mut m = Map::new();
                m.insert(c.axis.key().into(), floats(&c.x));
                m.insert("values".into(), floats(&c.values));
                match &c.sigma {
                    Some(Sigma::Constant(s)) => {
                        m.insert("sigma".into(), floats(&[*s])[0].clone());
                    }
                    Some(Sigma::PerPoint(s)) => {
                        m.insert("sigma".into(), floats(s));
                    }
                    None => {}
                }
                cs.insert(name.clone(), Value::Object(m));
            }
            o.insert("channels".into(), Value::Object(cs));
        }
        if !self.scalars.is_empty() {
            let s: Map<String, Value> = self
                .scalars
                .iter()
                .map(|(k, v)| (k.clone(), floats(&[*v])[0].clone()))
                .collect();
            o.insert("scalars".into(), Value::Object(s));
        }
        if let Some(n) = &self.notes {
            o.insert("notes".into(), n.clone().into());
        }
        Value::Object(o)
    }

    /// The scenario kind.
    pub fn kind(&self) -> &str {
        self.scenario["kind"].as_str().unwrap_or("")
    }

    /// The scenario parsed, defaults filled in (it was validated on reading).
    pub fn spec(&self) -> ScenarioSpec {
        ScenarioSpec::from_value(self.scenario.clone())
            .expect("a recording's scenario is validated when it is read")
    }

    /// Condition keys the format does not name (kept, reported).
    pub fn unknown_conditions(&self) -> Vec<String> {
        self.conditions
            .keys()
            .filter(|k| !CONDITION_KEYS.contains(&k.as_str()))
            .cloned()
            .collect()
    }

    /// Recorded observables no simulation of this kind gives (kept, compared with nothing).
    pub fn unsimulated(&self) -> Vec<String> {
        self.scalars
            .keys()
            .filter(|k| UNSIMULATED_SCALARS.contains(&k.as_str()))
            .cloned()
            .collect()
    }

    /// A short description: id, kind, the channels with their points, the
    /// scalars, and what was kept but is not used.
    pub fn summary(&self) -> Value {
        let channels: Map<String, Value> = self
            .channels
            .iter()
            .map(|(k, c)| {
                (
                    k.clone(),
                    serde_json::json!({
                        "axis": c.axis.key(),
                        "points": c.x.len(),
                        "from": c.x.first(),
                        "to": c.x.last(),
                    }),
                )
            })
            .collect();
        serde_json::json!({
            "id": self.id,
            "kind": self.kind(),
            "channels": channels,
            "scalars": self.scalars,
            "conditions": self.conditions,
            "unknown_conditions": self.unknown_conditions(),
            "unsimulated": self.unsimulated(),
        })
    }
}

/// Whole numbers stay as written by serde (`1.0` reads back as 1.0).
fn floats(v: &[f64]) -> Value {
    Value::Array(
        v.iter()
            .map(|x| {
                serde_json::Number::from_f64(*x)
                    .map(Value::Number)
                    .unwrap_or(Value::Null)
            })
            .collect(),
    )
}

fn non_negative(name: &str) -> bool {
    name.ends_with("_g")
        || name.ends_with("_kg_m3")
        || name.ends_with("_cv")
        || name.ends_with("fraction")
        || name.ends_with("_mm")
        || name.ends_with("_pa")
        || name.ends_with("_mpa")
}

fn check_id(id: &str) -> Result<(), String> {
    if id.is_empty() || id.chars().count() > 128 {
        return Err("must be 1 to 128 characters".into());
    }
    if let Some(c) = id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || "._-:+@".contains(*c)))
    {
        return Err(format!(
            "`{id}`: {c:?} is not allowed in an id (letters, digits and . _ - : + @)"
        ));
    }
    Ok(())
}

fn check_conditions(m: &Map<String, Value>) -> Result<(), FieldError> {
    for (k, v) in m {
        let path = format!("conditions.{k}");
        match k.as_str() {
            "temperature_c" => {
                let t = finite_number(v, &path)?;
                if !(-60.0..=200.0).contains(&t) {
                    return Err(err(path, format!("{t} °C is outside -60 to 200 °C")));
                }
            }
            "relative_humidity" => {
                let h = finite_number(v, &path)?;
                if !(0.0..=1.0).contains(&h) {
                    let hint = if (1.0..=100.0).contains(&h) {
                        format!(" (written as a fraction: {h} % is {})", h / 100.0)
                    } else {
                        String::new()
                    };
                    return Err(err(path, format!("must be a fraction 0 to 1{hint}")));
                }
            }
            "open_time_min" => {
                let t = finite_number(v, &path)?;
                if t < 0.0 {
                    return Err(err(path, format!("must be >= 0, not {t}")));
                }
            }
            "batch" if !(v.is_string() || v.is_number()) => {
                return Err(err(path, format!("must be a string, not {}", show(v))));
            }
            _ => {} // kept and reported
        }
    }
    Ok(())
}

fn read_channel(kind: &str, name: &str, c: &Value, path: &str) -> Result<Channel, FieldError> {
    let Some((_, axis, kinds)) = CHANNELS.iter().find(|(n, _, _)| *n == name) else {
        let valid = channel_names(kind);
        return Err(err(
            path,
            format!(
                "not a channel this build simulates; a {kind} test may carry: {}",
                valid.join(", ")
            ),
        ));
    };
    if !kinds.contains(&kind) {
        return Err(err(
            path,
            format!(
                "a {kind} test does not give {name}; it may carry: {}",
                channel_names(kind).join(", ")
            ),
        ));
    }
    let obj = c.as_object().ok_or_else(|| {
        err(
            path,
            format!(
                "a channel is an object ({}, values), not {}",
                axis.key(),
                show(c)
            ),
        )
    })?;
    for k in obj.keys() {
        if k != axis.key() && k != "values" && k != "sigma" {
            let other = if *axis == Axis::Time {
                Axis::Displacement
            } else {
                Axis::Time
            };
            let why = if k == other.key() {
                format!("{name} is recorded against {}, not {k}", axis.key())
            } else {
                format!(
                    "unknown key; a channel has {}, values and sigma",
                    axis.key()
                )
            };
            return Err(err(format!("{path}.{k}"), why));
        }
    }
    let xs = obj.get(axis.key()).ok_or_else(|| {
        err(
            format!("{path}.{}", axis.key()),
            "missing: the channel's axis",
        )
    })?;
    let x = numbers(xs, &format!("{path}.{}", axis.key()))?;
    let vs = obj
        .get("values")
        .ok_or_else(|| err(format!("{path}.values"), "missing"))?;
    let values = numbers(vs, &format!("{path}.values"))?;
    if values.len() != x.len() {
        return Err(err(
            format!("{path}.values"),
            format!(
                "has {} points, {} has {}",
                values.len(),
                axis.key(),
                x.len()
            ),
        ));
    }
    if x.len() < 2 {
        return Err(err(
            format!("{path}.{}", axis.key()),
            "a series needs at least 2 points (one value goes in scalars)",
        ));
    }
    if *axis == Axis::Time {
        if let Some(k) = (1..x.len()).find(|&k| x[k] <= x[k - 1]) {
            return Err(err(
                format!("{path}.t_s[{k}]"),
                format!("time must increase: {} follows {}", x[k], x[k - 1]),
            ));
        }
    }
    let sigma = match obj.get("sigma") {
        None | Some(Value::Null) => None,
        Some(v @ Value::Array(_)) => {
            let s = numbers(v, &format!("{path}.sigma"))?;
            if s.len() != x.len() {
                return Err(err(
                    format!("{path}.sigma"),
                    format!("has {} points, {} has {}", s.len(), axis.key(), x.len()),
                ));
            }
            if let Some(k) = s.iter().position(|&v| v <= 0.0) {
                return Err(err(format!("{path}.sigma[{k}]"), "must be > 0"));
            }
            Some(Sigma::PerPoint(s))
        }
        Some(v) => {
            let s = finite_number(v, &format!("{path}.sigma"))?;
            if s <= 0.0 {
                return Err(err(
                    format!("{path}.sigma"),
                    format!("must be > 0, not {s}"),
                ));
            }
            Some(Sigma::Constant(s))
        }
    };
    Ok(Channel {
        axis: *axis,
        x,
        values,
        sigma,
    })
}

/// Reads the recordings of a JSON value: one recording or an array of them;
/// the paths of an array's errors start with the index (`[2].id`). Ids must
/// differ.
pub fn from_value(v: &Value) -> Result<Vec<Recording>, FieldError> {
    let out = match v {
        Value::Array(a) => {
            if a.is_empty() {
                return Err(err("", "an empty array: no recording to read"));
            }
            a.iter()
                .enumerate()
                .map(|(k, r)| Recording::from_value(r).map_err(|e| e.under(&format!("[{k}]"))))
                .collect::<Result<Vec<_>, _>>()?
        }
        other => vec![Recording::from_value(other)?],
    };
    for (k, r) in out.iter().enumerate() {
        if let Some(j) = out[..k].iter().position(|o| o.id == r.id) {
            let at = if out.len() > 1 {
                format!("[{k}].id")
            } else {
                "id".into()
            };
            return Err(err(
                at,
                format!("the id `{}` is given twice (also recording [{j}])", r.id),
            ));
        }
    }
    Ok(out)
}

/// Reads a JSON recordings file (one object or an array); the error names
/// the source, the line and the path.
pub fn parse_json(source: &str, text: &str) -> Result<Vec<Recording>, RecordingError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let v: Value = serde_json::from_str(text).map_err(|e| RecordingError {
        source: source.to_string(),
        line: (e.line() > 0).then_some(e.line()),
        path: String::new(),
        reason: json_error(text, &e),
    })?;
    from_value(&v).map_err(|e| {
        let lines = value_lines(text);
        let line = line_of(&lines, &e.path);
        RecordingError::at(source, line, e)
    })
}

/// Reads one CSV series (`t_s,residual_mass_g`, `displacement_mm,force_n`,
/// `t_s,fill_height_mm`, a header line then two numbers a line; blank and
/// `#` lines skipped) with the JSON beside it: a scenario (`{"kind": ...}`)
/// or a recording without this channel (to carry id, conditions, scalars).
/// `default_id` names the recording when the JSON beside gives no id.
pub fn parse_csv(
    csv_source: &str,
    csv_text: &str,
    beside_source: &str,
    beside_text: &str,
    default_id: &str,
) -> Result<Recording, RecordingError> {
    let csv_err = |line: usize, path: &str, reason: String| RecordingError {
        source: csv_source.to_string(),
        line: Some(line),
        path: path.to_string(),
        reason,
    };
    let csv_text = csv_text.strip_prefix('\u{feff}').unwrap_or(csv_text);
    let mut rows = csv_text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = rows.next().ok_or_else(|| {
        csv_err(
            1,
            "",
            "empty: a header line (t_s,residual_mass_g) then numbers".into(),
        )
    })?;
    let cols: Vec<String> = header
        .split(',')
        .map(|c| c.trim().trim_matches('"').to_string())
        .collect();
    let axis = match cols.first().map(String::as_str) {
        Some("t_s") => Axis::Time,
        Some("displacement_mm") => Axis::Displacement,
        _ => {
            return Err(csv_err(
                hline,
                "",
                format!(
                    "the header reads `{header}`; it must be t_s,CHANNEL or displacement_mm,force_n"
                ),
            ))
        }
    };
    if cols.len() != 2 || cols[1].is_empty() {
        return Err(csv_err(
            hline,
            "",
            format!(
                "the header reads `{header}`; one series: two columns, {},CHANNEL",
                axis.key()
            ),
        ));
    }
    let name = cols[1].clone();
    let (mut xs, mut ys, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    for (line, row) in rows {
        let f: Vec<&str> = row.split(',').map(str::trim).collect();
        if f.len() != 2 {
            return Err(csv_err(
                line,
                "",
                format!(
                    "{} fields; every row has two ({},{name})",
                    f.len(),
                    axis.key()
                ),
            ));
        }
        for (k, col) in [(0usize, axis.key()), (1, name.as_str())] {
            match f[k].parse::<f64>() {
                Ok(v) if v.is_finite() => {
                    if k == 0 {
                        xs.push(v)
                    } else {
                        ys.push(v)
                    }
                }
                _ => {
                    return Err(csv_err(
                        line,
                        col,
                        format!("`{}` is not a finite number", f[k]),
                    ))
                }
            }
        }
        lines.push(line);
    }
    let beside_text = beside_text.strip_prefix('\u{feff}').unwrap_or(beside_text);
    let beside: Value = serde_json::from_str(beside_text).map_err(|e| RecordingError {
        source: beside_source.to_string(),
        line: (e.line() > 0).then_some(e.line()),
        path: String::new(),
        reason: json_error(beside_text, &e),
    })?;
    let beside_lines = value_lines(beside_text);
    let beside_err = |e: FieldError| {
        let line = line_of(&beside_lines, &e.path);
        RecordingError::at(beside_source, line, e)
    };
    let mut wrapped = false;
    let mut rec = match beside {
        Value::Object(m) if m.contains_key("format") => m,
        Value::Object(m) if m.contains_key("kind") => {
            wrapped = true;
            let mut r = Map::new();
            r.insert("format".into(), FORMAT.into());
            r.insert("scenario".into(), Value::Object(m));
            r
        }
        _ => {
            return Err(beside_err(err(
                "",
                "the JSON beside a CSV is a scenario ({\"kind\": ...}) or a recording without this channel",
            )))
        }
    };
    rec.entry("id").or_insert_with(|| default_id.into());
    let channels = rec
        .entry("channels")
        .or_insert_with(|| Value::Object(Map::new()));
    let Some(cm) = channels.as_object_mut() else {
        return Err(beside_err(err("channels", "must be an object")));
    };
    if cm.contains_key(&name) {
        return Err(beside_err(err(
            format!("channels.{name}"),
            "is given here and in the CSV; give it once",
        )));
    }
    cm.insert(
        name.clone(),
        serde_json::json!({ axis.key(): floats(&xs), "values": floats(&ys) }),
    );
    Recording::from_value(&Value::Object(rec)).map_err(|e| {
        // a point of the series is a line of the CSV; anything else is the JSON's
        let prefix = format!("channels.{name}");
        if let Some(rest) = e.path.strip_prefix(&prefix) {
            let point = rest
                .rsplit_once('[')
                .and_then(|(_, i)| i.trim_end_matches(']').parse::<usize>().ok());
            let line = point.and_then(|k| lines.get(k).copied()).unwrap_or(hline);
            return RecordingError::at(csv_source, Some(line), e);
        }
        // a scenario beside was wrapped as the recording's `scenario`
        match e.path.strip_prefix("scenario.") {
            Some(p) if wrapped => beside_err(FieldError::new(p, e.reason)),
            _ if wrapped && e.path == "scenario" => beside_err(FieldError::new("", e.reason)),
            _ => beside_err(e),
        }
    })
}

/// Reads a request body: recordings as JSON (one object or an array), or one
/// CSV series in an envelope, `{"csv": "t_s,residual_mass_g\n...", "id": ...,
/// "scenario": {...}}` or `{"csv": ..., "recording": {...}}` (a recording
/// without the CSV's channel). Errors name `body` with the line, or for the
/// CSV `csv` with the CSV's own line and column.
pub fn parse_body(text: &str) -> Result<Vec<Recording>, RecordingError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let envelope = match serde_json::from_str::<Value>(text) {
        Ok(Value::Object(m)) if m.contains_key("csv") => m,
        _ => return parse_json("body", text),
    };
    let body_err = |path: &str, reason: String| {
        let lines = value_lines(text);
        RecordingError {
            source: "body".into(),
            line: line_of(&lines, path),
            path: path.to_string(),
            reason,
        }
    };
    for k in envelope.keys() {
        if !["csv", "id", "scenario", "recording"].contains(&k.as_str()) {
            return Err(body_err(
                k,
                "unknown key; a CSV envelope has csv, id and scenario (or recording)".into(),
            ));
        }
    }
    let Some(Value::String(csv)) = envelope.get("csv") else {
        return Err(body_err("csv", "must be the CSV text, a string".into()));
    };
    let (key, beside) = match (envelope.get("scenario"), envelope.get("recording")) {
        (Some(s), None) => ("scenario", s),
        (None, Some(r)) => ("recording", r),
        _ => {
            return Err(body_err(
                "",
                "a CSV envelope carries either scenario or recording (the JSON beside the CSV)"
                    .into(),
            ))
        }
    };
    let id = match envelope.get("id") {
        Some(Value::String(s)) => s.clone(),
        Some(other) => {
            return Err(body_err(
                "id",
                format!("must be a string, not {}", show(other)),
            ))
        }
        None if key == "recording" => String::new(),
        None => return Err(body_err("id", "missing: the recording's id".into())),
    };
    let beside_text = serde_json::to_string_pretty(beside).unwrap_or_default();
    parse_csv("csv", csv, key, &beside_text, &id)
        .map(|r| vec![r])
        .map_err(|mut e| {
            if e.source == "csv" {
                let col = if e.path.is_empty() {
                    String::new()
                } else {
                    format!(" (column {})", e.path)
                };
                e.reason = format!("{}{col}", e.reason);
                e.path = "csv".into();
            } else {
                e.path = if e.path.is_empty() {
                    key.to_string()
                } else {
                    format!("{key}.{}", e.path)
                };
                e.source = "body".into();
                e.line = None;
            }
            e
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The example of the format document.
    fn droop() -> Value {
        json!({
            "format": "remora.recording/1",
            "id": "droop-steel-r1",
            "scenario": {
                "kind": "drip_droop",
                "substrate": "galvanized_steel",
                "paste_mass_g": 2.0,
                "plate_mm": [30, 30],
                "tilt_deg": 90,
                "tilt_duration_s": 1.0,
                "hold_s": 300
            },
            "conditions": { "temperature_c": 23.0, "relative_humidity": 0.45, "open_time_min": 10, "batch": "B1" },
            "channels": {
                "residual_mass_g": { "t_s": [0.0, 0.5, 1.0], "values": [2.000, 1.998, 1.991] }
            },
            "scalars": { "residual_mass_g": 1.62 }
        })
    }

    #[test]
    fn the_format_example_reads_and_round_trips() {
        let r = Recording::from_value(&droop()).unwrap();
        assert_eq!(r.id, "droop-steel-r1");
        assert_eq!(r.kind(), "drip_droop");
        let c = &r.channels["residual_mass_g"];
        assert_eq!((c.axis, c.x.len()), (Axis::Time, 3));
        assert_eq!(r.scalars["residual_mass_g"], 1.62);
        assert!(r.unknown_conditions().is_empty());
        let back = Recording::from_value(&r.to_value()).unwrap();
        assert_eq!(back, r);
        let text = serde_json::to_string_pretty(&json!([r.to_value(), {
            "format": FORMAT, "id": "pull-1",
            "scenario": {"kind": "pulloff", "geometry": "plates"},
            "channels": {"force_n": {"displacement_mm": [0.0, 0.1, 0.2], "values": [0.0, 0.08, 0.01], "sigma": 0.002}},
            "scalars": {"peak_force_n": 0.08, "peel_strength_mpa": 0.3},
            "conditions": {"operator": "jd"}
        }]))
        .unwrap();
        let rs = parse_json("t.json", &text).unwrap();
        assert_eq!(rs.len(), 2);
        assert_eq!(rs[1].unknown_conditions(), vec!["operator".to_string()]);
        assert_eq!(rs[1].unsimulated(), vec!["peel_strength_mpa".to_string()]);
        assert_eq!(
            rs[1].channels["force_n"].sigma,
            Some(Sigma::Constant(0.002))
        );
        let again = serde_json::to_string(&Value::Array(rs.iter().map(|r| r.to_value()).collect()))
            .unwrap();
        assert_eq!(parse_json("t.json", &again).unwrap(), rs);
    }

    fn refused(v: Value) -> FieldError {
        Recording::from_value(&v).expect_err("refused")
    }

    #[test]
    fn every_bad_field_is_named() {
        let with = |f: &dyn Fn(&mut Value)| {
            let mut v = droop();
            f(&mut v);
            refused(v)
        };
        type Edit = Box<dyn Fn(&mut Value)>;
        let cases: Vec<(Edit, &str, &str)> = vec![
            (
                Box::new(|v| v["format"] = json!("remora.recording/2")),
                "format",
                "remora.recording/1",
            ),
            (
                Box::new(|v| {
                    v.as_object_mut().unwrap().remove("format");
                }),
                "format",
                "missing",
            ),
            (Box::new(|v| v["id"] = json!("a b")), "id", "not allowed"),
            (Box::new(|v| v["id"] = json!(7)), "id", "string"),
            (
                Box::new(|v| v["scenario"]["kind"] = json!("peel")),
                "scenario.kind",
                "bulk_density",
            ),
            (
                Box::new(|v| v["scenario"]["tilt_degrees"] = json!(90)),
                "scenario.tilt_degrees",
                "unknown field",
            ),
            (
                Box::new(|v| v["scenario"]["paste_mass_g"] = json!(-2.0)),
                "scenario.paste_mass_g",
                "",
            ),
            (
                Box::new(|v| v["conditions"]["relative_humidity"] = json!(45)),
                "conditions.relative_humidity",
                "0.45",
            ),
            (
                Box::new(|v| v["channels"]["residual_mass_g"]["t_s"] = json!([0.0, 1.0, 0.5])),
                "channels.residual_mass_g.t_s[2]",
                "increase",
            ),
            (
                Box::new(|v| v["channels"]["residual_mass_g"]["values"] = json!([2.0, 1.9])),
                "channels.residual_mass_g.values",
                "2 points",
            ),
            (
                Box::new(|v| v["channels"]["residual_mass_g"]["values"][1] = json!("x")),
                "channels.residual_mass_g.values[1]",
                "finite number",
            ),
            (
                Box::new(|v| v["channels"]["residual_mass_g"]["sigma"] = json!(0)),
                "channels.residual_mass_g.sigma",
                "> 0",
            ),
            (
                Box::new(|v| {
                    v["channels"]["residual_mass"] = json!({"t_s": [0, 1], "values": [1, 1]})
                }),
                "channels.residual_mass",
                "residual_mass_g",
            ),
            (
                Box::new(|v| {
                    v["channels"]["force_n"] = json!({"displacement_mm": [0, 1], "values": [1, 1]})
                }),
                "channels.force_n",
                "does not give",
            ),
            (
                Box::new(|v| {
                    v["channels"]["residual_mass_g"]["displacement_mm"] = json!([0, 1, 2])
                }),
                "channels.residual_mass_g.displacement_mm",
                "against t_s",
            ),
            (
                Box::new(|v| v["scalars"]["bulk_density_kg_m3"] = json!(600)),
                "scalars.bulk_density_kg_m3",
                "dropped_mass_g",
            ),
            (
                Box::new(|v| v["scalars"]["residual_mass_g"] = json!(-1.0)),
                "scalars.residual_mass_g",
                ">= 0",
            ),
            (
                Box::new(|v| v["scalar"] = json!({})),
                "scalar",
                "unknown key",
            ),
            (
                Box::new(|v| {
                    v.as_object_mut().unwrap().remove("channels");
                    v.as_object_mut().unwrap().remove("scalars");
                }),
                "",
                "nothing was measured",
            ),
        ];
        for (f, path, needle) in cases {
            let e = with(&*f);
            assert_eq!(e.path, path, "{e}");
            assert!(
                e.reason.contains(needle),
                "{path}: `{}` lacks `{needle}`",
                e.reason
            );
        }
    }

    #[test]
    fn a_file_error_gives_the_line_and_duplicate_ids_are_refused() {
        let text = "[\n{\"format\": \"remora.recording/1\", \"id\": \"a\",\n \"scenario\": {\"kind\": \"bulk_density\"},\n \"scalars\": {\"bulk_density_kg_m3\": 600}},\n{\"format\": \"remora.recording/1\", \"id\": \"b\",\n \"scenario\": {\"kind\": \"bulk_density\"},\n \"channels\": {\"fill_height_mm\": {\"t_s\": [0, 1],\n   \"values\": [30, null]}}}\n]";
        let e = parse_json("bulk.json", text).unwrap_err();
        assert_eq!(
            (e.line, e.path.as_str()),
            (Some(8), "[1].channels.fill_height_mm.values[1]"),
            "{e}"
        );
        assert!(
            e.to_string().starts_with("bulk.json:8: [1].channels"),
            "{e}"
        );
        let dup = text
            .replace("\"id\": \"b\"", "\"id\": \"a\"")
            .replace("null", "29");
        let e = parse_json("bulk.json", &dup).unwrap_err();
        assert_eq!((e.line, e.path.as_str()), (Some(5), "[1].id"), "{e}");
        let e = parse_json("bulk.json", "{\"format\": ").unwrap_err();
        assert_eq!(e.line, Some(1));
        assert!(parse_json("x", "[]").is_err());
    }

    #[test]
    fn csv_series_read_with_the_scenario_beside() {
        let csv = "t_s,residual_mass_g\n0,2.0\n\n0.5,1.99\n1.0,1.98\n";
        let scen = r#"{"kind": "drip_droop", "substrate": "fiberboard_tape"}"#;
        let r = parse_csv("r1.csv", csv, "r1.json", scen, "r1").unwrap();
        assert_eq!(r.id, "r1");
        assert_eq!(r.channels["residual_mass_g"].values, vec![2.0, 1.99, 1.98]);
        // a recording beside: its id and scalars kept
        let env = r#"{"format": "remora.recording/1", "id": "d-7", "scenario": {"kind": "drip_droop"}, "scalars": {"residual_mass_g": 1.9}}"#;
        let r = parse_csv("r1.csv", csv, "r1.json", env, "r1").unwrap();
        assert_eq!((r.id.as_str(), r.scalars["residual_mass_g"]), ("d-7", 1.9));
        // errors: a bad number names its line and column, a non-increasing time its line
        let e = parse_csv(
            "r1.csv",
            "t_s,residual_mass_g\n0,2\n0.5,abc\n",
            "r1.json",
            scen,
            "r1",
        )
        .unwrap_err();
        assert_eq!(
            (e.source.as_str(), e.line, e.path.as_str()),
            ("r1.csv", Some(3), "residual_mass_g"),
            "{e}"
        );
        let e = parse_csv(
            "r1.csv",
            "t_s,residual_mass_g\n0,2\n# note\n0,1.9\n",
            "r1.json",
            scen,
            "r1",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        let e = parse_csv("r1.csv", "time,mass\n0,2\n", "r1.json", scen, "r1").unwrap_err();
        assert_eq!(e.line, Some(1), "{e}");
        let e = parse_csv(
            "r1.csv",
            "t_s,residual_mass_g\n0,2,3\n",
            "r1.json",
            scen,
            "r1",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
        let e = parse_csv(
            "p.csv",
            "displacement_mm,force_n\n0,0\n1,0.1\n",
            "p.json",
            scen,
            "p",
        )
        .unwrap_err();
        assert_eq!(
            (e.source.as_str(), e.path.as_str()),
            ("p.csv", "channels.force_n"),
            "{e}"
        );
        let e = parse_csv(
            "r1.csv",
            csv,
            "r1.json",
            "{\n\"kind\": \"drip_droop\",\n\"tilt_deg\": \"steep\"}",
            "r1",
        )
        .unwrap_err();
        assert_eq!((e.source.as_str(), e.line), ("r1.json", Some(3)), "{e}");
    }
}
