//! The cycle: everything that runs once per `JointState`. Nothing here allocates, locks or makes
//! a system call beyond reading the clock; [`crate::setup`] builds what it uses.
//!
//! One tick: check the state → check the tracking load → pick the controller from the latest
//! belief and choice → build its QP at the reference and solve it → integrate the set-point →
//! guard it → the command. Any failure on the way selects a safe controller instead, and the
//! reason is counted and recorded.

use model::{JointVector, RobotModel};
use nalgebra::Point3;
use shm_types::{Belief, CommandMode, ControllerChoice, JointCommand, JointState};

use crate::config::SafeMode;
use crate::controllers::cartesian::{self, CartesianParams, TaskError};
use crate::controllers::grid::{GridTarget, Leg, TargetGrid, ToolAt};
use crate::controllers::limits::{LimitParams, limit_rows};
use crate::controllers::safe::{self, Retract};
use crate::qp::{BoxQp, ClarabelQp, JointRows, QpFailure, QpProblem, QpSolver};
use crate::recorder::{CycleRecord, FlightRecorder};
use crate::setpoint::{self, Reference};

pub use crate::faults::{Active, Counters, FALLBACK_KINDS, Fallback};

/// Everything that parametrises the cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleParams {
    /// The cycle time (s).
    pub dt_s: f64,
    /// Cartesian controller gains and regularisation.
    pub cartesian: CartesianParams,
    /// Limit rows.
    pub limits: LimitParams,
    /// A belief older than this is stale (ns).
    pub belief_max_age_ns: u64,
    /// A choice older than this is stale (ns).
    pub choice_max_age_ns: u64,
    /// Joint stiffness K of the robot's impedance controller, for the load check.
    pub stiffness: JointVector,
    /// Limit on |K (q_d − q)| per joint (N·m), q_d − q low-passed.
    pub load_limit_nm: JointVector,
    /// Gain α in (0, 1] of the low-pass on the tracking error the load check compares
    /// (1: the raw error of each cycle).
    pub load_filter_gain: f64,
    /// The safe controller.
    pub safe_mode: SafeMode,
    /// The retract controller.
    pub retract: Retract,
    /// Under `Hold`, switch to retract after this many faulted cycles in a row.
    pub retract_after_cycles: Option<u64>,
}

/// The QP solver the cycle uses.
pub enum Solver {
    /// Our active-set solver.
    ActiveSet(BoxQp),
    /// clarabel (allocates once per solve).
    Clarabel(Box<ClarabelQp>),
}

impl Solver {
    fn solve(&mut self, problem: &QpProblem, x: &mut JointVector) -> Result<(), QpFailure> {
        match self {
            Self::ActiveSet(s) => s.solve(problem, x),
            Self::Clarabel(s) => s.solve(problem, x),
        }
    }
}

/// The result of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickOutput {
    /// The command to send.
    pub command: JointCommand,
    /// The controller that produced it.
    pub active: Active,
    /// Why a safe controller was active, if it was.
    pub fallback: Option<Fallback>,
    /// QP solve time (ns), 0 if no QP ran.
    pub qp_ns: u64,
    /// Age of the belief used or checked (ns).
    pub belief_age_ns: Option<u64>,
    /// Age of the choice used or checked (ns).
    pub choice_age_ns: Option<u64>,
    /// Whether this cycle started a fault (a dump of the flight recorder is due).
    pub fault_started: bool,
}

/// Whether a message with header `candidate` is newer than the one kept (`kept`): a later
/// stamp, or the same stamp and a later sequence number. Stamps, not sequence numbers alone,
/// so that a restarted publisher, whose numbers start again at 1, is heard at once.
fn newer(candidate: &shm_types::MsgHeader, kept: &shm_types::MsgHeader) -> bool {
    (candidate.stamp_ns, candidate.seq) > (kept.stamp_ns, kept.seq)
}

/// ω of the yield controller (rad/s): the reference gives way within about 0.1 s.
const YIELD_OMEGA: f64 = 10.0;

/// The selected Cartesian controller: its index and target.
type Selection = (u32, GridTarget);

/// The cycle's state, all of it preallocated.
pub struct Cycle {
    robot: RobotModel,
    params: CycleParams,
    grid: TargetGrid,
    solver: Solver,
    problem: QpProblem,
    rows: [JointRows; model::MAX_DOF],
    reference: Option<Reference>,
    episode: u32,
    last_state_seq: u64,
    belief: Option<Belief>,
    choice: Option<ControllerChoice>,
    belief_refused: bool,
    choice_refused: bool,
    warm_start: JointVector,
    /// The low-passed tracking error q_d − q of the load check (rad).
    tracking_error_filtered_rad: JointVector,
    faulted_in_a_row: u64,
    command_seq: u64,
    counters: Counters,
    recorder: FlightRecorder,
    clock: fn() -> u64,
    ages: (Option<u64>, Option<u64>),
    /// The search's clock: controller `.0`'s search started at stamp `.1` (ns).
    search_since: Option<(u32, u64)>,
    /// The move under way: controller `.0` began to cross at stamp `.1` (ns) and has not come
    /// down yet.
    crossing_since: Option<(u32, u64)>,
}

impl Cycle {
    /// Assembles a cycle. `clock` returns monotonic ns; it times the QP only, never decides.
    pub fn new(
        robot: RobotModel,
        params: CycleParams,
        grid: TargetGrid,
        solver: Solver,
        clock: fn() -> u64,
    ) -> Self {
        Self {
            problem: QpProblem::new(robot.dof()),
            rows: [JointRows::default(); model::MAX_DOF],
            robot,
            params,
            grid,
            solver,
            reference: None,
            episode: 0,
            last_state_seq: 0,
            belief: None,
            choice: None,
            belief_refused: false,
            choice_refused: false,
            warm_start: JointVector::zeros(),
            tracking_error_filtered_rad: JointVector::zeros(),
            faulted_in_a_row: 0,
            command_seq: 0,
            counters: Counters::default(),
            recorder: FlightRecorder::new(),
            clock,
            ages: (None, None),
            search_since: None,
            crossing_since: None,
        }
    }

    /// The robot model.
    pub fn robot(&self) -> &RobotModel {
        &self.robot
    }

    /// The target grid.
    pub fn grid(&self) -> &TargetGrid {
        &self.grid
    }

    /// What has been counted.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The flight recorder.
    pub fn recorder(&self) -> &FlightRecorder {
        &self.recorder
    }

    /// The flight recorder, to complete the last record with timings.
    pub fn recorder_mut(&mut self) -> &mut FlightRecorder {
        &mut self.recorder
    }

    /// The QP built in the last cycle that ran a Cartesian controller.
    pub fn last_problem(&self) -> &QpProblem {
        &self.problem
    }

    /// The current reference, if the cycle has started.
    pub fn reference(&self) -> Option<&Reference> {
        self.reference.as_ref()
    }

    /// Offers a received belief: kept if valid and newer (see [`newer`]), else counted and, if
    /// invalid, the belief is distrusted until a valid one arrives.
    pub fn offer_belief(&mut self, belief: &Belief) {
        let consistent = belief.validate().is_ok() && belief.n_joints as usize == self.robot.dof();
        if !consistent {
            self.counters.refused_beliefs += 1;
            self.belief_refused = true;
            return;
        }
        if self.belief.is_none_or(|b| newer(&belief.header, &b.header)) {
            self.belief = Some(*belief);
            self.belief_refused = false;
        }
    }

    /// Offers a received controller choice, as [`Cycle::offer_belief`].
    pub fn offer_choice(&mut self, choice: &ControllerChoice) {
        if choice.validate().is_err() {
            self.counters.refused_choices += 1;
            self.choice_refused = true;
            return;
        }
        if self.choice.is_none_or(|c| newer(&choice.header, &c.header)) {
            self.choice = Some(*choice);
            self.choice_refused = false;
        }
    }

    /// Runs one cycle for `state`. Returns `None` only if the state is refused before any
    /// reference exists (nothing safe to command yet).
    pub fn tick(&mut self, state: &JointState) -> Option<TickOutput> {
        let start_ns = (self.clock)();
        let dof = self.robot.dof();
        let state_ok = state.validate().is_ok() && state.n_joints as usize == dof;
        let q_measured = self.robot.joint_vector(state.q());
        if state_ok {
            self.track_sequence(state, &q_measured);
        }
        let reference = self.reference?;
        self.counters.cycles += 1;
        limit_rows(
            &self.robot,
            &self.params.limits,
            &reference.q_rad,
            &reference.qd_rad_s,
            &mut self.rows[..dof],
        );
        self.ages = (None, None);
        let plan = if state_ok {
            self.load_check(&reference, &q_measured)
                .and_then(|()| self.select(state))
        } else {
            Err(Fallback::InvalidState)
        };
        let mut qp_ns = 0;
        let (mut active, mut fallback, mut task_error, mut qdd) = match plan {
            Ok((index, target)) => match self.solve_cartesian(
                &reference,
                (index, &target),
                state.header.stamp_ns,
                &mut qp_ns,
            ) {
                Ok((qdd, error)) => (Active::Cartesian { index }, None, error, qdd),
                Err(failure) => {
                    let (active, qdd) = self.safe_acceleration(&reference);
                    (
                        active,
                        Some(Fallback::QpFailed(failure)),
                        TaskError::default(),
                        qdd,
                    )
                }
            },
            Err(reason @ Fallback::LoadLimit { .. }) => {
                let rows = &self.rows[..dof];
                let qdd = safe::yield_to(&reference, &q_measured, YIELD_OMEGA, rows);
                (Active::Yield, Some(reason), TaskError::default(), qdd)
            }
            Err(reason) => {
                let (active, qdd) = self.safe_acceleration(&reference);
                (active, Some(reason), TaskError::default(), qdd)
            }
        };
        let mut next = reference.integrated(&qdd, self.params.dt_s);
        if let Err(violation) = setpoint::check(&self.robot, &next) {
            self.counters.guard_replacements += 1;
            fallback = Some(Fallback::GuardRejected(violation));
            active = Active::Hold;
            task_error = TaskError::default();
            qdd = safe::hold(&reference, self.params.dt_s, &self.rows[..dof], dof);
            next = reference.integrated(&qdd, self.params.dt_s);
            if setpoint::check(&self.robot, &next).is_err() {
                self.counters.emergency_rests += 1;
                next = setpoint::emergency_rest(&self.robot, &reference.q_rad);
            }
        }
        self.reference = Some(next);
        let fault_started = self.count_fallback(fallback);
        let command = self.command(state, &next, fallback.is_some());
        self.recorder.push(CycleRecord {
            state_seq: state.header.seq,
            stamp_ns: state.header.stamp_ns,
            active,
            fallback,
            q_measured,
            reference: next,
            task_error: task_error.error,
            qp_ns,
            compute_ns: (self.clock)().saturating_sub(start_ns),
        });
        Some(TickOutput {
            command,
            active,
            fallback,
            qp_ns,
            belief_age_ns: self.ages.0,
            choice_age_ns: self.ages.1,
            fault_started,
        })
    }

    /// Starts or restarts the reference at the measured pose on the first state and on every
    /// new episode, and counts skipped states.
    fn track_sequence(&mut self, state: &JointState, q_measured: &JointVector) {
        let restart = self.reference.is_none() || state.episode != self.episode;
        if restart {
            if self.reference.is_some() {
                // A new episode: the belief and the choice were about the last one.
                self.belief = None;
                self.choice = None;
            }
            self.reference = Some(setpoint::emergency_rest(&self.robot, q_measured));
            self.episode = state.episode;
            self.warm_start = JointVector::zeros();
            self.tracking_error_filtered_rad = JointVector::zeros();
            self.search_since = None;
            self.crossing_since = None;
        } else if state.header.seq > self.last_state_seq + 1 {
            self.counters.skipped_states += state.header.seq - self.last_state_seq - 1;
        }
        self.last_state_seq = state.header.seq;
    }

    /// The impedance torque of the low-passed tracking error must stay within the load limit.
    /// Every joint's filter advances each cycle, whichever joint trips.
    fn load_check(
        &mut self,
        reference: &Reference,
        q_measured: &JointVector,
    ) -> Result<(), Fallback> {
        let dof = self.robot.dof();
        let gain = self.params.load_filter_gain;
        let error_rad = reference.q_rad - q_measured;
        let filtered = &mut self.tracking_error_filtered_rad;
        *filtered += gain * (error_rad - *filtered);
        match (0..dof).find(|&i| {
            (self.params.stiffness[i] * filtered[i]).abs() > self.params.load_limit_nm[i]
        }) {
            Some(i) => Err(Fallback::LoadLimit { joint: i as u32 }),
            None => Ok(()),
        }
    }

    /// The Cartesian controller the latest belief and choice select, or why there is none.
    fn select(&mut self, state: &JointState) -> Result<Selection, Fallback> {
        if self.belief_refused {
            return Err(Fallback::InvalidBelief);
        }
        let belief = self.belief.ok_or(Fallback::NoBelief)?;
        let belief_age = state.header.stamp_ns.saturating_sub(belief.header.stamp_ns);
        self.ages.0 = Some(belief_age);
        if belief_age > self.params.belief_max_age_ns {
            return Err(Fallback::StaleBelief {
                age_ms: (belief_age / 1_000_000).min(u64::from(u32::MAX)) as u32,
            });
        }
        if self.choice_refused {
            return Err(Fallback::InvalidChoice);
        }
        let choice = self.choice.ok_or(Fallback::NoChoice)?;
        let choice_age = state.header.stamp_ns.saturating_sub(choice.header.stamp_ns);
        self.ages.1 = Some(choice_age);
        if choice_age > self.params.choice_max_age_ns {
            return Err(Fallback::StaleChoice {
                age_ms: (choice_age / 1_000_000).min(u64::from(u32::MAX)) as u32,
            });
        }
        let index = choice.controller_index;
        let expected = self.grid.n_controllers(belief.components().len());
        if choice.n_controllers as usize != expected {
            return Err(Fallback::ChoiceOutOfRange { index });
        }
        let stamp_ns = state.header.stamp_ns;
        if let Some(held) = self
            .held_by_search(&belief, stamp_ns)
            .or_else(|| self.held_by_crossing(&belief, stamp_ns))
        {
            return Ok(held);
        }
        let target = self
            .grid
            .target(&belief, index)
            .map_err(|_| Fallback::ChoiceOutOfRange { index })?;
        Ok((index, target))
    }

    /// The controller, with its target, whose search still holds the choice: one whose search's
    /// clock has run for less than its `hold_s` keeps running whatever the latest choice says,
    /// so that a choice that flips away after a decision or two does not cut a search short.
    fn held_by_search(&self, belief: &Belief, stamp_ns: u64) -> Option<Selection> {
        let (index, since_ns) = self.search_since?;
        let target = self.grid.target(belief, index).ok()?;
        let searching_s = stamp_ns.saturating_sub(since_ns) as f64 * 1e-9;
        (searching_s < target.search?.hold_s).then_some((index, target))
    }

    /// The controller, with its target, whose move still holds the choice: one that began to
    /// cross less than the transit's `hold_s` ago and has not come down yet keeps running
    /// whatever the latest choice says, so that a choice that flips between two targets every
    /// decision does not keep the tool crossing between them.
    fn held_by_crossing(&self, belief: &Belief, stamp_ns: u64) -> Option<Selection> {
        let (index, since_ns) = self.crossing_since?;
        let target = self.grid.target(belief, index).ok()?;
        let crossing_s = stamp_ns.saturating_sub(since_ns) as f64 * 1e-9;
        (crossing_s < self.grid.crossing_hold_s()).then_some((index, target))
    }

    /// Follows the move of controller `index` after this cycle's `leg`: a move starts when it
    /// begins to cross, and ends when it has come down or its search has begun; the record of
    /// another controller's move is dropped, so that an expired hold does not restart.
    fn track_crossing(&mut self, index: u32, leg: Leg, stamp_ns: u64) {
        let kept = self.crossing_since.filter(|(i, _)| *i == index);
        self.crossing_since = match leg {
            _ if self.search_since.is_some() => None,
            Leg::Arrived => None,
            Leg::Cross if kept.is_none() => Some((index, stamp_ns)),
            _ => kept,
        };
    }

    /// Builds and solves the Cartesian controller's QP at the reference, toward this cycle's goal
    /// (the target, the waypoint of its guarded approach, or the target moved by its search).
    /// A search needs the state's stamp and where the tool is: the reference less the load
    /// check's low-passed tracking error, because a single measurement is as noisy as the
    /// encoders (1° in the benchmark tasks, centimetres at the TCP).
    fn solve_cartesian(
        &mut self,
        reference: &Reference,
        (index, target): (u32, &GridTarget),
        stamp_ns: u64,
        qp_ns: &mut u64,
    ) -> Result<(JointVector, TaskError), QpFailure> {
        let poses = self.robot.forward(&reference.q_rad);
        let measured_world_tcp = target.search.map(|_| {
            let q_filtered = reference.q_rad - self.tracking_error_filtered_rad;
            let tcp = self.robot.forward(&q_filtered).pose_world_tcp;
            Point3::from(tcp.translation.vector)
        });
        let searching_s = self
            .search_since
            .filter(|(since_index, _)| *since_index == index)
            .map(|(_, since_ns)| stamp_ns.saturating_sub(since_ns) as f64 * 1e-9);
        let tool = ToolAt {
            reference_world_tcp: poses.pose_world_tcp,
            measured_world_tcp,
            searching_s,
        };
        let goal = self.grid.goal(target, &tool);
        self.search_since = match (goal.searching, searching_s) {
            (false, _) => None,
            (true, None) if goal.at_face => Some((index, stamp_ns)),
            (true, _) => self.search_since,
        };
        self.track_crossing(index, goal.leg, stamp_ns);
        let goal = goal.pose;
        let error = cartesian::build_cost(
            &self.robot,
            &self.params.cartesian,
            &poses,
            &reference.q_rad,
            &reference.qd_rad_s,
            &goal,
            &mut self.problem,
        );
        self.problem.rows = self.rows;
        let mut x = self.warm_start;
        let start = (self.clock)();
        let result = self.solver.solve(&self.problem, &mut x);
        *qp_ns = (self.clock)().saturating_sub(start);
        result?;
        self.warm_start = x;
        Ok((x, error))
    }

    /// The safe controller's acceleration: hold, or retract when configured or when a hold has
    /// lasted long enough.
    fn safe_acceleration(&self, reference: &Reference) -> (Active, JointVector) {
        let dof = self.robot.dof();
        let rows = &self.rows[..dof];
        let retract = match self.params.safe_mode {
            SafeMode::Retract => true,
            SafeMode::Hold => self
                .params
                .retract_after_cycles
                .is_some_and(|n| self.faulted_in_a_row >= n),
        };
        if retract {
            let qdd = self
                .params
                .retract
                .acceleration(reference, self.params.dt_s, rows, dof);
            (Active::Retract, qdd)
        } else {
            (
                Active::Hold,
                safe::hold(reference, self.params.dt_s, rows, dof),
            )
        }
    }

    /// Counts the cycle's fallback; returns whether it starts a run of faulted cycles.
    fn count_fallback(&mut self, fallback: Option<Fallback>) -> bool {
        match fallback {
            Some(reason) => {
                self.counters.fallbacks[reason.kind()] += 1;
                self.faulted_in_a_row += 1;
                self.faulted_in_a_row == 1
            }
            None => {
                self.faulted_in_a_row = 0;
                false
            }
        }
    }

    fn command(&mut self, state: &JointState, next: &Reference, safe: bool) -> JointCommand {
        self.command_seq += 1;
        let dof = self.robot.dof();
        let mode = if safe {
            CommandMode::Safe
        } else {
            CommandMode::Track
        };
        let mut command = JointCommand::zeroed();
        command.header = shm_types::MsgHeader::new(
            shm_types::MessageKind::JointCommand,
            self.command_seq,
            state.header.stamp_ns,
        );
        command.answers_seq = state.header.seq;
        command.n_joints = dof as u32;
        command.mode = mode as u32;
        command.q_d_rad[..dof].copy_from_slice(&next.q_rad.as_slice()[..dof]);
        command.qd_d_rad_s[..dof].copy_from_slice(&next.qd_rad_s.as_slice()[..dof]);
        command.qdd_d_rad_s2[..dof].copy_from_slice(&next.qdd_rad_s2.as_slice()[..dof]);
        command
    }
}
