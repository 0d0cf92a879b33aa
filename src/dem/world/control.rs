//! What a caller hands a run: cancellation, progress, output frames, and a
//! saved bed to start from or a hook for the settled one.

use super::*;

/// Cancellation and progress for long runs (the job runner uses both).
#[derive(Default)]
pub struct RunControl<'a> {
    pub cancel: Option<&'a AtomicBool>,
    /// Called with (simulated time so far, planned simulated time) about every
    /// `progress_every` steps.
    pub progress: Option<&'a mut (dyn FnMut(f64, f64) + Send)>,
    pub progress_every: u64,
    /// Called with the simulation at t = 0 and then each time another
    /// `snapshot_every_s` of simulated time has passed (output frames); the
    /// scenarios also call it once at their end (see [`RunControl::final_snapshot`]).
    pub snapshot: Option<&'a mut (dyn FnMut(&Simulation) + Send)>,
    pub snapshot_every_s: f64,
    /// Simulated time of the next snapshot (kept across `run` calls).
    /// [`RunControl::final_state_only`] sets it to infinity with
    /// `snapshot_every_s` 0: then only the scenario's end is handed over.
    pub snapshot_next_s: f64,
    /// Simulated time the whole protocol plans to reach (0: each `run` call's
    /// own end), so progress over a protocol run in many calls (a hold in
    /// chunks) counts towards its end rather than each chunk's.
    pub plan_end_s: f64,
    /// Start from this settled bed instead of placing and settling the paste
    /// (paste scenarios; the spec may differ only where a branch may, see
    /// [`crate::dem::scenarios::ScenarioSpec::branch_paths`]).
    pub from_state: Option<&'a Checkpoint>,
    /// Handed the settled bed of a paste scenario, before its protocol goes on.
    pub on_settled: Option<&'a mut (dyn FnMut(&Checkpoint) + Send)>,
    /// Time each part of every step (`remora bench scenarios`): six clock
    /// readings a step, nothing else changes.
    pub profile_steps: bool,
}

impl<'a> RunControl<'a> {
    /// A control whose snapshot hook is called once, with the final state
    /// (not at t = 0, not on the way).
    pub fn final_state_only(hook: &'a mut (dyn FnMut(&Simulation) + Send)) -> Self {
        RunControl {
            snapshot: Some(hook),
            snapshot_every_s: 0.0,
            snapshot_next_s: f64::INFINITY,
            ..Default::default()
        }
    }

    /// Takes a snapshot now if one is due.
    pub(super) fn snapshot_due(&mut self, sim: &Simulation) {
        if let Some(f) = self.snapshot.as_mut() {
            // a half-step tolerance so frames land on the steps nearest the times
            if sim.state.time + 0.5 * sim.config.dt >= self.snapshot_next_s {
                f(sim);
                let every = if self.snapshot_every_s > 0.0 {
                    self.snapshot_every_s
                } else {
                    f64::INFINITY
                };
                while self.snapshot_next_s <= sim.state.time + 0.5 * sim.config.dt {
                    self.snapshot_next_s += every;
                }
            }
        }
    }

    /// The last frame of a run (unless one was just taken at this time).
    pub fn final_snapshot(&mut self, sim: &Simulation) {
        if let Some(f) = self.snapshot.as_mut() {
            let every = self.snapshot_every_s.max(0.0);
            if self.snapshot_next_s - every < sim.state.time - 0.5 * sim.config.dt || every == 0.0 {
                f(sim);
            }
        }
    }
}
