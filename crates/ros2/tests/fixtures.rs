//! Each message's CDR against bytes rosbags (0.11.9, its ROS 2 Jazzy store) serialised from the
//! same values, checked in as hex (`tests/fixtures/*.hex`), and read back where the bench reads
//! that type.

#![allow(clippy::unwrap_used)]

use hephaestus_ros2::msgs::*;

fn fixture(name: &str) -> Vec<u8> {
    let path = format!("{}/tests/fixtures/{name}.hex", env!("CARGO_MANIFEST_DIR"));
    let hex = std::fs::read_to_string(&path).unwrap();
    let hex = hex.trim();
    (0..hex.len() / 2)
        .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}

fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header::new(Time { sec, nanosec }, frame)
}

#[test]
fn joint_state() {
    let js = JointState {
        header: header(1_766_577_600, 250_000_000, "base_link"),
        name: ["base_yaw", "shoulder", "elbow", "gripper"]
            .map(String::from)
            .to_vec(),
        position: vec![0.1, -0.5, 1.25, 1.0],
        velocity: vec![0.0, 0.25, -0.125, 0.0],
        effort: vec![],
    };
    assert_eq!(js.to_cdr(), fixture("joint_state"));
    assert_eq!(JointState::from_cdr(&fixture("joint_state")).unwrap(), js);
}

#[test]
fn tf_message() {
    let t = |frame: &str, child: &str, translation, rotation| TransformStamped {
        header: header(5, 7, frame),
        child_frame_id: child.into(),
        translation,
        rotation,
    };
    let tf = TfMessage {
        transforms: vec![
            t("world", "base_link", [0.0, 0.0, 0.055], [0.0, 0.0, 0.0, 1.0]),
            t("base_link", "link1", [0.01, -0.02, 0.03], [0.5, -0.5, 0.5, 0.5]),
        ],
    };
    assert_eq!(tf.to_cdr(), fixture("tf_message"));
    assert_eq!(TfMessage::from_cdr(&fixture("tf_message")).unwrap(), tf);
}

#[test]
fn compressed_image() {
    let data = [0xff, 0xd8, 0xff, 0xe0, 1, 2, 3, 0xff, 0xd9];
    let image = CompressedImage {
        header: header(2, 3, "camera_optical"),
        format: "jpeg".into(),
        data: &data,
    };
    assert_eq!(image.to_cdr(), fixture("compressed_image"));
}

#[test]
fn camera_info() {
    let info = CameraInfo {
        header: header(2, 3, "camera_optical"),
        height: 600,
        width: 800,
        distortion_model: "equidistant".into(),
        d: vec![0.01, -0.002, 0.0003, -0.00004],
        k: [420.0, 0.0, 400.0, 0.0, 421.0, 300.0, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [420.0, 0.0, 400.0, 0.0, 0.0, 421.0, 300.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    };
    assert_eq!(info.to_cdr(), fixture("camera_info"));
}

#[test]
fn marker_array() {
    let markers = MarkerArray {
        markers: vec![Marker {
            header: header(9, 10, "base_link"),
            ns: "balls".into(),
            id: 3,
            position: [0.1, 0.02, 0.012],
            diameter: 0.024,
            color: [0.9, 0.1, 0.1, 1.0],
            lifetime_s: 1.5,
            text: "red".into(),
        }],
    };
    assert_eq!(markers.to_cdr(), fixture("marker_array"));
}

#[test]
fn string_and_empty() {
    let s = StringMsg {
        data: r#"{"to":"approach"}"#.into(),
    };
    assert_eq!(s.to_cdr(), fixture("string"));
    assert_eq!(StringMsg::from_cdr(&fixture("string")).unwrap(), s);
    assert_eq!(Empty.to_cdr(), fixture("empty"));
    Empty::from_cdr(&fixture("empty")).unwrap();
}

#[test]
fn joint_trajectory() {
    let traj = JointTrajectory {
        header: Header::default(),
        joint_names: ["base_yaw", "shoulder", "elbow"].map(String::from).to_vec(),
        points: vec![TrajectoryPoint {
            positions: vec![0.0, 0.5, 1.0],
            time_from_start: Time { sec: 2, nanosec: 0 },
            ..TrajectoryPoint::default()
        }],
    };
    assert_eq!(traj.to_cdr(), fixture("joint_trajectory"));
    assert_eq!(
        JointTrajectory::from_cdr(&fixture("joint_trajectory")).unwrap(),
        traj
    );
    // Cut anywhere, it is an error, never a panic or an allocation its counts ask for.
    let whole = fixture("joint_trajectory");
    for cut in 0..whole.len() {
        assert!(JointTrajectory::from_cdr(&whole[..cut]).is_err(), "cut at {cut}");
    }
}
