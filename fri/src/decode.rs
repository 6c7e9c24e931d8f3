//! Strict, allocation-free decoding of monitoring messages.
//!
//! Every field the bridge uses is checked for its wire type and range; a missing required field,
//! an undefined enum code, a truncated field or a wrong identifier rejects the whole message.
//! Fields the bridge does not use are not decoded, but checked against the schema
//! ([`crate::shape`]). A field that
//! occurs twice merges as protobuf says: the last scalar wins, repeated values append.

use crate::messages::{
    ClientCommandMode, ConnectionInfo, ControlMode, DriveState, Header, IpoData, Joints,
    MONITOR_MESSAGE_ID, Monitor, MonitorData, OperationMode, OverlayType, Quality, RobotInfo,
    SafetyState, SessionState, TimeStamp,
};
use crate::shape::{self, Kind};
use crate::wire::{DecodeError, Reader, WireType, expect_wire};

/// Decodes a monitoring message payload (already unframed).
pub fn decode_monitor(payload: &[u8]) -> Result<Monitor, DecodeError> {
    let mut reader = Reader::new(payload);
    let mut monitor = Monitor::default();
    let mut header = PartialHeader::default();
    let mut connection = PartialConnection::default();
    let mut robot_info = None;
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match field {
            1 => {
                merge_header(&mut nested(&mut reader, wire, at)?, &mut header)?;
                check_identifier(header.id)?;
            }
            2 => merge_robot_info(
                &mut nested(&mut reader, wire, at)?,
                robot_info.get_or_insert_with(RobotInfo::default),
            )?,
            3 => merge_monitor_data(
                &mut nested(&mut reader, wire, at)?,
                monitor
                    .monitor_data
                    .get_or_insert_with(MonitorData::default),
            )?,
            4 => merge_connection(&mut nested(&mut reader, wire, at)?, &mut connection)?,
            5 => merge_ipo(
                &mut nested(&mut reader, wire, at)?,
                monitor.ipo_data.get_or_insert_with(IpoData::default),
            )?,
            6 => shape::check(&mut reader, wire, Kind::Message(shape::TRANSFORMATION), at)?,
            15 => shape::check(&mut reader, wire, Kind::Message(shape::END_OF), at)?,
            _ => reader.skip(wire)?,
        }
    }
    monitor.header = header.finish()?;
    monitor.robot_info = robot_info;
    monitor.connection_info = connection.finish()?;
    Ok(monitor)
}

/// The identifier is checked as soon as the header is read, so that another message type is
/// named as such rather than as a field error further on.
fn check_identifier(id: Option<u32>) -> Result<(), DecodeError> {
    match id {
        Some(found) if found != MONITOR_MESSAGE_ID => Err(DecodeError::WrongIdentifier {
            found,
            expected: MONITOR_MESSAGE_ID,
        }),
        _ => Ok(()),
    }
}

fn nested<'a>(
    reader: &mut Reader<'a>,
    wire: WireType,
    at: usize,
) -> Result<Reader<'a>, DecodeError> {
    expect_wire(wire, WireType::Len, at)?;
    reader.nested()
}

fn varint(reader: &mut Reader<'_>, wire: WireType, at: usize) -> Result<u64, DecodeError> {
    expect_wire(wire, WireType::Varint, at)?;
    reader.varint()
}

fn uint32(reader: &mut Reader<'_>, wire: WireType, at: usize) -> Result<u32, DecodeError> {
    expect_wire(wire, WireType::Varint, at)?;
    reader.varint_u32()
}

fn double(reader: &mut Reader<'_>, wire: WireType, at: usize) -> Result<f64, DecodeError> {
    expect_wire(wire, WireType::Fixed64, at)?;
    reader.fixed64_f64()
}

/// `MessageHeader` with its three required fields still to be seen.
#[derive(Default)]
struct PartialHeader {
    id: Option<u32>,
    seq: Option<u32>,
    reflected: Option<u32>,
}

impl PartialHeader {
    fn finish(&self) -> Result<Header, DecodeError> {
        let missing = |field| DecodeError::MissingField { field };
        Ok(Header {
            message_identifier: self.id.ok_or(missing("header.messageIdentifier"))?,
            sequence_counter: self.seq.ok_or(missing("header.sequenceCounter"))?,
            reflected_sequence_counter: self
                .reflected
                .ok_or(missing("header.reflectedSequenceCounter"))?,
        })
    }
}

fn merge_header(reader: &mut Reader<'_>, header: &mut PartialHeader) -> Result<(), DecodeError> {
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match field {
            1 => header.id = Some(uint32(reader, wire, at)?),
            2 => header.seq = Some(uint32(reader, wire, at)?),
            3 => header.reflected = Some(uint32(reader, wire, at)?),
            _ => reader.skip(wire)?,
        }
    }
    Ok(())
}

/// `ConnectionInfo` as read so far; `seen` tells whether the message occurred at all.
#[derive(Default)]
struct PartialConnection {
    seen: bool,
    state: Option<SessionState>,
    quality: Option<Quality>,
    send_period_ms: Option<u32>,
    receive_multiplier: Option<u32>,
}

impl PartialConnection {
    fn finish(&self) -> Result<Option<ConnectionInfo>, DecodeError> {
        if !self.seen {
            return Ok(None);
        }
        let missing = |field| DecodeError::MissingField { field };
        Ok(Some(ConnectionInfo {
            session_state: self.state.ok_or(missing("connectionInfo.sessionState"))?,
            quality: self.quality.ok_or(missing("connectionInfo.quality"))?,
            send_period_ms: self.send_period_ms,
            receive_multiplier: self.receive_multiplier,
        }))
    }
}

fn merge_connection(
    reader: &mut Reader<'_>,
    info: &mut PartialConnection,
) -> Result<(), DecodeError> {
    info.seen = true;
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match field {
            1 => info.state = Some(SessionState::from_code(varint(reader, wire, at)?)?),
            2 => info.quality = Some(Quality::from_code(varint(reader, wire, at)?)?),
            3 => info.send_period_ms = Some(uint32(reader, wire, at)?),
            4 => info.receive_multiplier = Some(uint32(reader, wire, at)?),
            _ => reader.skip(wire)?,
        }
    }
    Ok(())
}

fn merge_robot_info(reader: &mut Reader<'_>, info: &mut RobotInfo) -> Result<(), DecodeError> {
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match field {
            1 => {
                expect_wire(wire, WireType::Varint, at)?;
                info.number_of_joints = Some(reader.varint_i32()?);
            }
            2 => info.safety_state = Some(SafetyState::from_code(varint(reader, wire, at)?)?),
            5 => merge_drive_states(reader, wire, info)?,
            6 => info.operation_mode = Some(OperationMode::from_code(varint(reader, wire, at)?)?),
            7 => info.control_mode = Some(ControlMode::from_code(varint(reader, wire, at)?)?),
            _ => reader.skip(wire)?,
        }
    }
    Ok(())
}

/// `driveState`: unpacked (one varint per tag) or packed (one length-delimited run).
fn merge_drive_states(
    reader: &mut Reader<'_>,
    wire: WireType,
    info: &mut RobotInfo,
) -> Result<(), DecodeError> {
    let mut push = |code: u64| {
        let state = DriveState::from_code(code)?;
        let slot =
            info.drive_states
                .get_mut(info.drive_state_count)
                .ok_or(DecodeError::TooMany {
                    field: "robotInfo.driveState",
                    max: crate::messages::FRI_JOINTS,
                })?;
        *slot = state;
        info.drive_state_count += 1;
        Ok(())
    };
    match wire {
        WireType::Varint => push(reader.varint()?),
        WireType::Len => {
            let mut packed = reader.nested()?;
            while !packed.is_empty() {
                push(packed.varint()?)?;
            }
            Ok(())
        }
        other => Err(DecodeError::BadWireType {
            offset: reader.offset(),
            wire_type: other as u8,
        }),
    }
}

fn merge_monitor_data(reader: &mut Reader<'_>, data: &mut MonitorData) -> Result<(), DecodeError> {
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        let joints = |slot: &mut Option<Joints>, reader: &mut Reader<'_>, name| {
            merge_joints(
                &mut nested(reader, wire, at)?,
                slot.get_or_insert(Joints::EMPTY),
                name,
            )
        };
        match field {
            1 => joints(
                &mut data.measured_joint_position,
                reader,
                "monitorData.measuredJointPosition",
            )?,
            2 => joints(
                &mut data.measured_torque,
                reader,
                "monitorData.measuredTorque",
            )?,
            3 => joints(
                &mut data.commanded_joint_position,
                reader,
                "monitorData.commandedJointPosition",
            )?,
            4 => joints(
                &mut data.commanded_torque,
                reader,
                "monitorData.commandedTorque",
            )?,
            5 => joints(
                &mut data.external_torque,
                reader,
                "monitorData.externalTorque",
            )?,
            15 => data.timestamp = Some(decode_timestamp(&mut nested(reader, wire, at)?)?),
            6 => shape::check(reader, wire, Kind::Message(shape::CARTESIAN_VECTOR), at)?,
            8 => shape::check(reader, wire, Kind::Message(shape::IO_VALUE), at)?,
            9 => shape::check(reader, wire, Kind::Message(shape::TRANSFORMATION), at)?,
            10 => shape::check(reader, wire, Kind::Message(shape::REDUNDANCY), at)?,
            _ => reader.skip(wire)?,
        }
    }
    Ok(())
}

fn merge_ipo(reader: &mut Reader<'_>, ipo: &mut IpoData) -> Result<(), DecodeError> {
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match field {
            1 => merge_joints(
                &mut nested(reader, wire, at)?,
                ipo.joint_position.get_or_insert(Joints::EMPTY),
                "ipoData.jointPosition",
            )?,
            10 => {
                ipo.client_command_mode =
                    Some(ClientCommandMode::from_code(varint(reader, wire, at)?)?)
            }
            11 => ipo.overlay_type = Some(OverlayType::from_code(varint(reader, wire, at)?)?),
            12 => ipo.tracking_performance = Some(double(reader, wire, at)?),
            2 => shape::check(reader, wire, Kind::Message(shape::TRANSFORMATION), at)?,
            3 => shape::check(reader, wire, Kind::Message(shape::REDUNDANCY), at)?,
            _ => reader.skip(wire)?,
        }
    }
    Ok(())
}

/// `JointValues.value`: unpacked or packed doubles.
fn merge_joints(
    reader: &mut Reader<'_>,
    joints: &mut Joints,
    name: &'static str,
) -> Result<(), DecodeError> {
    while let Some((field, wire)) = reader.tag()? {
        if field != 1 {
            reader.skip(wire)?;
            continue;
        }
        match wire {
            WireType::Fixed64 => joints.push(reader.fixed64_f64()?, name)?,
            WireType::Len => {
                let mut packed = reader.nested()?;
                while !packed.is_empty() {
                    joints.push(packed.fixed64_f64()?, name)?;
                }
            }
            other => {
                return Err(DecodeError::BadWireType {
                    offset: reader.offset(),
                    wire_type: other as u8,
                });
            }
        }
    }
    Ok(())
}

fn decode_timestamp(reader: &mut Reader<'_>) -> Result<TimeStamp, DecodeError> {
    let (mut sec, mut nanosec) = (None, None);
    while let Some((field, wire)) = reader.tag()? {
        let at = reader.offset();
        match field {
            1 => sec = Some(uint32(reader, wire, at)?),
            2 => nanosec = Some(uint32(reader, wire, at)?),
            _ => reader.skip(wire)?,
        }
    }
    Ok(TimeStamp {
        sec: sec.ok_or(DecodeError::MissingField {
            field: "monitorData.timestamp.sec",
        })?,
        nanosec: nanosec.ok_or(DecodeError::MissingField {
            field: "monitorData.timestamp.nanosec",
        })?,
    })
}
