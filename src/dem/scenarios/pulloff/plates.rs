//! `pulloff` with `geometry: "plates"` (Figure 4d): paste poured on the lower
//! plate (or a user's STL) settles, the upper plate presses it to a layer and
//! pulls it apart; the force on the upper plate gives the tensile strength.

use super::super::super::vec3::Vec3;
use super::super::super::walls::{Wall, WallShape};
use super::super::super::world::{Flow, RunControl, RunOutcome, Simulation};
use super::super::paste::Paste;
use super::super::protocol::{settle_at_rest, AtRest};
use super::super::surface::PlacedStl;
use super::super::{finish, ScenarioError, Series, SimResult};
use super::PulloffSpec;
use std::collections::BTreeMap;
use std::sync::Arc;

/// `plates`: how long the pressed layer relaxes before the pull (s).
pub(super) const PLATES_RELAX_S: f64 = 0.05;
/// `plates`: the pull ends once the upper plate has carried only its hanging
/// paste over this much of it (m), or after `pull_mm`.
pub(super) const PLATES_PARTED_M: f64 = 1e-3;
/// `plates`: the poured paste is settled once no particle moves faster than
/// this (m/s) ...
const PLATES_AT_REST_M_S: f64 = 5e-3;
/// ... for this long (s) ...
const PLATES_AT_REST_WINDOW_S: f64 = 0.02;
/// ... sampled this often (s).
const PLATES_SAMPLE_S: f64 = 0.001;

impl PulloffSpec {
    /// `plates`: the user's STL placed, when the lower plate is one.
    pub(super) fn stl(&self) -> Option<Result<Arc<PlacedStl>, ScenarioError>> {
        self.surface
            .placed(1e-3 * self.particle_radius_mm * (1.0 + self.radius_spread))
    }

    /// `plates`: the lower plate's half extents (m) and its highest point
    /// (m): the flat plate's, or the STL's footprint and crest.
    pub(super) fn plates_substrate(&self) -> Result<([f64; 2], f64), ScenarioError> {
        Ok(match self.stl().transpose()? {
            Some(p) => (p.half, p.top),
            None => ([0.5e-3 * self.plate_mm[0], 0.5e-3 * self.plate_mm[1]], 0.0),
        })
    }

    /// The plates test: paste poured on the lower plate settles, the upper plate
    /// comes down and presses it to `layer_mm`, the layer relaxes, then the upper
    /// plate is pulled up `pull_mm` at `speed_m_s`. The force the paste exerts on
    /// the upper plate gives `peak_force_n` (largest tension), `tensile_strength_pa`
    /// (over the plate area) and `work_of_separation_j`; where the paste ends up
    /// (`upper_mass_fraction`) tells adhesive from cohesive failure.
    pub(super) fn run_plates(&self, control: &mut RunControl) -> Result<SimResult, ScenarioError> {
        let pst = self.paste()?;
        let ([hx, hy], crest) = self.plates_substrate()?;
        let stl = self.stl().transpose()?;
        // poured over the middle 90 % of the plate, above its highest point
        let super::super::paste::PutDown {
            particles,
            top: col_top,
            mut pour,
        } = pst.column(
            [0.9 * hx, 0.9 * hy],
            crest + 0.05 * pst.radius,
            self.seed,
            &self.fill,
        )?;
        let Paste {
            set,
            radius: r,
            ts,
            particle_mass: m_p,
            count,
            r_max,
            ..
        } = pst;
        let plate = |z: f64, nz: f64| {
            Wall::fixed(
                WallShape::Rectangle {
                    center: [0.0, 0.0, z],
                    normal: [0.0, 0.0, nz],
                    u_axis: [1.0, 0.0, 0.0],
                    half_extents: [hx, hy],
                },
                &self.substrate,
            )
        };
        let top0 = col_top + 2.0 * r;
        let lower = match &stl {
            Some(p) => Wall::mesh(&p.mesh, &self.substrate),
            None => plate(0.0, 1.0),
        };
        let walls = [lower, plate(top0, -1.0)];
        let config = super::super::paste::settling_config(&ts, r, self.damping_integration);
        let dt = ts.dt_s;
        let upper_z = move |s: &Simulation| {
            s.state.walls[1]
                .pose()
                .to_world(Vec3::new(0.0, 0.0, top0))
                .z
        };
        // tension on the upper plate: the paste pulling it down
        let tension = |s: &Simulation| -s.wall_reaction(1).z;
        let fall_out = |s: &mut Simulation| {
            s.remove_particles(|p, i| p.pos[i].z < -5.0 * r || !p.pos[i].is_finite())
                .len()
        };

        // 1. settle under gravity (until at rest)
        let rest = AtRest {
            max_s: self.settle_s,
            speed_m_s: PLATES_AT_REST_M_S,
            window_s: PLATES_AT_REST_WINDOW_S,
            min_s: 0.0,
            sample_s: PLATES_SAMPLE_S,
            window_at_most_half: false,
        };
        let settle = |sim: &mut Simulation, control: &mut RunControl| {
            super::super::pour::pour_then_settle(pour.as_mut(), sim, control, |sim, control| {
                settle_at_rest(sim, &rest, control, |_| {})
            })
        };
        let settled_spec = PulloffSpec {
            paste_mass_g: Some(self.mass_g()),
            ..self.clone()
        };
        let (mut sim, mut outcome) = super::super::settled_bed(
            control,
            "pulloff",
            super::super::PLATES_BRANCH,
            &settled_spec,
            set,
            config,
            |set, config| Simulation::new(set, particles, &walls, config),
            settle,
        )?;
        super::super::pour::check_poured(pour.as_ref(), outcome)?;
        let settle_end = sim.state.time;
        // the paste's surface: the mean over cells of two diameters of the
        // highest top, so that one tall strand of a poured deposit does not
        // set the press (a numerical choice that decided the result when this
        // was the highest particle: a factory deposit was pressed at its tips)
        let top = super::super::paste::surface_height(&sim, [hx, hy], 4.0 * r);
        // by default 85 % of the paste's height over the substrate's highest point
        let layer = self
            .layer_mm
            .map(|l| l * 1e-3)
            .unwrap_or(crest + 0.85 * (top - crest));
        let mut lost = 0usize;
        // 2. press: the upper plate comes down to the layer height, first at
        // once to a diameter over the highest particle (nothing touches it
        // above that: a factory's plate starts over the factory, and pressing
        // from there took tens of millions of particle-steps of empty travel)
        if outcome != RunOutcome::Cancelled {
            let p = &sim.state.particles;
            let highest = (0..p.len())
                .map(|i| p.pos[i].z + p.radius[i])
                .fold(f64::NEG_INFINITY, f64::max);
            let drop = upper_z(&sim) - (highest + 2.0 * r_max).max(layer);
            if drop > 0.0 {
                sim.state.walls[1].shift(Vec3::new(0.0, 0.0, -drop));
            }
        }
        if outcome != RunOutcome::Cancelled {
            let v = self.press_speed_m_s;
            sim.state.walls[1].set_velocity(Vec3::new(0.0, 0.0, -v));
            let steps = ((upper_z(&sim) - layer) / v / dt).ceil().max(0.0) as u64;
            sim.set_phase("press");
            outcome = sim.run(steps, u64::MAX, control, |_| Flow::Continue);
            sim.state.walls[1].set_velocity(Vec3::ZERO);
            lost += fall_out(&mut sim);
        }
        let press_force = tension(&sim).min(0.0).abs();
        // 3. relax at the pressed gap
        if outcome != RunOutcome::Cancelled {
            let steps = (PLATES_RELAX_S / dt).ceil() as u64;
            sim.set_phase("relax");
            outcome = sim.run(steps, u64::MAX, control, |_| Flow::Continue);
        }
        let z_pressed = upper_z(&sim);
        // 4. pull
        let mut f_series = Series::default();
        let mut s_series = Series::default();
        let mut peak = 0.0f64;
        let mut disp_at_peak = 0.0;
        let mut work = 0.0;
        let v = self.speed_m_s;
        // heights before the pull, by particle id (slots are reordered)
        let ids = sim
            .state
            .particles
            .id
            .iter()
            .map(|&k| k as usize + 1)
            .max()
            .unwrap_or(0);
        let mut z_before = vec![f64::NAN; ids];
        for (k, p) in sim.state.particles.id.iter().zip(&sim.state.particles.pos) {
            z_before[*k as usize] = p.z;
        }
        // the paste that went up with the upper plate (more than half the pull)
        let upper_count = |s: &Simulation| {
            let lift = upper_z(s) - z_pressed;
            s.state
                .particles
                .id
                .iter()
                .zip(&s.state.particles.pos)
                .filter(|(k, p)| p.z - z_before[**k as usize] > 0.5 * lift)
                .count()
        };
        // apart: the upper plate carries only the paste hanging from it
        let parted = |tension: f64, upper: usize, peak: f64| {
            let hanging = upper as f64 * m_p * 9.81;
            (tension - hanging).abs() <= 0.1 * hanging + 1e-3 * peak.max(1e-12)
        };
        if outcome != RunOutcome::Cancelled {
            sim.state.walls[1].set_velocity(Vec3::new(0.0, 0.0, v));
            let steps = (self.pull_mm * 1e-3 / v / dt).ceil() as u64;
            let keep = (steps / self.series_points as u64).max(1);
            // whether the plates have parted, looked at every 0.02 mm of pull;
            // the pull ends once they have stayed apart for PLATES_PARTED_M
            let check = ((0.02e-3 / v / dt).ceil() as u64).max(1);
            let apart_for = (PLATES_PARTED_M / v / dt).ceil() as u64;
            let mut apart_since: Option<u64> = None;
            let mut k = 0u64;
            sim.set_phase("pull");
            outcome = sim.run(steps, 1, control, |s| {
                k += 1;
                let f = tension(s);
                let d = upper_z(s) - z_pressed;
                work += f.max(0.0) * v * dt;
                if f > peak {
                    peak = f;
                    disp_at_peak = d;
                }
                if k.is_multiple_of(keep) {
                    f_series.push(s.state.time, f);
                    s_series.push(s.state.time, d);
                }
                if k.is_multiple_of(check) {
                    if !parted(f, upper_count(s), peak) {
                        apart_since = None;
                    } else if k - *apart_since.get_or_insert(k) >= apart_for {
                        return Flow::Stop;
                    }
                }
                Flow::Continue
            });
            sim.state.walls[1].set_velocity(Vec3::ZERO);
        }
        lost += fall_out(&mut sim);
        let upper = upper_count(&sim);
        let final_tension = tension(&sim);
        let hanging = upper as f64 * m_p * 9.81;
        let separated = parted(final_tension, upper, peak);
        let area = 4.0 * hx * hy;
        let mut scalars = BTreeMap::new();
        scalars.insert("peak_force_n".into(), peak);
        scalars.insert("tensile_strength_pa".into(), peak / area);
        scalars.insert("work_of_separation_j".into(), work);
        scalars.insert("displacement_at_peak_m".into(), disp_at_peak);
        scalars.insert("layer_m".into(), z_pressed);
        scalars.insert("press_force_n".into(), press_force);
        scalars.insert("final_force_n".into(), final_tension);
        scalars.insert("hanging_weight_n".into(), hanging);
        scalars.insert("separated".into(), if separated { 1.0 } else { 0.0 });
        scalars.insert("particles".into(), count as f64);
        scalars.insert("lost_particles".into(), lost as f64);
        let left = sim.state.particles.len().max(1) as f64;
        scalars.insert("upper_mass_fraction".into(), upper as f64 / left);
        scalars.insert("paste_mass_g".into(), m_p * count as f64 * 1e3);
        scalars.insert("settle_end_s".into(), settle_end);
        let mut series = BTreeMap::new();
        series.insert("force_n".into(), f_series);
        series.insert("separation_m".into(), s_series);
        let spec = PulloffSpec {
            paste_mass_g: Some(self.mass_g()),
            layer_mm: Some(z_pressed * 1e3),
            ..self.clone()
        };
        Ok(finish(
            control, "pulloff", &spec, self.seed, &ts, &sim, outcome, scalars, series,
        ))
    }
}
