//! Byte-exact against `../shared/reference/fri-vectors.json` (copied to `tests/data/`): the
//! bridge's own codec and the prost schema, both framings.

use fri::decode::decode_monitor;
use fri::encode::encode_command;
use fri::messages::{
    COMMAND_MESSAGE_ID, ClientCommandMode, Command, Header, Joints, MAX_DATAGRAM_BYTES,
    MONITOR_MESSAGE_ID, OverlayType, Quality, SessionState,
};
use fri::schema;
use fri::session::{CommandMode, Session};
use fri::wire::DecodeError;
use fri::wire::framing::{Framing, FramingError};
use prost::Message;

const Q: [f64; 7] = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];

fn vector(name: &str) -> Vec<u8> {
    let text = include_str!("data/fri-vectors.json");
    let json: serde_json::Value = serde_json::from_str(text).unwrap();
    let hex = json[name]
        .as_str()
        .unwrap_or_else(|| panic!("no vector {name}"));
    (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
        .collect()
}

fn command_of_vector() -> Command {
    let mut command = Command::header_only(Header {
        message_identifier: COMMAND_MESSAGE_ID,
        sequence_counter: 6,
        reflected_sequence_counter: 7,
    });
    command.joint_position = Some(Joints::full(Q));
    command
}

#[test]
fn own_decoder_reads_the_monitoring_vector() {
    let monitor = decode_monitor(&vector("monitor_payload_hex")).unwrap();
    assert_eq!(monitor.header.message_identifier, MONITOR_MESSAGE_ID);
    assert_eq!(monitor.header.sequence_counter, 7);
    assert_eq!(monitor.header.reflected_sequence_counter, 6);
    let connection = monitor.connection_info.unwrap();
    assert_eq!(connection.session_state, SessionState::CommandingActive);
    assert_eq!(connection.quality, Quality::Excellent);
    // The vector's bytes say sendPeriod 1 (0x18 0x01), though its description says 5 ms.
    assert_eq!(connection.send_period_ms, Some(1));
    assert_eq!(connection.receive_multiplier, Some(1));
    let ipo = monitor.ipo_data.unwrap();
    assert_eq!(ipo.joint_position.unwrap().as_slice(), &Q);
    assert_eq!(
        ipo.client_command_mode,
        Some(ClientCommandMode::JointPosition)
    );
    assert_eq!(ipo.overlay_type, Some(OverlayType::Joint));
}

#[test]
fn prost_schema_encodes_the_monitoring_vector_byte_for_byte() {
    let message = schema::FriMonitoringMessage {
        header: schema::MessageHeader {
            message_identifier: MONITOR_MESSAGE_ID,
            sequence_counter: 7,
            reflected_sequence_counter: 6,
        },
        connection_info: Some(schema::ConnectionInfo {
            session_state: schema::FriSessionState::CommandingActive as i32,
            quality: schema::FriConnectionQuality::Excellent as i32,
            send_period: Some(1),
            receive_multiplier: Some(1),
        }),
        ipo_data: Some(schema::MessageIpoData {
            joint_position: Some(schema::JointValues { value: Q.to_vec() }),
            client_command_mode: Some(schema::ClientCommandMode::JointPosition as i32),
            overlay_type: Some(schema::OverlayType::Joint as i32),
            ..Default::default()
        }),
        ..Default::default()
    };
    assert_eq!(message.encode_to_vec(), vector("monitor_payload_hex"));
    let decoded = schema::FriMonitoringMessage::decode(&vector("monitor_payload_hex")[..]).unwrap();
    assert_eq!(decoded, message);
}

#[test]
fn own_encoder_writes_the_command_vector_in_both_framings() {
    let mut buf = [0u8; MAX_DATAGRAM_BYTES];
    let len = encode_command(&command_of_vector(), Framing::Bare, &mut buf).unwrap();
    assert_eq!(&buf[..len], &vector("command_payload_hex")[..]);
    let len = encode_command(&command_of_vector(), Framing::LengthCrc, &mut buf).unwrap();
    assert_eq!(&buf[..len], &vector("command_framed_2_7_hex")[..]);
    assert_eq!(
        len,
        77 + 8,
        "a joint-position command is 77 bytes plus the frame"
    );
}

#[test]
fn prost_schema_agrees_with_the_command_vector() {
    let decoded = schema::FriCommandMessage::decode(&vector("command_payload_hex")[..]).unwrap();
    assert_eq!(decoded.header.sequence_counter, 6);
    assert_eq!(decoded.header.reflected_sequence_counter, 7);
    let q = decoded
        .command_data
        .as_ref()
        .unwrap()
        .joint_position
        .as_ref()
        .unwrap();
    assert_eq!(q.value, Q);
    assert_eq!(decoded.encode_to_vec(), vector("command_payload_hex"));
}

#[test]
fn wrench_is_packed_in_both_codecs() {
    let wrench = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3];
    let mut command = Command::header_only(Header {
        message_identifier: COMMAND_MESSAGE_ID,
        sequence_counter: 0,
        reflected_sequence_counter: 0,
    });
    command.wrench = Some(wrench);
    let mut buf = [0u8; MAX_DATAGRAM_BYTES];
    let len = encode_command(&command, Framing::Bare, &mut buf).unwrap();
    assert_eq!(&buf[..len], &vector("wrench_command_payload_hex")[..]);
    let decoded =
        schema::FriCommandMessage::decode(&vector("wrench_command_payload_hex")[..]).unwrap();
    let element = &decoded
        .command_data
        .unwrap()
        .cartesian_wrench_feed_forward
        .unwrap()
        .element;
    assert_eq!(element, &wrench);
}

#[test]
fn framing_is_detected_and_checked() {
    let framed = vector("monitor_framed_2_7_hex");
    let bare = vector("monitor_payload_hex");
    assert_eq!(Framing::detect(&framed), Framing::LengthCrc);
    assert_eq!(Framing::detect(&bare), Framing::Bare);
    assert_eq!(Framing::LengthCrc.unframe(&framed).unwrap(), &bare[..]);
    // Our own framing of the payload gives the vector's frame.
    let mut buf = vec![0u8; bare.len() + 8];
    buf[4..4 + bare.len()].copy_from_slice(&bare);
    let len = Framing::LengthCrc.finish(&mut buf, bare.len()).unwrap();
    assert_eq!(&buf[..len], &framed[..]);
    // A framed datagram is not a bare message, and a bare one is not a frame.
    assert!(decode_monitor(&framed).is_err());
    assert!(Framing::LengthCrc.unframe(&bare).is_err());
}

#[test]
fn a_bad_crc_or_length_is_rejected_with_its_reason() {
    let mut framed = vector("monitor_framed_2_7_hex");
    let last = framed.len() - 1;
    framed[last] ^= 1;
    assert!(matches!(
        Framing::LengthCrc.unframe(&framed),
        Err(FramingError::BadCrc { .. })
    ));
    let framed = vector("monitor_framed_2_7_hex");
    assert!(matches!(
        Framing::LengthCrc.unframe(&framed[..framed.len() - 1]),
        Err(FramingError::LengthMismatch {
            declared: 92,
            available: 91
        })
    ));
    assert_eq!(
        Framing::LengthCrc.unframe(&framed[..5]),
        Err(FramingError::TooShort { len: 5 })
    );
}

#[test]
fn wrong_identifier_and_missing_fields_are_rejected() {
    let command = vector("command_payload_hex");
    assert_eq!(
        decode_monitor(&command),
        Err(DecodeError::WrongIdentifier {
            found: COMMAND_MESSAGE_ID,
            expected: MONITOR_MESSAGE_ID
        })
    );
    // Header without its reflected counter: 0a 07 08 c2a29101 10 07.
    let no_reflected = [0x0a, 0x07, 0x08, 0xc2, 0xa2, 0x91, 0x01, 0x10, 0x07];
    assert_eq!(
        decode_monitor(&no_reflected),
        Err(DecodeError::MissingField {
            field: "header.reflectedSequenceCounter"
        })
    );
    assert_eq!(
        decode_monitor(&[]),
        Err(DecodeError::MissingField {
            field: "header.messageIdentifier"
        })
    );
}

/// A cut inside a field fails to decode. A cut at a field boundary is a valid, shorter protobuf
/// (bare framing cannot tell), but then lacks what COMMANDING_ACTIVE needs, and the session
/// refuses it. In 2.7 framing the length catches every cut.
#[test]
fn every_truncation_of_the_monitoring_vector_is_rejected() {
    let payload = vector("monitor_payload_hex");
    for len in 0..payload.len() {
        let mut session = Session::new(CommandMode::JointPosition, 20);
        let accepted = decode_monitor(&payload[..len])
            .ok()
            .and_then(|m| session.on_monitor(&m).ok());
        assert!(
            accepted.is_none(),
            "a cut at {len} of {} bytes was accepted",
            payload.len()
        );
    }
    let framed = vector("monitor_framed_2_7_hex");
    for len in 0..framed.len() {
        assert!(
            Framing::LengthCrc.unframe(&framed[..len]).is_err(),
            "framed cut at {len}"
        );
    }
}

#[test]
fn field_numbers_outside_protobufs_range_are_rejected() {
    // Key 33669791165 (field 4208723895, beyond 2^29 - 1), as the mutation fuzzer found: prost
    // refuses it, and so must we.
    let mut bytes = vec![0xbd, 0xfb, 0x80, 0xb7, 0x7d];
    bytes.push(0x00);
    assert!(matches!(
        decode_monitor(&bytes),
        Err(DecodeError::BadFieldNumber { offset: 0 })
    ));
    assert!(schema::FriMonitoringMessage::decode(&bytes[..]).is_err());
    // Field 0 likewise.
    assert!(matches!(
        decode_monitor(&[0x00, 0x00]),
        Err(DecodeError::BadFieldNumber { offset: 0 })
    ));
}
