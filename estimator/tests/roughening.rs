//! The roughening kernel's spread: plain, it widens a component by √(1 + h²); with Liu–West
//! shrinkage it keeps the component's mean and spread.

use estimator::gmm::{Component, Linear};
use estimator::roughening::RougheningKernel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const DOF: usize = 7;
const COPIES: usize = 20_000;
const MEAN_X_M: f64 = 0.6;
const MEAN_Y_M: f64 = -0.1;
const MEAN_YAW_RAD: f64 = 0.3;
const SIGMA_X_M: f64 = 0.02;
const SIGMA_Y_M: f64 = 0.005;
const SIGMA_YAW_RAD: f64 = 0.1;

fn component() -> Component {
    let mut mean_linear = Linear::zeros();
    mean_linear[DOF] = MEAN_X_M;
    mean_linear[DOF + 1] = MEAN_Y_M;
    mean_linear[DOF + 2] = 0.05;
    let mut var_linear = Linear::from_element(1e-4);
    var_linear[DOF] = SIGMA_X_M * SIGMA_X_M;
    var_linear[DOF + 1] = SIGMA_Y_M * SIGMA_Y_M;
    Component {
        heft: 1.0,
        mean_linear,
        var_linear,
        mean_orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, MEAN_YAW_RAD),
        var_orientation: Vector3::new(1e-4, 1e-4, SIGMA_YAW_RAD * SIGMA_YAW_RAD),
    }
}

/// Copies drawn from the component itself, then roughened; the x, y and yaw offsets from the
/// component's mean.
fn roughened_offsets(kernel: RougheningKernel) -> [Vec<f64>; 3] {
    let c = component();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut offsets = [Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..COPIES {
        let mut normal = || rng.sample::<f64, _>(StandardNormal);
        let (x, y, yaw) = (
            MEAN_X_M + SIGMA_X_M * normal(),
            MEAN_Y_M + SIGMA_Y_M * normal(),
            MEAN_YAW_RAD + SIGMA_YAW_RAD * normal(),
        );
        let mut pose = Isometry3::from_parts(
            Translation3::new(x, y, 0.05),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        );
        kernel.jitter(&mut pose, &c, DOF, &mut rng);
        let (roll, pitch, yaw) = pose.rotation.euler_angles();
        assert!(
            roll.abs() < 1e-12 && pitch.abs() < 1e-12,
            "the jitter tilted the object"
        );
        assert_eq!(
            pose.translation.z, 0.05,
            "the jitter moved the object off the table"
        );
        offsets[0].push(pose.translation.x - MEAN_X_M);
        offsets[1].push(pose.translation.y - MEAN_Y_M);
        offsets[2].push(yaw - MEAN_YAW_RAD);
    }
    offsets
}

fn mean_and_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// With 20 000 copies a standard deviation is known to about 0.5 %; 3 % tells 1 from
/// √(1 + 0.8²) ≈ 1.28 and from the shrinkage's error, were it applied with the wrong sign or
/// to the wrong coordinate.
const TOLERANCE: f64 = 0.03;

/// Roughens copies drawn from the component with `kernel` and checks, in x, y and yaw, that
/// their mean stays the component's and their spread is `expected` times the component's.
fn assert_spread(kernel: RougheningKernel, expected: f64, label: &str) {
    let offsets = roughened_offsets(kernel);
    for (name, v, sigma) in [
        ("x", &offsets[0], SIGMA_X_M),
        ("y", &offsets[1], SIGMA_Y_M),
        ("yaw", &offsets[2], SIGMA_YAW_RAD),
    ] {
        let (mean, std) = mean_and_std(v);
        assert!(
            mean.abs() < 0.05 * sigma,
            "{label}, {name}: mean offset {mean}"
        );
        assert!(
            (std / sigma / expected - 1.0).abs() < TOLERANCE,
            "{label}, {name}: spread {} of the component's, expected {expected}",
            std / sigma
        );
    }
}

#[test]
fn plain_roughening_widens_each_coordinate_by_the_bandwidth() {
    let h: f64 = 0.8;
    assert_spread(
        RougheningKernel::new(h, false),
        (1.0 + h * h).sqrt(),
        "plain h 0.8",
    );
}

#[test]
fn shrinking_roughening_keeps_the_components_mean_and_spread() {
    for h in [0.35, 0.8] {
        assert_spread(
            RougheningKernel::new(h, true),
            1.0,
            &format!("shrinking h {h}"),
        );
    }
}

#[test]
fn a_bandwidth_of_one_with_shrinkage_redraws_each_copy_from_the_component() {
    // a = 0: every copy is pulled onto the mean, then drawn with the component's own spread.
    let offsets = roughened_offsets(RougheningKernel::new(1.0, true));
    let (_, std_x) = mean_and_std(&offsets[0]);
    assert!(
        (std_x / SIGMA_X_M - 1.0).abs() < TOLERANCE,
        "{}",
        std_x / SIGMA_X_M
    );
}
