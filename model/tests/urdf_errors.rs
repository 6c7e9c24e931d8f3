//! Malformed URDF gets an error naming the file, the line and the element.

use std::path::Path;

use model::{RobotModel, UrdfRobot};

const GOOD: &str = r#"<robot name="two">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <link name="l1">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="tip" type="fixed"><parent link="l1"/><child link="tool"/><origin xyz="0 0 0.2"/></joint>
  <link name="tool"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
</robot>"#;

fn error(text: &str) -> String {
    let file = Path::new("test.urdf");
    match UrdfRobot::from_str(text, file)
        .map_err(model::ModelError::from)
        .and_then(|u| RobotModel::from_urdf(&u, "tool"))
    {
        Ok(_) => panic!("should be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_good_chain_lumps_fixed_links() {
    let urdf = UrdfRobot::from_str(GOOD, Path::new("test.urdf")).unwrap();
    let robot = RobotModel::from_urdf(&urdf, "tool").unwrap();
    assert_eq!(robot.dof(), 1);
    let link = &robot.links()[0];
    assert!(
        (link.inertial.mass_kg - 1.5).abs() < 1e-12,
        "the tool's mass is lumped into l1"
    );
    assert!((link.inertial.com_m.z - 0.2 * 0.5 / 1.5).abs() < 1e-12);
    let tcp = robot.forward(&model::JointVector::zeros()).pose_world_tcp;
    assert!((tcp.translation.z - 0.3).abs() < 1e-12);
}

#[test]
fn errors_name_line_and_element() {
    let cases = [
        (GOOD.replace("velocity=\"1\"", "velocity=\"fast\""), "test.urdf:6", "velocity"),
        (GOOD.replace("type=\"revolute\"", "type=\"planar\""), "test.urdf:3", "planar"),
        (GOOD.replace("<limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/>", ""), "test.urdf:3", "<limit>"),
        (GOOD.replace("ixx=\"0.01\"", "ixx=\"-0.01\""), "test.urdf:9", "positive definite"),
        (GOOD.replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>"), "test.urdf:3", "axis"),
        (GOOD.replace("<link name=\"l1\">", "<link name=\"l1\"><collision><geometry><mesh filename=\"x.stl\"/></geometry></collision>"), "test.urdf:8", "mesh"),
    ];
    for (text, location, mention) in cases {
        let err = error(&text);
        assert!(err.contains(location) && err.contains(mention), "{err}");
    }
}

#[test]
fn structural_errors_are_named() {
    assert!(
        error(&GOOD.replace("<child link=\"l1\"/>", "<child link=\"nope\"/>"))
            .contains("`nope`, which does not exist")
    );
    assert!(
        error("<robot name=\"x\"><link name=\"a\"/><link name=\"b\"/></robot>")
            .contains("exactly one root")
    );
    let urdf = UrdfRobot::from_str(GOOD, Path::new("test.urdf")).unwrap();
    let missing_tool = RobotModel::from_urdf(&urdf, "gripper")
        .unwrap_err()
        .to_string();
    assert!(
        missing_tool.contains("tool link `gripper` does not exist"),
        "{missing_tool}"
    );
    assert!(error("<robot><link name=\"a\"/></robot").contains("not well-formed"));
}
