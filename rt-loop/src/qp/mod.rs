//! The acceleration-resolved QP of eq. (7), and the solvers for it.
//!
//! minimise ½ xᵀ H x + gᵀ x over the joint accelerations x = q̈_d, subject to the joint limit
//! rows. Every row of the paper's QP bounds a single joint (critically damped position rows,
//! first-order velocity rows, acceleration bounds), so the feasible set is a box. Two solvers:
//!
//! * [`BoxQp`]: our own primal active-set method for box-constrained strictly convex QPs. Exact,
//!   allocation-free, a few µs. The RT loop's default.
//! * [`ClarabelQp`]: clarabel's interior-point solver on the same rows, built once with a fixed
//!   sparsity pattern and updated in place each cycle. It allocates once per solve (its internal
//!   timers), so it is the reference the tests check [`BoxQp`] against, and an opt-in backend.
//!
//! See docs/decisions/0005-allocation-free-cycle.md.

mod box_qp;
mod clarabel_qp;

pub use box_qp::BoxQp;
pub use clarabel_qp::ClarabelQp;

use model::{JointMatrix, JointVector, MAX_DOF};

/// Why a QP could not be solved. The cycle falls back to a safe controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpFailure {
    /// A coefficient is NaN or infinite.
    NonFinite,
    /// A joint's lower bound exceeds its upper bound.
    Infeasible {
        /// The joint.
        joint: usize,
    },
    /// The Hessian is not positive definite on the free variables.
    NotConvex,
    /// The solver did not converge within its iteration limit.
    IterationLimit,
    /// The backend reported another failure (clarabel status code).
    Backend {
        /// Backend-specific code.
        code: u32,
    },
}

/// The limit rows of one joint, each already an acceleration bound (rad/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointRows {
    /// q̈ ≤ a_max and q̈ ≥ −a_max.
    pub acceleration: (f64, f64),
    /// First-order velocity rows: q̇ + q̈ dt within ±v_max.
    pub velocity: (f64, f64),
    /// Critically damped position rows: q̈ ≥ ω²(q_min − q) − 2ωq̇ and q̈ ≤ ω²(q_max − q) − 2ωq̇.
    pub position: (f64, f64),
    /// The next step's position stays within the limits: q + q̇dt + ½q̈dt² within [q_min, q_max].
    pub step: (f64, f64),
}

impl JointRows {
    /// The tightest of the rows, as (lower, upper).
    pub fn bounds(&self) -> (f64, f64) {
        let rows = [self.acceleration, self.velocity, self.position, self.step];
        let lower = rows.iter().map(|r| r.0).fold(f64::NEG_INFINITY, f64::max);
        let upper = rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        (lower, upper)
    }
}

/// One QP instance: n variables, the cost and the limit rows of each joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpProblem {
    /// Number of variables (the robot's joints).
    pub n: usize,
    /// H, symmetric positive definite on the first n variables.
    pub hessian: JointMatrix,
    /// g.
    pub gradient: JointVector,
    /// Limit rows of each joint.
    pub rows: [JointRows; MAX_DOF],
}

impl QpProblem {
    /// An empty problem of `n` variables: zero cost, unbounded rows.
    pub fn new(n: usize) -> Self {
        let open = (f64::NEG_INFINITY, f64::INFINITY);
        Self {
            n,
            hessian: JointMatrix::identity(),
            gradient: JointVector::zeros(),
            rows: [JointRows {
                acceleration: open,
                velocity: open,
                position: open,
                step: open,
            }; MAX_DOF],
        }
    }

    /// The cost ½ xᵀ H x + gᵀ x.
    pub fn cost(&self, x: &JointVector) -> f64 {
        0.5 * x.dot(&(self.hessian * x)) + self.gradient.dot(x)
    }

    /// Per-variable (lower, upper) bounds; variables past n are pinned to 0.
    pub fn box_bounds(&self) -> (JointVector, JointVector) {
        let mut lower = JointVector::zeros();
        let mut upper = JointVector::zeros();
        for i in 0..self.n {
            (lower[i], upper[i]) = self.rows[i].bounds();
        }
        (lower, upper)
    }
}

/// A solver of [`QpProblem`]s.
pub trait QpSolver {
    /// Solves `problem`; `x` holds a warm start on entry (ignored by solvers without one) and
    /// the solution on success.
    fn solve(&mut self, problem: &QpProblem, x: &mut JointVector) -> Result<(), QpFailure>;
}
