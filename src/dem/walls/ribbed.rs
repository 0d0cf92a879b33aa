//! The bionic ribbed tape: a height field generated from the paper's Table 2
//! factors (longitudinal frequency, strip depth, transverse frequency).
//!
//! The paper does not define the geometry; this module's reading (documented
//! with pictures in `docs/ribbed-tape.md`) follows the remora sucker of its §2.1,
//! a disc of 16–28 transverse lamellae split by a central longitudinal pleat:
//!
//! - x runs along the tape (`tape_mm[0]`), y across it (`tape_mm[1]`); the tape
//!   is centred on the origin, z = 0 is the bottom of the grooves.
//! - **transverse frequency** C = the number of transverse lamellae (ridges
//!   running across the tape, along y) over the tape length: C cells of length
//!   L/C along x, one lamella of the chosen `profile` filling each cell.
//! - **strip depth** D (mm) = the crest-to-groove depth of those lamellae, taken
//!   as millimetres as printed (levels 10, 14, 18; optimum 11.822 mm).
//! - **longitudinal frequency** A = the number of longitudinal pleats (ridges
//!   running along x) across the width, one centred in each of A cells of width
//!   W/A (A = 1 is the sucker's central pleat); each pleat is `pleat_width_mm`
//!   wide and `rib_height_mm` high (defaults 3.5 mm and 1.2 mm, the "pleat
//!   height 1.2 mm, spacing 3.5 mm" of the paper's conclusion 3) and rides on
//!   the lamellae: h(x, y) = D·p_C(x) + H·p_A(y).
//!
//! Frequencies may be fractional (an optimiser's point between levels): the
//! last cell is then cut by the tape edge. Every dimension is a field, so a user
//! can change the mapping (for example `rib_height_mm = strip_depth_mm` makes
//! both families equally deep).

use super::super::vec3::Vec3;
use super::mesh::{height_field, MeshError, TriMesh};
use serde::{Deserialize, Serialize};

/// Cross-section of a rib over one cell, 0 at the cell ends and 1 at its middle.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum RibProfile {
    /// `(1 − cos 2πs) / 2`: smooth crests and grooves.
    #[default]
    Sinusoidal,
    /// A tent: straight flanks, sharp crest and groove.
    Triangular,
    /// A flat crest of `crest_fraction` of the cell with raised-cosine flanks
    /// `rounding_mm` wide (a rectangle with rounded edges).
    Rectangular,
}

/// The ribbed tape (all lengths in mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RibSpec {
    /// Table 2 factor A (levels 1, 2, 3): longitudinal pleats across the width.
    pub longitudinal_frequency: f64,
    /// Table 2 factor B (levels 10, 14, 18): lamella crest-to-groove depth, mm.
    pub strip_depth_mm: f64,
    /// Table 2 factor C (levels 2, 4, 6): transverse lamellae along the length.
    pub transverse_frequency: f64,
    /// Tape length (x) and width (y), mm.
    pub tape_mm: [f64; 2],
    /// Shape of lamellae and pleats.
    pub profile: RibProfile,
    /// Height of each longitudinal pleat, mm.
    pub rib_height_mm: f64,
    /// Base width of each longitudinal pleat, mm (at most its cell, W/A).
    pub pleat_width_mm: f64,
    /// `rectangular` only: crest plateau as a fraction of the cell (0–1).
    pub crest_fraction: f64,
    /// `rectangular` only: width of each rounded flank, mm (clamped to fit the cell).
    pub rounding_mm: f64,
    /// Mesh grid spacing, mm.
    pub resolution_mm: f64,
    /// Concave folds between facets flatter than this (degrees) are treated as
    /// the smooth surface they tessellate: one contact, not one per facet near
    /// each crease (see `TriMesh::with_smooth_folds`); 0 = exact polyhedron.
    pub smooth_fold_deg: f64,
}

impl Default for RibSpec {
    /// The design centre of Table 2 on the paper's 200 × 200 mm tape.
    fn default() -> Self {
        RibSpec {
            longitudinal_frequency: 2.0,
            strip_depth_mm: 14.0,
            transverse_frequency: 4.0,
            tape_mm: [200.0, 200.0],
            profile: RibProfile::Sinusoidal,
            rib_height_mm: 1.2,
            pleat_width_mm: 3.5,
            crest_fraction: 0.5,
            rounding_mm: 2.0,
            resolution_mm: 0.5,
            smooth_fold_deg: 20.0,
        }
    }
}

/// Largest mesh the generator builds (vertices), so a typo in `resolution_mm`
/// cannot take all memory.
pub const MAX_TAPE_VERTICES: usize = 2_000_000;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RibError {
    #[error("ribs.{field}: {reason} (got {value})")]
    Invalid {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("ribs.resolution_mm: {value} mm makes {vertices} vertices, more than {max}; use a coarser resolution")]
    TooFine {
        value: f64,
        vertices: usize,
        max: usize,
    },
    #[error("ribs: {0}")]
    Mesh(#[from] MeshError),
}

impl RibSpec {
    /// Checks every field; the error names the field.
    pub fn validate(&self) -> Result<(), RibError> {
        let check = |field, value: f64, ok: bool, reason| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(RibError::Invalid {
                    field,
                    value,
                    reason,
                })
            }
        };
        let f = self;
        check(
            "longitudinal_frequency",
            f.longitudinal_frequency,
            f.longitudinal_frequency >= 0.0,
            "must be a finite number ≥ 0",
        )?;
        check(
            "strip_depth_mm",
            f.strip_depth_mm,
            f.strip_depth_mm >= 0.0,
            "must be a finite number ≥ 0",
        )?;
        check(
            "transverse_frequency",
            f.transverse_frequency,
            f.transverse_frequency >= 0.0,
            "must be a finite number ≥ 0",
        )?;
        check(
            "tape_mm[0]",
            f.tape_mm[0],
            f.tape_mm[0] > 0.0,
            "must be a finite length > 0",
        )?;
        check(
            "tape_mm[1]",
            f.tape_mm[1],
            f.tape_mm[1] > 0.0,
            "must be a finite length > 0",
        )?;
        check(
            "rib_height_mm",
            f.rib_height_mm,
            f.rib_height_mm >= 0.0,
            "must be a finite number ≥ 0",
        )?;
        check(
            "pleat_width_mm",
            f.pleat_width_mm,
            f.pleat_width_mm > 0.0,
            "must be a finite width > 0",
        )?;
        check(
            "crest_fraction",
            f.crest_fraction,
            f.crest_fraction > 0.0 && f.crest_fraction < 1.0,
            "must lie strictly between 0 and 1",
        )?;
        check(
            "rounding_mm",
            f.rounding_mm,
            f.rounding_mm >= 0.0,
            "must be a finite number ≥ 0",
        )?;
        check(
            "smooth_fold_deg",
            f.smooth_fold_deg,
            (0.0..=90.0).contains(&f.smooth_fold_deg),
            "must lie between 0 and 90 degrees",
        )?;
        check(
            "resolution_mm",
            f.resolution_mm,
            f.resolution_mm > 0.0 && f.resolution_mm <= f.tape_mm[0].min(f.tape_mm[1]),
            "must be > 0 and no larger than the tape",
        )?;
        Ok(())
    }

    /// Grid cells along x and y for the mesh.
    pub fn grid_cells(&self) -> (usize, usize) {
        let n = |len: f64| ((len / self.resolution_mm).ceil() as usize).max(1);
        (n(self.tape_mm[0]), n(self.tape_mm[1]))
    }

    /// Highest point of the surface, mm (lamella crest plus pleat).
    pub fn max_height_mm(&self) -> f64 {
        let pleat = if self.longitudinal_frequency > 0.0 {
            self.rib_height_mm
        } else {
            0.0
        };
        let lam = if self.transverse_frequency > 0.0 {
            self.strip_depth_mm
        } else {
            0.0
        };
        lam + pleat
    }
}

/// Height of the tape surface above the groove bottom at (`x_mm`, `y_mm`),
/// tape centred on the origin (x along the tape). Points beyond the tape
/// continue the pattern.
pub fn height_mm(spec: &RibSpec, x_mm: f64, y_mm: f64) -> f64 {
    height_slope_mm(spec, x_mm, y_mm).0
}

/// The tape as a triangle mesh in metres (the height field sampled every
/// `resolution_mm`, normals +z, centred on the origin, groove bottom at z = 0).
pub fn ribbed_tape(spec: &RibSpec) -> Result<TriMesh, RibError> {
    ribbed_window(spec, spec.tape_mm)
}

/// The central `window_mm` (length, width) of the tape as a triangle mesh, the
/// same surface as [`ribbed_tape`] over less tape (what a scenario simulates).
pub fn ribbed_window(spec: &RibSpec, window_mm: [f64; 2]) -> Result<TriMesh, RibError> {
    spec.validate()?;
    let [l, w] = [
        window_mm[0].min(spec.tape_mm[0]),
        window_mm[1].min(spec.tape_mm[1]),
    ];
    if !(l > 0.0 && w > 0.0) {
        return Err(RibError::Invalid {
            field: "window_mm",
            value: l.min(w),
            reason: "must be > 0",
        });
    }
    let n = |len: f64| ((len / spec.resolution_mm).ceil() as usize).max(1);
    let (nx, ny) = (n(l), n(w));
    let vertices = (nx + 1).saturating_mul(ny + 1);
    if vertices > MAX_TAPE_VERTICES {
        return Err(RibError::TooFine {
            value: spec.resolution_mm,
            vertices,
            max: MAX_TAPE_VERTICES,
        });
    }
    let mm = 1e-3;
    let surface = RibSurface::new(spec);
    let mesh = height_field(
        -0.5 * l * mm,
        0.5 * l * mm,
        -0.5 * w * mm,
        0.5 * w * mm,
        nx,
        ny,
        |x, y| surface.height_mm(x / mm, y / mm) * mm,
    );
    Ok(mesh.with_smooth_folds(spec.smooth_fold_deg))
}

/// Intervals of the tabulated sinusoid (see [`sinusoid`]).
const SINUSOID_INTERVALS: usize = 1024;

/// `(1 − cos 2πs)/2` and its slope `π sin 2πs` at the nodes `s = k/N`, the
/// slope times the node spacing (what the cubic Hermite interpolant uses).
fn sinusoid_table() -> &'static [[f64; 2]] {
    static TABLE: std::sync::OnceLock<Vec<[f64; 2]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        use std::f64::consts::{PI, TAU};
        let h = 1.0 / SINUSOID_INTERVALS as f64;
        (0..=SINUSOID_INTERVALS)
            .map(|k| {
                let (sn, cs) = (TAU * (k as f64 * h)).sin_cos();
                [0.5 - 0.5 * cs, PI * sn * h]
            })
            .collect()
    })
}

/// `(1 − cos 2πs)/2` and its slope `π sin 2πs` for `s` ∈ [0, 1], by cubic
/// Hermite interpolation of [`sinusoid_table`]: the value within 2·10⁻¹² and
/// the slope within 10⁻⁸ of the trigonometric ones (`tests::
/// the_tabulated_sinusoid_is_the_trigonometric_one`), the slope exactly the
/// derivative of the value (so a closest-point search converges on one
/// consistent C¹ surface), and no libm call: `sin_cos` was a sixth of a
/// `rib_drop` run.
#[inline(always)]
fn sinusoid(table: &[[f64; 2]], s: f64) -> (f64, f64) {
    let n = SINUSOID_INTERVALS;
    let x = s * n as f64;
    // `as` saturates: a negative or NaN s lands in the first interval
    let i = (x as usize).min(n - 1);
    let t = x - i as f64;
    let ([p0, m0], [p1, m1]) = (table[i], table[i + 1]);
    let (t2, dp) = (t * t, p1 - p0);
    let t3 = t2 * t;
    let p = p0 + (3.0 * t2 - 2.0 * t3) * dp + (t3 - 2.0 * t2 + t) * m0 + (t3 - t2) * m1;
    let slope = (6.0 * (t - t2) * dp + (3.0 * t2 - 4.0 * t + 1.0) * m0 + (3.0 * t2 - 2.0 * t) * m1)
        * n as f64;
    (p, slope)
}

/// One rib family's cross-section, its constants folded once.
#[derive(Debug, Clone, Copy)]
struct Section {
    profile: RibProfile,
    /// `rectangular`: half the crest plateau and the flank's ends (cell units).
    half_crest: f64,
    u0: f64,
    u1: f64,
    /// `rectangular`: the flank width ρ (cell units) and 1/ρ; ρ = 0 is a step.
    rho: f64,
    inv_rho: f64,
}

impl Section {
    fn new(spec: &RibSpec, cell_mm: f64) -> Section {
        let half_crest = 0.5 * spec.crest_fraction;
        let rho = (spec.rounding_mm / cell_mm)
            .min(spec.crest_fraction)
            .min(1.0 - spec.crest_fraction);
        Section {
            profile: spec.profile,
            half_crest,
            u0: half_crest - 0.5 * rho,
            u1: half_crest + 0.5 * rho,
            rho,
            inv_rho: 1.0 / rho,
        }
    }

    /// The profile and its slope d/ds at cell coordinate `s` ∈ [0, 1]. At a
    /// kink (the triangular crest and groove, the ends of a rectangular
    /// flank) the slope is the mean of its two one-sided values, as a central
    /// difference gives.
    #[inline(always)]
    fn at(&self, table: &[[f64; 2]], s: f64) -> (f64, f64) {
        match self.profile {
            RibProfile::Sinusoidal => sinusoid(table, s),
            RibProfile::Triangular => {
                let v = 2.0 * s - 1.0;
                let slope = if v == 0.0 || s <= 0.0 || s >= 1.0 {
                    0.0
                } else {
                    -2.0 * v.signum()
                };
                (1.0 - v.abs(), slope)
            }
            RibProfile::Rectangular => {
                let u = (s - 0.5).abs();
                if self.rho <= 0.0 {
                    return (if u <= self.half_crest { 1.0 } else { 0.0 }, 0.0);
                }
                if u <= self.u0 {
                    (1.0, 0.0)
                } else if u >= self.u1 {
                    (0.0, 0.0)
                } else {
                    // the raised-cosine flank (1 + cos πv)/2, v ∈ [0, 1]: one
                    // minus the sinusoid at v/2
                    let (p, dp) = sinusoid(table, 0.5 * (u - self.u0) * self.inv_rho);
                    let du_ds = if s > 0.5 { 1.0 } else { -1.0 };
                    (1.0 - p, -0.5 * self.inv_rho * dp * du_ds)
                }
            }
        }
    }
}

/// The ribbed surface ready to evaluate at every step: the spec's constants
/// folded (no division per evaluation) and the sinusoid tabulated.
#[derive(Debug, Clone)]
pub struct RibSurface {
    table: &'static [[f64; 2]],
    /// Lamellae along x: on when C > 0 and D > 0.
    lamellae: bool,
    depth: f64,
    /// C / L (1/mm) and L/2 (mm): the cell coordinate is (x + L/2)·C/L.
    per_x: f64,
    half_l: f64,
    lamella: Section,
    /// Pleats across y: on when A > 0 and H > 0.
    pleats: bool,
    height: f64,
    /// A / W (1/mm), W/A and W/2 (mm).
    per_y: f64,
    cell_y: f64,
    half_w: f64,
    /// The pleat's width (mm), half of it and its inverse.
    half_pw: f64,
    inv_pw: f64,
    pleat: Section,
}

impl RibSurface {
    pub fn new(spec: &RibSpec) -> RibSurface {
        let [l, w] = spec.tape_mm;
        let (c, a) = (spec.transverse_frequency, spec.longitudinal_frequency);
        let cell_y = w / a;
        let pw = spec.pleat_width_mm.min(cell_y);
        RibSurface {
            table: sinusoid_table(),
            lamellae: c > 0.0 && spec.strip_depth_mm > 0.0,
            depth: spec.strip_depth_mm,
            per_x: c / l,
            half_l: 0.5 * l,
            lamella: Section::new(spec, l / c),
            pleats: a > 0.0 && spec.rib_height_mm > 0.0,
            height: spec.rib_height_mm,
            per_y: a / w,
            cell_y,
            half_w: 0.5 * w,
            half_pw: 0.5 * pw,
            inv_pw: 1.0 / pw,
            pleat: Section::new(spec, pw),
        }
    }

    /// Height above the groove bottom at (`x_mm`, `y_mm`) (see [`height_mm`]).
    #[inline]
    pub fn height_mm(&self, x_mm: f64, y_mm: f64) -> f64 {
        self.height_slope_mm(x_mm, y_mm).0
    }

    /// Height above the groove bottom and the slopes ∂h/∂x, ∂h/∂y at
    /// (`x_mm`, `y_mm`), tape centred on the origin (see [`height_slope_mm`]).
    #[inline(always)]
    pub fn height_slope_mm(&self, x_mm: f64, y_mm: f64) -> (f64, f64, f64) {
        let (mut h, mut hx, mut hy) = (0.0, 0.0, 0.0);
        if self.lamellae {
            let t = (x_mm + self.half_l) * self.per_x;
            let (p, dp) = self.lamella.at(self.table, t - floor(t));
            h += self.depth * p;
            hx = self.depth * self.per_x * dp;
        }
        if self.pleats {
            let t = (y_mm + self.half_w) * self.per_y;
            let u = (t - floor(t) - 0.5) * self.cell_y;
            if u.abs() < self.half_pw {
                let (p, dp) = self.pleat.at(self.table, 0.5 + u * self.inv_pw);
                h += self.height * p;
                hy = self.height * self.inv_pw * dp;
            }
        }
        (h, hx, hy)
    }
}

/// Height of the tape surface (as [`height_mm`]) and its slopes ∂h/∂x, ∂h/∂y
/// in one evaluation: what the contact search needs at every step, without
/// the four extra height evaluations of a central difference. A caller that
/// evaluates many points builds one [`RibSurface`] and asks it.
pub fn height_slope_mm(spec: &RibSpec, x_mm: f64, y_mm: f64) -> (f64, f64, f64) {
    RibSurface::new(spec).height_slope_mm(x_mm, y_mm)
}

/// `t.floor()` without libm: baseline x86-64 has no rounding instruction, so
/// `f64::floor` is a call, a few percent of a `rib_drop` run. Exact (the same
/// value as `floor`) for |t| < 2⁵², which a point on the tape always is.
#[inline(always)]
fn floor(t: f64) -> f64 {
    if t.abs() >= 4.5e15 || t.is_nan() {
        return t.floor();
    }
    let i = t as i64 as f64;
    if i > t {
        i - 1.0
    } else {
        // −0.0 stays −0.0
        i.copysign(t)
    }
}

/// Unit normal of the analytic surface (upwards), from its analytic slopes.
pub fn normal(spec: &RibSpec, x_mm: f64, y_mm: f64) -> Vec3 {
    let (_, hx, hy) = height_slope_mm(spec, x_mm, y_mm);
    Vec3::new(-hx, -hy, 1.0).normalized()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inline_floor_is_f64_floor() {
        for t in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999,
            -2.999_999,
            1e15,
            -1e15,
            7e15,
            -7e15,
            f64::INFINITY,
        ] {
            assert_eq!(floor(t).to_bits(), t.floor().to_bits(), "{t}");
        }
        assert!(floor(f64::NAN).is_nan());
    }

    /// The profiles from their trigonometric definitions (what the table
    /// replaces), at cell coordinate `s` in a cell `cell_mm` long.
    fn trigonometric_profile(spec: &RibSpec, s: f64, cell_mm: f64) -> (f64, f64) {
        use std::f64::consts::{PI, TAU};
        match spec.profile {
            RibProfile::Sinusoidal => {
                let (sn, cs) = (TAU * s).sin_cos();
                (0.5 - 0.5 * cs, PI * sn)
            }
            RibProfile::Triangular => Section::new(spec, cell_mm).at(sinusoid_table(), s),
            RibProfile::Rectangular => {
                let c = 0.5 * spec.crest_fraction;
                let rho = (spec.rounding_mm / cell_mm)
                    .min(spec.crest_fraction)
                    .min(1.0 - spec.crest_fraction);
                let u = (s - 0.5).abs();
                let (u0, u1) = (c - 0.5 * rho, c + 0.5 * rho);
                if rho <= 0.0 {
                    (if u <= c { 1.0 } else { 0.0 }, 0.0)
                } else if u <= u0 {
                    (1.0, 0.0)
                } else if u >= u1 {
                    (0.0, 0.0)
                } else {
                    let (sn, cs) = (PI * (u - u0) / rho).sin_cos();
                    let du_ds = if s > 0.5 { 1.0 } else { -1.0 };
                    (0.5 + 0.5 * cs, -0.5 * PI / rho * sn * du_ds)
                }
            }
        }
    }

    #[test]
    fn the_tabulated_sinusoid_is_the_trigonometric_one() {
        let table = sinusoid_table();
        let (mut dv, mut ds): (f64, f64) = (0.0, 0.0);
        let n = 1_000_003;
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let (p, dp) = sinusoid(table, s);
            let (sn, cs) = (std::f64::consts::TAU * s).sin_cos();
            dv = dv.max((p - (0.5 - 0.5 * cs)).abs());
            ds = ds.max((dp - std::f64::consts::PI * sn).abs());
        }
        assert!(dv < 2e-12, "value off by {dv:e}");
        assert!(ds < 1e-8, "slope off by {ds:e}");
        // the rectangular profile's raised-cosine flanks come from the same table
        for (cell, rounding) in [(50.0, 2.0), (3.5, 2.0), (33.3, 9.0), (50.0, 0.0)] {
            let spec = RibSpec {
                profile: RibProfile::Rectangular,
                rounding_mm: rounding,
                ..RibSpec::default()
            };
            let sec = Section::new(&spec, cell);
            for k in 0..=100_000 {
                let s = k as f64 / 100_000.0;
                let (p, dp) = sec.at(table, s);
                let (q, dq) = trigonometric_profile(&spec, s, cell);
                assert!(
                    (p - q).abs() < 2e-12,
                    "cell {cell}: value at {s}: {p} vs {q}"
                );
                let rho = sec.rho.max(1e-300);
                assert!(
                    (dp - dq).abs() < 1e-8 / rho,
                    "cell {cell}: slope at {s}: {dp} vs {dq}"
                );
            }
        }
    }

    #[test]
    fn profiles_are_zero_at_cell_ends_and_one_in_the_middle() {
        for p in [
            RibProfile::Sinusoidal,
            RibProfile::Triangular,
            RibProfile::Rectangular,
        ] {
            let s = RibSpec {
                profile: p,
                ..RibSpec::default()
            };
            let at = |u: f64| RibSurface::new(&s).lamella.at(sinusoid_table(), u).0;
            assert!(at(0.0).abs() < 1e-12, "{p:?}");
            assert!((at(0.5) - 1.0).abs() < 1e-12, "{p:?}");
            assert!(at(1.0).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn lamellae_and_pleats_where_expected() {
        let s = RibSpec {
            longitudinal_frequency: 1.0,
            strip_depth_mm: 10.0,
            transverse_frequency: 2.0,
            ..RibSpec::default()
        };
        // C = 2 lamellae: crests at x = −50 and +50, grooves at −100, 0, 100 (y off the pleat)
        assert!((height_mm(&s, -50.0, 50.0) - 10.0).abs() < 1e-12);
        assert!((height_mm(&s, 50.0, 50.0) - 10.0).abs() < 1e-12);
        assert!(height_mm(&s, 0.0, 50.0).abs() < 1e-12);
        assert!(height_mm(&s, -100.0, 50.0).abs() < 1e-12);
        // the central pleat (A = 1) at y = 0 adds 1.2 mm, 3.5 mm wide
        assert!((height_mm(&s, 0.0, 0.0) - 1.2).abs() < 1e-12);
        assert!(height_mm(&s, 0.0, 1.76).abs() < 1e-12);
        assert!((s.max_height_mm() - 11.2).abs() < 1e-12);
    }

    #[test]
    fn spec_json_defaults_and_unknown_fields() {
        let s: RibSpec =
            serde_json::from_str(r#"{"strip_depth_mm": 18, "profile": "triangular"}"#).unwrap();
        assert_eq!(s.strip_depth_mm, 18.0);
        assert_eq!(s.profile, RibProfile::Triangular);
        assert_eq!(s.tape_mm, [200.0, 200.0]);
        assert!(serde_json::from_str::<RibSpec>(r#"{"strip_depht_mm": 18}"#).is_err());
    }

    #[test]
    fn validation_names_the_field() {
        let s = RibSpec {
            resolution_mm: 0.0,
            ..RibSpec::default()
        };
        match ribbed_tape(&s) {
            Err(RibError::Invalid { field, .. }) => assert_eq!(field, "resolution_mm"),
            other => panic!("{other:?}"),
        }
        let s = RibSpec {
            resolution_mm: 0.05,
            ..RibSpec::default()
        };
        assert!(matches!(ribbed_tape(&s), Err(RibError::TooFine { .. })));
    }

    #[test]
    fn analytic_slopes_match_central_differences() {
        let e = 1e-5;
        for p in [
            RibProfile::Sinusoidal,
            RibProfile::Triangular,
            RibProfile::Rectangular,
        ] {
            for (a, c) in [(1.0, 2.0), (2.0, 4.0), (3.0, 6.0), (1.7, 3.3)] {
                let s = RibSpec {
                    profile: p,
                    longitudinal_frequency: a,
                    transverse_frequency: c,
                    ..RibSpec::default()
                };
                let mut checked = 0;
                for i in 0..4000 {
                    // a deterministic scatter over the tape and a little beyond
                    let x = -110.0 + 220.0 * ((i as f64 * 0.618_033_988_7) % 1.0);
                    let y = -110.0 + 220.0 * ((i as f64 * 0.414_213_562_3) % 1.0);
                    let (_, hx, hy) = height_slope_mm(&s, x, y);
                    // skip points with a kink inside the stencil (one-sided slopes differ)
                    let (_, ax, ay) = height_slope_mm(&s, x - 2.0 * e, y - 2.0 * e);
                    let (_, bx, by) = height_slope_mm(&s, x + 2.0 * e, y + 2.0 * e);
                    if (ax - bx).abs() > 1e-3 || (ay - by).abs() > 1e-3 {
                        continue;
                    }
                    let fx = (height_mm(&s, x + e, y) - height_mm(&s, x - e, y)) / (2.0 * e);
                    let fy = (height_mm(&s, x, y + e) - height_mm(&s, x, y - e)) / (2.0 * e);
                    let close = |g: f64, f: f64| (f - g).abs() < 1e-5 * (1.0 + g.abs());
                    assert!(close(hx, fx), "{p:?} ∂h/∂x at ({x}, {y}): {hx} vs {fx}");
                    assert!(close(hy, fy), "{p:?} ∂h/∂y at ({x}, {y}): {hy} vs {fy}");
                    checked += 1;
                }
                assert!(checked > 3500, "{p:?}: only {checked} smooth points");
            }
        }
    }

    #[test]
    fn mesh_vertices_lie_on_the_height_field() {
        let s = RibSpec {
            tape_mm: [40.0, 30.0],
            resolution_mm: 1.0,
            ..RibSpec::default()
        };
        let m = ribbed_tape(&s).unwrap();
        assert_eq!(m.triangles().len(), 2 * 40 * 30);
        for v in m.vertices() {
            let h = height_mm(&s, v.x * 1e3, v.y * 1e3) * 1e-3;
            assert!((v.z - h).abs() < 1e-15);
        }
    }
}
