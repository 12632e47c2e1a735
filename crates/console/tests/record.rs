//! `console --mcap`: the session recorded at the wall clock as the ROS world reads it — the
//! joints at every reading (50 a second while idle), their frames, the camera's pictures five
//! a second with the calibration once it is known, and a sort's transitions and balls.

#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::{Setup, bench};
use hephaestus_ros2::msgs::{JointState, StringMsg};

#[test]
fn a_session_is_recorded_at_the_wall_clock_and_every_topic_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("session.mcap");
    let b = bench(Setup {
        mcap: Some(path.clone()),
        ..Setup::default()
    });
    let started = hephaestus_ros2::recorder::wall_clock_ns();
    b.console.calibrate_by_hand(8).unwrap();
    assert_eq!(
        b.post("/api/jog", "a", r#"{"axis": "z", "step_mm": 10}"#).status,
        200
    );
    assert_eq!(b.post("/api/gripper", "a", r#"{"closed": true}"#).status, 200);
    std::thread::sleep(Duration::from_millis(1500));
    let common::Bench { console, .. } = b;
    let done = console.shutdown().unwrap().expect("a recording");
    assert!(done.seconds > 1.5, "{done:?}");
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, done.messages);
    let mut by_topic: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        by_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, m.data.to_vec()));
    }
    let js = &by_topic["/joint_states"];
    assert!(
        js[0].0 >= started - 5_000_000_000,
        "at the wall clock: {}",
        js[0].0
    );
    let span = (js.last().unwrap().0 - js[0].0) as f64 / 1e9;
    assert!(
        js.len() as f64 / span >= 40.0,
        "{} joint states in {span:.1} s",
        js.len()
    );
    // The gripper closed: its joint at 0 in the last state.
    let last = JointState::from_cdr(&js.last().unwrap().1).unwrap();
    assert_eq!(last.name.last().map(String::as_str), Some("gripper"));
    assert_eq!(last.position.last(), Some(&0.0));
    assert!(by_topic["/tf"].len() >= js.len());
    // Pictures five a second, each with the calibration once it is known.
    let images = by_topic["/camera/image_raw/compressed"].len();
    assert!(
        images as f64 >= 3.0 * done.seconds && images as f64 <= 6.0 * done.seconds,
        "{images} in {}",
        done.seconds
    );
    assert!(!by_topic["/camera/camera_info"].is_empty());
    let urdf = StringMsg::from_cdr(&by_topic["/robot_description"][0].1).unwrap();
    assert!(urdf.data.contains("base_yaw"));
}
