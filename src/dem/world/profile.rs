//! Where a run's wall time goes: per protocol phase (always: one clock
//! reading per [`Simulation::run`] call) and per part of the step (when the
//! run's [`RunControl::profile_steps`] asks: six clock readings a step).

use super::*;

/// The steps, particle-steps and wall time of one protocol phase (`pour`,
/// `settle`, `press`, `turn`, `hold`; `run` for anything a scenario does not
/// name), summed over every `run` call made in it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhaseTime {
    pub phase: String,
    pub steps: u64,
    pub particle_steps: f64,
    pub wall_s: f64,
}

impl PhaseTime {
    pub fn particle_steps_per_s(&self) -> f64 {
        self.particle_steps / self.wall_s.max(1e-12)
    }
}

/// Wall time of each part of the step, summed over the profiled steps (s):
/// neighbour-list and wall-candidate rebuilds, the particle-pair pass, the
/// particle–wall pass, the per-particle sum (gravity, task buffers, walls)
/// and the integration (kicks and drift). What a run spent besides these
/// (observers, removals, a factory's batches, snapshots) is its wall time
/// less their sum.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepParts {
    pub neighbor_s: f64,
    pub pairs_s: f64,
    pub walls_s: f64,
    pub sum_s: f64,
    pub integrate_s: f64,
}

impl StepParts {
    pub fn total_s(&self) -> f64 {
        self.neighbor_s + self.pairs_s + self.walls_s + self.sum_s + self.integrate_s
    }
}

#[derive(Debug, Clone, Default)]
pub(super) struct Profile {
    pub(super) phase: &'static str,
    pub(super) phases: Vec<PhaseTime>,
    pub(super) parts: Option<StepParts>,
}

impl Profile {
    pub(super) fn add(&mut self, steps: u64, particles: usize, wall_s: f64) {
        let name = if self.phase.is_empty() {
            "run"
        } else {
            self.phase
        };
        let k = match self.phases.iter().position(|p| p.phase == name) {
            Some(k) => k,
            None => {
                self.phases.push(PhaseTime {
                    phase: name.to_string(),
                    ..PhaseTime::default()
                });
                self.phases.len() - 1
            }
        };
        let p = &mut self.phases[k];
        p.steps += steps;
        p.particle_steps += (steps as f64) * particles as f64;
        p.wall_s += wall_s;
    }

    /// Adds the time since `*t` to the part `part` picks and restarts `*t`.
    #[inline]
    pub(super) fn lap(&mut self, t: &mut Option<Instant>, part: fn(&mut StepParts) -> &mut f64) {
        if let (Some(p), Some(t0)) = (self.parts.as_mut(), t.as_mut()) {
            let now = Instant::now();
            *part(p) += (now - *t0).as_secs_f64();
            *t0 = now;
        }
    }
}

impl Simulation {
    /// Names the protocol phase the following `run` calls belong to.
    pub fn set_phase(&mut self, phase: &'static str) {
        self.profile.phase = phase;
    }

    /// The wall time of each phase so far, in the order they began.
    pub fn phase_times(&self) -> &[PhaseTime] {
        &self.profile.phases
    }

    /// The wall time of each part of the step, if profiled.
    pub fn step_parts(&self) -> Option<StepParts> {
        self.profile.parts
    }

    /// Starts timing the parts of each step (see [`StepParts`]).
    pub fn profile_steps(&mut self) {
        self.profile.parts.get_or_insert_with(StepParts::default);
    }
}
