//! The settle → turn → hold protocol shared by the drip and rib tests: paste is
//! placed above a substrate, settles under gravity, the substrate (with all its
//! walls) is turned by the rotating vice and held. Particles that fall clear of
//! the substrate are counted as dropped (with the time) and removed. When nothing
//! moves and nothing has detached for a window after the turn, the hold stops
//! early (a rate-independent contact model cannot change any more) unless the
//! whole hold is asked for; the simulated time saved is reported.

use super::super::vec3::Vec3;
use super::super::walls::Rotation;
use super::super::world::{Flow, RunControl, RunOutcome, Simulation};
use super::Series;
use serde::{Deserialize, Serialize};

/// Hold and early-stop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SteadyStop {
    /// Run the whole hold even when the bed is at rest.
    pub full_hold: bool,
    /// The bed is at rest when no particle moves faster than this (m/s) ...
    pub speed_m_s: f64,
    /// ... and nothing detached, for this long (s).
    pub window_s: f64,
}

impl Default for SteadyStop {
    fn default() -> Self {
        SteadyStop {
            full_hold: false,
            speed_m_s: 5e-3,
            window_s: 0.25,
        }
    }
}

/// What the protocol measured.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    pub run: Option<RunOutcome>,
    pub dropped_mass_kg: f64,
    pub dropped_count: usize,
    pub residual_mass: Series,
    pub drop_times_s: Vec<f64>,
    pub settle_end_s: f64,
    pub early_stopped: bool,
    pub simulated_s: f64,
    pub planned_s: f64,
}

/// Runs the settle (up to `settle_s`, ending early once the bed is at rest),
/// then installs the `turns` (wall index, rotation with `start_s` counted from
/// the end of the settle) and holds for `turn_and_hold_s`. `below_z(sim)` is
/// the height under which a particle counts as dropped.
pub fn settle_turn_hold(
    sim: &mut Simulation,
    settle_s: f64,
    turns: &[(usize, Rotation)],
    turn_and_hold_s: f64,
    steady: SteadyStop,
    control: &mut RunControl,
    below_z: &dyn Fn(&Simulation) -> f64,
) -> Outcome {
    let dt = sim.config.dt;
    let mut out = Outcome::default();
    let every = ((0.002 / dt).round() as u64).max(1);
    let total_mass: f64 = sim.particles.mass.iter().sum();
    // settle: stop once at rest for a window
    let window_steps = ((steady.window_s / dt).ceil() as u64).max(1);
    let mut rest_steps = 0u64;
    let settle_steps = (settle_s / dt).ceil() as u64;
    let r = sim.run(settle_steps, every, control, |s| {
        if max_speed(s) < steady.speed_m_s {
            rest_steps += every;
        } else {
            rest_steps = 0;
        }
        if rest_steps >= window_steps.min(settle_steps / 2 + 1) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    });
    out.settle_end_s = sim.time;
    if r == RunOutcome::Cancelled {
        out.run = Some(r);
        return out;
    }
    // the vice starts turning now
    let t0 = sim.time;
    for (w, rot) in turns {
        let mut rot = rot.clone();
        rot.start_s += t0;
        sim.walls[*w].rotation = Some(rot);
        sim.walls[*w].set_time(t0);
    }
    let turn_end = sim
        .walls
        .iter()
        .filter_map(|w| w.rotation.as_ref().map(|r| r.start_s + r.duration_s))
        .fold(t0, f64::max);
    let end = t0 + turn_and_hold_s;
    out.planned_s = end;
    let steps = ((end - sim.time) / dt).ceil().max(0.0) as u64;
    let mut dropped = 0.0;
    let mut count = 0usize;
    let mut quiet_since = f64::NAN;
    let mut drops: Vec<f64> = Vec::new();
    let mut series = Series::default();
    series.push(sim.time, total_mass);
    // the run loop hands out `&Simulation`; removal needs `&mut`, so the hold
    // runs in chunks of `every` steps
    let mut left = steps;
    let mut result = RunOutcome::Completed;
    while left > 0 {
        let k = left.min(every);
        let r = sim.run(k, u64::MAX, control, |_| Flow::Continue);
        left -= k;
        let zmin = below_z(sim);
        let gone = sim.remove_particles(|p, i| p.pos[i].z < zmin || !p.pos[i].is_finite());
        for (_, m) in &gone {
            dropped += m;
            count += 1;
            drops.push(sim.time);
        }
        series.push(sim.time, total_mass - dropped);
        if r == RunOutcome::Cancelled {
            result = r;
            break;
        }
        // steady state after the turn: nothing moving, nothing detached
        if sim.time > turn_end && !steady.full_hold {
            let quiet = gone.is_empty() && max_speed(sim) < steady.speed_m_s;
            if !quiet {
                quiet_since = f64::NAN;
            } else if quiet_since.is_nan() {
                quiet_since = sim.time;
            } else if sim.time - quiet_since >= steady.window_s {
                out.early_stopped = true;
                result = RunOutcome::Stopped;
                break;
            }
        }
    }
    out.run = Some(result);
    out.dropped_mass_kg = dropped;
    out.dropped_count = count;
    out.residual_mass = series;
    out.drop_times_s = drops;
    out.simulated_s = sim.time;
    out
}

/// Largest particle speed.
pub fn max_speed(s: &Simulation) -> f64 {
    s.particles
        .vel
        .iter()
        .map(|v| v.norm2())
        .fold(0.0, f64::max)
        .sqrt()
}

/// Lowest world z of a set of body-frame points of wall `w`.
pub fn lowest_z(s: &Simulation, w: usize, body_points: &[Vec3]) -> f64 {
    let pose = s.walls[w].pose();
    body_points
        .iter()
        .map(|&p| pose.to_world(p).z)
        .fold(f64::INFINITY, f64::min)
}
