//! `sort --mcap`: the run recorded as MCAP with the `ros2` profile, read back as a ROS tool
//! would (the schema, QoS and hash of each channel, the summary's statistics, every message
//! decoded), at the simulated run's clock; Ctrl-C leaves a whole file; bad paths and namespaces
//! are refused before anything runs.

#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;

use common::{run, s, scratch};
use hephaestus_ros2::msgs::{JointState, StringMsg, TfMessage};

/// Each topic's messages: (log time, bytes).
type ByTopic = BTreeMap<String, Vec<(u64, Vec<u8>)>>;

/// The summary of the recording at `path`, and every message in it.
fn messages(path: &std::path::Path) -> (mcap::Summary, ByTopic) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let mut by_topic = ByTopic::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        by_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, m.data.to_vec()));
    }
    (summary, by_topic)
}

#[test]
fn a_simulated_sort_is_recorded_as_ros2_mcap_that_every_topic_decodes_from() {
    let dir = scratch("ros2-mcap");
    let file = dir.join("sort.mcap");
    let out = run(&[
        "sort",
        "--seed",
        "3",
        "--json",
        "--mcap",
        s(&file),
        "--ros-namespace",
        "/lab/bench3",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["mcap"]["path"], s(&file));
    let (summary, by_topic) = messages(&file);
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, report["mcap"]["messages"].as_u64().unwrap());
    let topics: Vec<&str> = by_topic.keys().map(String::as_str).collect();
    for t in [
        "/lab/bench3/joint_states",
        "/lab/bench3/tf",
        "/lab/bench3/camera/image_raw/compressed",
        "/lab/bench3/camera/camera_info",
        "/lab/bench3/hephaestus/balls",
        "/lab/bench3/hephaestus/state",
        "/lab/bench3/robot_description",
    ] {
        assert!(topics.contains(&t), "{t} missing from {topics:?}");
    }
    for channel in summary.channels.values() {
        let schema = channel.schema.as_ref().expect("every channel has its schema");
        assert_eq!(
            (schema.encoding.as_str(), channel.message_encoding.as_str()),
            ("ros2msg", "cdr")
        );
        let ty: &'static str = hephaestus_ros2::types::def(&schema.name).unwrap().name;
        assert_eq!(
            channel.metadata["topic_type_hash"],
            hephaestus_ros2::types::rihs01(ty)
        );
        assert!(channel.metadata["offered_qos_profiles"].contains("reliability: "));
    }
    // Joint states every control tick, at least 40 a second of log time, from the fixed epoch.
    let js = &by_topic["/lab/bench3/joint_states"];
    let epoch = hephaestus_ros2::recorder::SIMULATED_EPOCH_NS;
    assert!(
        js[0].0 >= epoch && js[0].0 < epoch + 60_000_000_000,
        "{}",
        js[0].0
    );
    let span = (js.last().unwrap().0 - js[0].0) as f64 / 1e9;
    assert!(
        js.len() as f64 / span >= 40.0,
        "{} joint states in {span} s",
        js.len()
    );
    let first = JointState::from_cdr(&js[0].1).unwrap();
    assert_eq!(first.name[..3], ["base_yaw", "shoulder", "elbow"]);
    assert_eq!(first.header.stamp.nanos(), js[0].0);
    let worst_gap = js.windows(2).map(|w| w[1].0 - w[0].0).max().unwrap();
    assert!(worst_gap <= 25_000_000, "a gap of {worst_gap} ns");
    // The frames of the URDF, the board and the camera.
    let mut frames: Vec<String> = by_topic["/lab/bench3/tf"]
        .iter()
        .flat_map(|(_, b)| TfMessage::from_cdr(b).unwrap().transforms)
        .map(|t| t.child_frame_id)
        .collect();
    frames.sort();
    frames.dedup();
    assert_eq!(
        frames,
        [
            "board",
            "camera_optical",
            "frame0",
            "link1",
            "link2",
            "link3",
            "tool"
        ]
    );
    // One image (and its calibration, and the balls) for each look; the state's transitions.
    let looks = by_topic["/lab/bench3/camera/image_raw/compressed"].len();
    assert!(looks >= 4);
    assert_eq!(by_topic["/lab/bench3/camera/camera_info"].len(), looks);
    assert_eq!(by_topic["/lab/bench3/hephaestus/balls"].len(), looks);
    let states: Vec<serde_json::Value> = by_topic["/lab/bench3/hephaestus/state"]
        .iter()
        .map(|(_, b)| serde_json::from_str(&StringMsg::from_cdr(b).unwrap().data).unwrap())
        .collect();
    assert!(
        states.iter().filter(|s| s["decides_a_ball"] == true).count() >= 4,
        "{states:?}"
    );
    let urdf = StringMsg::from_cdr(&by_topic["/lab/bench3/robot_description"][0].1).unwrap();
    assert!(urdf.data.contains("<robot name=\"hephaestus\""));
    // The same seed records the same run.
    let again = dir.join("again.mcap");
    assert!(
        run(&[
            "sort",
            "--seed",
            "3",
            "--mcap",
            s(&again),
            "--ros-namespace",
            "/lab/bench3"
        ])
        .status
        .success()
    );
    assert_eq!(
        messages(&again).1.keys().collect::<Vec<_>>(),
        by_topic.keys().collect::<Vec<_>>()
    );
    assert_eq!(messages(&again).1["/lab/bench3/joint_states"].len(), js.len());
}

#[test]
fn bad_namespaces_and_recording_paths_are_refused_before_the_sort() {
    let dir = scratch("ros2-bad");
    let config = dir.join("hephaestus.toml");
    std::fs::write(&config, hephaestus_config::Config::default().to_toml_string()).unwrap();
    for (args, says) in [
        (
            vec!["sort", "--mcap", "x.mcap", "--ros-namespace", "/"],
            "--ros-namespace",
        ),
        (
            vec!["sort", "--mcap", "x.mcap", "--ros-namespace", "lab bench"],
            "--ros-namespace",
        ),
        (
            vec!["sort", "--mcap", "x.mcap", "--ros-namespace", "../up"],
            "--ros-namespace",
        ),
        (vec!["sort", "--mcap", s(&dir)], "is a directory"),
        (vec!["sort", "--ros2", "192.168.1.20:7447"], "--ros2"),
        (vec!["sort", "--ros2", "tcp/host:0"], "--ros2"),
        (vec!["console", "--ros2", "tcp/a b:7447"], "--ros2"),
        (
            vec!["sort", "--ros2", "tcp/127.0.0.1:7447", "--ros-domain", "233"],
            "--ros-domain",
        ),
        (vec!["sort", "--ros2-commands"], "--ros2"),
        (
            vec!["--config", s(&config), "sort", "--mcap", s(&config)],
            "over the input",
        ),
    ] {
        let out = run(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(said.contains(says), "{args:?}: {said}");
    }
    assert!(!dir.join("x.mcap").exists());
    // A domain from the environment is checked as the flag is.
    let out = common::run_env(
        &["sort", "--ros2", "tcp/127.0.0.1:7447"],
        &[("ROS_DOMAIN_ID", "999")],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--ros-domain"));
}

/// Built without the `ros2` and `foxglove` features, a well-formed --ros2 or --foxglove is
/// refused before any work, saying how to build it.
#[test]
fn live_flags_without_their_features_say_how_to_get_them() {
    let mut flags: Vec<(&[&str], &str)> = Vec::new();
    if !cfg!(feature = "ros2") {
        flags.push((&["--ros2", "tcp/127.0.0.1:7447"], "--features ros2"));
    }
    if !cfg!(feature = "foxglove") {
        flags.push((&["--foxglove"], "--features foxglove"));
    }
    for (flag, says) in flags {
        for cmd in ["sort", "console"] {
            let out = run(&[&[cmd][..], flag].concat());
            assert_eq!(out.status.code(), Some(2), "{cmd} {flag:?}");
            let said = String::from_utf8_lossy(&out.stderr);
            assert!(said.contains(says), "{cmd}: {said}");
        }
    }
}

#[cfg(unix)]
#[test]
#[ignore = "a sort on the wall clock, interrupted: a few seconds"]
fn ctrl_c_mid_recording_leaves_a_whole_mcap() {
    let dir = scratch("ros2-ctrl-c");
    let file = dir.join("cut.mcap");
    let out = common::signalled(
        &["sort", "--realtime", "--mcap", s(&file)],
        std::time::Duration::from_millis(4000),
        nix::sys::signal::Signal::SIGINT,
        std::time::Duration::from_secs(60),
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (summary, by_topic) = messages(&file);
    assert!(summary.stats.unwrap().message_count > 10);
    assert!(!by_topic["/joint_states"].is_empty());
    // Nothing but the recording beside it: no part file left.
    let left: Vec<_> = std::fs::read_dir(dir.join("."))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

/// `emulate --world --mcap`: what the world holds, under NS/world, until Ctrl-C — the arm, the
/// camera's view, the balls (none put down: an empty array), the URDF; nothing to stop.
#[cfg(unix)]
#[test]
#[ignore = "the emulated world on the wall clock, interrupted: a few seconds"]
fn the_emulated_world_is_recorded_under_its_own_namespace_until_ctrl_c() {
    let dir = scratch("ros2-world");
    let file = dir.join("world.mcap");
    let out = common::signalled(
        &[
            "emulate",
            "--world",
            "--udp",
            "127.0.0.1:0",
            "--camera-http",
            "127.0.0.1:0",
            "--mcap",
            s(&file),
            "--ros-namespace",
            "/lab/b1",
        ],
        std::time::Duration::from_millis(2500),
        nix::sys::signal::Signal::SIGINT,
        std::time::Duration::from_secs(60),
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (_, by_topic) = messages(&file);
    let js = &by_topic["/lab/b1/world/joint_states"];
    // 50 a second for about two seconds (the rendering of the first frames takes its share).
    assert!(js.len() > 40, "{}", js.len());
    let first = JointState::from_cdr(&js[0].1).unwrap();
    assert_eq!(first.name, ["base_yaw", "shoulder", "elbow", "gripper"]);
    assert!(!by_topic["/lab/b1/world/camera/image_raw/compressed"].is_empty());
    assert!(!by_topic["/lab/b1/world/hephaestus/balls"].is_empty());
    assert_eq!(by_topic["/lab/b1/world/robot_description"].len(), 1);
    // Log times are the wall clock's.
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    assert!(now - js[0].0 < 600_000_000_000, "{}", js[0].0);
}

#[test]
fn world_topics_need_the_world_and_take_no_commands() {
    for (args, says) in [
        (
            vec!["emulate", "--udp", "127.0.0.1:0", "--mcap", "x.mcap"],
            "with --world",
        ),
        (
            vec![
                "emulate",
                "--world",
                "--udp",
                "127.0.0.1:0",
                "--camera-http",
                "127.0.0.1:0",
                "--ros2",
                "tcp/127.0.0.1:7447",
                "--ros2-commands",
            ],
            "takes no commands",
        ),
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(said.contains(says), "{args:?}: {said}");
    }
}
