//! The wire contract's layouts, validators and service names.

use core::mem::{align_of, size_of};

use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use proptest::prelude::*;
use shm_types::*;

#[test]
fn layouts_are_pinned() {
    assert_eq!(size_of::<MsgHeader>(), 24);
    assert_eq!(size_of::<JointState>(), 184);
    assert_eq!(size_of::<JointCommand>(), 280);
    assert_eq!(size_of::<StepRecord>(), 24 + 184 + 280);
    assert_eq!(size_of::<GmmComponent>(), 256);
    assert_eq!(size_of::<Belief>(), 64 + 4 * 256);
    assert_eq!(size_of::<ControllerChoice>(), 48 + 4 * 64);
    assert_eq!(size_of::<GroundTruth>(), 280);
    assert_eq!(size_of::<Health>(), 104);
    assert_eq!(size_of::<SimControl>(), 40);
    for align in [
        align_of::<JointState>(),
        align_of::<JointCommand>(),
        align_of::<Belief>(),
        align_of::<ControllerChoice>(),
        align_of::<GroundTruth>(),
        align_of::<Health>(),
        align_of::<StepRecord>(),
    ] {
        assert_eq!(align, 8);
    }
    assert_eq!(core::mem::offset_of!(JointState, header), 0);
    assert_eq!(core::mem::offset_of!(JointState, q_rad), 40);
    assert_eq!(core::mem::offset_of!(JointCommand, q_d_rad), 40);
}

#[test]
fn type_names_carry_the_layout_version() {
    // SAFETY: reading the type name has no preconditions; the trait marks it unsafe only
    // because implementors must keep it unique.
    let names = unsafe {
        [
            JointState::type_name(),
            JointCommand::type_name(),
            StepRecord::type_name(),
            Belief::type_name(),
            ControllerChoice::type_name(),
            GroundTruth::type_name(),
            Health::type_name(),
            SimControl::type_name(),
        ]
    };
    for name in names {
        assert!(
            name.starts_with("proprio.") && name.ends_with(".v1"),
            "{name}"
        );
    }
}

#[test]
fn joint_state_rejects_non_finite_and_oversized_input() {
    assert!(JointState::new(1, 0, 0, &[0.1; 7], None).is_ok());
    let nan = JointState::new(1, 0, 0, &[0.0, f64::NAN], None);
    assert_eq!(
        nan,
        Err(MessageError::NonFinite {
            field: "q_rad",
            index: 1
        })
    );
    let inf_tau = JointState::new(1, 0, 0, &[0.0; 2], Some(&[0.0, f64::INFINITY]));
    assert_eq!(
        inf_tau,
        Err(MessageError::NonFinite {
            field: "tau_nm",
            index: 1
        })
    );
    assert!(matches!(
        JointState::new(1, 0, 0, &[0.0; MAX_JOINTS + 1], None),
        Err(MessageError::TooLong { .. })
    ));
    assert!(matches!(
        JointState::new(1, 0, 0, &[0.0; 3], Some(&[0.0; 2])),
        Err(MessageError::Inconsistent { .. })
    ));
}

#[test]
fn a_never_written_sample_does_not_validate() {
    assert!(matches!(
        JointState::zeroed().validate(),
        Err(MessageError::LayoutVersion { found: 0, .. })
    ));
    assert!(JointCommand::zeroed().validate().is_err());
    assert!(Belief::zeroed().validate().is_err());
    assert!(ControllerChoice::zeroed().validate().is_err());
}

#[test]
fn validate_catches_corruption_after_construction() {
    let mut state = JointState::new(3, 10, 0, &[0.5; 7], None).unwrap();
    state.q_rad[6] = f64::NEG_INFINITY;
    assert_eq!(
        state.validate(),
        Err(MessageError::NonFinite {
            field: "q_rad",
            index: 6
        })
    );
    state.q_rad[6] = 0.0;
    state.n_joints = 99;
    assert!(matches!(
        state.validate(),
        Err(MessageError::TooLong { .. })
    ));
    state.n_joints = 7;
    state.header.kind = MessageKind::Belief as u16;
    assert!(matches!(
        state.validate(),
        Err(MessageError::WrongKind { .. })
    ));
}

#[test]
fn command_answers_its_state_and_checks_its_parts() {
    let state = JointState::new(41, 1234, 2, &[0.0; 7], None).unwrap();
    let cmd = JointCommand::new(
        7,
        &state,
        CommandMode::Track,
        &[0.1; 7],
        &[0.0; 7],
        &[0.0; 7],
    )
    .unwrap();
    assert_eq!(cmd.answers_seq, 41);
    assert_eq!(cmd.header.stamp_ns, 1234);
    assert!(cmd.validate().is_ok());
    let record = StepRecord::new(&state, &cmd).unwrap();
    assert!(record.validate().is_ok());
    let other = JointState::new(42, 1239, 2, &[0.0; 7], None).unwrap();
    assert!(StepRecord::new(&other, &cmd).is_err());
    let mut bad = cmd;
    bad.mode = 77;
    assert_eq!(
        bad.validate(),
        Err(MessageError::UnknownCode {
            field: "mode",
            code: 77
        })
    );
    assert!(
        JointCommand::new(
            8,
            &state,
            CommandMode::Safe,
            &[0.1; 7],
            &[f64::NAN; 7],
            &[0.0; 7]
        )
        .is_err()
    );
}

fn two_mode_belief() -> Belief {
    let mut belief = Belief::zeroed();
    belief.header = MsgHeader::new(MessageKind::Belief, 1, 0);
    belief.n_components = 2;
    belief.n_joints = 7;
    belief.n_particles = 300;
    belief.effective_sample_size = 150.0;
    belief.entropy_upper_bound_nat = -3.0;
    for (i, heft) in [0.3, 0.7].into_iter().enumerate() {
        let c = &mut belief.components[i];
        c.heft = heft;
        c.orientation_wxyz = [1.0, 0.0, 0.0, 0.0];
        c.var_position_m2 = [1e-4; 3];
    }
    belief
}

#[test]
fn belief_checks_hefts_quaternions_and_variances() {
    assert_eq!(two_mode_belief().validate(), Ok(()));
    let mut b = two_mode_belief();
    b.components[1].heft = 0.6;
    assert!(matches!(
        b.validate(),
        Err(MessageError::Inconsistent { .. })
    ));
    let mut b = two_mode_belief();
    b.components[0].orientation_wxyz = [0.9, 0.0, 0.0, 0.0];
    assert!(matches!(
        b.validate(),
        Err(MessageError::OutOfRange {
            field: "orientation_wxyz",
            ..
        })
    ));
    let mut b = two_mode_belief();
    b.components[0].var_orientation_rad2[2] = -1e-9;
    assert!(matches!(b.validate(), Err(MessageError::OutOfRange { .. })));
    let mut b = two_mode_belief();
    b.components[1].q_robot_rad[3] = f64::NAN;
    assert!(matches!(b.validate(), Err(MessageError::NonFinite { .. })));
    let mut b = two_mode_belief();
    b.effective_sample_size = 301.0;
    assert!(b.validate().is_err());
}

#[test]
fn controller_choice_index_must_be_in_range() {
    assert!(ControllerChoice::new(1, 0, 1, 3, 8, None).is_ok());
    assert!(ControllerChoice::new(1, 0, 1, 8, 8, None).is_err());
    assert!(ControllerChoice::new(1, 0, 1, 0, (MAX_CONTROLLERS + 1) as u32, None).is_err());
    assert!(ControllerChoice::new(1, 0, 1, 0, 2, Some(&[0.0, f32::NAN])).is_err());
    let with_q = ControllerChoice::new(1, 0, 1, 1, 2, Some(&[-3.0, -2.0])).unwrap();
    assert_eq!(with_q.q_values_valid, 1);
}

#[test]
fn sim_control_and_health_decode_their_codes() {
    assert_eq!(
        SimControl::reset(1, 0, 99).validate(),
        Ok(SimCommand::Reset)
    );
    let mut bad = SimControl::reset(1, 0, 99);
    bad.command = 5;
    assert!(bad.validate().is_err());
    let health = Health::new(ProcessKind::RtLoop, ProcessState::Degraded, 1, 0);
    assert!(health.validate().is_ok());
    let mut bad = health;
    bad.source = 0;
    assert!(bad.validate().is_err());
}

#[test]
fn service_names_use_the_prefix() {
    let name = service_name(DEFAULT_PREFIX, Channel::JointState).unwrap();
    assert_eq!(name.as_str(), "proprio/joint_state");
    let other = service_name("lab-b_2", Channel::Health(ProcessKind::Estimator)).unwrap();
    assert_eq!(other.as_str(), "lab-b_2/health/estimator");
    assert_eq!(
        service_name("", Channel::Belief),
        Err(ServiceNameError::Empty)
    );
    assert_eq!(
        service_name("a/b", Channel::Belief),
        Err(ServiceNameError::BadCharacter { index: 1 })
    );
    assert_eq!(
        service_name("-x", Channel::Belief),
        Err(ServiceNameError::BadCharacter { index: 0 })
    );
    let long = "p".repeat(MAX_PREFIX_LEN);
    assert!(service_name(&long, Channel::Health(ProcessKind::PolicyHost)).is_ok());
    let too_long = "p".repeat(MAX_PREFIX_LEN + 1);
    assert!(matches!(
        service_name(&too_long, Channel::Belief),
        Err(ServiceNameError::TooLong { .. })
    ));
}

/// Reinterprets arbitrary bytes as a message, as a peer's corrupted sample would arrive.
fn from_bytes<T: Copy>(bytes: &[u8]) -> T {
    assert!(bytes.len() >= size_of::<T>());
    // SAFETY: every message type consists only of integers and floats (crate contract), so any
    // bit pattern is a valid value; read_unaligned handles the alignment of the byte buffer.
    unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(7),
        ..ProptestConfig::default()
    })]
    #[test]
    fn new_accepts_exactly_the_finite_inputs(q in proptest::collection::vec(any::<f64>(), 0..=MAX_JOINTS)) {
        let result = JointState::new(1, 0, 0, &q, None);
        prop_assert_eq!(result.is_ok(), q.iter().all(|v| v.is_finite()));
        if let Ok(state) = result {
            prop_assert!(state.validate().is_ok());
            prop_assert_eq!(state.q(), &q[..]);
        }
    }

    #[test]
    fn validate_never_panics_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 1100)) {
        let _ = from_bytes::<JointState>(&bytes).validate();
        let _ = from_bytes::<JointCommand>(&bytes).validate();
        let _ = from_bytes::<StepRecord>(&bytes).validate();
        let _ = from_bytes::<Belief>(&bytes).validate();
        let _ = from_bytes::<ControllerChoice>(&bytes).validate();
        let _ = from_bytes::<GroundTruth>(&bytes).validate();
        let _ = from_bytes::<Health>(&bytes).validate();
        let _ = from_bytes::<SimControl>(&bytes).validate();
    }
}
