//! The QP of eq. (7) on clarabel, built once and updated in place.
//!
//! The limit rows are rows of A x ≤ b: for each of the acceleration, velocity, position and
//! step rows, n rows bound x from above (+eᵢ) and n from below (−eᵢ), 8n rows in all. H is given
//! as its dense upper triangle. Presolve is off so that the fixed sparsity pattern lets every
//! cycle call `update_P`, `update_q` and `update_b` instead of rebuilding the solver.
//!
//! clarabel 0.11.1 allocates once per `solve()`, in its internal timers: the tests use this
//! solver as the reference for [`super::BoxQp`], and the RT loop uses it only when configured to.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use model::JointVector;

use super::{QpFailure, QpProblem, QpSolver};

/// Row blocks of A, in order; each has n upper rows then n lower rows.
const ROW_KINDS: usize = 4;

/// Stand-in for an infinite bound (rad/s²): far beyond any joint, small enough to keep the
/// interior-point iterates well scaled (presolve, which drops infinite rows, must stay off).
const UNBOUNDED: f64 = 1e6;

/// The clarabel solver of one problem size.
pub struct ClarabelQp {
    n: usize,
    solver: DefaultSolver<f64>,
    hessian_values: Vec<f64>,
    gradient: Vec<f64>,
    bounds: Vec<f64>,
}

impl ClarabelQp {
    /// Builds the solver for `n` variables. Setup only: this allocates.
    pub fn new(n: usize) -> Self {
        let p = upper_triangle_pattern(n);
        let a = limit_rows(n);
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            max_iter: 100,
            ..DefaultSettings::default()
        };
        let gradient = vec![0.0; n];
        let bounds = vec![UNBOUNDED; 2 * ROW_KINDS * n];
        let cones = [NonnegativeConeT(2 * ROW_KINDS * n)];
        let solver = DefaultSolver::new(&p, &gradient, &a, &bounds, &cones, settings)
            .expect("a well-formed QP of fixed shape");
        Self {
            n,
            hessian_values: p.nzval.clone(),
            solver,
            gradient,
            bounds,
        }
    }

    fn load(&mut self, problem: &QpProblem) {
        let n = self.n;
        let mut k = 0;
        for column in 0..n {
            for row in 0..=column {
                self.hessian_values[k] = problem.hessian[(row, column)];
                k += 1;
            }
        }
        self.gradient
            .copy_from_slice(&problem.gradient.as_slice()[..n]);
        for (i, rows) in problem.rows.iter().take(n).enumerate() {
            let kinds = [rows.acceleration, rows.velocity, rows.position, rows.step];
            for (kind, (lower, upper)) in kinds.iter().enumerate() {
                self.bounds[2 * n * kind + i] = finite_or_unbounded(*upper);
                self.bounds[2 * n * kind + n + i] = finite_or_unbounded(-*lower);
            }
        }
    }
}

impl QpSolver for ClarabelQp {
    fn solve(&mut self, problem: &QpProblem, x: &mut JointVector) -> Result<(), QpFailure> {
        if problem.n != self.n {
            return Err(QpFailure::Backend { code: 100 });
        }
        self.load(problem);
        let update = self
            .solver
            .update_P(&self.hessian_values)
            .and_then(|()| self.solver.update_q(&self.gradient))
            .and_then(|()| self.solver.update_b(&self.bounds));
        if update.is_err() {
            return Err(QpFailure::Backend { code: 101 });
        }
        self.solver.solve();
        match self.solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                x.fill(0.0);
                for (dst, src) in x.iter_mut().zip(&self.solver.solution.x) {
                    *dst = *src;
                }
                Ok(())
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(QpFailure::Infeasible { joint: 0 })
            }
            SolverStatus::MaxIterations => Err(QpFailure::IterationLimit),
            other => Err(QpFailure::Backend { code: other as u32 }),
        }
    }
}

fn finite_or_unbounded(value: f64) -> f64 {
    if value.is_nan() {
        value
    } else {
        value.clamp(-UNBOUNDED, UNBOUNDED)
    }
}

/// The dense upper triangle of an n×n matrix, every entry stored (explicit zeros included, so
/// that updates never change the pattern).
fn upper_triangle_pattern(n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for column in 0..n {
        rowval.extend(0..=column);
        colptr.push(rowval.len());
    }
    let nzval = vec![1.0; rowval.len()];
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// A (8n × n): per row kind, +I for the upper rows then −I for the lower rows.
fn limit_rows(n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for column in 0..n {
        for kind in 0..ROW_KINDS {
            rowval.push(2 * n * kind + column);
            nzval.push(1.0);
            rowval.push(2 * n * kind + n + column);
            nzval.push(-1.0);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(2 * ROW_KINDS * n, n, colptr, rowval, nzval)
}
