//! Meshes made from formulas: flat planes and height fields.

use super::super::super::vec3::Vec3;
use super::TriMesh;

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
