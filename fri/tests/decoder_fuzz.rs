//! Property tests of the decoder over arbitrary and mutated bytes: it never panics, whatever it
//! accepts prost reads the same way, and it reads every well-formed message prost writes.

use fri::decode::decode_monitor;
use fri::messages::{Joints, MONITOR_MESSAGE_ID, Monitor};
use fri::schema;
use fri::wire::framing::Framing;
use proptest::prelude::*;
use prost::Message;

fn joints_of(values: &Option<schema::JointValues>) -> Option<Vec<f64>> {
    values.as_ref().map(|j| j.value.clone())
}

fn own_joints(values: &Option<Joints>) -> Option<Vec<f64>> {
    values.as_ref().map(|j| j.as_slice().to_vec())
}

/// What both decoders must agree on.
fn assert_agree(own: &Monitor, theirs: &schema::FriMonitoringMessage) {
    assert_eq!(own.header.sequence_counter, theirs.header.sequence_counter);
    assert_eq!(
        own.header.reflected_sequence_counter,
        theirs.header.reflected_sequence_counter
    );
    match (&own.connection_info, &theirs.connection_info) {
        (Some(a), Some(b)) => {
            assert_eq!(a.session_state.code() as i32, b.session_state);
            assert_eq!(a.quality.code() as i32, b.quality);
            assert_eq!(a.send_period_ms, b.send_period);
            assert_eq!(a.receive_multiplier, b.receive_multiplier);
        }
        (None, None) => {}
        other => panic!("connection info differs: {other:?}"),
    }
    let (own_data, data) = (
        own.monitor_data.unwrap_or_default(),
        theirs.monitor_data.clone(),
    );
    let data = data.unwrap_or_default();
    let same = |a: Option<Vec<f64>>, b: Option<Vec<f64>>| {
        assert_eq!(
            a.map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
            b.map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        );
    };
    same(
        own_joints(&own_data.measured_joint_position),
        joints_of(&data.measured_joint_position),
    );
    same(
        own_joints(&own_data.measured_torque),
        joints_of(&data.measured_torque),
    );
    let ipo = theirs.ipo_data.clone().unwrap_or_default();
    same(
        own_joints(&own.ipo_data.unwrap_or_default().joint_position),
        joints_of(&ipo.joint_position),
    );
}

fn joint_values() -> impl Strategy<Value = Option<schema::JointValues>> {
    prop::option::of(
        prop::collection::vec(any::<f64>(), 0..=7).prop_map(|value| schema::JointValues { value }),
    )
}

prop_compose! {
    fn monitoring_message()(
        seq in any::<u32>(),
        reflected in any::<u32>(),
        state in 0i32..5,
        quality in 0i32..4,
        send_period in prop::option::of(any::<u32>()),
        multiplier in prop::option::of(any::<u32>()),
        measured in joint_values(),
        torque in joint_values(),
        ipo in joint_values(),
        with_connection in any::<bool>(),
        mode in prop::option::of(0i32..5),
    ) -> schema::FriMonitoringMessage {
        schema::FriMonitoringMessage {
            header: schema::MessageHeader {
                message_identifier: MONITOR_MESSAGE_ID,
                sequence_counter: seq,
                reflected_sequence_counter: reflected,
            },
            connection_info: with_connection.then_some(schema::ConnectionInfo {
                session_state: state,
                quality,
                send_period,
                receive_multiplier: multiplier,
            }),
            monitor_data: Some(schema::MessageMonitorData {
                measured_joint_position: measured,
                measured_torque: torque,
                ..Default::default()
            }),
            ipo_data: Some(schema::MessageIpoData {
                joint_position: ipo,
                client_command_mode: mode,
                ..Default::default()
            }),
            ..Default::default()
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_bytes_never_panic_and_agree_when_accepted(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let _ = Framing::LengthCrc.unframe(&bytes);
        let _ = Framing::detect(&bytes);
        if let Ok(own) = decode_monitor(&bytes) {
            let theirs = schema::FriMonitoringMessage::decode(&bytes[..])
                .expect("prost reads what the strict decoder accepts");
            assert_agree(&own, &theirs);
        }
    }

    #[test]
    fn every_message_prost_writes_is_read_alike(message in monitoring_message()) {
        let bytes = message.encode_to_vec();
        let own = decode_monitor(&bytes).expect("a well-formed message decodes");
        assert_agree(&own, &message);
    }

    #[test]
    fn mutated_messages_never_panic(message in monitoring_message(), flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4)) {
        let mut bytes = message.encode_to_vec();
        for (index, mask) in flips {
            let i = index.index(bytes.len());
            bytes[i] ^= mask;
        }
        if let Ok(own) = decode_monitor(&bytes) {
            let theirs = schema::FriMonitoringMessage::decode(&bytes[..])
                .expect("prost reads what the strict decoder accepts");
            assert_agree(&own, &theirs);
        }
    }
}
