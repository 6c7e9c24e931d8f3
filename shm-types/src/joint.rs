//! Joint state from the hardware role, and joint set-points to it.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{
    MAX_JOINTS, MessageError, MessageKind, MsgHeader, check_count, check_finite, fill_finite,
};

/// Bits of [`JointState::flags`].
pub struct JointStateFlags;

impl JointStateFlags {
    /// `tau_nm` holds measured joint torques.
    pub const TORQUE_VALID: u32 = 1 << 0;
    /// The state comes from the simulator, not from a robot.
    pub const SIMULATED: u32 = 1 << 1;
    /// The hardware role has had no fresh command and is holding its last set-point.
    pub const HOLDING_NO_COMMAND: u32 = 1 << 2;
    /// Every defined bit.
    pub const ALL: u32 = Self::TORQUE_VALID | Self::SIMULATED | Self::HOLDING_NO_COMMAND;
}

/// Measured joint state, published by the hardware role (FRI bridge or simulator) every cycle.
///
/// `header.seq` numbers the states, `header.stamp_ns` is the encoder reading's time.
///
/// # Safety
///
/// `#[repr(C)]`, integers and floats only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.JointState.v1")]
#[repr(C)]
pub struct JointState {
    /// Common header; kind [`MessageKind::JointState`].
    pub header: MsgHeader,
    /// Episode number: the simulator increments it at each reset; hardware keeps it constant.
    pub episode: u32,
    /// Number of valid joints, at most [`MAX_JOINTS`].
    pub n_joints: u32,
    /// [`JointStateFlags`] bits.
    pub flags: u32,
    /// Reserved, zero.
    pub _reserved: u32,
    /// Measured joint positions (rad, or m for prismatic joints).
    pub q_rad: [f64; MAX_JOINTS],
    /// Measured joint torques (N·m, or N) when [`JointStateFlags::TORQUE_VALID`] is set, else 0.
    pub tau_nm: [f64; MAX_JOINTS],
}

const _: () = assert!(core::mem::size_of::<JointState>() == 24 + 16 + 2 * 8 * MAX_JOINTS);
const _: () = assert!(core::mem::align_of::<JointState>() == 8);

impl JointState {
    /// An all-zero state, as in a never-written sample. It does not validate.
    pub const fn zeroed() -> Self {
        Self {
            header: MsgHeader::zeroed(),
            episode: 0,
            n_joints: 0,
            flags: 0,
            _reserved: 0,
            q_rad: [0.0; MAX_JOINTS],
            tau_nm: [0.0; MAX_JOINTS],
        }
    }

    /// Builds a state from measured positions and, optionally, torques of the same length.
    pub fn new(
        seq: u64,
        stamp_ns: u64,
        episode: u32,
        q_rad: &[f64],
        tau_nm: Option<&[f64]>,
    ) -> Result<Self, MessageError> {
        let mut state = Self::zeroed();
        state.header = MsgHeader::new(MessageKind::JointState, seq, stamp_ns);
        state.episode = episode;
        state.n_joints = q_rad.len() as u32;
        fill_finite(&mut state.q_rad, q_rad, "q_rad")?;
        if let Some(tau) = tau_nm {
            if tau.len() != q_rad.len() {
                return Err(MessageError::Inconsistent {
                    what: "tau_nm and q_rad lengths differ",
                });
            }
            fill_finite(&mut state.tau_nm, tau, "tau_nm")?;
            state.flags |= JointStateFlags::TORQUE_VALID;
        }
        Ok(state)
    }

    /// The valid joint positions.
    pub fn q(&self) -> &[f64] {
        &self.q_rad[..(self.n_joints as usize).min(MAX_JOINTS)]
    }

    /// Checks version, kind, joint count, flags and finiteness of the valid entries.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::JointState)?;
        let n = check_count(self.n_joints, MAX_JOINTS, "n_joints")?;
        if self.flags & !JointStateFlags::ALL != 0 {
            return Err(MessageError::UnknownCode {
                field: "flags",
                code: self.flags,
            });
        }
        check_finite(&self.q_rad[..n], "q_rad")?;
        check_finite(&self.tau_nm[..n], "tau_nm")
    }
}

/// What a [`JointCommand`] asks for. Travels as a `u32` code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandMode {
    /// Track the set-point (q_d, q̇_d, q̈_d) under joint impedance control.
    Track = 1,
    /// The sender is in a safe controller (hold or retract); the set-point is still to be
    /// tracked, the mode is informative.
    Safe = 2,
}

impl CommandMode {
    /// Decodes a mode code.
    pub fn from_code(code: u32) -> Result<Self, MessageError> {
        match code {
            1 => Ok(Self::Track),
            2 => Ok(Self::Safe),
            _ => Err(MessageError::UnknownCode {
                field: "mode",
                code,
            }),
        }
    }
}

/// Gripper or auxiliary command carried beside the joint set-point.
///
/// # Safety
///
/// `#[repr(C)]`, floats and integers only, 24 bytes, no implicit padding.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.AuxCommand.v1")]
#[repr(C)]
pub struct AuxCommand {
    /// Commanded gripper opening (m); meaningful when `active` is 1.
    pub gripper_width_m: f64,
    /// Commanded gripping force limit (N).
    pub gripper_force_n: f64,
    /// 1 when the gripper command is meant, 0 otherwise.
    pub active: u32,
    /// Reserved, zero.
    pub _reserved: u32,
}

const _: () = assert!(core::mem::size_of::<AuxCommand>() == 24);

impl AuxCommand {
    /// No auxiliary command.
    pub const fn none() -> Self {
        Self {
            gripper_width_m: 0.0,
            gripper_force_n: 0.0,
            active: 0,
            _reserved: 0,
        }
    }
}

/// A joint set-point for the robot's joint impedance controller, published by rt-loop in answer
/// to one [`JointState`].
///
/// `header.seq` numbers the commands; `header.stamp_ns` repeats the answered state's stamp.
///
/// # Safety
///
/// `#[repr(C)]`, integers and floats only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.JointCommand.v1")]
#[repr(C)]
pub struct JointCommand {
    /// Common header; kind [`MessageKind::JointCommand`].
    pub header: MsgHeader,
    /// Sequence number of the [`JointState`] this command answers.
    pub answers_seq: u64,
    /// Number of valid joints, at most [`MAX_JOINTS`].
    pub n_joints: u32,
    /// [`CommandMode`] code.
    pub mode: u32,
    /// Desired joint positions q_d (rad or m).
    pub q_d_rad: [f64; MAX_JOINTS],
    /// Desired joint velocities q̇_d (rad/s or m/s).
    pub qd_d_rad_s: [f64; MAX_JOINTS],
    /// Desired joint accelerations q̈_d (rad/s² or m/s²).
    pub qdd_d_rad_s2: [f64; MAX_JOINTS],
    /// Gripper / auxiliary command.
    pub aux: AuxCommand,
}

const _: () = assert!(core::mem::size_of::<JointCommand>() == 24 + 16 + 3 * 8 * MAX_JOINTS + 24);
const _: () = assert!(core::mem::align_of::<JointCommand>() == 8);

impl JointCommand {
    /// An all-zero command, as in a never-written sample. It does not validate.
    pub const fn zeroed() -> Self {
        Self {
            header: MsgHeader::zeroed(),
            answers_seq: 0,
            n_joints: 0,
            mode: 0,
            q_d_rad: [0.0; MAX_JOINTS],
            qd_d_rad_s: [0.0; MAX_JOINTS],
            qdd_d_rad_s2: [0.0; MAX_JOINTS],
            aux: AuxCommand::none(),
        }
    }

    /// Builds a command answering `state`, from equally long set-point slices.
    pub fn new(
        seq: u64,
        state: &JointState,
        mode: CommandMode,
        q_d_rad: &[f64],
        qd_d_rad_s: &[f64],
        qdd_d_rad_s2: &[f64],
    ) -> Result<Self, MessageError> {
        if qd_d_rad_s.len() != q_d_rad.len() || qdd_d_rad_s2.len() != q_d_rad.len() {
            return Err(MessageError::Inconsistent {
                what: "set-point slices differ in length",
            });
        }
        let mut cmd = Self::zeroed();
        cmd.header = MsgHeader::new(MessageKind::JointCommand, seq, state.header.stamp_ns);
        cmd.answers_seq = state.header.seq;
        cmd.n_joints = q_d_rad.len() as u32;
        cmd.mode = mode as u32;
        fill_finite(&mut cmd.q_d_rad, q_d_rad, "q_d_rad")?;
        fill_finite(&mut cmd.qd_d_rad_s, qd_d_rad_s, "qd_d_rad_s")?;
        fill_finite(&mut cmd.qdd_d_rad_s2, qdd_d_rad_s2, "qdd_d_rad_s2")?;
        Ok(cmd)
    }

    /// Checks version, kind, joint count, mode and finiteness of the valid entries.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::JointCommand)?;
        let n = check_count(self.n_joints, MAX_JOINTS, "n_joints")?;
        CommandMode::from_code(self.mode)?;
        check_finite(&self.q_d_rad[..n], "q_d_rad")?;
        check_finite(&self.qd_d_rad_s[..n], "qd_d_rad_s")?;
        check_finite(&self.qdd_d_rad_s2[..n], "qdd_d_rad_s2")?;
        check_finite(&[self.aux.gripper_width_m, self.aux.gripper_force_n], "aux")
    }
}
