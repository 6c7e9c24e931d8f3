//! The FRI schema for prost, written from the field table in
//! `../shared/reference/fri-protocol.md` (no KUKA code). The fake controller encodes and decodes
//! with it; the bridge's own allocation-free codec ([`crate::decode`], [`crate::encode`]) is
//! checked against it in the tests. prost allocates (`Vec`, `String`), so the bridge's cycle does
//! not use it.
//!
//! The schema is that of FRI 2.x. The 1.x `Transformation` (12 matrix values) decodes as a
//! [`QuaternionTransformation`] with 12 elements; 1.x's `commandedJointPosition` is field 3.

#![allow(missing_docs)]

/// `FRISessionState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum FriSessionState {
    Idle = 0,
    MonitoringWait = 1,
    MonitoringReady = 2,
    CommandingWait = 3,
    CommandingActive = 4,
}

/// `FRIConnectionQuality`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum FriConnectionQuality {
    Poor = 0,
    Fair = 1,
    Good = 2,
    Excellent = 3,
}

/// `SafetyState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum SafetyState {
    NormalOperation = 0,
    SafetyStopLevel0 = 1,
    SafetyStopLevel1 = 2,
    SafetyStopLevel2 = 3,
}

/// `OperationMode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum OperationMode {
    TestMode1 = 0,
    TestMode2 = 1,
    AutomaticMode = 2,
}

/// `DriveState`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum DriveState {
    Off = 0,
    Transitioning = 1,
    Active = 2,
}

/// `ControlMode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum ControlMode {
    PositionControlmode = 0,
    CartesianImpedanceControlmode = 1,
    JointImpedanceControlmode = 2,
    NoControlmode = 3,
}

/// `ClientCommandMode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum ClientCommandMode {
    NoCommandMode = 0,
    JointPosition = 1,
    Wrench = 2,
    Torque = 3,
    CartesianPose = 4,
}

/// `OverlayType`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum OverlayType {
    NoOverlay = 0,
    Joint = 1,
    Cartesian = 2,
}

/// `FriIOType`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum FriIoType {
    Boolean = 0,
    Digital = 1,
    Analog = 2,
}

/// `FriIODirection`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum FriIoDirection {
    Input = 0,
    Output = 1,
}

/// `RedundancyStrategy`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, prost::Enumeration)]
#[repr(i32)]
pub enum RedundancyStrategy {
    E1 = 0,
    None = 4,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct JointValues {
    #[prost(double, repeated, packed = "false", tag = "1")]
    pub value: Vec<f64>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct TimeStamp {
    #[prost(uint32, required, tag = "1")]
    pub sec: u32,
    #[prost(uint32, required, tag = "2")]
    pub nanosec: u32,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct CartesianVector {
    #[prost(double, repeated, tag = "1")]
    pub element: Vec<f64>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct QuaternionTransformation {
    #[prost(string, required, tag = "1")]
    pub name: String,
    #[prost(double, repeated, tag = "2")]
    pub element: Vec<f64>,
    #[prost(message, optional, tag = "3")]
    pub timestamp: Option<TimeStamp>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct FriIoValue {
    #[prost(string, required, tag = "1")]
    pub name: String,
    #[prost(enumeration = "FriIoType", required, tag = "2")]
    pub r#type: i32,
    #[prost(enumeration = "FriIoDirection", required, tag = "3")]
    pub direction: i32,
    #[prost(uint64, optional, tag = "4")]
    pub digital_value: Option<u64>,
    #[prost(double, optional, tag = "5")]
    pub analog_value: Option<f64>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct RedundancyInformation {
    #[prost(enumeration = "RedundancyStrategy", required, tag = "1")]
    pub strategy: i32,
    #[prost(double, required, tag = "2")]
    pub value: f64,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageHeader {
    #[prost(uint32, required, tag = "1")]
    pub message_identifier: u32,
    #[prost(uint32, required, tag = "2")]
    pub sequence_counter: u32,
    #[prost(uint32, required, tag = "3")]
    pub reflected_sequence_counter: u32,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct ConnectionInfo {
    #[prost(enumeration = "FriSessionState", required, tag = "1")]
    pub session_state: i32,
    #[prost(enumeration = "FriConnectionQuality", required, tag = "2")]
    pub quality: i32,
    #[prost(uint32, optional, tag = "3")]
    pub send_period: Option<u32>,
    #[prost(uint32, optional, tag = "4")]
    pub receive_multiplier: Option<u32>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct RobotInfo {
    #[prost(int32, optional, tag = "1")]
    pub number_of_joints: Option<i32>,
    #[prost(enumeration = "SafetyState", optional, tag = "2")]
    pub safety_state: Option<i32>,
    #[prost(enumeration = "DriveState", repeated, packed = "false", tag = "5")]
    pub drive_state: Vec<i32>,
    #[prost(enumeration = "OperationMode", optional, tag = "6")]
    pub operation_mode: Option<i32>,
    #[prost(enumeration = "ControlMode", optional, tag = "7")]
    pub control_mode: Option<i32>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageMonitorData {
    #[prost(message, optional, tag = "1")]
    pub measured_joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "2")]
    pub measured_torque: Option<JointValues>,
    #[prost(message, optional, tag = "3")]
    pub commanded_joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "4")]
    pub commanded_torque: Option<JointValues>,
    #[prost(message, optional, tag = "5")]
    pub external_torque: Option<JointValues>,
    #[prost(message, optional, tag = "6")]
    pub external_force: Option<CartesianVector>,
    #[prost(message, repeated, tag = "8")]
    pub read_io_request: Vec<FriIoValue>,
    #[prost(message, optional, tag = "9")]
    pub measured_cartesian_pose: Option<QuaternionTransformation>,
    #[prost(message, optional, tag = "10")]
    pub measured_redundancy_information: Option<RedundancyInformation>,
    #[prost(message, optional, tag = "15")]
    pub timestamp: Option<TimeStamp>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageIpoData {
    #[prost(message, optional, tag = "1")]
    pub joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "2")]
    pub cartesian_pose: Option<QuaternionTransformation>,
    #[prost(message, optional, tag = "3")]
    pub redundancy_information: Option<RedundancyInformation>,
    #[prost(enumeration = "ClientCommandMode", optional, tag = "10")]
    pub client_command_mode: Option<i32>,
    #[prost(enumeration = "OverlayType", optional, tag = "11")]
    pub overlay_type: Option<i32>,
    #[prost(double, optional, tag = "12")]
    pub tracking_performance: Option<f64>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageCommandData {
    #[prost(message, optional, tag = "1")]
    pub joint_position: Option<JointValues>,
    #[prost(message, optional, tag = "2")]
    pub cartesian_wrench_feed_forward: Option<CartesianVector>,
    #[prost(message, optional, tag = "3")]
    pub joint_torque: Option<JointValues>,
    #[prost(message, repeated, tag = "4")]
    pub commanded_transformations: Vec<QuaternionTransformation>,
    #[prost(message, repeated, tag = "5")]
    pub write_io_request: Vec<FriIoValue>,
    #[prost(message, optional, tag = "6")]
    pub cartesian_pose: Option<QuaternionTransformation>,
    #[prost(message, optional, tag = "7")]
    pub redundancy_information: Option<RedundancyInformation>,
}

/// `MessageEndOf` (≤ 2.5, never set).
#[derive(Clone, PartialEq, prost::Message)]
pub struct MessageEndOf {}

#[derive(Clone, PartialEq, prost::Message)]
pub struct FriMonitoringMessage {
    #[prost(message, required, tag = "1")]
    pub header: MessageHeader,
    #[prost(message, optional, tag = "2")]
    pub robot_info: Option<RobotInfo>,
    #[prost(message, optional, tag = "3")]
    pub monitor_data: Option<MessageMonitorData>,
    #[prost(message, optional, tag = "4")]
    pub connection_info: Option<ConnectionInfo>,
    #[prost(message, optional, tag = "5")]
    pub ipo_data: Option<MessageIpoData>,
    #[prost(message, repeated, tag = "6")]
    pub requested_transformations: Vec<QuaternionTransformation>,
    #[prost(message, optional, tag = "15")]
    pub end_of_message_data: Option<MessageEndOf>,
}

#[derive(Clone, PartialEq, prost::Message)]
pub struct FriCommandMessage {
    #[prost(message, required, tag = "1")]
    pub header: MessageHeader,
    #[prost(message, optional, tag = "2")]
    pub command_data: Option<MessageCommandData>,
    #[prost(message, optional, tag = "15")]
    pub end_of_message_data: Option<MessageEndOf>,
}
