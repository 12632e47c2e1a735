//! The arm as a URDF: a link per DH frame with the same capsules the simulator draws (as
//! cylinders), revolute joints with the model's limits; built as `urdf-rs`'s model and written
//! by it (names from the configuration are escaped by its XML writer).

use hephaestus_kinematics::{ArmModel, DhRow, JointVector};
use nalgebra::{IsometryMatrix3, Point3, Rotation3, Translation3, Vector3};
use urdf_rs::{
    Axis, Color, Geometry, Inertial, Joint, JointLimit, JointType, Link, LinkName, Material, Pose, Robot,
    Vec3, Vec4, Visual,
};

/// The fixed part of a DH row, `Rz(θ)·Tz(d)·Tx(a)·Rx(α)`, that follows its joint's rotation.
pub fn dh_static(row: &DhRow) -> IsometryMatrix3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), row.theta);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), row.alpha);
    IsometryMatrix3::from_parts(Translation3::from(rz * Vector3::new(row.a, 0.0, row.d)), rz * rx)
}

/// URDF link names: the robot frame, the frame joint 1 turns about (the base row's end), the
/// link each joint drives, the tool.
pub const LINKS: [&str; 6] = ["base_link", "frame0", "link1", "link2", "link3", "tool"];

/// A transform as URDF's origin: metres (URDF's unit) and fixed-axis roll, pitch, yaw.
fn origin(t: &IsometryMatrix3<f64>) -> Pose {
    // Rounding residue (1e-17 for an exact zero) written out in full is noise: snap it, and
    // −0 with it.
    let clean = |v: f64| if v.abs() < 1e-12 { 0.0 } else { v };
    let p = t.translation.vector / 1000.0;
    let (r, pi, y) = t.rotation.euler_angles();
    Pose {
        xyz: Vec3([p.x, p.y, p.z].map(clean)),
        rpy: Vec3([r, pi, y].map(clean)),
    }
}

/// A material by name only: the colours are given once, at the top of the file.
fn material(name: &str) -> Option<Material> {
    Some(Material {
        name: name.to_owned(),
        ..Material::default()
    })
}

fn visual(name: &str, pose: &IsometryMatrix3<f64>, geometry: Geometry, material_name: &str) -> Visual {
    Visual {
        name: Some(name.to_owned()),
        origin: origin(pose),
        geometry,
        material: material(material_name),
    }
}

fn joint(name: &str, joint_type: JointType, parent: &str, child: &str, pose: &IsometryMatrix3<f64>) -> Joint {
    Joint {
        name: name.to_owned(),
        joint_type,
        origin: origin(pose),
        parent: LinkName {
            link: parent.to_owned(),
        },
        child: LinkName {
            link: child.to_owned(),
        },
        axis: Axis::default(),
        limit: JointLimit::default(),
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    }
}

/// The arm `model` as URDF's model, named `name`.
pub fn urdf_robot(model: &ArmModel, name: &str) -> Robot {
    // Joint k (1..=3) turns link k about the z axis of the DH frame before it, whose pose at
    // q = 0 is frames[k − 1]; link k carries the capsule that moves with that frame.
    let zero = JointVector::zeros();
    let frames = model.frames(&zero);
    let mut links: Vec<Link> = LINKS
        .iter()
        .map(|name| Link {
            name: (*name).to_owned(),
            // The masses are not modelled: urdf-rs writes a zero inertial.
            inertial: Inertial::default(),
            visual: Vec::new(),
            collision: Vec::new(),
        })
        .collect();
    for shape in &model.link_shapes(&zero) {
        let local = frames.0[shape.frame].inverse();
        let (a, b) = (local * Point3::from(shape.a), local * Point3::from(shape.b));
        let axis = b - a;
        // A cylinder stands along its z axis: turn z onto the link (a half turn when opposite).
        let rot = Rotation3::rotation_between(&Vector3::z(), &axis)
            .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
        let pose = IsometryMatrix3::from_parts(Translation3::from((a.coords + b.coords) / 2.0), rot);
        let geometry = Geometry::Cylinder {
            radius: shape.radius / 1000.0,
            length: axis.norm() / 1000.0,
        };
        links[shape.frame + 2]
            .visual
            .push(visual(shape.name, &pose, geometry, "arm"));
    }
    links[5].visual.push(visual(
        "gripper",
        &IsometryMatrix3::identity(),
        Geometry::Box {
            size: Vec3([0.024, 0.03, 0.012]),
        },
        "gripper",
    ));
    let mut joints = vec![joint(
        "base",
        JointType::Fixed,
        LINKS[0],
        LINKS[1],
        &dh_static(model.base()),
    )];
    for (k, j) in model.joints().iter().enumerate() {
        // The fixed part of the previous row places this joint; URDF turns about the axis after.
        let pose = if k == 0 {
            IsometryMatrix3::identity()
        } else {
            dh_static(&model.joints()[k - 1].dh)
        };
        let mut revolute = joint(&j.name, JointType::Revolute, LINKS[k + 1], LINKS[k + 2], &pose);
        revolute.axis = Axis {
            xyz: Vec3([0.0, 0.0, 1.0]),
        };
        revolute.limit = JointLimit {
            lower: j.limits.min,
            upper: j.limits.max,
            effort: 1.0,
            velocity: j.max_velocity,
            ..JointLimit::default()
        };
        joints.push(revolute);
    }
    joints.push(joint(
        "tool",
        JointType::Fixed,
        LINKS[4],
        LINKS[5],
        &dh_static(&model.joints()[2].dh),
    ));
    let colored = |name: &str, rgba: [f64; 4]| Material {
        name: name.to_owned(),
        color: Some(Color { rgba: Vec4(rgba) }),
        ..Material::default()
    };
    Robot {
        name: name.to_owned(),
        version: None,
        links,
        joints,
        materials: vec![
            colored("arm", [0.15, 0.16, 0.19, 1.0]),
            colored("gripper", [0.55, 0.55, 0.6, 1.0]),
        ],
    }
}

/// The URDF of `model`, named `name`, as XML text.
pub fn to_urdf(model: &ArmModel, name: &str) -> Result<String, crate::PlotError> {
    let xml = urdf_rs::write_to_string(&urdf_robot(model, name))
        .map_err(|e| crate::PlotError::Draw(Box::new(e)))?;
    Ok(format!(
        "<?xml version=\"1.0\"?>\n<!-- Generated by `hephaestus urdf` from the arm's configuration. -->\n{xml}\n"
    ))
}
