//! A simulated truth that differs from the model the filter assumes.
//!
//! The filter predicts contacts with the task file's friction coefficients and the object's
//! mass; a real cell's are known only roughly. Scaling them in the simulated world alone, with
//! the filter and the controllers left on the task file, measures what such an error costs.

use model::Task;

/// How the simulated truth departs from the task file (1 keeps a quantity as it is).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthModel {
    /// Multiplies every Coulomb friction coefficient: the robot's links and tool, the
    /// fixtures, the object.
    pub friction_scale: f64,
    /// Multiplies the object's mass.
    pub object_mass_scale: f64,
}

impl Default for TruthModel {
    fn default() -> Self {
        Self::NOMINAL
    }
}

/// A scale that is not a finite positive number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} must be a finite number above 0, got {value}")]
pub struct TruthModelError {
    /// The scale named as its flag.
    pub what: &'static str,
    /// The value refused.
    pub value: f64,
}

impl TruthModel {
    /// The truth is the task file.
    pub const NOMINAL: Self = Self {
        friction_scale: 1.0,
        object_mass_scale: 1.0,
    };

    /// A truth with these scales, each a finite number above 0.
    pub fn new(friction_scale: f64, object_mass_scale: f64) -> Result<Self, TruthModelError> {
        for (what, value) in [
            ("--truth-friction-scale", friction_scale),
            ("--truth-mass-scale", object_mass_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(TruthModelError { what, value });
            }
        }
        Ok(Self {
            friction_scale,
            object_mass_scale,
        })
    }

    /// Whether the truth is the task file.
    pub fn is_nominal(&self) -> bool {
        *self == Self::NOMINAL
    }

    /// The task the simulated world is built from.
    pub fn world_task(&self, task: &Task) -> Task {
        let mut truth = task.clone();
        truth.robot.friction *= self.friction_scale;
        for fixture in &mut truth.fixtures {
            fixture.friction *= self.friction_scale;
        }
        truth.object.friction *= self.friction_scale;
        truth.object.mass_kg *= self.object_mass_scale;
        truth
    }

    /// A phrase for tables and reports, empty when nominal.
    pub fn describe(&self) -> String {
        if self.is_nominal() {
            return String::new();
        }
        format!(
            "the simulated truth's friction × {}, object mass × {} (the filter keeps the task file's)",
            self.friction_scale, self.object_mass_scale
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task() -> Task {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/tasks/peg-in-hole-guarded.toml"
        );
        Task::load(std::path::Path::new(path)).expect("the guarded task loads")
    }

    #[test]
    fn scales_every_friction_and_the_object_mass_only_in_the_world_task() {
        let task = task();
        let truth = TruthModel::new(2.0, 0.5).unwrap().world_task(&task);
        assert_eq!(truth.robot.friction, 2.0 * task.robot.friction);
        assert_eq!(truth.object.friction, 2.0 * task.object.friction);
        assert_eq!(truth.object.mass_kg, 0.5 * task.object.mass_kg);
        for (scaled, original) in truth.fixtures.iter().zip(&task.fixtures) {
            assert_eq!(scaled.friction, 2.0 * original.friction);
        }
        assert_eq!(truth.prior, task.prior);
        assert_eq!(TruthModel::NOMINAL.world_task(&task), task);
    }

    #[test]
    fn refuses_scales_that_are_not_finite_and_positive() {
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = TruthModel::new(bad, 1.0).unwrap_err();
            assert_eq!(err.what, "--truth-friction-scale");
            let err = TruthModel::new(1.0, bad).unwrap_err();
            assert_eq!(err.what, "--truth-mass-scale");
            assert!(err.to_string().contains("finite number above 0"));
        }
        assert!(TruthModel::new(1.0, 1.0).unwrap().is_nominal());
        assert!(TruthModel::NOMINAL.describe().is_empty());
    }
}
