//! The cylinder / beaker: an analytic shape (wall, optional bottom disc, rims)
//! and its triangulated twin for STL export and cross-checks.
//!
//! Like the meshes, the shape is two-sided (a particle outside the beaker
//! touches the outer face of the wall) and reports every local minimum of the
//! distance: a particle in the inside corner of a closed beaker touches the
//! wall and the bottom (two contacts); above the top rim, or below the open
//! bottom, it touches the rim circle (an edge contact).

use super::super::vec3::Vec3;
use super::mesh::{MeshError, TriMesh};
use super::motion::Mat3;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ShapeError {
    #[error("{shape}.{field}: {reason} (got {value})")]
    Invalid {
        shape: &'static str,
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

pub(crate) fn check(
    shape: &'static str,
    field: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), ShapeError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ShapeError::Invalid {
            shape,
            field,
            value,
            reason,
        })
    }
}

fn check_dims(shape: &'static str, radius: f64, height: f64) -> Result<(), ShapeError> {
    let len = "must be a finite length > 0";
    check(shape, "radius", radius, radius > 0.0, len)?;
    check(shape, "height", height, height > 0.0, len)
}

/// Which part of the cylinder a contact is on (the key for contact history).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CylinderPart {
    /// The curved wall (inside or outside face).
    Wall,
    /// The bottom disc (closed beakers).
    Bottom,
    /// The circle at the top of the wall.
    TopRim,
    /// The circle at the bottom of the wall (the disc's rim when closed).
    BottomRim,
}

/// One sphere–cylinder contact (same meaning as [`super::mesh::MeshContact`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderContact {
    /// Unit normal from the surface to the sphere centre.
    pub n: Vec3,
    /// Overlap δ = r − distance.
    pub delta: f64,
    /// Closest point on the surface.
    pub point: Vec3,
    pub part: CylinderPart,
}

/// A cylinder wall of `radius` from `base` (the bottom centre) up `height`
/// along the unit `axis`, with an optional bottom disc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    base: Vec3,
    axis: Vec3,
    /// A unit vector perpendicular to the axis (used on the axis itself).
    perp: Vec3,
    radius: f64,
    height: f64,
    closed_bottom: bool,
}

impl Cylinder {
    pub fn new(
        base: Vec3,
        axis: Vec3,
        radius: f64,
        height: f64,
        closed_bottom: bool,
    ) -> Result<Cylinder, ShapeError> {
        check_dims("cylinder", radius, height)?;
        check(
            "cylinder",
            "axis",
            axis.norm(),
            axis.is_finite() && axis.norm() > 0.0,
            "must be a non-zero finite vector",
        )?;
        check(
            "cylinder",
            "base",
            base.norm(),
            base.is_finite(),
            "must be finite",
        )?;
        let axis = axis.normalized();
        let trial = if axis.x.abs() < 0.9 {
            Vec3::new(1.0, 0.0, 0.0)
        } else {
            Vec3::new(0.0, 1.0, 0.0)
        };
        let perp = (trial - axis * trial.dot(axis)).normalized();
        Ok(Cylinder {
            base,
            axis,
            perp,
            radius,
            height,
            closed_bottom,
        })
    }

    /// A beaker of `volume_m3` whose height is `aspect` times its diameter
    /// (a 50 mL beaker: radius ≈ 20 mm, height ≈ 40 mm for aspect 1).
    pub fn beaker(base: Vec3, volume_m3: f64, aspect: f64) -> Result<Cylinder, ShapeError> {
        check(
            "beaker",
            "volume_m3",
            volume_m3,
            volume_m3 > 0.0,
            "must be > 0",
        )?;
        check("beaker", "aspect", aspect, aspect > 0.0, "must be > 0")?;
        // V = π r² · 2 r aspect
        let r = (volume_m3 / (2.0 * std::f64::consts::PI * aspect)).cbrt();
        Cylinder::new(base, Vec3::new(0.0, 0.0, 1.0), r, 2.0 * r * aspect, true)
    }

    pub fn radius(&self) -> f64 {
        self.radius
    }
    pub fn height(&self) -> f64 {
        self.height
    }
    pub fn base(&self) -> Vec3 {
        self.base
    }
    pub fn axis(&self) -> Vec3 {
        self.axis
    }
    pub fn closed_bottom(&self) -> bool {
        self.closed_bottom
    }
    /// The cylinder moved rigidly: `x' = R x + t` (orthonormal `R`).
    pub fn transformed(&self, rotation: &Mat3, translation: Vec3) -> Cylinder {
        Cylinder {
            base: rotation.mul(self.base) + translation,
            axis: rotation.mul(self.axis),
            perp: rotation.mul(self.perp),
            ..*self
        }
    }
    /// Inner volume (m³).
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.radius * self.radius * self.height
    }

    /// Appends every contact of the sphere (`center`, `radius`) with overlap
    /// δ > −`reach` (at most two: wall and bottom in the inside corner).
    pub fn contacts(&self, center: Vec3, radius: f64, reach: f64, out: &mut Vec<CylinderContact>) {
        let cutoff = radius + reach;
        let w = center - self.base;
        let z = w.dot(self.axis);
        let radial = w - self.axis * z;
        let rho = radial.norm();
        let er = if rho > 0.0 {
            radial * (1.0 / rho)
        } else {
            self.perp
        };
        let mut push = |p: Vec3, part: CylinderPart, fallback_n: Vec3| {
            let d = center - p;
            let dist = d.norm();
            if dist < cutoff {
                out.push(CylinderContact {
                    n: if dist > 0.0 {
                        d * (1.0 / dist)
                    } else {
                        fallback_n
                    },
                    delta: radius - dist,
                    point: p,
                    part,
                });
            }
        };
        let rim = |zz: f64| self.base + self.axis * zz + er * self.radius;
        if (0.0..=self.height).contains(&z) {
            push(rim(z), CylinderPart::Wall, -er);
        } else if z > self.height {
            push(rim(self.height), CylinderPart::TopRim, self.axis);
        } else if !(self.closed_bottom && rho <= self.radius) {
            push(rim(0.0), CylinderPart::BottomRim, -self.axis);
        }
        if self.closed_bottom && rho <= self.radius {
            push(self.base + radial, CylinderPart::Bottom, self.axis);
        }
    }

    /// The triangulated cylinder with `segments` facets around (see [`cylinder_mesh`]),
    /// placed at this cylinder's base and axis.
    pub fn mesh(&self, segments: usize) -> Result<TriMesh, ShapeError> {
        let m = cylinder_mesh(self.radius, self.height, segments, self.closed_bottom)?;
        // columns: the local x, y, z axes in the world
        let x = self.perp;
        let y = self.axis.cross(x);
        let r = Mat3([
            Vec3::new(x.x, y.x, self.axis.x),
            Vec3::new(x.y, y.y, self.axis.y),
            Vec3::new(x.z, y.z, self.axis.z),
        ]);
        Ok(m.transformed(&r, self.base))
    }
}

/// A triangulated cylinder wall of `radius` and `height` on the z axis, bottom
/// at z = 0, with `segments` facets around (vertices on the circle, so the
/// facets lie inside it by at most the sag `radius (1 − cos π/segments)`),
/// rings spaced about one facet width apart so the triangles are near-square,
/// and, when `closed_bottom`, a disc of concentric rings sharing the wall's
/// bottom ring. Wall normals point inwards, the bottom's up. Concave folds up
/// to one facet angle (at most 40°) count as smooth (`TriMesh::with_smooth_folds`),
/// so inside the wall a particle feels one contact, as with [`Cylinder`].
pub fn cylinder_mesh(
    radius: f64,
    height: f64,
    segments: usize,
    closed_bottom: bool,
) -> Result<TriMesh, ShapeError> {
    check_dims("cylinder_mesh", radius, height)?;
    check(
        "cylinder_mesh",
        "segments",
        segments as f64,
        (3..=100_000).contains(&segments),
        "must be between 3 and 100000",
    )?;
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
    Ok(TriMesh::new(v, t)?.with_smooth_folds(fold))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cyl() -> Cylinder {
        Cylinder::new(Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), 0.02, 0.04, true).unwrap()
    }

    #[test]
    fn inside_wall_bottom_and_corner() {
        let c = cyl();
        let r = 0.001;
        let mut out = Vec::new();
        c.contacts(Vec3::new(0.0195, 0.0, 0.02), r, 0.0, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].part, CylinderPart::Wall);
        assert!((out[0].delta - 0.0005).abs() < 1e-12);
        assert!((out[0].n - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        out.clear();
        c.contacts(Vec3::new(0.0, 0.0, 0.0008), r, 0.0, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].part, CylinderPart::Bottom);
        out.clear();
        c.contacts(Vec3::new(0.0, 0.0195, 0.0008), r, 0.0, &mut out);
        assert_eq!(out.len(), 2);
        out.clear();
        c.contacts(Vec3::new(0.0, 0.02, 0.0405), r, 0.0, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].part, CylinderPart::TopRim);
        assert!((out[0].delta - 0.0005).abs() < 1e-12);
    }

    #[test]
    fn tilted_cylinder_mesh_agrees_with_the_shape() {
        let axis = Vec3::new(0.3, -0.2, 1.0);
        let base = Vec3::new(0.1, 0.2, -0.05);
        let c = Cylinder::new(base, axis, 0.02, 0.04, true).unwrap();
        let m = c.mesh(96).unwrap();
        let sag = 0.02 * (1.0 - (std::f64::consts::PI / 96.0).cos());
        let a = c.axis();
        let e = c.perp;
        let r = 0.001;
        for k in 0..200 {
            let phi = k as f64 * 0.37;
            let radial = e * phi.cos() + a.cross(e) * phi.sin();
            let p = base + a * (0.004 + 0.00015 * k as f64) + radial * (0.02 - 0.0009);
            let mut want = Vec::new();
            c.contacts(p, r, 0.0, &mut want);
            let mut got = Vec::new();
            m.contacts(p, r, 0.0, &mut got);
            assert_eq!(want.len(), 1);
            let deepest = got.iter().map(|g| g.delta).fold(f64::MIN, f64::max);
            assert!(deepest >= want[0].delta - 1e-12 && deepest <= want[0].delta + sag + 1e-12);
        }
    }

    #[test]
    fn transformed_cylinder_moves_its_contacts() {
        let c = cyl();
        let r = Mat3::axis_angle(Vec3::new(1.0, 0.0, 0.0).normalized(), 1.0);
        let t = Vec3::new(0.1, 0.0, 0.0);
        let m = c.transformed(&r, t);
        let p = Vec3::new(0.0195, 0.0, 0.02);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        c.contacts(p, 0.001, 0.0, &mut a);
        m.contacts(r.mul(p) + t, 0.001, 0.0, &mut b);
        assert_eq!(a.len(), b.len());
        assert!((a[0].delta - b[0].delta).abs() < 1e-15);
        assert!((r.mul(a[0].n) - b[0].n).norm() < 1e-12);
    }

    #[test]
    fn beaker_of_50_ml() {
        let b = Cylinder::beaker(Vec3::ZERO, 50e-6, 1.0).unwrap();
        assert!((b.volume() - 50e-6).abs() < 1e-12);
        assert!((b.radius() - 0.01996).abs() < 1e-4);
        assert!(Cylinder::beaker(Vec3::ZERO, -1.0, 1.0).is_err());
    }

    #[test]
    fn mesh_is_closed_at_the_bottom_and_open_at_the_top() {
        let m = cylinder_mesh(0.02, 0.04, 48, true).unwrap();
        // only the top ring is a boundary
        assert_eq!(m.boundary_edge_count(), 48);
        let open = cylinder_mesh(0.02, 0.04, 48, false).unwrap();
        assert_eq!(open.boundary_edge_count(), 96);
        // area: wall (polygon perimeter × h) + disc (polygon area)
        let s = 48.0;
        let pi = std::f64::consts::PI;
        let wall = s * 2.0 * 0.02 * (pi / s).sin() * 0.04;
        let disc = 0.5 * s * 0.02 * 0.02 * (2.0 * pi / s).sin();
        assert!((m.area() - wall - disc).abs() < 1e-12);
        assert!(matches!(
            cylinder_mesh(0.02, 0.04, 2, true),
            Err(ShapeError::Invalid {
                field: "segments",
                ..
            })
        ));
    }
}
