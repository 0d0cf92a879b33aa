//! Meshes made from formulas: flat planes, height fields and the cylinder.

use super::super::super::vec3::Vec3;
use super::TriMesh;
use crate::error::FieldError;

/// A flat rectangle `[x0, x1] × [y0, y1]` at height `z`, split into `nx × ny`
/// squares of two triangles each (normals +z). Handy for tests and plates.
pub fn grid_plane(x0: f64, x1: f64, y0: f64, y1: f64, z: f64, nx: usize, ny: usize) -> TriMesh {
    height_field(x0, x1, y0, y1, nx, ny, |_, _| z)
}

/// A height field `z = f(x, y)` over `[x0, x1] × [y0, y1]` on an `nx × ny` grid of
/// squares, each split into two triangles along alternating diagonals (so the
/// triangulation has no preferred direction); normals point up (+z).
pub fn height_field(
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    nx: usize,
    ny: usize,
    f: impl Fn(f64, f64) -> f64,
) -> TriMesh {
    let (nx, ny) = (nx.max(1), ny.max(1));
    let mut v = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        let y = y0 + (y1 - y0) * j as f64 / ny as f64;
        for i in 0..=nx {
            let x = x0 + (x1 - x0) * i as f64 / nx as f64;
            v.push(Vec3::new(x, y, f(x, y)));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, b, d]);
                t.push([b, c, d]);
            }
        }
    }
    TriMesh::new(v, t).expect("a finite height field is a valid mesh")
}

/// A triangulated cylinder wall of `radius` and `height` on the z axis, bottom
/// at z = 0, with `segments` facets around (vertices on the circle, so the
/// facets lie inside it by at most the sag `radius (1 − cos π/segments)`),
/// rings spaced about one facet width apart so the triangles are near-square,
/// and, when `closed_bottom`, a disc of concentric rings sharing the wall's
/// bottom ring. Wall normals point inwards, the bottom's up. Concave folds up
/// to one facet angle (at most 40°) count as smooth (`TriMesh::with_smooth_folds`),
/// so inside the wall a particle feels one contact, as on the analytic tube.
pub fn cylinder_mesh(
    radius: f64,
    height: f64,
    segments: usize,
    closed_bottom: bool,
) -> Result<TriMesh, FieldError> {
    let len = "must be a finite length > 0";
    if !(radius.is_finite() && radius > 0.0) {
        return Err(FieldError::new("radius", len));
    }
    if !(height.is_finite() && height > 0.0) {
        return Err(FieldError::new("height", len));
    }
    if !(3..=100_000).contains(&segments) {
        return Err(FieldError::new("segments", "must be between 3 and 100000"));
    }
    let tau = 2.0 * std::f64::consts::PI;
    let facet = tau * radius / segments as f64;
    let nz = ((height / facet).round() as usize).clamp(1, 100_000);
    let ring = |r: f64, z: f64, v: &mut Vec<Vec3>| {
        for j in 0..segments {
            let a = tau * j as f64 / segments as f64;
            v.push(Vec3::new(r * a.cos(), r * a.sin(), z));
        }
    };
    let mut v = Vec::new();
    for k in 0..=nz {
        ring(radius, height * k as f64 / nz as f64, &mut v);
    }
    let mut t = Vec::new();
    let s = segments as u32;
    let quad = |t: &mut Vec<[u32; 3]>, lo: u32, hi: u32, j: u32, up: bool| {
        let j1 = (j + 1) % s;
        let (a, b, c, d) = (lo + j, lo + j1, hi + j1, hi + j);
        if up {
            t.push([a, b, c]);
            t.push([a, c, d]);
        } else {
            t.push([a, c, b]);
            t.push([a, d, c]);
        }
    };
    for k in 0..nz as u32 {
        for j in 0..s {
            // counter-clockwise seen from outside is outward; reversed: inward
            quad(&mut t, k * s, (k + 1) * s, j, false);
        }
    }
    if closed_bottom {
        let nr = ((segments as f64 / tau).round() as usize).max(1);
        // rings from the wall's bottom ring (index 0, radius R) inwards
        let mut ring_start = vec![0u32];
        for i in 1..nr {
            ring_start.push(v.len() as u32);
            ring(radius * (nr - i) as f64 / nr as f64, 0.0, &mut v);
        }
        let centre = v.len() as u32;
        v.push(Vec3::ZERO);
        for w in ring_start.windows(2) {
            for j in 0..s {
                // outer ring w[0], inner w[1]; up-facing
                quad(&mut t, w[1], w[0], j, false);
            }
        }
        let inner = *ring_start.last().unwrap();
        for j in 0..s {
            t.push([centre, inner + j, inner + (j + 1) % s]);
        }
    }
    // the wall's folds (360°/segments) tessellate a smooth wall; the 90° bottom
    // corner stays two faces
    let fold = (1.01 * 360.0 / segments as f64).min(40.0);
    TriMesh::new(v, t)
        .map(|m| m.with_smooth_folds(fold))
        .map_err(|e| FieldError::new("mesh", e.to_string()))
}
