//! The feature layout on hand-made beliefs.

use std::path::PathBuf;

use model::task::Task;
use policy_host::features::{
    FEATURE_LIMIT, FeatureError, FeatureLayout, LOG_VARIANCE_CENTRE, LOG_VARIANCE_SCALE,
};
use shm_types::{Belief, MessageKind, MsgHeader};

fn cube_task() -> Task {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/cube-on-table.toml");
    Task::load(&path).expect("shipped task")
}

/// Two components: the first at the prior's first mode with known spreads, the second 5 cm
/// along +x and yawed by 0.1 rad.
fn belief() -> Belief {
    let mut b = Belief::zeroed();
    b.header = MsgHeader::new(MessageKind::Belief, 4, 20_000_000);
    b.source_state_seq = 4;
    b.n_components = 2;
    b.n_joints = 7;
    b.n_particles = 300;
    b.effective_sample_size = 120.0;
    for (i, c) in b.components.iter_mut().take(2).enumerate() {
        c.heft = if i == 0 { 0.75 } else { 0.25 };
        c.q_robot_rad[..7].copy_from_slice(&[0.1, 0.6, 0.0, -1.6, 0.0, 0.9, i as f64]);
        c.position_m = [0.6 + 0.05 * i as f64, 0.12, 0.04];
        let half_yaw = 0.05 * i as f64;
        c.orientation_wxyz = [half_yaw.cos(), 0.0, 0.0, half_yaw.sin()];
        c.var_q_robot_rad2[..7].fill(1e-4);
        c.var_position_m2 = [1e-4, 4e-4, 1e-6];
        c.var_orientation_rad2 = [1e-6, 1e-6, 0.04];
    }
    b
}

#[test]
fn the_layout_has_2n_plus_13_values_per_component() {
    let layout = FeatureLayout::of(&cube_task(), 7, 2);
    assert_eq!(layout.per_component(), 27);
    assert_eq!(layout.belief_len(), 54);
    assert_eq!(layout.point_len(), 13);
}

#[test]
fn components_are_written_in_the_documented_layout() {
    let layout = FeatureLayout::of(&cube_task(), 7, 2);
    let mut out = vec![f32::NAN; layout.belief_len()];
    layout.write_belief(&belief(), &mut out).unwrap();
    assert!(out.iter().all(|v| v.is_finite()));
    let (first, second) = out.split_at(27);
    assert_eq!(first[0], 0.75);
    assert_eq!(second[0], 0.25);
    assert_eq!(&first[1..8], &[0.1, 0.6, 0.0, -1.6, 0.0, 0.9, 0.0]);
    // The first component sits at the reference: zero position and orientation features.
    assert!(
        first[8..14].iter().all(|v| v.abs() < 1e-6),
        "{:?}",
        &first[8..14]
    );
    // The second: 5 cm is half a position unit along x, and its yaw is 0.1 rad.
    assert!((second[8] - 0.5).abs() < 1e-6, "{}", second[8]);
    assert!((second[13] - 0.1).abs() < 1e-6, "{}", second[13]);
    // Log variances: 1e-4 maps to 0; 0.04 maps to ln(400)/4.
    let log_feature = |v: f64| ((v.ln() - LOG_VARIANCE_CENTRE) / LOG_VARIANCE_SCALE) as f32;
    assert!(first[14..21].iter().all(|v| v.abs() < 1e-6));
    assert!((first[22] - log_feature(4e-4)).abs() < 1e-6);
    assert!((first[26] - log_feature(0.04)).abs() < 1e-6);
}

#[test]
fn a_mode_that_left_the_scene_is_clamped_to_the_feature_limit() {
    let layout = FeatureLayout::of(&cube_task(), 7, 2);
    let mut fallen = belief();
    // Particles of a cube pushed off the table, 28 m below it (seen in rollouts), with a
    // spread no estimator should report.
    fallen.components[1].position_m[2] = -28.0;
    fallen.components[1].var_position_m2[2] = 1e20;
    let mut out = vec![f32::NAN; layout.belief_len()];
    layout.write_belief(&fallen, &mut out).unwrap();
    let second = &out[27..];
    assert_eq!(second[8 + 2], -FEATURE_LIMIT, "the fallen mode's height");
    assert_eq!(second[14 + 7 + 2], FEATURE_LIMIT, "its height variance");
    // The rest of the belief is as it was.
    let mut plain = vec![f32::NAN; layout.belief_len()];
    layout.write_belief(&belief(), &mut plain).unwrap();
    assert_eq!(out[..27], plain[..27]);
    let mut point = vec![f32::NAN; layout.point_len()];
    let far = nalgebra::Isometry3::translation(0.6, 0.12, -28.0);
    layout.write_point(&[0.0; 7], &far, &mut point);
    assert_eq!(point[7 + 2], -FEATURE_LIMIT);
}

#[test]
fn a_belief_of_another_shape_is_refused() {
    let layout = FeatureLayout::of(&cube_task(), 7, 2);
    let mut out = vec![0.0; layout.belief_len()];
    let mut one = belief();
    one.n_components = 1;
    one.components[0].heft = 1.0;
    one.components[1] = shm_types::GmmComponent::zeroed();
    assert_eq!(
        layout.write_belief(&one, &mut out),
        Err(FeatureError::Components {
            found: 1,
            expected: 2
        })
    );
    let six = FeatureLayout::of(&cube_task(), 6, 2);
    assert!(matches!(
        six.write_belief(&belief(), &mut out),
        Err(FeatureError::Joints { found: 7, .. })
    ));
}

#[test]
fn an_invalid_belief_is_refused() {
    let layout = FeatureLayout::of(&cube_task(), 7, 2);
    let mut out = vec![0.0; layout.belief_len()];
    let mut bad = belief();
    bad.components[1].position_m[2] = f64::NAN;
    assert!(matches!(
        layout.write_belief(&bad, &mut out),
        Err(FeatureError::Invalid(_))
    ));
}
