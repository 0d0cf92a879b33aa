//! A user's STL as the substrate of a turn test: `surface: {"type": "stl",
//! "path": "scan.stl", "units": "mm"}` (the CLI reads the file) or
//! `{"type": "stl", "data_base64": "...", "units": "mm"}` (the file's bytes,
//! as the service takes them). The paper's rib geometry came from a 3D scan
//! of the remora's sucker, so a scanned surface is how its users arrive.
//!
//! The mesh is placed with its footprint (its bounding box in x and y)
//! centred on the origin and its lowest point at z = 0, facing up (+z); the
//! paste is put down over that footprint above its highest point. A mesh is
//! refused, with what is wrong, when an edge is shared by more than two
//! triangles (not a surface), when its footprint is too small for the paste
//! particles or implausibly large for the units given (a file in metres read
//! as millimetres), or when it cannot be read.

use super::super::vec3::Vec3;
use super::super::walls::mesh::TriMesh;
use super::ScenarioError;
use crate::error::FieldError;
use base64::Engine as _;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The length unit an STL file is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StlUnits {
    #[default]
    Mm,
    Cm,
    M,
    In,
}

impl StlUnits {
    pub fn to_m(self) -> f64 {
        match self {
            StlUnits::Mm => 1e-3,
            StlUnits::Cm => 1e-2,
            StlUnits::M => 1.0,
            StlUnits::In => 0.0254,
        }
    }
}

/// A substrate read from an STL file: the file's bytes (`data_base64`), or
/// its `path` for the CLI, which reads the file (relative to the spec's
/// folder) into `data_base64` before the spec is parsed and keeps the path
/// as the bytes' name.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StlSurface {
    /// The STL file (ASCII or binary). Only the CLI reads paths; through the
    /// service send the bytes as `data_base64` (a path beside them names them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// The STL file's bytes, base64 (RFC 4648, standard alphabet).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data_base64: Option<String>,
    /// The unit the file's coordinates are in (`mm`, `cm`, `m`, `in`).
    #[serde(default)]
    pub units: StlUnits,
    /// The mesh read and placed, once: a spec asks for its footprint, height
    /// and mesh many times (checks, planned work, the run), and clones of the
    /// spec share it.
    #[serde(skip)]
    placed: std::sync::OnceLock<Result<Arc<PlacedStl>, FieldError>>,
}

/// Reads every STL surface of a spec given by `path` alone into its
/// `data_base64` with `read` (the CLI's file access; the library reads no
/// files), keeping the path as the bytes' name.
pub fn inline_stl_files(
    spec: &mut serde_json::Value,
    read: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
) -> Result<(), String> {
    match spec {
        serde_json::Value::Object(o) => {
            let is_stl = o.get("type").and_then(|t| t.as_str()) == Some("stl");
            if is_stl && !o.contains_key("data_base64") {
                if let Some(p) = o.get("path").and_then(|p| p.as_str()).map(str::to_string) {
                    let bytes = read(&p).map_err(|e| format!("surface.path: {e}"))?;
                    o.insert(
                        "data_base64".into(),
                        base64::engine::general_purpose::STANDARD
                            .encode(bytes)
                            .into(),
                    );
                }
            }
            for v in o.values_mut() {
                inline_stl_files(v, read)?;
            }
            Ok(())
        }
        serde_json::Value::Array(a) => a.iter_mut().try_for_each(|v| inline_stl_files(v, read)),
        _ => Ok(()),
    }
}

/// Equal when written the same (the placed mesh is derived from that).
impl PartialEq for StlSurface {
    fn eq(&self, other: &Self) -> bool {
        (&self.path, &self.data_base64, self.units)
            == (&other.path, &other.data_base64, other.units)
    }
}

/// A substrate's surface as written: a built-in one by name (one of
/// `names`), or `{"type": "stl", ...}`. `Ok(Err(name))` is a name.
pub(crate) fn read_surface(
    v: serde_json::Value,
    names: &[&str],
) -> Result<Result<StlSurface, String>, String> {
    let list = || {
        names
            .iter()
            .map(|n| format!("\"{n}\""))
            .chain(["{\"type\": \"stl\", ...}".to_string()])
            .collect::<Vec<_>>()
            .join(" | ")
    };
    match v {
        serde_json::Value::String(n) if names.contains(&n.as_str()) => Ok(Err(n)),
        serde_json::Value::Object(mut o) => {
            match o.remove("type") {
                Some(serde_json::Value::String(t)) if t == "stl" => {}
                Some(serde_json::Value::String(t))
                    if names.contains(&t.as_str()) && o.is_empty() =>
                {
                    return Ok(Err(t))
                }
                _ => return Err(format!("surface: must be {}", list())),
            }
            serde_json::from_value(serde_json::Value::Object(o))
                .map(Ok)
                .map_err(|e| format!("surface: {e}"))
        }
        _ => Err(format!("surface: must be {}", list())),
    }
}

/// An STL surface as written: `{"type": "stl", ...}`.
pub(crate) fn stl_value(stl: &StlSurface) -> serde_json::Value {
    let mut v = serde_json::to_value(stl).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        o.insert("type".into(), "stl".into());
    }
    v
}

/// The JSON Schema of a surface field: one of `names`, or the STL object.
pub(crate) fn surface_schema(names: &[&str]) -> schemars::Schema {
    schemars::json_schema!({
        "oneOf": [
            {"type": "string", "enum": names},
            {
                "type": "object",
                "additionalProperties": false,
                "required": ["type"],
                "description": "A user's STL as the substrate: `path` (the CLI reads it) or `data_base64` (the file's bytes; the service reads no paths), in `units`. Placed with its footprint centred on the origin and its lowest point at z = 0, facing up.",
                "properties": {
                    "type": {"const": "stl"},
                    "path": {"type": "string"},
                    "data_base64": {"type": "string", "contentEncoding": "base64"},
                    "units": {"type": "string", "enum": ["mm", "cm", "m", "in"], "default": "mm"}
                }
            }
        ]
    })
}

/// The smallest footprint side, in particle diameters, a substrate must have.
const MIN_SIDE_DIAMETERS: f64 = 4.0;
/// The largest footprint side (m): larger is a unit mistake, not a tape.
const MAX_SIDE_M: f64 = 5.0;

/// A placed STL substrate.
#[derive(Debug)]
pub(crate) struct PlacedStl {
    /// The mesh, footprint centred on the origin, lowest point at z = 0 (m).
    pub mesh: TriMesh,
    /// Half extents of its footprint (m).
    pub half: [f64; 2],
    /// Its highest point (m).
    pub top: f64,
    /// The triangles over each cell of a `BINS` × `BINS` grid of the footprint.
    bins: Vec<Vec<u32>>,
}

/// Cells per side of the grid that [`PlacedStl::height`] looks triangles up in.
const BINS: usize = 64;

impl StlSurface {
    fn bytes(&self) -> Result<Vec<u8>, ScenarioError> {
        match (&self.path, &self.data_base64) {
            (None, None) => Err(ScenarioError::field(
                "surface",
                "an stl surface needs data_base64 (the file's bytes) or, from the CLI, path",
            )),
            (Some(p), None) => Err(ScenarioError::field(
                "surface.path",
                format!("`{p}` was not read: the service reads no files; send the file's bytes as surface.data_base64"),
            )),
            (_, Some(b)) => base64::engine::general_purpose::STANDARD
                .decode(b.trim())
                .map_err(|e| {
                    ScenarioError::field("surface.data_base64", format!("not base64: {e}"))
                }),
        }
    }

    /// The mesh, checked and placed, for paste particles of largest radius
    /// `r_max` (m); read once per spec (and its clones).
    pub(crate) fn place(&self, r_max: f64) -> Result<Arc<PlacedStl>, ScenarioError> {
        let p = self
            .placed
            .get_or_init(|| {
                self.read().map(Arc::new).map_err(|e| match e {
                    ScenarioError::Invalid(f) => f,
                    other => FieldError::new("surface", other.to_string()),
                })
            })
            .clone()
            .map_err(ScenarioError::Invalid)?;
        let (sx, sy) = (2.0 * p.half[0], 2.0 * p.half[1]);
        let mm = |v: f64| v / self.units.to_m();
        let unit = format!("{:?}", self.units).to_lowercase();
        let smallest = MIN_SIDE_DIAMETERS * 2.0 * r_max;
        if sx.min(sy) < smallest {
            return Err(ScenarioError::field(
                "surface.units",
                format!(
                    "the mesh's footprint is {:.3} × {:.3} {unit}, narrower than {MIN_SIDE_DIAMETERS} particle diameters ({:.3} {unit}): are the units right?",
                    mm(sx),
                    mm(sy),
                    mm(smallest)
                ),
            ));
        }
        Ok(p)
    }

    /// Reads the STL, checks that it is a surface of a plausible size, and
    /// places it.
    fn read(&self) -> Result<PlacedStl, ScenarioError> {
        let bytes = self.bytes()?;
        let field = "surface.data_base64";
        let mesh = TriMesh::from_stl(&bytes, self.units.to_m())
            .map_err(|e| ScenarioError::field(field, e.to_string()))?;
        // a surface: no edge shared by more than two triangles
        if let Some(e) = (0..mesh.edge_count()).find(|&e| mesh.edge_triangles(e).len() > 2) {
            let tris = mesh.edge_triangles(e);
            return Err(ScenarioError::field(
                field,
                format!(
                    "the mesh is not a surface: an edge is shared by {} triangles ({}); a substrate is a sheet or a closed solid",
                    tris.len(),
                    tris.iter()
                        .map(|t| format!("#{t}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let (lo, hi) = mesh.bounding_box();
        let (sx, sy) = (hi.x - lo.x, hi.y - lo.y);
        let unit = format!("{:?}", self.units).to_lowercase();
        if sx.max(sy) > MAX_SIDE_M {
            return Err(ScenarioError::field(
                "surface.units",
                format!(
                    "the mesh's footprint is {:.1} × {:.1} m read as {unit}: larger than {MAX_SIDE_M} m; are the units right?",
                    sx, sy
                ),
            ));
        }
        let shift = Vec3::new(-0.5 * (lo.x + hi.x), -0.5 * (lo.y + hi.y), -lo.z);
        let mesh = mesh.transformed(&super::super::walls::Mat3::IDENTITY, shift);
        let half = [0.5 * sx, 0.5 * sy];
        let mut bins = vec![Vec::new(); BINS * BINS];
        let v = mesh.vertices();
        for (k, t) in mesh.triangles().iter().enumerate() {
            let xs = t.map(|i| v[i as usize].x);
            let ys = t.map(|i| v[i as usize].y);
            let (i0, i1) = (
                bin(xs.iter().copied().fold(f64::INFINITY, f64::min), half[0]),
                bin(
                    xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    half[0],
                ),
            );
            let (j0, j1) = (
                bin(ys.iter().copied().fold(f64::INFINITY, f64::min), half[1]),
                bin(
                    ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    half[1],
                ),
            );
            for j in j0..=j1 {
                for i in i0..=i1 {
                    bins[j * BINS + i].push(k as u32);
                }
            }
        }
        Ok(PlacedStl {
            mesh,
            half,
            top: hi.z - lo.z,
            bins,
        })
    }
}

/// The bin of coordinate `c` over [−half, half].
fn bin(c: f64, half: f64) -> usize {
    (((c + half) / (2.0 * half) * BINS as f64).floor().max(0.0) as usize).min(BINS - 1)
}

impl PlacedStl {
    /// The surface's height (m) under (x, y): the highest triangle above that
    /// point, 0 outside the mesh.
    pub fn height(&self, x: f64, y: f64) -> f64 {
        if x.abs() > self.half[0] || y.abs() > self.half[1] {
            return 0.0;
        }
        let v = self.mesh.vertices();
        let tris = self.mesh.triangles();
        self.bins[bin(y, self.half[1]) * BINS + bin(x, self.half[0])]
            .iter()
            .filter_map(|&k| {
                let t = &tris[k as usize];
                let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
                let d = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
                if d.abs() < 1e-300 {
                    return None;
                }
                let l1 = ((b.y - c.y) * (x - c.x) + (c.x - b.x) * (y - c.y)) / d;
                let l2 = ((c.y - a.y) * (x - c.x) + (a.x - c.x) * (y - c.y)) / d;
                let l3 = 1.0 - l1 - l2;
                let tol = -1e-12;
                (l1 >= tol && l2 >= tol && l3 >= tol).then_some(l1 * a.z + l2 * b.z + l3 * c.z)
            })
            .fold(0.0, f64::max)
    }
}

/// A flat-plate substrate or a user's STL in its place (the drip test's plate,
/// the lower plate of the plates pull-off): `"plate"` (the default, the
/// scenario's `plate_mm`) or `{"type": "stl", "path": ..., "units": "mm"}`
/// (`plate_mm` is then unused: the paste covers the mesh's footprint).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "serde_json::Value", into = "serde_json::Value")]
pub enum PlateSurface {
    #[default]
    Plate,
    Stl(StlSurface),
}

impl PlateSurface {
    pub fn is_plate(&self) -> bool {
        *self == PlateSurface::Plate
    }

    /// The user's STL placed for paste particles of largest radius `r_max`
    /// (m); `None` for the flat plate.
    pub(crate) fn placed(&self, r_max: f64) -> Option<Result<Arc<PlacedStl>, ScenarioError>> {
        match self {
            PlateSurface::Stl(stl) => Some(stl.place(r_max)),
            PlateSurface::Plate => None,
        }
    }
}

impl TryFrom<serde_json::Value> for PlateSurface {
    type Error = String;
    fn try_from(v: serde_json::Value) -> Result<Self, String> {
        Ok(match read_surface(v, &["plate"])? {
            Ok(stl) => PlateSurface::Stl(stl),
            Err(_) => PlateSurface::Plate,
        })
    }
}

impl From<PlateSurface> for serde_json::Value {
    fn from(s: PlateSurface) -> Self {
        match s {
            PlateSurface::Plate => "plate".into(),
            PlateSurface::Stl(stl) => stl_value(&stl),
        }
    }
}

impl schemars::JsonSchema for PlateSurface {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "PlateSurface".into()
    }
    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        surface_schema(&["plate"])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::walls::mesh::grid_plane;

    fn surface_of(mesh: &TriMesh, units: StlUnits) -> StlSurface {
        let scale = 1.0 / units.to_m();
        StlSurface {
            data_base64: Some(
                base64::engine::general_purpose::STANDARD.encode(mesh.to_stl_binary_scaled(scale)),
            ),
            units,
            ..StlSurface::default()
        }
    }

    #[test]
    fn a_plane_is_placed_centred_on_its_footprint_with_its_base_at_zero() {
        // 40 × 20 mm, off-centre and raised, written in mm
        let m = grid_plane(0.01, 0.05, 0.02, 0.04, 0.007, 4, 2);
        let p = surface_of(&m, StlUnits::Mm).place(1e-3).unwrap();
        assert!((p.half[0] - 0.02).abs() < 1e-12 && (p.half[1] - 0.01).abs() < 1e-12);
        let (lo, hi) = p.mesh.bounding_box();
        assert!(lo.z.abs() < 1e-12 && hi.z.abs() < 1e-12 && (lo.x + hi.x).abs() < 1e-12);
        assert_eq!(p.height(0.0, 0.0), 0.0);
    }

    #[test]
    fn the_height_follows_a_sloped_surface() {
        // a plane rising 1 in 4 along x: z = (x + hx)/4 once placed
        let m = grid_plane(0.0, 0.04, 0.0, 0.04, 0.0, 4, 4);
        let verts: Vec<Vec3> = m
            .vertices()
            .iter()
            .map(|v| Vec3::new(v.x, v.y, 0.25 * v.x))
            .collect();
        let sloped = TriMesh::new(verts, m.triangles().to_vec()).unwrap();
        let p = surface_of(&sloped, StlUnits::M).place(1e-3).unwrap();
        for x in [-0.015, 0.0, 0.012] {
            let h = p.height(x, 0.003);
            assert!((h - 0.25 * (x + 0.02)).abs() < 1e-7, "{x}: {h}");
        }
        assert!((p.top - 0.01).abs() < 1e-8);
    }

    #[test]
    fn wrong_units_a_non_surface_and_bad_bytes_are_named() {
        let m = grid_plane(0.0, 0.04, 0.0, 0.04, 0.0, 4, 4);
        // written in mm but read as m: 40 m across
        let mut s = surface_of(&m, StlUnits::Mm);
        s.units = StlUnits::M;
        let e = s.place(1e-3).unwrap_err().to_string();
        assert!(
            e.starts_with("surface.units") && e.contains("units right"),
            "{e}"
        );
        // written in m but read as mm: 0.04 mm across
        let mut s = surface_of(&m, StlUnits::M);
        s.units = StlUnits::Mm;
        let e = s.place(1e-3).unwrap_err().to_string();
        assert!(
            e.starts_with("surface.units") && e.contains("narrower"),
            "{e}"
        );
        // three triangles on one edge
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.04, 0.0, 0.0),
            Vec3::new(0.02, 0.04, 0.0),
            Vec3::new(0.02, -0.04, 0.0),
            Vec3::new(0.02, 0.0, 0.04),
        ];
        let fin = TriMesh::new(v, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap();
        let e = surface_of(&fin, StlUnits::M)
            .place(1e-3)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("not a surface") && e.contains("3 triangles"),
            "{e}"
        );
        let s = StlSurface {
            data_base64: Some("***".into()),
            ..StlSurface::default()
        };
        let e = s.place(1e-3).unwrap_err().to_string();
        assert!(e.starts_with("surface.data_base64: not base64"), "{e}");
        // a path nobody read (the service) is refused with what to send
        let s = StlSurface {
            path: Some("/etc/scan.stl".into()),
            ..StlSurface::default()
        };
        let e = s.place(1e-3).unwrap_err().to_string();
        assert!(
            e.starts_with("surface.path") && e.contains("data_base64"),
            "{e}"
        );
    }
}
