//! The URDF parses with a URDF crate, holds the model's limits, and its kinematics and link
//! shapes are the model's.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_viz::{LINKS, to_urdf};
use nalgebra::{IsometryMatrix3, Point3, Rotation3, Translation3, Unit, Vector3};
use proptest::prelude::*;

fn pose(o: &urdf_rs::Pose) -> IsometryMatrix3<f64> {
    // URDF: metres; roll, pitch, yaw about fixed axes (R = Rz·Ry·Rx).
    let p = Vector3::from(*o.xyz) * 1000.0;
    IsometryMatrix3::from_parts(
        Translation3::from(p),
        Rotation3::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
    )
}

/// Every link's pose at `q` by walking the parsed joints from the root.
fn link_poses(
    robot: &urdf_rs::Robot,
    model: &ArmModel,
    q: &JointVector,
) -> Vec<(String, IsometryMatrix3<f64>)> {
    let mut out = vec![(robot.links[0].name.clone(), IsometryMatrix3::identity())];
    let mut k = 0;
    while k < out.len() {
        let (name, at) = out[k].clone();
        for j in robot.joints.iter().filter(|j| j.parent.link == name) {
            let mut t = at * pose(&j.origin);
            if j.joint_type == urdf_rs::JointType::Revolute {
                let i = model
                    .joints()
                    .iter()
                    .position(|m| m.name == j.name)
                    .expect("the model's joints");
                let axis = Unit::new_normalize(Vector3::from(*j.axis.xyz));
                t *= Rotation3::from_axis_angle(&axis, q[i]);
            }
            out.push((j.child.link.clone(), t));
        }
        k += 1;
    }
    out
}

fn parsed() -> (ArmModel, urdf_rs::Robot) {
    let model = ArmModel::hephaestus();
    let text = to_urdf(&model, "hephaestus").unwrap();
    let robot = urdf_rs::read_from_string(&text).expect("the URDF parses");
    (model, robot)
}

#[test]
fn links_joints_and_limits() {
    let (model, robot) = parsed();
    assert_eq!(robot.name, "hephaestus");
    let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, LINKS);
    let revolute: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Revolute)
        .collect();
    assert_eq!(revolute.len(), 3);
    for (j, m) in revolute.iter().zip(model.joints()) {
        assert_eq!(j.name, m.name);
        assert!((j.limit.lower - m.limits.min).abs() < 1e-8);
        assert!((j.limit.upper - m.limits.max).abs() < 1e-8);
        assert!((j.limit.velocity - m.max_velocity).abs() < 1e-5);
    }
    // Three links carry the capsules as cylinders, the tool the gripper.
    let cylinders = robot
        .links
        .iter()
        .flat_map(|l| &l.visual)
        .filter(|v| matches!(v.geometry, urdf_rs::Geometry::Cylinder { .. }))
        .count();
    assert_eq!(cylinders, 3);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn urdf_kinematics_is_the_model(q1 in -1.5f64..1.5, q2 in -1.0f64..1.5, q3 in -1.5f64..1.0) {
        let (model, robot) = parsed();
        let q = JointVector::new(q1, q2, q3);
        let poses = link_poses(&robot, &model, &q);
        let tool = poses.iter().find(|(n, _)| n == "tool").expect("a tool link").1;
        // Positions to a micrometre (the file holds them to that).
        prop_assert!((tool.translation.vector - model.forward(&q)).norm() < 1e-3);
        let frames = model.frames(&q);
        prop_assert!((tool.rotation.matrix() - frames.tool().rotation.matrix()).norm() < 1e-6);
        // Each cylinder lies where the model's capsule is.
        for shape in model.link_shapes(&q) {
            let visual = robot.links.iter().flat_map(|l| l.visual.iter().map(move |v| (l, v)))
                .find(|(_, v)| v.name.as_deref() == Some(shape.name)).expect("a visual per capsule");
            let link = poses.iter().find(|(n, _)| *n == visual.0.name).unwrap().1;
            let urdf_rs::Geometry::Cylinder { radius, length } = visual.1.geometry else { panic!("a cylinder") };
            let v = link * pose(&visual.1.origin);
            let half = v.rotation * Vector3::new(0.0, 0.0, length * 500.0);
            let (a, b) = (v * Point3::origin() - half, v * Point3::origin() + half);
            prop_assert!((a.coords - shape.a).norm() < 1e-2 && (b.coords - shape.b).norm() < 1e-2);
            prop_assert!((radius * 1000.0 - shape.radius).abs() < 1e-3);
        }
    }
}
