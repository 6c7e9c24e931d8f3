//! Controller synthesis: the N_C = n · N_G Cartesian targets from the belief's object modes.
//!
//! Target j of mode i is T_world_target = T_world_object(μ_o,i) · t_j, with t_j the TCP pose in
//! the object frame from the task file. Controller index a selects mode a / n and target a % n.

use model::task::ControllersSpec;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use shm_types::{Belief, GmmComponent, MAX_CONTROLLERS, MAX_GMM_COMPONENTS};

/// The task's targets, in the object frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetGrid {
    targets: heapless::Vec<Isometry3<f64>, { MAX_CONTROLLERS / MAX_GMM_COMPONENTS }>,
}

/// Why a controller index does not name a controller of the current belief.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutOfRange {
    /// The index.
    pub index: u32,
    /// The number of controllers the belief and grid define.
    pub n_controllers: u32,
}

impl TargetGrid {
    /// The grid of a task. Setup only.
    pub fn new(spec: &ControllersSpec) -> Result<Self, String> {
        let mut targets = heapless::Vec::new();
        for target in &spec.targets {
            targets
                .push(target.pose.isometry())
                .map_err(|_| format!("at most {} targets per mode", targets.capacity()))?;
        }
        if targets.is_empty() {
            return Err("the task defines no [[controllers.target]]".to_string());
        }
        Ok(Self { targets })
    }

    /// Targets per object mode, n.
    pub fn per_mode(&self) -> usize {
        self.targets.len()
    }

    /// N_C for a belief with `components` modes.
    pub fn n_controllers(&self, components: usize) -> usize {
        self.targets.len() * components
    }

    /// The world pose of controller `index`'s target under `belief`.
    pub fn target(&self, belief: &Belief, index: u32) -> Result<Isometry3<f64>, OutOfRange> {
        let n = self.targets.len();
        let n_controllers = self.n_controllers(belief.components().len());
        let a = index as usize;
        if a >= n_controllers {
            return Err(OutOfRange {
                index,
                n_controllers: n_controllers as u32,
            });
        }
        let mode = object_pose(&belief.components()[a / n]);
        Ok(mode * self.targets[a % n])
    }
}

/// The object pose of a GMM component's mean.
pub fn object_pose(component: &GmmComponent) -> Isometry3<f64> {
    let [w, x, y, z] = component.orientation_wxyz;
    let [px, py, pz] = component.position_m;
    Isometry3::from_parts(
        Translation3::new(px, py, pz),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}
