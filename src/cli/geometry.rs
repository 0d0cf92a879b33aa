//! `remora geometry`: export the ribbed tape as STL, inspect an STL file.

use crate::dem::scenarios::RibDropSpec;
use crate::dem::walls::mesh::TriMesh;
use crate::dem::walls::ribbed::{ribbed_tape, RibProfile};
use crate::dem::walls::stl::{read_stl, StlEncoding};
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct GeometryArgs {
    #[command(subcommand)]
    pub command: GeometryCommand,
}

#[derive(Debug, Subcommand)]
pub enum GeometryCommand {
    /// Write the ribbed tape as STL (the whole tape, or the window a rib_drop spec simulates).
    Tape(TapeArgs),
    /// Read an STL file (ASCII or binary) as a mesh wall would and report on it.
    Inspect(InspectArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Units {
    M,
    Mm,
    Cm,
    In,
}

impl Units {
    fn to_m(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Mm => 1e-3,
            Units::Cm => 1e-2,
            Units::In => 0.0254,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Profile {
    Sinusoidal,
    Triangular,
    Rectangular,
}

#[derive(Debug, Args)]
pub struct TapeArgs {
    /// A rib_drop spec whose `ribs` and `tape_mm` to use (default: the example spec).
    pub spec: Option<PathBuf>,
    /// Table 2 factor A (overrides the spec).
    #[arg(long)]
    pub longitudinal_frequency: Option<f64>,
    /// Table 2 factor B, mm (overrides the spec).
    #[arg(long)]
    pub strip_depth_mm: Option<f64>,
    /// Table 2 factor C (overrides the spec).
    #[arg(long)]
    pub transverse_frequency: Option<f64>,
    /// Rib profile (overrides the spec).
    #[arg(long, value_enum)]
    pub profile: Option<Profile>,
    /// Mesh spacing, mm (overrides the spec).
    #[arg(long)]
    pub resolution_mm: Option<f64>,
    /// Only the central window the spec simulates (its `window_mm` and fidelity).
    #[arg(long)]
    pub window: bool,
    /// Output STL file.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Units of the coordinates written.
    #[arg(long, value_enum, default_value = "mm")]
    pub units: Units,
    /// Write ASCII STL instead of binary.
    #[arg(long)]
    pub ascii: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct InspectArgs {
    pub file: PathBuf,
    /// Units of the file's coordinates.
    #[arg(long, value_enum, default_value = "mm")]
    pub units: Units,
    /// Welding tolerance in the file's units (default: 1e-6 of the bounding-box diagonal).
    #[arg(long)]
    pub weld: Option<f64>,
    #[arg(long)]
    pub json: bool,
}

/// What `geometry tape` and `geometry inspect` report (lengths in mm).
#[derive(Debug, Serialize)]
pub struct MeshReport {
    pub file: String,
    pub encoding: String,
    pub name: String,
    pub facets: usize,
    pub triangles: usize,
    pub vertices: usize,
    pub edges: usize,
    pub boundary_edges: usize,
    pub flat_patches: usize,
    pub area_mm2: f64,
    pub bbox_min_mm: [f64; 3],
    pub bbox_max_mm: [f64; 3],
}

fn report(file: &str, encoding: &str, name: &str, facets: usize, m: &TriMesh) -> MeshReport {
    let (lo, hi) = m.bounding_box();
    MeshReport {
        file: file.into(),
        encoding: encoding.into(),
        name: name.into(),
        facets,
        triangles: m.triangles().len(),
        vertices: m.vertices().len(),
        edges: m.edge_count(),
        boundary_edges: m.boundary_edge_count(),
        flat_patches: m.patch_count(),
        area_mm2: m.area() * 1e6,
        bbox_min_mm: [lo.x * 1e3, lo.y * 1e3, lo.z * 1e3],
        bbox_max_mm: [hi.x * 1e3, hi.y * 1e3, hi.z * 1e3],
    }
}

fn print(r: &MeshReport, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(r)?);
    } else {
        println!(
            "{}: {} triangles, {} vertices, {} boundary edges, {} flat patches, area {:.1} mm², box [{:.2}, {:.2}, {:.2}]–[{:.2}, {:.2}, {:.2}] mm",
            r.file,
            r.triangles,
            r.vertices,
            r.boundary_edges,
            r.flat_patches,
            r.area_mm2,
            r.bbox_min_mm[0],
            r.bbox_min_mm[1],
            r.bbox_min_mm[2],
            r.bbox_max_mm[0],
            r.bbox_max_mm[1],
            r.bbox_max_mm[2]
        );
    }
    Ok(())
}

pub fn run(a: GeometryArgs) -> Result<()> {
    match a.command {
        GeometryCommand::Tape(t) => tape(t),
        GeometryCommand::Inspect(i) => inspect(i),
    }
}

fn tape(a: TapeArgs) -> Result<()> {
    let mut spec = match &a.spec {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            let mut v: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("spec: {e}"))?;
            match v.get("kind").and_then(|k| k.as_str()) {
                Some("rib_drop") | None => {}
                Some(k) => bail!("spec: kind `{k}` has no tape (use a rib_drop spec)"),
            }
            if let Some(o) = v.as_object_mut() {
                o.remove("kind");
            }
            serde_json::from_value::<RibDropSpec>(v).map_err(|e| anyhow::anyhow!("spec: {e}"))?
        }
        None => RibDropSpec::default(),
    };
    if let Some(x) = a.longitudinal_frequency {
        spec.ribs.longitudinal_frequency = x;
    }
    if let Some(x) = a.strip_depth_mm {
        spec.ribs.strip_depth_mm = x;
    }
    if let Some(x) = a.transverse_frequency {
        spec.ribs.transverse_frequency = x;
    }
    if let Some(p) = a.profile {
        spec.ribs.profile = match p {
            Profile::Sinusoidal => RibProfile::Sinusoidal,
            Profile::Triangular => RibProfile::Triangular,
            Profile::Rectangular => RibProfile::Rectangular,
        };
    }
    if let Some(x) = a.resolution_mm {
        spec.ribs.resolution_mm = x;
    }
    let mesh = if a.window {
        spec.tape_mesh()?
    } else {
        let ribs = crate::dem::walls::ribbed::RibSpec {
            tape_mm: spec.tape_mm,
            ..spec.ribs.clone()
        };
        ribbed_tape(&ribs).map_err(|e| anyhow::anyhow!("{e}"))?
    };
    let scale = 1.0 / a.units.to_m();
    let bytes = if a.ascii {
        mesh.to_stl_ascii_scaled("remora_ribbed_tape", scale)
            .into_bytes()
    } else {
        mesh.to_stl_binary_scaled(scale)
    };
    std::fs::write(&a.out, bytes)
        .with_context(|| format!("--out: cannot write {}", a.out.display()))?;
    let enc = if a.ascii { "ascii" } else { "binary" };
    print(
        &report(
            &a.out.display().to_string(),
            enc,
            "remora_ribbed_tape",
            mesh.triangles().len(),
            &mesh,
        ),
        a.json,
    )
}

fn inspect(a: InspectArgs) -> Result<()> {
    let bytes =
        std::fs::read(&a.file).with_context(|| format!("cannot read {}", a.file.display()))?;
    let s = a.units.to_m();
    let soup = read_stl(&bytes, s).map_err(|e| anyhow::anyhow!("{}: {e}", a.file.display()))?;
    if let Some(w) = a.weld {
        if !(w.is_finite() && w >= 0.0) {
            bail!("--weld: must be a finite length >= 0");
        }
    }
    let mesh = TriMesh::from_soup(&soup.facets, a.weld.map(|w| w * s))
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.file.display()))?;
    let enc = match soup.encoding {
        StlEncoding::Ascii => "ascii",
        StlEncoding::Binary => "binary",
    };
    print(
        &report(
            &a.file.display().to_string(),
            enc,
            &soup.name,
            soup.facets.len(),
            &mesh,
        ),
        a.json,
    )
}
