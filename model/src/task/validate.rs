//! Range checks of a parsed task file. Each failure names the field's dotted path.

use super::{GoalSpec, SearchSpec, ShapeSpec, TASK_FORMAT_VERSION, Task, TaskError, TransitSpec};
use crate::robot::RobotModel;

type Check = Result<(), TaskError>;

impl Task {
    /// Checks every field that does not need the robot model.
    pub(super) fn validate(&self) -> Check {
        if self.format_version != TASK_FORMAT_VERSION {
            return Err(self.invalid(
                "format_version",
                format!("{TASK_FORMAT_VERSION}, found {}", self.format_version),
            ));
        }
        if self.name.trim().is_empty() {
            return Err(self.invalid("name", "a non-empty name"));
        }
        self.validate_robot()?;
        self.validate_physics()?;
        self.validate_scene()?;
        self.validate_prior()?;
        self.validate_controllers()?;
        self.validate_episode()
    }

    fn validate_episode(&self) -> Check {
        let e = &self.episode;
        self.positive("episode.action_period_s", e.action_period_s)?;
        let steps = e.action_period_s / self.physics.dt_s;
        if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
            return Err(self.invalid(
                "episode.action_period_s",
                format!(
                    "a whole number of physics.dt_s ({} s), found {}",
                    self.physics.dt_s, e.action_period_s
                ),
            ));
        }
        if e.max_actions == 0 {
            return Err(self.invalid("episode.max_actions", "at least 1, found 0"));
        }
        if let Some(leash) = e.object_leash_m {
            self.positive("episode.object_leash_m", leash)?;
        }
        match &self.goal {
            None => Ok(()),
            Some(GoalSpec::TcpAt { xyz_m, tolerance_m }) => {
                self.all_finite("goal.xyz_m", xyz_m)?;
                self.positive("goal.tolerance_m", *tolerance_m)
            }
            Some(GoalSpec::EntropyBelow {
                threshold_nat,
                dimensions,
            }) => {
                self.all_finite("goal.threshold_nat", &[*threshold_nat])?;
                let unique: std::collections::HashSet<_> = dimensions.iter().collect();
                if dimensions.is_empty() || unique.len() != dimensions.len() {
                    return Err(self.invalid("goal.dimensions", "a non-empty list without repeats"));
                }
                Ok(())
            }
        }
    }

    fn validate_controllers(&self) -> Check {
        let c = &self.controllers;
        self.positive("controllers.time_constant_s", c.time_constant_s)?;
        for (i, target) in c.targets.iter().enumerate() {
            let field = format!("controllers.target[{i}].pose");
            self.pose(&field, &target.pose.xyz_m, &target.pose.rpy_rad)?;
            if let Some(approach) = &target.approach_xyz_m {
                let field = format!("controllers.target[{i}].approach_xyz_m");
                self.all_finite(&field, approach)?;
                if c.transit.is_none() {
                    return Err(self.invalid(&field, "a [controllers.transit] to approach with"));
                }
            }
            if let Some(search) = &target.search {
                self.validate_search(&format!("controllers.target[{i}].search"), search)?;
            }
        }
        if let Some(transit) = &c.transit {
            self.validate_transit(transit)?;
        }
        let capacity = shm_types::MAX_CONTROLLERS / shm_types::MAX_GMM_COMPONENTS;
        if c.targets.len() > capacity {
            return Err(self.invalid(
                "controllers.target",
                format!("at most {capacity} targets, found {}", c.targets.len()),
            ));
        }
        Ok(())
    }

    fn validate_search(&self, field: &str, s: &SearchSpec) -> Check {
        self.positive(&format!("{field}.radius_m"), s.radius_m)?;
        self.positive(&format!("{field}.circle_period_s"), s.circle_period_s)?;
        self.positive(&format!("{field}.spiral_period_s"), s.spiral_period_s)?;
        self.non_negative(&format!("{field}.yaw_rad"), s.yaw_rad)?;
        self.positive(&format!("{field}.yaw_period_s"), s.yaw_period_s)?;
        self.all_finite(&format!("{field}.engage_m"), &[s.engage_m])?;
        self.positive(&format!("{field}.fade_m"), s.fade_m)?;
        self.positive(&format!("{field}.press_m"), s.press_m)?;
        self.non_negative(&format!("{field}.hold_s"), s.hold_s)
    }

    fn validate_transit(&self, t: &TransitSpec) -> Check {
        self.positive("controllers.transit.height_m", t.height_m)?;
        self.positive("controllers.transit.capture_radius_m", t.capture_radius_m)?;
        self.non_negative("controllers.transit.funnel_slope", t.funnel_slope)?;
        self.non_negative("controllers.transit.lift_band_m", t.lift_band_m)?;
        self.non_negative("controllers.transit.hold_s", t.hold_s)?;
        if t.lift_band_m >= t.height_m {
            return Err(self.invalid(
                "controllers.transit.lift_band_m",
                format!(
                    "less than height_m ({}), found {}",
                    t.height_m, t.lift_band_m
                ),
            ));
        }
        Ok(())
    }

    fn validate_robot(&self) -> Check {
        let r = &self.robot;
        self.all_finite("robot.q_initial_rad", &r.q_initial_rad)?;
        self.positive(
            "robot.stiffness_revolute_nm_rad",
            r.stiffness_revolute_nm_rad,
        )?;
        self.positive("robot.stiffness_prismatic_n_m", r.stiffness_prismatic_n_m)?;
        self.positive("robot.damping_ratio", r.damping_ratio)?;
        self.non_negative("robot.friction", r.friction)?;
        self.pose("robot.base", &r.base.xyz_m, &r.base.rpy_rad)?;
        if let Some(tool) = &r.tool {
            self.pose("robot.tool.tcp", &tool.tcp.xyz_m, &tool.tcp.rpy_rad)?;
            for (i, part) in tool.parts.iter().enumerate() {
                let field = format!("robot.tool.part[{i}]");
                self.shape(&format!("{field}.shape"), &part.shape)?;
                self.pose(
                    &format!("{field}.pose"),
                    &part.pose.xyz_m,
                    &part.pose.rpy_rad,
                )?;
                self.positive(&format!("{field}.mass_kg"), part.mass_kg)?;
            }
        }
        Ok(())
    }

    fn validate_physics(&self) -> Check {
        let p = &self.physics;
        if !(p.dt_s.is_finite() && p.dt_s > 0.0 && p.dt_s <= 0.1) {
            return Err(self.invalid("physics.dt_s", "a time step in (0, 0.1] s"));
        }
        if !(1..=64).contains(&p.solver_iterations) {
            return Err(self.invalid("physics.solver_iterations", "an integer in 1..=64"));
        }
        if !(1..=64).contains(&p.pgs_iterations) {
            return Err(self.invalid("physics.pgs_iterations", "an integer in 1..=64"));
        }
        self.all_finite("physics.gravity_m_s2", &p.gravity_m_s2)?;
        self.non_negative("encoder.sigma_deg", self.encoder.sigma_deg)?;
        let n = &self.object_noise;
        self.non_negative("object_noise.force_sigma_n", n.force_sigma_n)?;
        self.non_negative("object_noise.torque_sigma_nm", n.torque_sigma_nm)?;
        self.positive("object_noise.tau_s", n.tau_s)
    }

    fn validate_scene(&self) -> Check {
        for (i, fixture) in self.fixtures.iter().enumerate() {
            let field = format!("fixture[{i}]");
            self.shape(&format!("{field}.shape"), &fixture.shape)?;
            let pose = &fixture.pose;
            self.pose(&format!("{field}.pose"), &pose.xyz_m, &pose.rpy_rad)?;
            self.non_negative(&format!("{field}.friction"), fixture.friction)?;
        }
        let o = &self.object;
        if o.parts.is_empty() {
            return Err(self.invalid("object.part", "at least one [[object.part]]"));
        }
        for (i, part) in o.parts.iter().enumerate() {
            let field = format!("object.part[{i}]");
            self.shape(&format!("{field}.shape"), &part.shape)?;
            self.pose(
                &format!("{field}.pose"),
                &part.pose.xyz_m,
                &part.pose.rpy_rad,
            )?;
        }
        self.positive("object.mass_kg", o.mass_kg)?;
        self.non_negative("object.friction", o.friction)?;
        if !(0.0..=1.0).contains(&o.restitution) {
            return Err(self.invalid("object.restitution", "a value in [0, 1]"));
        }
        Ok(())
    }

    fn validate_prior(&self) -> Check {
        if self.prior.modes.is_empty() {
            return Err(self.invalid("prior.mode", "at least one [[prior.mode]]"));
        }
        for (i, mode) in self.prior.modes.iter().enumerate() {
            let field = format!("prior.mode[{i}]");
            self.positive(&format!("{field}.weight"), mode.weight)?;
            self.pose(
                &format!("{field}.mean"),
                &mode.mean.xyz_m,
                &mode.mean.rpy_rad,
            )?;
            for (name, values) in [
                ("xyz_sigma_m", &mode.xyz_sigma_m),
                ("rotvec_sigma_rad", &mode.rotvec_sigma_rad),
            ] {
                if let Some(j) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                    return Err(self.invalid(
                        format!("{field}.{name}[{j}]"),
                        "a finite standard deviation >= 0",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks the fields that depend on the robot: lengths per joint, initial configuration
    /// within the position limits, names of ignored collision pairs.
    pub(super) fn check_against_robot(&self, robot: &RobotModel) -> Check {
        self.check_configuration("robot.q_initial_rad", &self.robot.q_initial_rad, robot)?;
        if let Some(i) = robot
            .joints()
            .iter()
            .position(|j| j.limits.acceleration.is_nan() || j.limits.acceleration <= 0.0)
        {
            return Err(self.invalid(
                format!("robot.acceleration_limits_rad_s2[{i}]"),
                "a positive acceleration limit",
            ));
        }
        if let Some(q_safe) = &self.robot.q_safe_rad {
            self.check_configuration("robot.q_safe_rad", q_safe, robot)?;
        }
        self.check_ignored_pairs(robot)
    }

    /// One finite value per joint, within the joint's position limits.
    fn check_configuration(&self, field: &str, q: &[f64], robot: &RobotModel) -> Check {
        let dof = robot.dof();
        if q.len() != dof {
            return Err(self.invalid(
                field,
                format!("{dof} values (one per joint), found {}", q.len()),
            ));
        }
        self.all_finite(field, q)?;
        for (i, (q, joint)) in q.iter().zip(robot.joints()).enumerate() {
            if *q < joint.limits.lower || *q > joint.limits.upper {
                return Err(self.invalid(
                    format!("{field}[{i}]"),
                    format!(
                        "a position of joint `{}` within [{}, {}], found {q}",
                        joint.name, joint.limits.lower, joint.limits.upper
                    ),
                ));
            }
        }
        Ok(())
    }

    fn check_ignored_pairs(&self, robot: &RobotModel) -> Check {
        let known = |name: &str| {
            robot.base().name == name || robot.links().iter().any(|link| link.name == name)
        };
        for (i, pair) in self.robot.collision_ignore.iter().enumerate() {
            for (j, name) in pair.iter().enumerate() {
                if !known(name) {
                    return Err(self.invalid(
                        format!("robot.collision_ignore[{i}][{j}]"),
                        format!("the name of a link of the model, found `{name}`"),
                    ));
                }
            }
        }
        Ok(())
    }

    fn positive(&self, field: &str, value: f64) -> Check {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(field, format!("a finite value > 0, found {value}")))
        }
    }

    fn non_negative(&self, field: &str, value: f64) -> Check {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(field, format!("a finite value >= 0, found {value}")))
        }
    }

    fn all_finite(&self, field: &str, values: &[f64]) -> Check {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(self.invalid(format!("{field}[{i}]"), "a finite number")),
        }
    }

    fn pose(&self, field: &str, xyz: &[f64; 3], rpy: &[f64; 3]) -> Check {
        self.all_finite(&format!("{field}.xyz_m"), xyz)?;
        self.all_finite(&format!("{field}.rpy_rad"), rpy)
    }

    fn shape(&self, field: &str, shape: &ShapeSpec) -> Check {
        if shape.shape().is_valid() {
            Ok(())
        } else {
            Err(self.invalid(field, "finite, positive dimensions"))
        }
    }
}
