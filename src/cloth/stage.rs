//! The cloth step's stages and their timers: one [`Stage`] per function of the step, so a
//! report can say which ran and what each cost.

use std::time::Duration;

/// A stage of the cloth step, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Gravity, damping, explicit position prediction.
    Predict,
    /// Body contact: untangling, preventing penetrations, friction.
    CollideBody,
    /// The constraint sweeps: membrane, bending, contact, strain limiting of violators.
    ProjectConstraints,
    /// The coarse level's corrections inside the sweeps (garments over 6K vertices).
    CoarseLevel,
    /// Self-collision.
    CollideSelf,
    /// Velocities from positions, the NaN guard.
    UpdateVelocities,
    /// The frame-end strain limit (global projections with the contacts).
    LimitStrain,
    /// η1, η2 per triangle and the fit statistics.
    MeasureStrain,
    /// A garment shown refined on its simulation: the shown mesh's contact and limit.
    FineLevel,
}

impl Stage {
    pub const ALL: [Stage; 9] = [
        Stage::Predict,
        Stage::CollideBody,
        Stage::ProjectConstraints,
        Stage::CoarseLevel,
        Stage::CollideSelf,
        Stage::UpdateVelocities,
        Stage::LimitStrain,
        Stage::MeasureStrain,
        Stage::FineLevel,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Predict => "predict",
            Stage::CollideBody => "collide_body",
            Stage::ProjectConstraints => "project_constraints",
            Stage::CoarseLevel => "coarse_level",
            Stage::CollideSelf => "collide_self",
            Stage::UpdateVelocities => "update_velocities",
            Stage::LimitStrain => "limit_strain",
            Stage::MeasureStrain => "measure_strain",
            Stage::FineLevel => "fine_level",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Accumulated time and calls per stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimers {
    seconds: [f64; 9],
    calls: [u64; 9],
}

impl StageTimers {
    pub fn add(&mut self, s: Stage, d: Duration) {
        self.seconds[s.index()] += d.as_secs_f64();
        self.calls[s.index()] += 1;
    }

    /// Moves `d` of `from`'s time to `to` (a stage timed inside another's call).
    pub fn move_time(&mut self, from: Stage, to: Stage, d: Duration) {
        self.seconds[from.index()] -= d.as_secs_f64();
        self.add(to, d);
    }

    pub fn seconds(&self, s: Stage) -> f64 {
        self.seconds[s.index()]
    }

    pub fn calls(&self, s: Stage) -> u64 {
        self.calls[s.index()]
    }

    /// The stages that ran, in pipeline order, with their total seconds.
    pub fn ran(&self) -> impl Iterator<Item = (Stage, f64)> + '_ {
        Stage::ALL
            .into_iter()
            .filter(|s| self.calls(*s) > 0)
            .map(|s| (s, self.seconds(s)))
    }

    /// Seconds over all stages.
    pub fn total(&self) -> f64 {
        self.seconds.iter().sum()
    }

    /// Adds `other`'s times and calls (a simulated level's timers into its shown one).
    pub fn merge(&mut self, other: &StageTimers) {
        for i in 0..self.seconds.len() {
            self.seconds[i] += other.seconds[i];
            self.calls[i] += other.calls[i];
        }
    }
}
