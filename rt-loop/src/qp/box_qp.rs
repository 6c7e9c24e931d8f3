//! A primal active-set solver for strictly convex QPs with box constraints.
//!
//! Each iteration fixes the variables of the active set at their bounds and minimises over the
//! others (one Cholesky solve of at most 9×9). If that minimiser leaves the box, the step is
//! cut at the first bound it crosses, which joins the active set; otherwise the bound with the
//! most negative multiplier leaves it, until every multiplier is non-negative (the KKT
//! conditions). Every iterate is feasible and the cost decreases, so it terminates; in practice
//! within a few iterations. Static nalgebra types only: nothing allocates.

use model::{JointMatrix, JointVector, MAX_DOF};

use super::{QpFailure, QpProblem, QpSolver};

/// Where a variable stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    Free,
    AtLower,
    AtUpper,
}

/// The active-set solver. It keeps no state between solves beyond its settings; the warm start
/// comes in through `x`.
#[derive(Clone, Copy, Debug)]
pub struct BoxQp {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Multipliers above −tolerance count as non-negative.
    pub tolerance: f64,
}

impl Default for BoxQp {
    fn default() -> Self {
        Self {
            max_iterations: 64,
            tolerance: 1e-12,
        }
    }
}

impl QpSolver for BoxQp {
    fn solve(&mut self, problem: &QpProblem, x: &mut JointVector) -> Result<(), QpFailure> {
        let n = problem.n;
        check_finite(problem)?;
        let (lower, upper) = problem.box_bounds();
        let mut status = [Status::AtLower; MAX_DOF];
        for i in 0..n {
            if lower[i].is_nan() || upper[i].is_nan() {
                return Err(QpFailure::NonFinite);
            }
            if lower[i] > upper[i] {
                return Err(QpFailure::Infeasible { joint: i });
            }
            let start = if x[i].is_finite() { x[i] } else { 0.0 };
            x[i] = start.clamp(lower[i], upper[i]);
            status[i] = classify(x[i], lower[i], upper[i]);
        }
        for value in x.iter_mut().skip(n) {
            *value = 0.0;
        }
        for _ in 0..self.max_iterations {
            let candidate = minimise_over_free(problem, x, &status)?;
            match first_blocking_bound(n, x, &candidate, &lower, &upper, &status) {
                Some((alpha, blocking, bound_status)) => {
                    *x += (candidate - *x) * alpha;
                    x[blocking] = if bound_status == Status::AtLower {
                        lower[blocking]
                    } else {
                        upper[blocking]
                    };
                    status[blocking] = bound_status;
                }
                None => {
                    *x = candidate;
                    match most_negative_multiplier(problem, x, &status, self.tolerance) {
                        Some(release) => status[release] = Status::Free,
                        None => return Ok(()),
                    }
                }
            }
        }
        Err(QpFailure::IterationLimit)
    }
}

fn check_finite(problem: &QpProblem) -> Result<(), QpFailure> {
    let n = problem.n;
    let hessian_ok = problem
        .hessian
        .fixed_view::<MAX_DOF, MAX_DOF>(0, 0)
        .iter()
        .all(|v| v.is_finite());
    let gradient_ok = problem.gradient.iter().take(n).all(|v| v.is_finite());
    if hessian_ok && gradient_ok {
        Ok(())
    } else {
        Err(QpFailure::NonFinite)
    }
}

fn classify(x: f64, lower: f64, upper: f64) -> Status {
    if x <= lower {
        Status::AtLower
    } else if x >= upper {
        Status::AtUpper
    } else {
        Status::Free
    }
}

/// The minimiser over the free variables with the others held at their current values.
fn minimise_over_free(
    problem: &QpProblem,
    x: &JointVector,
    status: &[Status; MAX_DOF],
) -> Result<JointVector, QpFailure> {
    let mut system = JointMatrix::identity();
    let mut rhs = JointVector::zeros();
    for i in 0..problem.n {
        if status[i] != Status::Free {
            rhs[i] = x[i];
            continue;
        }
        rhs[i] = -problem.gradient[i];
        for j in 0..problem.n {
            if status[j] == Status::Free {
                system[(i, j)] = problem.hessian[(i, j)];
            } else {
                rhs[i] -= problem.hessian[(i, j)] * x[j];
            }
        }
    }
    let cholesky = system.cholesky().ok_or(QpFailure::NotConvex)?;
    Ok(cholesky.solve(&rhs))
}

/// The largest step α in (0, 1) from `x` toward `candidate` that stays in the box, the variable
/// that blocks it and the bound it reaches; `None` if the whole step is feasible.
fn first_blocking_bound(
    n: usize,
    x: &JointVector,
    candidate: &JointVector,
    lower: &JointVector,
    upper: &JointVector,
    status: &[Status; MAX_DOF],
) -> Option<(f64, usize, Status)> {
    let mut best: Option<(f64, usize, Status)> = None;
    for i in (0..n).filter(|i| status[*i] == Status::Free) {
        let (bound, bound_status) = if candidate[i] < lower[i] {
            (lower[i], Status::AtLower)
        } else if candidate[i] > upper[i] {
            (upper[i], Status::AtUpper)
        } else {
            continue;
        };
        let alpha = ((bound - x[i]) / (candidate[i] - x[i])).clamp(0.0, 1.0);
        if best.is_none_or(|(a, _, _)| alpha < a) {
            best = Some((alpha, i, bound_status));
        }
    }
    best
}

/// The bound variable whose multiplier is most negative (it should be released), if any.
fn most_negative_multiplier(
    problem: &QpProblem,
    x: &JointVector,
    status: &[Status; MAX_DOF],
    tolerance: f64,
) -> Option<usize> {
    let gradient = problem.hessian * x + problem.gradient;
    let mut worst: Option<(f64, usize)> = None;
    for i in 0..problem.n {
        let multiplier = match status[i] {
            Status::Free => continue,
            Status::AtLower => gradient[i],
            Status::AtUpper => -gradient[i],
        };
        if multiplier < -tolerance && worst.is_none_or(|(m, _)| multiplier < m) {
            worst = Some((multiplier, i));
        }
    }
    worst.map(|(_, i)| i)
}
