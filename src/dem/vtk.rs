//! ParaView output: VTK XML PolyData (`.vtp`) of the particles (points with
//! radius, id, material, velocity and spin) and of the walls (their surfaces at
//! the current pose), and a `.pvd` collection that lists the frames with their
//! simulated times. Pure text builders; the CLI writes the files.

use super::vec3::Vec3;
use super::world::Simulation;
use std::fmt::Write;

/// One frame of the particles: a point per particle with `radius` (m), `id`,
/// `material`, `velocity` (m/s) and `omega` (rad/s). In ParaView, show it with
/// the Point Gaussian representation scaled by `radius`, or a Glyph filter.
pub fn particles_vtp(sim: &Simulation) -> String {
    let p = &sim.state.particles;
    let n = p.len();
    let mut s = String::with_capacity(200 + n * 160);
    header(&mut s, sim.state.time);
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    scalars(
        &mut s,
        "radius",
        "Float64",
        p.radius.iter().map(|r| format!("{r:e}")),
    );
    scalars(&mut s, "id", "UInt32", p.id.iter().map(|k| k.to_string()));
    scalars(
        &mut s,
        "material",
        "UInt16",
        p.material.iter().map(|k| k.to_string()),
    );
    vectors(&mut s, "velocity", &p.vel);
    vectors(&mut s, "omega", &p.omega);
    s.push_str("</PointData>\n<Points>\n");
    vectors(&mut s, "Points", &p.pos);
    s.push_str("</Points>\n<Verts>\n");
    connectivity(&mut s, (0..n).map(|i| vec![i as u32]));
    s.push_str("</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

/// One frame of the walls: every wall's surface at the current pose as
/// triangles, with the wall's index as cell data `wall`. Infinite planes are
/// drawn as squares of half-side `plane_extent` (m) around the particles.
pub fn walls_vtp(sim: &Simulation, plane_extent: f64) -> String {
    let p = &sim.state.particles;
    let around = if p.is_empty() {
        Vec3::ZERO
    } else {
        p.pos.iter().fold(Vec3::ZERO, |a, &x| a + x) * (1.0 / p.len() as f64)
    };
    let mut verts: Vec<Vec3> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut owner: Vec<usize> = Vec::new();
    for (k, w) in sim.state.walls.iter().enumerate() {
        let (v, t) = w.surface(around, plane_extent);
        let off = verts.len() as u32;
        verts.extend(v);
        owner.extend(std::iter::repeat_n(k, t.len()));
        tris.extend(t.iter().map(|t| [t[0] + off, t[1] + off, t[2] + off]));
    }
    let mut s = String::with_capacity(200 + verts.len() * 60 + tris.len() * 30);
    header(&mut s, sim.state.time);
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        verts.len(),
        tris.len()
    );
    s.push_str("<CellData Scalars=\"wall\">\n");
    scalars(
        &mut s,
        "wall",
        "UInt16",
        owner.iter().map(|k| k.to_string()),
    );
    s.push_str("</CellData>\n<Points>\n");
    vectors(&mut s, "Points", &verts);
    s.push_str("</Points>\n<Polys>\n");
    connectivity(&mut s, tris.iter().map(|t| t.to_vec()));
    s.push_str("</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

/// A ParaView collection: `frames` are (simulated time s, part, file name
/// relative to the `.pvd`); part 0 and 1 are shown as separate blocks.
pub fn pvd(frames: &[(f64, u32, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, part, file) in frames {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:e}\" group=\"\" part=\"{part}\" file=\"{}\"/>",
            xml_escape(file)
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn header(s: &mut String, time: f64) {
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    let _ = writeln!(
        s,
        "<FieldData><DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray></FieldData>"
    );
}

fn scalars(s: &mut String, name: &str, ty: &str, values: impl Iterator<Item = String>) {
    let _ = writeln!(
        s,
        "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
    );
    for (k, v) in values.enumerate() {
        s.push_str(&v);
        s.push(if k % 8 == 7 { '\n' } else { ' ' });
    }
    s.push_str("\n</DataArray>\n");
}

fn vectors(s: &mut String, name: &str, v: &[Vec3]) {
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for x in v {
        let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
    }
    s.push_str("</DataArray>\n");
}

fn connectivity(s: &mut String, cells: impl Iterator<Item = Vec<u32>>) {
    let mut offsets = Vec::new();
    let mut total = 0usize;
    s.push_str("<DataArray type=\"UInt32\" Name=\"connectivity\" format=\"ascii\">\n");
    for c in cells {
        for k in &c {
            let _ = write!(s, "{k} ");
        }
        total += c.len();
        offsets.push(total);
        if offsets.len() % 8 == 0 {
            s.push('\n');
        }
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt32\" Name=\"offsets\" format=\"ascii\">\n");
    for (k, o) in offsets.iter().enumerate() {
        let _ = write!(s, "{o}{}", if k % 8 == 7 { '\n' } else { ' ' });
    }
    s.push_str("\n</DataArray>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::materials::{MaterialSet, GALVANIZED_STEEL, PASTE};
    use crate::dem::particles::{ParticleInit, Particles};
    use crate::dem::walls::{Wall, WallShape};
    use crate::dem::world::SimConfig;

    fn sim() -> Simulation {
        let set = MaterialSet::paper_table_1();
        let m = set.material_index(PASTE).unwrap() as u16;
        let mut p = Particles::default();
        for k in 0..3 {
            p.push(ParticleInit::at(
                Vec3::new(0.002 * k as f64, 0.0, 0.001),
                0.0008,
                1677.0,
                m,
            ));
        }
        let walls = [
            Wall::fixed(
                WallShape::Plane {
                    point: [0.0; 3],
                    normal: [0.0, 0.0, 1.0],
                },
                GALVANIZED_STEEL,
            ),
            Wall::fixed(
                WallShape::Tube {
                    base: [0.0; 3],
                    axis: [0.0, 0.0, 1.0],
                    radius: 0.01,
                    height: 0.02,
                },
                GALVANIZED_STEEL,
            ),
        ];
        let cfg = SimConfig {
            dt: 1e-6,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            skin: 2e-4,
            reorder: false,
            damping_integration: Default::default(),
        };
        Simulation::new(set, p, &walls, cfg).unwrap()
    }

    /// The numbers inside `<DataArray ... Name="name" ...>`.
    fn array(doc: &str, name: &str) -> Vec<f64> {
        let tag = format!("Name=\"{name}\"");
        let at = doc.find(&tag).expect("array present");
        let body = &doc[at + doc[at..].find('>').unwrap() + 1..];
        let body = &body[..body.find("</DataArray>").unwrap()];
        body.split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect()
    }

    #[test]
    fn particle_frame_holds_every_particle_with_its_fields() {
        let s = sim();
        let doc = particles_vtp(&s);
        assert!(doc.contains("NumberOfPoints=\"3\""));
        let pts = array(&doc, "Points");
        assert_eq!(pts.len(), 9);
        assert_eq!(pts[3], 0.002);
        assert_eq!(array(&doc, "radius"), vec![0.0008; 3]);
        assert_eq!(array(&doc, "offsets"), vec![1.0, 2.0, 3.0]);
        assert_eq!(array(&doc, "velocity").len(), 9);
    }

    #[test]
    fn wall_frame_triangulates_each_wall_with_valid_indices() {
        let s = sim();
        let doc = walls_vtp(&s, 0.01);
        let pts = array(&doc, "Points");
        let conn = array(&doc, "connectivity");
        let walls = array(&doc, "wall");
        let n_pts = pts.len() / 3;
        assert!(conn.iter().all(|&k| (k as usize) < n_pts));
        assert_eq!(conn.len(), 3 * walls.len());
        assert_eq!(
            walls.iter().filter(|&&w| w == 0.0).count(),
            2,
            "plane: one square"
        );
        assert!(
            walls.iter().filter(|&&w| w == 1.0).count() > 100,
            "tube: faceted"
        );
        // the tube's points lie on its radius
        for p in pts.chunks(3).skip(4) {
            assert!((p[0].hypot(p[1]) - 0.01).abs() < 1e-12);
        }
        let c = pvd(&[(0.0, 0, "a.vtp".into()), (0.5, 1, "b&c.vtp".into())]);
        assert!(c.contains("timestep=\"5e-1\" group=\"\" part=\"1\" file=\"b&amp;c.vtp\""));
    }
}
