//! What the bench says on ROS 2, topic by topic: the joints (by their URDF names, radians), the
//! frames of the URDF `hephaestus urdf` writes (computed from its joints as
//! robot_state_publisher would) with the board and the camera, the camera's images and its
//! calibration, the balls where the camera located them, the state machine's transitions, and
//! the URDF itself.

use hephaestus_camera::{BoardPose, BoardToRobot, Camera, Distortion};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_vision::BallColor;
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::keys::Qos;
use crate::msgs::{
    CameraInfo, Header, JointState, Marker, MarkerArray, StringMsg, TfMessage, Time, TransformStamped,
};

/// A topic: its name under the namespace, its type and the QoS it is offered with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topic {
    /// The name, relative (`joint_states`).
    pub name: &'static str,
    /// `pkg/msg/Name`.
    pub ty: &'static str,
    /// As offered.
    pub qos: Qos,
}

/// `/joint_states`: every control tick.
pub const JOINT_STATES: Topic = Topic {
    name: "joint_states",
    ty: "sensor_msgs/msg/JointState",
    qos: Qos::reliable(10),
};
/// `/tf`: the arm's frames with each joint state, the board and the camera.
pub const TF: Topic = Topic {
    name: "tf",
    ty: "tf2_msgs/msg/TFMessage",
    qos: Qos::reliable(100),
};
/// `/camera/image_raw/compressed`: each frame the camera gave, as JPEG.
pub const IMAGE: Topic = Topic {
    name: "camera/image_raw/compressed",
    ty: "sensor_msgs/msg/CompressedImage",
    qos: Qos::sensor(5),
};
/// `/camera/camera_info`: the calibrated camera, with each image.
pub const CAMERA_INFO: Topic = Topic {
    name: "camera/camera_info",
    ty: "sensor_msgs/msg/CameraInfo",
    qos: Qos::reliable(10),
};
/// `/hephaestus/balls`: each ball located, in its colour.
pub const BALLS: Topic = Topic {
    name: "hephaestus/balls",
    ty: "visualization_msgs/msg/MarkerArray",
    qos: Qos::reliable(10),
};
/// `/hephaestus/state`: the state machine's transitions, a JSON document each.
pub const STATE: Topic = Topic {
    name: "hephaestus/state",
    ty: "std_msgs/msg/String",
    qos: Qos::reliable(10),
};
/// `/robot_description`: the URDF, once.
pub const ROBOT_DESCRIPTION: Topic = Topic {
    name: "robot_description",
    ty: "std_msgs/msg/String",
    qos: Qos {
        reliable: true,
        transient_local: true,
        depth: 1,
    },
};

/// Every topic the bench publishes.
pub const PUBLISHED: [Topic; 7] = [
    JOINT_STATES,
    TF,
    IMAGE,
    CAMERA_INFO,
    BALLS,
    STATE,
    ROBOT_DESCRIPTION,
];

/// The frame of the robot's base, which the others hang from.
pub const BASE_FRAME: &str = "base_link";
/// The board's frame (its corner (0, 0), its axes), in the robot's base frame.
pub const BOARD_FRAME: &str = "board";
/// The camera's optical frame (x right, y down, z along the view), as OpenCV and ROS have it.
pub const CAMERA_FRAME: &str = "camera_optical";

/// A `Time` for `ns` nanoseconds since the UNIX epoch.
pub fn stamp(ns: u64) -> Time {
    Time::from_nanos(ns)
}

/// One joint of the URDF: its parent and child links, where it sits, and (a revolute one) which
/// joint angle turns it about its z axis.
#[derive(Debug, Clone)]
struct UrdfJoint {
    parent: String,
    child: String,
    origin: IsometryMatrix3<f64>,
    turns_with: Option<usize>,
}

/// The arm's frames as the URDF names and places them.
#[derive(Debug, Clone)]
pub struct ArmFrames {
    joints: Vec<UrdfJoint>,
    /// The joints' names, in the order of the joint vector.
    pub names: [String; 3],
}

impl ArmFrames {
    /// The frames of `model`'s URDF (`hephaestus urdf`).
    pub fn of(model: &ArmModel) -> ArmFrames {
        let robot = hephaestus_viz::urdf_robot(model, "hephaestus");
        let names: [String; 3] = [0, 1, 2].map(|i| model.joints()[i].name.clone());
        let joints = robot
            .joints
            .iter()
            .map(|j| {
                let [x, y, z] = j.origin.xyz.0;
                let [r, p, w] = j.origin.rpy.0;
                let origin = IsometryMatrix3::from_parts(
                    Translation3::new(x, y, z),
                    Rotation3::from_euler_angles(r, p, w),
                );
                UrdfJoint {
                    parent: j.parent.link.clone(),
                    child: j.child.link.clone(),
                    origin,
                    turns_with: names.iter().position(|n| *n == j.name),
                }
            })
            .collect();
        ArmFrames { joints, names }
    }

    /// Each link in its parent at joint angles `q` (rad), stamped `stamp`.
    pub fn transforms(&self, stamp: Time, q: &JointVector) -> Vec<TransformStamped> {
        self.joints
            .iter()
            .map(|j| {
                let turn = j.turns_with.map_or(0.0, |k| q[k]);
                let pose = j.origin * Rotation3::from_axis_angle(&Vector3::z_axis(), turn);
                transform(stamp, &j.parent, &j.child, &pose)
            })
            .collect()
    }
}

/// A transform of `child` in `parent`, `pose` in metres.
fn transform(stamp: Time, parent: &str, child: &str, pose: &IsometryMatrix3<f64>) -> TransformStamped {
    let q = UnitQuaternion::from_rotation_matrix(&pose.rotation);
    let t = pose.translation.vector;
    TransformStamped {
        header: Header::new(stamp, parent),
        child_frame_id: child.to_owned(),
        translation: [t.x, t.y, t.z],
        rotation: [q.i, q.j, q.k, q.w],
    }
}

/// `pose` (mm) in metres.
fn in_metres(pose: &IsometryMatrix3<f64>) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::from(pose.translation.vector / 1000.0),
        pose.rotation,
    )
}

/// The board and the camera in the robot's base frame: the board where `board_to_robot` puts
/// it, the camera where the calibration's pose (board → camera) puts it.
pub fn scene_transforms(
    stamp: Time,
    board_to_robot: &BoardToRobot,
    pose: Option<&BoardPose>,
) -> Vec<TransformStamped> {
    let m = board_to_robot.matrix;
    let rotation = nalgebra::Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    );
    let board = IsometryMatrix3::from_parts(
        Translation3::new(m[0][3], m[1][3], m[2][3]),
        Rotation3::from_matrix(&rotation),
    );
    let mut out = vec![transform(stamp, BASE_FRAME, BOARD_FRAME, &in_metres(&board))];
    if let Some(pose) = pose {
        // The pose takes board points into the camera: the camera in the board is its inverse.
        let camera_in_board = pose.inverse();
        out.push(transform(
            stamp,
            BOARD_FRAME,
            CAMERA_FRAME,
            &in_metres(&camera_in_board),
        ));
    }
    out
}

/// The `/tf` of the arm at `q` and the scene.
pub fn tf(frames: &ArmFrames, stamp: Time, q: &JointVector, scene: &[TransformStamped]) -> TfMessage {
    let mut transforms = frames.transforms(stamp, q);
    transforms.extend(scene.iter().cloned().map(|mut t| {
        t.header.stamp = stamp;
        t
    }));
    TfMessage { transforms }
}

/// The joints at `q` (rad) moving at `qd` (rad/s), and the gripper's opening (0 closed, π
/// open: the hobby servo's horn, radians) when known.
pub fn joint_state(
    frames: &ArmFrames,
    stamp: Time,
    q: &JointVector,
    qd: &JointVector,
    gripper: Option<f64>,
) -> JointState {
    let mut name: Vec<String> = frames.names.to_vec();
    let mut position: Vec<f64> = q.iter().copied().collect();
    let mut velocity: Vec<f64> = qd.iter().copied().collect();
    if let Some(g) = gripper {
        name.push("gripper".into());
        position.push(g);
        velocity.push(0.0);
    }
    JointState {
        header: Header::new(stamp, BASE_FRAME),
        name,
        position,
        velocity,
        effort: Vec::new(),
    }
}

/// The calibrated `camera`, as `sensor_msgs/CameraInfo` has it: `plumb_bob` (k1 k2 p1 p2 k3)
/// for the pinhole model, `equidistant` (k1–k4) for the fisheye one.
pub fn camera_info(stamp: Time, camera: &Camera) -> CameraInfo {
    let (model, d) = match camera.distortion {
        Distortion::Pinhole { .. } => ("plumb_bob", camera.distortion.coefficients()),
        Distortion::Fisheye { .. } => ("equidistant", camera.distortion.coefficients()),
    };
    let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
    CameraInfo {
        header: Header::new(stamp, CAMERA_FRAME),
        width: camera.image_size[0],
        height: camera.image_size[1],
        distortion_model: model.into(),
        d: d.to_vec(),
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    }
}

/// Each ball in `seen` (its colour, its centre in the robot frame, mm), a sphere of `radius_mm`
/// in its colour, shown for `lifetime_s`.
pub fn balls(
    stamp: Time,
    seen: &[(BallColor, Vector3<f64>)],
    radius_mm: f64,
    lifetime_s: f64,
) -> MarkerArray {
    let markers = seen
        .iter()
        .enumerate()
        .map(|(k, (color, robot))| {
            let [r, g, bl] = color.display_rgb().map(|c| f32::from(c) / 255.0);
            Marker {
                header: Header::new(stamp, BASE_FRAME),
                ns: "balls".into(),
                id: i32::try_from(k).unwrap_or(i32::MAX),
                position: [robot.x / 1000.0, robot.y / 1000.0, robot.z / 1000.0],
                diameter: 2.0 * radius_mm / 1000.0,
                color: [r, g, bl, 1.0],
                lifetime_s,
                text: color.to_string(),
            }
        })
        .collect();
    MarkerArray { markers }
}

/// A JSON document as a `std_msgs/String`.
pub fn json(value: &serde_json::Value) -> StringMsg {
    StringMsg {
        data: value.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_urdf_frames_put_the_tool_where_the_model_does() {
        let model = ArmModel::hephaestus();
        let frames = ArmFrames::of(&model);
        assert_eq!(frames.names, ["base_yaw", "shoulder", "elbow"]);
        for q in [[0.0, 0.0, 0.0], [0.4, 0.3, -0.5], [-1.0, 1.2, 0.8]] {
            let q = JointVector::from(q);
            let chain = frames.transforms(Time::default(), &q);
            // Down the chain from base_link to tool.
            let mut at = IsometryMatrix3::identity();
            let mut link = BASE_FRAME.to_owned();
            while let Some(t) = chain.iter().find(|t| t.header.frame_id == link) {
                let [x, y, z] = t.translation;
                let [i, j, k, w] = t.rotation;
                let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k));
                at *= IsometryMatrix3::from_parts(Translation3::new(x, y, z), rot.to_rotation_matrix());
                link = t.child_frame_id.clone();
            }
            assert_eq!(link, "tool");
            let want = model.forward(&q) / 1000.0;
            assert!(
                (at.translation.vector - want).norm() < 1e-9,
                "{q:?}: {} vs {want}",
                at.translation.vector
            );
        }
    }
}
