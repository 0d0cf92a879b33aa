//! Welding a triangle soup: vertices closer than a tolerance merged, so that
//! neighbouring triangles share edges (the contact de-duplication needs it).

use super::super::super::vec3::Vec3;
use std::collections::HashMap;

/// Merges vertices closer than `tol` (same units as the vertices) and remaps the
/// triangles; triangles that collapse (two corners welded together) are dropped.
/// Returns the welded vertices and triangles.
pub fn weld(vertices: &[Vec3], triangles: &[[u32; 3]], tol: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let tol = tol.max(0.0);
    let h = if tol > 0.0 { tol } else { 1.0 };
    let key = |p: Vec3| {
        if tol > 0.0 {
            [
                (p.x / h).floor() as i64,
                (p.y / h).floor() as i64,
                (p.z / h).floor() as i64,
            ]
        } else {
            [
                p.x.to_bits() as i64,
                p.y.to_bits() as i64,
                p.z.to_bits() as i64,
            ]
        }
    };
    let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(vertices.len());
    let mut out_v: Vec<Vec3> = Vec::new();
    let mut remap = Vec::with_capacity(vertices.len());
    for &p in vertices {
        let k = key(p);
        let mut found = None;
        if tol > 0.0 {
            'search: for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(list) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            for &i in list {
                                if (out_v[i as usize] - p).norm2() <= tol * tol {
                                    found = Some(i);
                                    break 'search;
                                }
                            }
                        }
                    }
                }
            }
        } else if let Some(list) = cells.get(&k) {
            found = list.first().copied();
        }
        let i = found.unwrap_or_else(|| {
            let i = out_v.len() as u32;
            out_v.push(p);
            cells.entry(k).or_default().push(i);
            i
        });
        remap.push(i);
    }
    let tris = triangles
        .iter()
        .map(|t| {
            [
                remap[t[0] as usize],
                remap[t[1] as usize],
                remap[t[2] as usize],
            ]
        })
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    (out_v, tris)
}
