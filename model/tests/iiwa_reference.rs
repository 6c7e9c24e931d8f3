//! The iiwa 7 R800 model against the reference values of `docs/robot-model.md` (computed from
//! the same published figures by an independent implementation).

use std::f64::consts::PI;
use std::path::PathBuf;

use model::{JointVector, RobotModel};
use nalgebra::{Point3, SMatrix, Vector3};

fn iiwa() -> RobotModel {
    let urdf = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/robots/iiwa7_r800.urdf");
    RobotModel::from_urdf_file(&urdf, "iiwa_link_ee").expect("the shipped URDF loads")
}

fn q(values: [f64; 7]) -> JointVector {
    iiwa().joint_vector(&values)
}

const Q_A: [f64; 7] = [0.0, PI / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0];
const Q_B: [f64; 7] = [0.0, PI / 4.0, 0.0, -PI / 2.0, 0.0, PI / 4.0, 0.0];
const Q_C: [f64; 7] = [0.3, -0.5, 0.7, 1.2, -0.4, 0.9, 1.1];

fn assert_close(what: &str, got: &[f64], want: &[f64], tolerance: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tolerance,
            "{what}[{i}]: got {g:.6}, want {w:.6} (tolerance {tolerance})"
        );
    }
}

#[test]
fn chain_has_seven_joints_and_the_published_mass() {
    let robot = iiwa();
    assert_eq!(robot.dof(), 7);
    let moving: f64 = robot.links().iter().map(|l| l.inertial.mass_kg).sum();
    let total = moving + robot.base().inertial.mass_kg;
    assert!((total - 23.9).abs() < 1e-5, "total mass {total}");
    assert!((moving - 19.044).abs() < 1e-3, "moving mass {moving}");
}

#[test]
fn joint_axes_at_zero_match_the_reference() {
    let robot = iiwa();
    let poses = robot.forward(&JointVector::zeros());
    let points = [
        [0.0, 0.0, 0.1475],
        [0.0, -0.0105, 0.34],
        [0.0, 0.0, 0.5475],
        [0.0, 0.0105, 0.74],
        [0.0, 0.0, 0.9475],
        [0.0, -0.0707, 1.14],
        [0.0, 0.0, 1.231],
    ];
    let axes = [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    for i in 0..7 {
        assert_close(
            "axis point",
            poses.origin_world_m[i].coords.as_slice(),
            &points[i],
            1e-9,
        );
        assert_close(
            "axis direction",
            poses.axis_world[i].as_slice(),
            &axes[i],
            1e-12,
        );
    }
    let flange = poses.pose_world_flange;
    assert_close(
        "flange at 0",
        flange.translation.vector.as_slice(),
        &[0.0, 0.0, 1.266],
        1e-9,
    );
    assert!(flange.rotation.angle() < 1e-12);
}

#[test]
fn flange_positions_match_the_reference() {
    let robot = iiwa();
    let cases = [
        (Q_A, [0.92600, 0.00000, 0.34000]),
        (Q_B, [0.56569, 0.00000, 0.21400]),
        (Q_C, [-0.45810, -0.45089, 0.77797]),
    ];
    for (config, want) in cases {
        let poses = robot.forward(&q(config));
        let got = poses.pose_world_flange.translation.vector;
        assert_close("flange position", got.as_slice(), &want, 6e-6);
    }
}

#[test]
fn gravity_torques_match_the_reference() {
    let robot = iiwa();
    let cases = [
        (Q_A, [0.000, -65.255, -0.439, 18.529, -0.440, -0.383, 0.000]),
        (Q_B, [0.000, -45.871, -0.311, 12.831, -0.311, 0.000, 0.000]),
        (Q_C, [0.000, 36.823, 5.472, -17.483, 0.464, 0.245, 0.000]),
    ];
    for (config, want) in cases {
        let tau = robot.gravity_torques(&robot.forward(&q(config)));
        assert_close("g(q)", &tau.as_slice()[..7], &want, 6e-4);
        assert_close("g(q) padding", &tau.as_slice()[7..], &[0.0, 0.0], 0.0);
    }
}

const M_ZERO: [[f64; 7]; 7] = [
    [
        0.05974, 0.03804, 0.03494, -0.02013, 0.01014, 0.00031, 0.00030,
    ],
    [
        0.03804, 3.93740, 0.04242, -1.41361, 0.03368, 0.04115, 0.00000,
    ],
    [
        0.03494, 0.04242, 0.03494, -0.02013, 0.01014, 0.00031, 0.00030,
    ],
    [
        -0.02013, -1.41361, -0.02013, 0.65808, -0.01575, -0.02552, 0.00000,
    ],
    [
        0.01014, 0.03368, 0.01014, -0.01575, 0.01014, 0.00031, 0.00030,
    ],
    [
        0.00031, 0.04115, 0.00031, -0.02552, 0.00031, 0.00988, 0.00000,
    ],
    [
        0.00030, 0.00000, 0.00030, 0.00000, 0.00030, 0.00000, 0.00030,
    ],
];

const M_QC: [[f64; 7]; 7] = [
    [
        1.65153, 0.40963, 0.82966, 0.28501, -0.01766, -0.00122, 0.00023,
    ],
    [
        0.40963, 2.72426, 0.61521, -0.69026, 0.00878, 0.02910, -0.00013,
    ],
    [
        0.82966, 0.61521, 0.57585, -0.00912, -0.00219, 0.00739, 0.00027,
    ],
    [
        0.28501, -0.69026, -0.00912, 0.64604, -0.02016, -0.01796, 0.00009,
    ],
    [
        -0.01766, 0.00878, -0.00219, -0.02016, 0.01334, 0.00019, 0.00019,
    ],
    [
        -0.00122, 0.02910, 0.00739, -0.01796, 0.00019, 0.00988, 0.00000,
    ],
    [
        0.00023, -0.00013, 0.00027, 0.00009, 0.00019, 0.00000, 0.00030,
    ],
];

#[test]
fn mass_matrix_matches_the_reference() {
    let robot = iiwa();
    for (config, want) in [([0.0; 7], M_ZERO), (Q_C, M_QC)] {
        let mass = robot.mass_matrix(&robot.forward(&q(config)));
        for r in 0..7 {
            let row: Vec<f64> = (0..7).map(|c| mass[(r, c)]).collect();
            assert_close(&format!("M row {r}"), &row, &want[r], 6e-6);
        }
        assert_eq!(mass[(7, 7)], 1.0, "padding keeps M invertible");
        assert_eq!(mass[(7, 0)], 0.0);
    }
}

/// Orientation difference as a rotation vector, for finite differences.
fn rotation_delta(a: &nalgebra::Isometry3<f64>, b: &nalgebra::Isometry3<f64>) -> Vector3<f64> {
    (b.rotation * a.rotation.inverse()).scaled_axis()
}

#[test]
fn tool_jacobian_matches_finite_differences() {
    let robot = iiwa();
    let q0 = q(Q_C);
    let jacobian = robot.tool_jacobian(&robot.forward(&q0));
    let h = 1e-6;
    for j in 0..7 {
        let mut plus = q0;
        let mut minus = q0;
        plus[j] += h;
        minus[j] -= h;
        let (p, m) = (robot.forward(&plus), robot.forward(&minus));
        let dv =
            (p.pose_world_tcp.translation.vector - m.pose_world_tcp.translation.vector) / (2.0 * h);
        let dw = rotation_delta(&m.pose_world_tcp, &p.pose_world_tcp) / (2.0 * h);
        for k in 0..3 {
            assert!((jacobian[(k, j)] - dv[k]).abs() < 1e-7, "J_v[{k},{j}]");
            assert!((jacobian[(3 + k, j)] - dw[k]).abs() < 1e-7, "J_w[{k},{j}]");
        }
    }
}

#[test]
fn jdot_qdot_matches_finite_differences() {
    let robot = iiwa();
    let q0 = q(Q_C);
    let qd = q([0.4, -0.3, 0.8, 0.5, -1.1, 0.7, 1.3]);
    let analytic = robot.tool_jdot_qdot(&robot.forward(&q0), &qd);
    let h = 1e-6;
    let j_plus = robot.tool_jacobian(&robot.forward(&(q0 + qd * h)));
    let j_minus = robot.tool_jacobian(&robot.forward(&(q0 - qd * h)));
    let numeric = (j_plus - j_minus) / (2.0 * h) * qd;
    for k in 0..6 {
        assert!(
            (analytic[k] - numeric[k]).abs() < 1e-6,
            "row {k}: analytic {} numeric {}",
            analytic[k],
            numeric[k]
        );
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy() {
    let robot = iiwa();
    let potential = |config: &JointVector| {
        let poses = robot.forward(config);
        robot
            .links()
            .iter()
            .enumerate()
            .map(|(i, link)| {
                let com = poses.pose_world_link[i] * Point3::from(link.inertial.com_m);
                -link.inertial.mass_kg * robot.gravity_world_m_s2().dot(&com.coords)
            })
            .sum::<f64>()
    };
    let q0 = q([0.2, 0.9, -0.4, -1.1, 0.6, 0.3, -0.8]);
    let tau = robot.gravity_torques(&robot.forward(&q0));
    let h = 1e-6;
    for j in 0..7 {
        let mut plus = q0;
        let mut minus = q0;
        plus[j] += h;
        minus[j] -= h;
        let numeric = (potential(&plus) - potential(&minus)) / (2.0 * h);
        assert!(
            (tau[j] - numeric).abs() < 1e-6,
            "g[{j}]: {} vs {numeric}",
            tau[j]
        );
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let robot = iiwa();
    let mass = robot.mass_matrix(&robot.forward(&q(Q_B)));
    let mass7: SMatrix<f64, 7, 7> = mass.fixed_view::<7, 7>(0, 0).into_owned();
    assert!((mass7 - mass7.transpose()).amax() < 1e-14);
    assert!(mass7.cholesky().is_some());
}

#[test]
fn armature_adds_to_the_diagonal() {
    let mut robot = iiwa();
    let before = robot.mass_matrix(&robot.forward(&q(Q_C)));
    robot
        .set_armature(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
        .unwrap();
    let after = robot.mass_matrix(&robot.forward(&q(Q_C)));
    let diff = after - before;
    for i in 0..7 {
        assert!((diff[(i, i)] - (i + 1) as f64).abs() < 1e-12);
    }
    assert!(
        robot.set_armature(&[1.0; 6]).is_err(),
        "wrong length is refused"
    );
    assert!(
        robot.set_armature(&[-1.0; 7]).is_err(),
        "negative armature is refused"
    );
}
