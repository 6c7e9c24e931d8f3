//! Allocation-free encoding of command messages, byte for byte as KUKA's nanopb encoder writes
//! them: fields in number order, joint arrays unpacked, the wrench packed.

use crate::messages::{Command, Header, Joints};
use crate::wire::framing::Framing;
use crate::wire::{Overflow, WireType, Writer, len_field_len, tag_len, varint_len};

/// Encodes `command` into `buf` with `framing`; returns the datagram length.
pub fn encode_command(
    command: &Command,
    framing: Framing,
    buf: &mut [u8],
) -> Result<usize, Overflow> {
    let capacity = buf.len();
    let offset = framing.payload_offset();
    let payload = buf.get_mut(offset..).ok_or(Overflow { capacity })?;
    let mut writer = Writer::new(payload);
    write_command(&mut writer, command).map_err(|_| Overflow { capacity })?;
    let payload_len = writer.len();
    framing.finish(buf, payload_len)
}

fn write_command(w: &mut Writer<'_>, command: &Command) -> Result<(), Overflow> {
    w.nested_header(1, header_len(&command.header))?;
    write_header(w, &command.header)?;
    if command.has_command_data() {
        w.nested_header(2, command_data_len(command))?;
        if let Some(q) = &command.joint_position {
            write_joints(w, 1, q)?;
        }
        if let Some(wrench) = &command.wrench {
            w.nested_header(2, len_field_len(1, 6 * 8))?;
            w.nested_header(1, 6 * 8)?;
            for value in wrench {
                w.f64_raw(*value)?;
            }
        }
        if let Some(tau) = &command.joint_torque {
            write_joints(w, 3, tau)?;
        }
    }
    Ok(())
}

fn header_len(header: &Header) -> usize {
    3 + varint_len(u64::from(header.message_identifier))
        + varint_len(u64::from(header.sequence_counter))
        + varint_len(u64::from(header.reflected_sequence_counter))
}

fn write_header(w: &mut Writer<'_>, header: &Header) -> Result<(), Overflow> {
    w.uint_field(1, u64::from(header.message_identifier))?;
    w.uint_field(2, u64::from(header.sequence_counter))?;
    w.uint_field(3, u64::from(header.reflected_sequence_counter))
}

/// Bytes of a `JointValues` body: one key and one double per value.
fn joints_len(joints: &Joints) -> usize {
    joints.len * (tag_len(1) + 8)
}

fn command_data_len(command: &Command) -> usize {
    let joints = |j: &Option<Joints>, field| {
        j.as_ref()
            .map_or(0, |j| len_field_len(field, joints_len(j)))
    };
    let wrench = command
        .wrench
        .map_or(0, |_| len_field_len(2, len_field_len(1, 6 * 8)));
    joints(&command.joint_position, 1) + wrench + joints(&command.joint_torque, 3)
}

fn write_joints(w: &mut Writer<'_>, field: u32, joints: &Joints) -> Result<(), Overflow> {
    w.nested_header(field, joints_len(joints))?;
    for value in joints.as_slice() {
        w.tag(1, WireType::Fixed64)?;
        w.f64_raw(*value)?;
    }
    Ok(())
}
