//! STL import and export for [`TriMesh`] (ASCII and binary), hand-written:
//! the format is small and a dependency would bring nothing but compile time.
//!
//! Binary or ASCII is decided by the file's length first: a binary file is
//! exactly `84 + 50 n` bytes for the triangle count `n` in its header, and
//! many binary exporters start their 80-byte header with `solid` too. Only when
//! the length does not fit is a file that starts with `solid` read as ASCII.
//! Triangle soups are welded (vertices closer than a tolerance merged) so that
//! neighbouring triangles share edges, which the contact de-duplication needs.

use super::super::vec3::Vec3;
use super::mesh::{weld, MeshError, TriMesh};
use std::fmt::Write as _;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StlError {
    #[error("STL: file is empty or shorter than any STL ({len} bytes)")]
    TooShort { len: usize },
    #[error("binary STL: header says {declared} triangles ({expected} bytes) but the file has {len} bytes")]
    BinaryLength {
        declared: u32,
        expected: u64,
        len: usize,
    },
    #[error("binary STL: triangle {triangle} at byte {offset}: non-finite coordinate")]
    BinaryNonFinite { triangle: usize, offset: usize },
    #[error("ASCII STL: line {line}: {message}")]
    Ascii { line: usize, message: String },
    #[error("ASCII STL: not UTF-8 at byte {offset}")]
    Utf8 { offset: usize },
    #[error("STL: unit_scale_to_m must be finite and > 0 (got {0})")]
    Scale(f64),
    #[error("STL: no non-degenerate triangles after welding")]
    NoTriangles,
    #[error("STL: {0}")]
    Mesh(#[from] MeshError),
}

/// Which encoding a file was read as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StlEncoding {
    Ascii,
    Binary,
}

/// The raw content of an STL file (scaled to metres, not welded).
#[derive(Debug, Clone)]
pub struct StlSoup {
    pub encoding: StlEncoding,
    /// Solid name (ASCII) or header text (binary, trimmed).
    pub name: String,
    /// Three corners per facet.
    pub facets: Vec<[Vec3; 3]>,
}

/// Reads an STL file into a facet list, coordinates multiplied by `unit_scale_to_m`
/// (1e-3 for a file in millimetres).
pub fn read_stl(bytes: &[u8], unit_scale_to_m: f64) -> Result<StlSoup, StlError> {
    if !(unit_scale_to_m.is_finite() && unit_scale_to_m > 0.0) {
        return Err(StlError::Scale(unit_scale_to_m));
    }
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
        let expected = 84 + 50 * n as u64;
        if expected == bytes.len() as u64 {
            return read_binary(bytes, n as usize, unit_scale_to_m);
        }
        if !starts_with_solid(bytes) {
            return Err(StlError::BinaryLength {
                declared: n,
                expected,
                len: bytes.len(),
            });
        }
    } else if !starts_with_solid(bytes) {
        return Err(StlError::TooShort { len: bytes.len() });
    }
    let text = std::str::from_utf8(bytes).map_err(|e| StlError::Utf8 {
        offset: e.valid_up_to(),
    })?;
    read_ascii(text, unit_scale_to_m)
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let s = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .map_or(&[][..], |i| &bytes[i..]);
    s.len() >= 5 && s[..5].eq_ignore_ascii_case(b"solid")
}

fn read_binary(bytes: &[u8], n: usize, scale: f64) -> Result<StlSoup, StlError> {
    let name = String::from_utf8_lossy(&bytes[..80])
        .trim_end_matches('\0')
        .trim()
        .to_string();
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let mut facets = Vec::with_capacity(n);
    for k in 0..n {
        let base = 84 + 50 * k;
        let mut tri = [Vec3::ZERO; 3];
        for (c, v) in tri.iter_mut().enumerate() {
            let o = base + 12 + 12 * c;
            let (x, y, z) = (f(o), f(o + 4), f(o + 8));
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                return Err(StlError::BinaryNonFinite {
                    triangle: k,
                    offset: o,
                });
            }
            *v = Vec3::new(x as f64, y as f64, z as f64) * scale;
        }
        facets.push(tri);
    }
    Ok(StlSoup {
        encoding: StlEncoding::Binary,
        name,
        facets,
    })
}

fn read_ascii(text: &str, scale: f64) -> Result<StlSoup, StlError> {
    let err = |line: usize, message: String| StlError::Ascii { line, message };
    let mut name = String::new();
    let mut facets = Vec::new();
    // State: inside a solid, inside a facet (with its loop's corners so far).
    let mut in_solid = false;
    let mut in_facet = false;
    let mut in_loop = false;
    let mut corners: Vec<Vec3> = Vec::with_capacity(4);
    let mut seen_solid = false;
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let mut tok = raw.split_whitespace();
        let Some(kw) = tok.next() else { continue };
        match kw.to_ascii_lowercase().as_str() {
            "solid" if !in_solid => {
                in_solid = true;
                if !seen_solid {
                    name = raw.trim_start()[5..].trim().to_string();
                }
                seen_solid = true;
            }
            "endsolid" if in_solid && !in_facet => in_solid = false,
            "facet" if in_solid && !in_facet => {
                // "facet normal nx ny nz": the normal is recomputed from the corners.
                in_facet = true;
            }
            "outer" if in_facet && !in_loop => in_loop = true,
            "vertex" if in_loop => {
                let mut v = [0.0f64; 3];
                for (k, c) in v.iter_mut().enumerate() {
                    let t = tok.next().ok_or_else(|| {
                        err(line, format!("vertex has {k} coordinates, expected 3"))
                    })?;
                    *c = t
                        .parse::<f64>()
                        .map_err(|_| err(line, format!("`{t}` is not a number")))?;
                    if !c.is_finite() {
                        return Err(err(line, format!("`{t}` is not finite")));
                    }
                }
                corners.push(Vec3::from_array(v) * scale);
            }
            "endloop" if in_loop => {
                if corners.len() < 3 {
                    return Err(err(
                        line,
                        format!("a facet needs 3 vertices, found {}", corners.len()),
                    ));
                }
                // More than three corners: a planar polygon, fanned.
                for k in 1..corners.len() - 1 {
                    facets.push([corners[0], corners[k], corners[k + 1]]);
                }
                corners.clear();
                in_loop = false;
            }
            "endfacet" if in_facet && !in_loop => in_facet = false,
            other => {
                let ctx = if in_loop {
                    "inside `outer loop`"
                } else if in_facet {
                    "inside `facet`"
                } else if in_solid {
                    "inside `solid`"
                } else {
                    "before `solid`"
                };
                return Err(err(line, format!("unexpected `{other}` {ctx}")));
            }
        }
    }
    if in_solid || in_facet {
        return Err(err(
            text.lines().count(),
            "file ends before `endsolid`".into(),
        ));
    }
    Ok(StlSoup {
        encoding: StlEncoding::Ascii,
        name,
        facets,
    })
}

impl TriMesh {
    /// Reads an ASCII or binary STL; coordinates are multiplied by
    /// `unit_scale_to_m` (1e-3 for millimetres). Vertices closer than 1e-6 of
    /// the bounding-box diagonal are welded (see [`TriMesh::from_stl_welded`]).
    pub fn from_stl(bytes: &[u8], unit_scale_to_m: f64) -> Result<TriMesh, StlError> {
        Self::from_stl_welded(bytes, unit_scale_to_m, None)
    }

    /// [`TriMesh::from_stl`] with an explicit welding tolerance in metres
    /// (`None`: 1e-6 of the bounding-box diagonal: above the f32 rounding of a
    /// binary file, about 6e-8 relative, so corners an exporter computed twice
    /// still weld, and far below any feature a particle could feel).
    pub fn from_stl_welded(
        bytes: &[u8],
        unit_scale_to_m: f64,
        weld_tol_m: Option<f64>,
    ) -> Result<TriMesh, StlError> {
        let soup = read_stl(bytes, unit_scale_to_m)?;
        Self::from_soup(&soup.facets, weld_tol_m)
    }

    /// A mesh from a facet list (welded, degenerate facets dropped).
    pub fn from_soup(facets: &[[Vec3; 3]], weld_tol_m: Option<f64>) -> Result<TriMesh, StlError> {
        if facets.is_empty() {
            return Err(StlError::NoTriangles);
        }
        let mut lo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        let mut v = Vec::with_capacity(facets.len() * 3);
        for f in facets {
            for &p in f {
                lo = Vec3::new(lo.x.min(p.x), lo.y.min(p.y), lo.z.min(p.z));
                hi = Vec3::new(hi.x.max(p.x), hi.y.max(p.y), hi.z.max(p.z));
                v.push(p);
            }
        }
        let tol = weld_tol_m.unwrap_or(1e-6 * (hi - lo).norm());
        let t: Vec<[u32; 3]> = (0..facets.len() as u32)
            .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
            .collect();
        let (wv, wt) = weld(&v, &t, tol);
        // Drop slivers that welding made (near-)degenerate.
        let wt: Vec<[u32; 3]> = wt
            .into_iter()
            .filter(|t| {
                let (a, b, c) = (wv[t[0] as usize], wv[t[1] as usize], wv[t[2] as usize]);
                let s = (b - a).norm2().max((c - a).norm2());
                (b - a).cross(c - a).norm2() > 1e-24 * s * s
            })
            .collect();
        if wt.is_empty() {
            return Err(StlError::NoTriangles);
        }
        Ok(TriMesh::new(wv, wt)?)
    }

    /// Binary STL in the mesh's units (metres): import with `unit_scale_to_m = 1`.
    pub fn to_stl_binary(&self) -> Vec<u8> {
        self.to_stl_binary_scaled(1.0)
    }

    /// Binary STL with coordinates multiplied by `scale` (1e3 writes millimetres).
    pub fn to_stl_binary_scaled(&self, scale: f64) -> Vec<u8> {
        let n = self.triangles().len();
        let mut b = Vec::with_capacity(84 + 50 * n);
        let mut header = [b' '; 80];
        let h = b"binary STL written by remora (not ASCII)";
        header[..h.len()].copy_from_slice(h);
        b.extend_from_slice(&header);
        b.extend_from_slice(&(n as u32).to_le_bytes());
        let put = |b: &mut Vec<u8>, v: Vec3| {
            for c in [v.x, v.y, v.z] {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        };
        for (k, t) in self.triangles().iter().enumerate() {
            put(&mut b, self.triangle_normal(k));
            for &i in t {
                put(&mut b, self.vertices()[i as usize] * scale);
            }
            b.extend_from_slice(&0u16.to_le_bytes());
        }
        b
    }

    /// ASCII STL in the mesh's units (metres), solid named `name`.
    pub fn to_stl_ascii(&self, name: &str) -> String {
        self.to_stl_ascii_scaled(name, 1.0)
    }

    /// ASCII STL with coordinates multiplied by `scale`.
    pub fn to_stl_ascii_scaled(&self, name: &str, scale: f64) -> String {
        let name: String = name
            .chars()
            .map(|c| if c.is_whitespace() { '_' } else { c })
            .collect();
        let mut s = String::with_capacity(64 + 260 * self.triangles().len());
        let _ = writeln!(s, "solid {name}");
        for (k, t) in self.triangles().iter().enumerate() {
            let n = self.triangle_normal(k);
            let _ = writeln!(s, "  facet normal {:e} {:e} {:e}", n.x, n.y, n.z);
            s.push_str("    outer loop\n");
            for &i in t {
                let v = self.vertices()[i as usize] * scale;
                let _ = writeln!(s, "      vertex {:e} {:e} {:e}", v.x, v.y, v.z);
            }
            s.push_str("    endloop\n  endfacet\n");
        }
        let _ = writeln!(s, "endsolid {name}");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::walls::mesh::grid_plane;

    #[test]
    fn ascii_errors_name_the_line() {
        let bad = "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 zz\n";
        match read_stl(bad.as_bytes(), 1.0) {
            Err(StlError::Ascii { line: 5, message }) => assert!(message.contains("zz")),
            other => panic!("{other:?}"),
        }
        let trunc = "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n";
        assert!(matches!(
            read_stl(trunc.as_bytes(), 1.0),
            Err(StlError::Ascii { .. })
        ));
        assert!(matches!(read_stl(b"", 1.0), Err(StlError::TooShort { .. })));
        assert!(matches!(
            read_stl(b"solid x\n", 0.0),
            Err(StlError::Scale(_))
        ));
    }

    #[test]
    fn binary_starting_with_solid_is_binary_and_bad_length_is_reported() {
        let m = grid_plane(0.0, 1.0, 0.0, 1.0, 0.0, 2, 2);
        let mut b = m.to_stl_binary();
        b[..5].copy_from_slice(b"solid");
        let soup = read_stl(&b, 1.0).unwrap();
        assert_eq!(soup.encoding, StlEncoding::Binary);
        assert_eq!(soup.facets.len(), 8);
        b.push(0);
        b[0] = b'x';
        assert!(matches!(
            read_stl(&b, 1.0),
            Err(StlError::BinaryLength { declared: 8, .. })
        ));
        let mut nan = m.to_stl_binary();
        nan[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(
            read_stl(&nan, 1.0).unwrap_err(),
            StlError::BinaryNonFinite {
                triangle: 0,
                offset: 96
            }
        );
    }

    proptest::proptest! {
        #[test]
        fn parser_never_panics(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400),
                               cut in 0usize..2000, flip in 0usize..2000, val in proptest::prelude::any::<u8>()) {
            let _ = TriMesh::from_stl(&bytes, 1.0);
            let m = grid_plane(0.0, 1.0, 0.0, 1.0, 0.0, 2, 2);
            let mut a = m.to_stl_ascii("p").into_bytes();
            let mut b = m.to_stl_binary();
            for v in [&mut a, &mut b] {
                let i = flip % v.len();
                v[i] = val;
                let _ = TriMesh::from_stl(v, 1e-3);
                v.truncate(cut % (v.len() + 1));
                let _ = TriMesh::from_stl(v, 1e-3);
            }
        }
    }

    #[test]
    fn corners_off_by_rounding_weld_and_tolerance_is_explicit() {
        let a = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\n\
                 facet normal 0 0 1\nouter loop\nvertex 0.0000001 0 0\nvertex 1 1.0000001 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let m = TriMesh::from_stl(a.as_bytes(), 1.0).unwrap();
        assert_eq!(m.vertices().len(), 4);
        assert_eq!(m.edge_count(), 5);
        let m = TriMesh::from_stl_welded(a.as_bytes(), 1.0, Some(0.0)).unwrap();
        assert_eq!(m.vertices().len(), 6);
    }

    #[test]
    fn ascii_quads_and_case() {
        let quad = "SOLID sq\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid sq\n";
        let m = TriMesh::from_stl(quad.as_bytes(), 1e-3).unwrap();
        assert_eq!(m.triangles().len(), 2);
        assert_eq!(m.vertices().len(), 4);
        assert!((m.area() - 1e-6).abs() < 1e-18);
    }
}
