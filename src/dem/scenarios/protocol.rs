//! The settle → turn → hold protocol shared by the drip and rib tests: paste is
//! placed above a substrate, settles under gravity, the substrate (with all its
//! walls) is turned by the rotating vice and held. Particles that fall clear of
//! the substrate are counted as dropped (with the time) and removed. When nothing
//! moves and nothing has detached for a window after the turn, the hold stops
//! early (a rate-independent contact model cannot change any more) unless the
//! whole hold is asked for or a contact family in use is rate-dependent (a
//! creeping paste changes exactly while it looks at rest); the simulated time
//! saved and the reason are reported (`manifest.early_stop`).

use super::super::vec3::Vec3;
use super::super::walls::{Rotation, Wall, WallShape};
use super::super::world::{Flow, RunControl, RunOutcome, Simulation};
use super::Series;
use serde::{Deserialize, Serialize};

/// Hold and early-stop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

/// Pressing the settled paste before the turn (the paper presses the paste onto
/// the tape): a non-stick plate the size of the substrate comes down at
/// `speed_m_s` to `to_mm` above the substrate's base (the plate's surface, the
/// tape's groove bottom), holds `hold_s`, and is lifted clear at `lift_speed_m_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Press {
    pub to_mm: f64,
    pub speed_m_s: f64,
    pub hold_s: f64,
    pub lift_speed_m_s: f64,
}

impl Default for Press {
    fn default() -> Self {
        Press {
            to_mm: 3.0,
            speed_m_s: 0.02,
            hold_s: 0.05,
            lift_speed_m_s: 0.5,
        }
    }
}

/// The press plate's material: `like` (the substrate) with adhesion off, as a
/// release film would be, so lifting it pulls no paste off.
pub const PRESS_PLATE: &str = "press_plate";

impl Press {
    pub fn validate(&self) -> Result<(), super::ScenarioError> {
        super::positive("press.to_mm", self.to_mm)?;
        super::positive("press.speed_m_s", self.speed_m_s)?;
        super::positive("press.lift_speed_m_s", self.lift_speed_m_s)?;
        if !(self.hold_s.is_finite() && self.hold_s >= 0.0) {
            return Err(super::ScenarioError::field(
                "press.hold_s",
                "must be a finite number >= 0",
            ));
        }
        Ok(())
    }

    /// Sets the press up over a substrate of half extents `half` (m): the
    /// non-stick material goes into `set`, the plate (facing down, its centre at
    /// height `z0`) onto `walls`; it is lifted clear of the paste's sweep
    /// during the turn afterwards.
    pub fn plan(
        &self,
        set: &mut crate::dem::materials::MaterialSet,
        substrate: &str,
        walls: &mut Vec<Wall>,
        z0: f64,
        half: [f64; 2],
        r_max: f64,
    ) -> Result<PressPlan, super::ScenarioError> {
        Press::add_material(set, crate::dem::materials::PASTE, substrate)?;
        walls.push(Wall::fixed(
            WallShape::Rectangle {
                center: [0.0, 0.0, z0],
                normal: [0.0, 0.0, -1.0],
                u_axis: [1.0, 0.0, 0.0],
                half_extents: half,
            },
            PRESS_PLATE,
        ));
        Ok(PressPlan {
            wall: walls.len() - 1,
            z0,
            to_z: self.to_mm * 1e-3,
            lift_z: z0 + 2.0 * half[0].max(half[1]) + 10.0 * r_max,
            press: self.clone(),
        })
    }

    /// The press's phases for [`super::limits::PlannedWork`]: the plate from
    /// `z0` down to `to_mm`, the hold and the lift (as [`Press::plan`] sets them).
    pub fn phases(&self, z0: f64, half: [f64; 2], r_max: f64) -> Vec<super::limits::Phase> {
        use super::limits::Phase;
        let to_z = self.to_mm * 1e-3;
        let lift_z = z0 + 2.0 * half[0].max(half[1]) + 10.0 * r_max;
        vec![
            Phase::new("press.speed_m_s", (z0 - to_z).max(0.0) / self.speed_m_s),
            Phase::new("press.hold_s", self.hold_s),
            Phase::new(
                "press.lift_speed_m_s",
                (lift_z - to_z).max(0.0) / self.lift_speed_m_s,
            ),
        ]
    }

    /// Adds the non-stick press-plate material (a copy of `like`) to `set`.
    pub fn add_material(
        set: &mut crate::dem::materials::MaterialSet,
        paste: &str,
        like: &str,
    ) -> Result<(), super::ScenarioError> {
        if set.material(PRESS_PLATE).is_ok() {
            return Ok(());
        }
        let mut m = set
            .material(like)
            .map_err(|e| super::ScenarioError::field("press", e))?
            .clone();
        m.name = PRESS_PLATE.into();
        let mut pair = set
            .interaction(paste, like)
            .map_err(|e| super::ScenarioError::field("press", e))?
            .clone();
        pair.materials = [paste.into(), PRESS_PLATE.into()];
        pair.jkr_surface_energy_j_m2 = 0.0;
        set.materials.push(m);
        set.interactions.push(pair);
        Ok(())
    }
}

/// The press of a scenario: wall `wall` (a plate facing down whose centre
/// starts at height `z0`) comes down to `to_z`, holds and lifts to `lift_z`.
#[derive(Debug, Clone)]
pub struct PressPlan {
    pub wall: usize,
    pub z0: f64,
    pub to_z: f64,
    pub lift_z: f64,
    pub press: Press,
}

/// Runs a [`PressPlan`]; returns how it ended and the largest force the paste
/// put on the plate (N).
pub fn press(
    sim: &mut Simulation,
    plan: &PressPlan,
    control: &mut RunControl,
) -> (RunOutcome, f64) {
    let (w, z0, to_z, p) = (plan.wall, plan.z0, plan.to_z, &plan.press);
    let dt = sim.config.dt;
    let z_of = |s: &Simulation| s.state.walls[w].pose().to_world(Vec3::new(0.0, 0.0, z0)).z;
    let mut peak = 0.0f64;
    sim.set_phase("press");
    let mut phase = |sim: &mut Simulation, v: f64, steps: u64, control: &mut RunControl| {
        sim.state.walls[w].set_velocity(Vec3::new(0.0, 0.0, v));
        let r = sim.run(steps, 10, control, |s| {
            peak = peak.max(s.wall_reaction(w).z);
            Flow::Continue
        });
        sim.state.walls[w].set_velocity(Vec3::ZERO);
        r
    };
    let down = ((z_of(sim) - to_z).max(0.0) / p.speed_m_s / dt).ceil() as u64;
    let mut r = phase(sim, -p.speed_m_s, down, control);
    if r != RunOutcome::Cancelled {
        r = phase(sim, 0.0, (p.hold_s / dt).ceil() as u64, control);
    }
    if r != RunOutcome::Cancelled {
        let up = ((plan.lift_z - z_of(sim)).max(0.0) / p.lift_speed_m_s / dt).ceil() as u64;
        r = phase(sim, p.lift_speed_m_s, up, control);
    }
    (r, peak)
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
    /// When the turn began (after the settle and the press): t = 0 of a
    /// recording's residual-mass channel.
    pub turn_start_s: f64,
    pub early_stopped: bool,
    pub simulated_s: f64,
    pub planned_s: f64,
    /// Largest force on the press plate (N), 0 without a press.
    pub press_force_n: f64,
    /// Whether the hold could stop once at rest, and why (for the manifest).
    pub early_stop: String,
}

/// How often a settle samples the particles' speeds (s of simulated time).
pub const SETTLE_SAMPLE_S: f64 = 0.002;

/// When a settling bed counts as at rest: no particle faster than
/// `speed_m_s` for `window_s`, sampled every `sample_s`, not before `min_s`
/// of settling, and within at most `max_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtRest {
    /// The longest settle (s).
    pub max_s: f64,
    /// At rest below this speed (m/s) ...
    pub speed_m_s: f64,
    /// ... for this long (s).
    pub window_s: f64,
    /// Never at rest before this much settling (s; 0 = from the start).
    pub min_s: f64,
    /// How often the speeds are sampled (s).
    pub sample_s: f64,
    /// A settle shorter than twice its window stops after half of it at rest
    /// (the turn tests: a short settle is still a settle).
    pub window_at_most_half: bool,
}

/// The one "settle until at rest" of the engine: runs `sim` up to
/// `rest.max_s`, calling `on_sample` at each sample, and stops once the bed
/// is at rest by `rest`'s criterion.
pub fn settle_at_rest(
    sim: &mut Simulation,
    rest: &AtRest,
    control: &mut RunControl,
    mut on_sample: impl FnMut(&Simulation) + Send,
) -> RunOutcome {
    let dt = sim.config.dt;
    let every = ((rest.sample_s / dt).round() as u64).max(1);
    let settle_steps = (rest.max_s / dt).ceil() as u64;
    let window_steps = ((rest.window_s / dt).ceil() as u64).max(1);
    let window_steps = if rest.window_at_most_half {
        window_steps.min(settle_steps / 2 + 1)
    } else {
        window_steps
    };
    let t0 = sim.state.time;
    let mut rest_steps = 0u64;
    sim.set_phase("settle");
    sim.run(settle_steps, every, control, |s| {
        on_sample(s);
        if max_speed(s) < rest.speed_m_s {
            rest_steps += every;
        } else {
            rest_steps = 0;
        }
        let long_enough = rest.min_s <= 0.0 || s.state.time - t0 > rest.min_s;
        if long_enough && rest_steps >= window_steps {
            Flow::Stop
        } else {
            Flow::Continue
        }
    })
}

/// Settles the paste of a turn test (up to `settle_s`, ending early once the
/// bed is at rest: no particle faster than `steady.speed_m_s` for
/// `steady.window_s`, or for half the settle when that is shorter).
pub fn settle(
    sim: &mut Simulation,
    settle_s: f64,
    turn_and_hold_s: f64,
    steady: SteadyStop,
    control: &mut RunControl,
) -> RunOutcome {
    control.plan_end_s = sim.state.time + settle_s + turn_and_hold_s;
    let rest = AtRest {
        max_s: settle_s,
        speed_m_s: steady.speed_m_s,
        window_s: steady.window_s,
        min_s: 0.0,
        sample_s: SETTLE_SAMPLE_S,
        window_at_most_half: true,
    };
    settle_at_rest(sim, &rest, control, |_| {})
}

/// After the [`settle`] (whose outcome is `settled`): the press if any, then
/// installs the `turns` (wall index, rotation with `start_s` counted from the
/// end of the press) and holds for `turn_and_hold_s` (simulated seconds).
/// From the end of the turn the slow relaxations run `creep_speedup` times
/// faster ([`Simulation::set_creep_speedup`]) and the residual-mass series and
/// drop times are given in their time: `turn_end + creep_speedup·(t −
/// turn_end)`. `below_z(sim)` is the height under which a particle counts as
/// dropped.
#[allow(clippy::too_many_arguments)]
pub fn turn_hold(
    sim: &mut Simulation,
    settled: RunOutcome,
    press_plan: Option<&PressPlan>,
    turns: &[(usize, Rotation)],
    turn_and_hold_s: f64,
    creep_speedup: f64,
    steady: SteadyStop,
    control: &mut RunControl,
    below_z: &dyn Fn(&Simulation) -> f64,
) -> Outcome {
    let dt = sim.config.dt;
    let mut out = Outcome::default();
    let every = ((0.002 / dt).round() as u64).max(1);
    let total_mass: f64 = sim.state.particles.mass.iter().sum();
    out.settle_end_s = sim.state.time;
    if settled == RunOutcome::Cancelled {
        out.run = Some(settled);
        return out;
    }
    if control.plan_end_s < sim.state.time {
        // continued from a saved bed: the settle's plan is not known here
        control.plan_end_s = sim.state.time + turn_and_hold_s;
    }
    if let Some(plan) = press_plan {
        let (r, f) = press(sim, plan, control);
        out.press_force_n = f;
        if r == RunOutcome::Cancelled {
            out.run = Some(r);
            return out;
        }
    }
    // the early stop assumes that a bed at rest stays at rest: true only when
    // every contact family in use is rate-independent
    let slow = sim.rate_dependent_families();
    let may_stop = !steady.full_hold && slow.is_empty();
    out.early_stop = if steady.full_hold {
        "off: the whole hold was asked for (steady.full_hold)".into()
    } else if !slow.is_empty() {
        format!(
            "off: {} changes at rest (rate-dependent), so the whole hold was run",
            slow.join(", ")
        )
    } else {
        format!(
            "on: every contact family in use is rate-independent, so the hold stops once nothing moved faster than {} m/s and nothing detached for {} s",
            steady.speed_m_s, steady.window_s
        )
    };
    // the vice starts turning now
    let t0 = sim.state.time;
    out.turn_start_s = t0;
    for (w, rot) in turns {
        let mut rot = rot.clone();
        rot.start_s += t0;
        sim.state.walls[*w].rotation = Some(rot);
        sim.state.walls[*w].set_time(t0);
    }
    let turn_end = sim
        .state
        .walls
        .iter()
        .filter_map(|w| w.rotation.as_ref().map(|r| r.start_s + r.duration_s))
        .fold(t0, f64::max);
    let end = t0 + turn_and_hold_s;
    out.planned_s = end;
    control.plan_end_s = end;
    let steps = ((end - sim.state.time) / dt).ceil().max(0.0) as u64;
    let mut dropped = 0.0;
    let mut count = 0usize;
    let mut quiet_since = f64::NAN;
    let mut drops: Vec<f64> = Vec::new();
    let mut series = Series::default();
    series.push(sim.state.time, total_mass);
    // the run loop hands out `&Simulation`; removal needs `&mut`, so the hold
    // runs in chunks of `every` steps
    let mut left = steps;
    let mut result = RunOutcome::Completed;
    // with a creep speedup, a chunk ends where the turn does, and the speedup
    // starts there; times after it are shown in the creep's time
    let rescaled = creep_speedup != 1.0;
    let mut sped_from = f64::INFINITY;
    let shown = |t: f64, from: f64| {
        if t > from {
            from + creep_speedup * (t - from)
        } else {
            t
        }
    };
    while left > 0 {
        let mut k = left.min(every);
        if rescaled && sped_from.is_infinite() {
            let to_turn_end = ((turn_end - sim.state.time) / dt).round();
            if to_turn_end <= 0.0 {
                sped_from = sim.state.time;
                sim.set_creep_speedup(creep_speedup);
            } else {
                k = k.min(to_turn_end as u64);
            }
        }
        sim.set_phase(if sim.state.time < turn_end {
            "turn"
        } else {
            "hold"
        });
        let r = sim.run(k, u64::MAX, control, |_| Flow::Continue);
        left -= k;
        let zmin = below_z(sim);
        let gone = sim.remove_particles(|p, i| p.pos[i].z < zmin || !p.pos[i].is_finite());
        for (_, m) in &gone {
            dropped += m;
            count += 1;
            drops.push(shown(sim.state.time, sped_from));
        }
        series.push(shown(sim.state.time, sped_from), total_mass - dropped);
        if r == RunOutcome::Cancelled {
            result = r;
            break;
        }
        // steady state after the turn: nothing moving, nothing detached
        if sim.state.time > turn_end && may_stop {
            let quiet = gone.is_empty() && max_speed(sim) < steady.speed_m_s;
            if !quiet {
                quiet_since = f64::NAN;
            } else if quiet_since.is_nan() {
                quiet_since = sim.state.time;
            } else if sim.state.time - quiet_since >= steady.window_s {
                out.early_stopped = true;
                result = RunOutcome::Stopped;
                break;
            }
        }
    }
    sim.set_creep_speedup(1.0);
    out.run = Some(result);
    out.dropped_mass_kg = dropped;
    out.dropped_count = count;
    out.residual_mass = series;
    out.drop_times_s = drops;
    out.simulated_s = sim.state.time;
    out
}

/// Largest particle speed.
pub fn max_speed(s: &Simulation) -> f64 {
    s.state
        .particles
        .vel
        .iter()
        .map(|v| v.norm2())
        .fold(0.0, f64::max)
        .sqrt()
}

/// Lowest world z of a set of body-frame points of wall `w`.
pub fn lowest_z(s: &Simulation, w: usize, body_points: &[Vec3]) -> f64 {
    let pose = s.state.walls[w].pose();
    body_points
        .iter()
        .map(|&p| pose.to_world(p).z)
        .fold(f64::INFINITY, f64::min)
}
