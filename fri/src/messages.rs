//! The FRI messages as fixed-capacity Rust values: what the bridge decodes from monitoring
//! messages and encodes into commands, without allocation. Field numbers and enum codes follow
//! `../shared/reference/fri-protocol.md`; [`crate::schema`] has the same schema for prost.

use crate::wire::DecodeError;

/// Values per joint array: the LBR iiwa has 7 joints, and FRI sends exactly 7.
pub const FRI_JOINTS: usize = 7;

/// `messageIdentifier` of monitoring messages (controller → client).
pub const MONITOR_MESSAGE_ID: u32 = 0x24_5142;
/// `messageIdentifier` of command messages (client → controller).
pub const COMMAND_MESSAGE_ID: u32 = 0x3_4001;

/// Largest datagram FRI uses.
pub const MAX_DATAGRAM_BYTES: usize = 1500;

macro_rules! fri_enum {
    ($(#[$doc:meta])* $name:ident, $field:literal { $($(#[$vdoc:meta])* $variant:ident = $code:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
        pub enum $name {
            $($(#[$vdoc])* $variant = $code),+
        }

        impl $name {
            /// Decodes a wire value; an undefined code is an error.
            pub fn from_code(code: u64) -> Result<Self, DecodeError> {
                match code {
                    $($code => Ok(Self::$variant),)+
                    value => Err(DecodeError::BadEnum { field: $field, value }),
                }
            }

            /// The wire value.
            pub const fn code(self) -> u32 {
                self as u32
            }
        }
    };
}

fri_enum!(
    /// `FRISessionState`.
    SessionState, "connectionInfo.sessionState" {
        /// No session.
        Idle = 0,
        /// Monitoring, waiting for good quality.
        MonitoringWait = 1,
        /// Monitoring, ready to command.
        MonitoringReady = 2,
        /// Commanding about to start: the client echoes the ipo position.
        CommandingWait = 3,
        /// Commanding: the robot follows the client.
        CommandingActive = 4,
    }
);

fri_enum!(
    /// `FRIConnectionQuality`.
    Quality, "connectionInfo.quality" {
        /// Poor.
        Poor = 0,
        /// Fair.
        Fair = 1,
        /// Good: the least quality that allows commanding.
        Good = 2,
        /// Excellent.
        Excellent = 3,
    }
);

fri_enum!(
    /// `SafetyState`.
    SafetyState, "robotInfo.safetyState" {
        /// Normal operation.
        Normal = 0,
        /// Safety stop 0.
        Stop0 = 1,
        /// Safety stop 1.
        Stop1 = 2,
        /// Safety stop 2.
        Stop2 = 3,
    }
);

fri_enum!(
    /// `OperationMode`.
    OperationMode, "robotInfo.operationMode" {
        /// T1.
        Test1 = 0,
        /// T2.
        Test2 = 1,
        /// AUT.
        Automatic = 2,
    }
);

fri_enum!(
    /// `DriveState`.
    DriveState, "robotInfo.driveState" {
        /// Off.
        Off = 0,
        /// Switching.
        Transitioning = 1,
        /// Active.
        Active = 2,
    }
);

fri_enum!(
    /// `ControlMode` of the robot's Java-side motion.
    ControlMode, "robotInfo.controlMode" {
        /// Position control.
        Position = 0,
        /// Cartesian impedance.
        CartesianImpedance = 1,
        /// Joint impedance.
        JointImpedance = 2,
        /// None.
        NoControl = 3,
    }
);

fri_enum!(
    /// `ClientCommandMode`.
    ClientCommandMode, "ipoData.clientCommandMode" {
        /// No commands.
        NoCommand = 0,
        /// Joint positions (POSITION in 1.x).
        JointPosition = 1,
        /// Joint positions plus a Cartesian wrench.
        Wrench = 2,
        /// Joint positions plus joint torques.
        Torque = 3,
        /// Cartesian pose (2.x).
        CartesianPose = 4,
    }
);

fri_enum!(
    /// `OverlayType`.
    OverlayType, "ipoData.overlayType" {
        /// No overlay.
        NoOverlay = 0,
        /// Joint overlay.
        Joint = 1,
        /// Cartesian overlay.
        Cartesian = 2,
    }
);

/// A joint array (`JointValues`) of at most [`FRI_JOINTS`] values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joints {
    /// Number of valid values.
    pub len: usize,
    /// The values; entries past `len` are 0.
    pub values: [f64; FRI_JOINTS],
}

impl Joints {
    /// No values.
    pub const EMPTY: Self = Self {
        len: 0,
        values: [0.0; FRI_JOINTS],
    };

    /// Seven values.
    pub const fn full(values: [f64; FRI_JOINTS]) -> Self {
        Self {
            len: FRI_JOINTS,
            values,
        }
    }

    /// The valid values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }

    /// Appends one value.
    pub fn push(&mut self, value: f64, field: &'static str) -> Result<(), DecodeError> {
        let slot = self.values.get_mut(self.len).ok_or(DecodeError::TooMany {
            field,
            max: FRI_JOINTS,
        })?;
        *slot = value;
        self.len += 1;
        Ok(())
    }

    /// Whether it holds all seven joints and every value is finite.
    pub fn is_complete_and_finite(&self) -> bool {
        self.len == FRI_JOINTS && self.values.iter().all(|v| v.is_finite())
    }
}

/// `MessageHeader`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Header {
    /// `messageIdentifier`.
    pub message_identifier: u32,
    /// `sequenceCounter` of the sender.
    pub sequence_counter: u32,
    /// `reflectedSequenceCounter`: the other side's last counter.
    pub reflected_sequence_counter: u32,
}

/// `ConnectionInfo`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConnectionInfo {
    /// Session state.
    pub session_state: SessionState,
    /// Connection quality.
    pub quality: Quality,
    /// `sendPeriod` (ms).
    pub send_period_ms: Option<u32>,
    /// `receiveMultiplier`: reply to every n-th message; 0 or 1 mean every one.
    pub receive_multiplier: Option<u32>,
}

/// `RobotInfo`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotInfo {
    /// `numberOfJoints`.
    pub number_of_joints: Option<i32>,
    /// `safetyState`.
    pub safety_state: Option<SafetyState>,
    /// Number of valid entries of `drive_states`.
    pub drive_state_count: usize,
    /// `driveState`, one per joint; entries past the count are `Off`.
    pub drive_states: [DriveState; FRI_JOINTS],
    /// `operationMode`.
    pub operation_mode: Option<OperationMode>,
    /// `controlMode`.
    pub control_mode: Option<ControlMode>,
}

impl Default for RobotInfo {
    fn default() -> Self {
        Self {
            number_of_joints: None,
            safety_state: None,
            drive_state_count: 0,
            drive_states: [DriveState::Off; FRI_JOINTS],
            operation_mode: None,
            control_mode: None,
        }
    }
}

/// `TimeStamp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TimeStamp {
    /// Unix seconds.
    pub sec: u32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `MessageMonitorData`, the fields the bridge uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MonitorData {
    /// Measured joint positions (rad).
    pub measured_joint_position: Option<Joints>,
    /// Measured joint torques (N·m).
    pub measured_torque: Option<Joints>,
    /// Commanded joint positions (rad), FRI 1.x only.
    pub commanded_joint_position: Option<Joints>,
    /// Commanded joint torques (N·m).
    pub commanded_torque: Option<Joints>,
    /// Estimated external torques (N·m).
    pub external_torque: Option<Joints>,
    /// Time of the measurement.
    pub timestamp: Option<TimeStamp>,
}

/// `MessageIpoData`, the fields the bridge uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IpoData {
    /// The interpolated position of the Java-side motion (rad).
    pub joint_position: Option<Joints>,
    /// The command mode the robot application expects.
    pub client_command_mode: Option<ClientCommandMode>,
    /// The overlay type.
    pub overlay_type: Option<OverlayType>,
    /// Tracking performance, 0 to 1.
    pub tracking_performance: Option<f64>,
}

/// `FRIMonitoringMessage`: controller → client, every send period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Monitor {
    /// Header.
    pub header: Header,
    /// Robot information.
    pub robot_info: Option<RobotInfo>,
    /// Measurements.
    pub monitor_data: Option<MonitorData>,
    /// Session state and quality.
    pub connection_info: Option<ConnectionInfo>,
    /// Java-side motion, present in the commanding states.
    pub ipo_data: Option<IpoData>,
}

/// `FRICommandMessage`: client → controller, the fields the bridge sends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Header.
    pub header: Header,
    /// `commandData.jointPosition` (rad).
    pub joint_position: Option<Joints>,
    /// `commandData.cartesianWrenchFeedForward` [Fx, Fy, Fz, τA, τB, τC] (N, N·m).
    pub wrench: Option<[f64; 6]>,
    /// `commandData.jointTorque` (N·m).
    pub joint_torque: Option<Joints>,
}

impl Command {
    /// A command message with only its header.
    pub const fn header_only(header: Header) -> Self {
        Self {
            header,
            joint_position: None,
            wrench: None,
            joint_torque: None,
        }
    }

    /// Whether it carries command data at all.
    pub fn has_command_data(&self) -> bool {
        self.joint_position.is_some() || self.wrench.is_some() || self.joint_torque.is_some()
    }
}
