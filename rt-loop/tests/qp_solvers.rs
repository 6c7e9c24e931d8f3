//! Our box-QP solver against clarabel on the same problems.

use model::{JointMatrix, JointVector, MAX_DOF};
use proptest::prelude::*;
use rt_loop::qp::{BoxQp, ClarabelQp, JointRows, QpFailure, QpProblem, QpSolver};

/// A random strictly convex problem: H = LLᵀ + εI, random g, random rows around zero.
fn problem(n: usize, l: &[f64], g: &[f64], bounds: &[(f64, f64)]) -> QpProblem {
    let mut p = QpProblem::new(n);
    let mut factor = JointMatrix::zeros();
    for r in 0..n {
        for c in 0..n {
            factor[(r, c)] = l[r * MAX_DOF + c];
        }
    }
    let mut hessian = factor * factor.transpose();
    for i in 0..n {
        hessian[(i, i)] += 1e-3;
    }
    for i in n..MAX_DOF {
        hessian[(i, i)] = 1.0;
    }
    p.hessian = hessian;
    for i in 0..n {
        p.gradient[i] = g[i];
        let (a, b) = bounds[i];
        let (lo, hi) = (a.min(b), a.max(b));
        p.rows[i] = JointRows {
            acceleration: (-10.0, 10.0),
            velocity: (lo - 1.0, hi + 1.0),
            position: (lo, hi),
            step: (lo - 0.5, hi + 0.5),
        };
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x9e3779b9),
        ..ProptestConfig::default()
    })]
    #[test]
    fn box_qp_matches_clarabel(
        n in 1usize..=7,
        l in proptest::collection::vec(-1.0f64..1.0, MAX_DOF * MAX_DOF),
        g in proptest::collection::vec(-5.0f64..5.0, MAX_DOF),
        bounds in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0), MAX_DOF),
    ) {
        let p = problem(n, &l, &g, &bounds);
        let mut ours = JointVector::zeros();
        BoxQp::default().solve(&p, &mut ours).unwrap();
        let mut reference = JointVector::zeros();
        ClarabelQp::new(n).solve(&p, &mut reference).unwrap();
        let (lower, upper) = p.box_bounds();
        for i in 0..n {
            prop_assert!(ours[i] >= lower[i] && ours[i] <= upper[i], "feasible");
        }
        let gap = p.cost(&ours) - p.cost(&reference);
        prop_assert!(gap <= 1e-7 * (1.0 + p.cost(&reference).abs()), "ours is not worse: gap {}", gap);
        prop_assert!((ours - reference).amax() < 1e-4, "same minimiser: {} vs {}", ours, reference);
    }
}

#[test]
fn clarabel_is_built_once_and_updated_in_place() {
    let mut solver = ClarabelQp::new(3);
    let mut x = JointVector::zeros();
    for shift in [0.0, 1.0, -2.0] {
        let mut p = QpProblem::new(3);
        for i in 0..3 {
            p.gradient[i] = shift + i as f64;
            p.rows[i].acceleration = (-1.5, 1.5);
        }
        solver.solve(&p, &mut x).unwrap();
        for i in 0..3 {
            let expected = (-(shift + i as f64)).clamp(-1.5, 1.5);
            assert!(
                (x[i] - expected).abs() < 1e-6,
                "{i}: {} vs {expected}",
                x[i]
            );
        }
    }
}

#[test]
fn bad_problems_fail_with_a_reason() {
    let mut x = JointVector::zeros();
    let mut p = QpProblem::new(2);
    p.rows[1].position = (1.0, -1.0);
    assert_eq!(
        BoxQp::default().solve(&p, &mut x),
        Err(QpFailure::Infeasible { joint: 1 })
    );
    let mut p = QpProblem::new(2);
    p.gradient[0] = f64::NAN;
    assert_eq!(
        BoxQp::default().solve(&p, &mut x),
        Err(QpFailure::NonFinite)
    );
    let mut p = QpProblem::new(2);
    p.hessian[(0, 0)] = -1.0;
    assert_eq!(
        BoxQp::default().solve(&p, &mut x),
        Err(QpFailure::NotConvex)
    );
}
