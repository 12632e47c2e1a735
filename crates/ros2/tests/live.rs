//! The live session against a zenoh router on loopback standing in for `rmw_zenohd`, and a
//! checker session standing in for ROS: exact data keys, 33-byte attachments numbered from 1,
//! payloads that decode, the node's and entities' liveliness tokens, the stop honoured
//! whatever its payload, trajectories taken only when asked for and checked first, an absent
//! router said once and no error.

#![cfg(feature = "zenoh")]
#![allow(clippy::unwrap_used)]

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hephaestus_ros2::keys::{self, Qos};
use hephaestus_ros2::live::{Commands, LiveOptions, Session};
use hephaestus_ros2::msgs::{Empty, JointState, JointTrajectory, Message, Time, TrajectoryPoint};
use zenoh::Wait;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn session(mode: &str, endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", &format!("\"{mode}\"")).unwrap();
    let key = if mode == "router" {
        "listen/endpoints"
    } else {
        "connect/endpoints"
    };
    c.insert_json5(key, &format!("[\"{endpoint}\"]")).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    zenoh::open(c).wait().unwrap()
}

fn until(what: &str, mut ok: impl FnMut() -> bool) {
    let t = Instant::now();
    while !ok() {
        assert!(t.elapsed() < Duration::from_secs(10), "{what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

struct Bench {
    _router: zenoh::Session,
    ros: zenoh::Session,
    live: Session,
    stop: Arc<AtomicBool>,
    trajectories: std::sync::mpsc::Receiver<JointTrajectory>,
    said: Arc<Mutex<Vec<String>>>,
}

fn bench(commands: bool) -> Bench {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let router = session("router", &endpoint);
    let ros = session("client", &endpoint);
    let stop = Arc::new(AtomicBool::new(false));
    let (to, trajectories) = std::sync::mpsc::sync_channel(4);
    let said = Arc::new(Mutex::new(Vec::new()));
    let kept = said.clone();
    let options = LiveOptions {
        endpoint,
        domain: 7,
        namespace: "lab/bench3".into(),
        node: hephaestus_ros2::keys::NODE,
        commands,
    };
    let live = Session::open(
        &options,
        Commands {
            stop: Some(stop.clone()),
            trajectories: Some(to),
            say: Arc::new(move |line| kept.lock().unwrap().push(line)),
        },
    )
    .unwrap();
    Bench {
        _router: router,
        ros,
        live,
        stop,
        trajectories,
        said,
    }
}

#[test]
fn samples_go_out_on_their_exact_keys_with_their_attachments_and_the_graph_sees_the_node() {
    let b = bench(false);
    // Each sample: its key, its payload, its attachment.
    type Got = Vec<(String, Vec<u8>, Vec<u8>)>;
    let got: Arc<Mutex<Got>> = Arc::default();
    let into = got.clone();
    let _sub = b
        .ros
        .declare_subscriber("7/**")
        .callback(move |s| {
            let attachment = s.attachment().map(|a| a.to_bytes().to_vec()).unwrap_or_default();
            into.lock().unwrap().push((
                s.key_expr().to_string(),
                s.payload().to_bytes().to_vec(),
                attachment,
            ));
        })
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let mut outlet = b.live.outlet();
    let js = JointState {
        name: vec!["base_yaw".into()],
        position: vec![0.5],
        ..JointState::default()
    };
    let topic = "/lab/bench3/joint_states";
    until("the samples", || {
        outlet.put(topic, JointState::TYPE, Qos::reliable(10), 0, &js.to_cdr());
        got.lock().unwrap().len() >= 3
    });
    let got = got.lock().unwrap().clone();
    let want = keys::data_key(7, topic, JointState::TYPE);
    assert_eq!(
        want,
        format!(
            "7/lab/bench3/joint_states/sensor_msgs::msg::dds_::JointState_/{}",
            hephaestus_ros2::types::rihs01(JointState::TYPE)
        )
    );
    for (k, (key, payload, attachment)) in got.iter().take(3).enumerate() {
        assert_eq!(key, &want);
        assert_eq!(JointState::from_cdr(payload).unwrap(), js);
        assert_eq!(attachment.len(), 33);
        let seq = i64::from_le_bytes(attachment[..8].try_into().unwrap());
        let ts = i64::from_le_bytes(attachment[8..16].try_into().unwrap());
        assert_eq!(attachment[16], 0x10);
        assert!(seq >= 1 && (k == 0 || seq > 1));
        assert!(ts > 1_700_000_000_000_000_000, "{ts}");
    }
    let seqs: Vec<i64> = got
        .iter()
        .map(|(_, _, a)| i64::from_le_bytes(a[..8].try_into().unwrap()))
        .collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "{seqs:?}");
    // The graph: the node's token and a token for each publisher and the stop subscription.
    drop(got);
    let replies = b.ros.liveliness().get("@ros2_lv/**").wait().unwrap();
    let mut tokens: Vec<String> = Vec::new();
    while let Ok(r) = replies.recv() {
        match r.result() {
            Ok(s) => tokens.push(s.key_expr().to_string()),
            Err(e) => eprintln!("REPLY ERR {e:?}"),
        }
    }
    let zid = &b.live.node().expect("connected").zid;
    assert!(
        tokens.contains(&format!("@ros2_lv/7/{zid}/0/0/NN/%/%lab%bench3/hephaestus")),
        "{tokens:?}"
    );
    assert!(
        tokens.iter().any(|t| t.contains(
            "/MP/%/%lab%bench3/hephaestus/%lab%bench3%joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_"
        )),
        "{tokens:?}"
    );
    assert!(
        tokens.iter().any(|t| t.contains(
            "/MS/%/%lab%bench3/hephaestus/%lab%bench3%hephaestus%stop/std_msgs::msg::dds_::Empty_/"
        )),
        "{tokens:?}"
    );
    assert!(
        !tokens.iter().any(|t| t.contains("joint_trajectory")),
        "no trajectory subscription without commands: {tokens:?}"
    );
    for t in &tokens {
        let parts = t.split('/').count();
        assert!(parts == 9 || parts == 13, "{t}");
        assert!(t.split('/').all(|p| !p.is_empty()), "{t}");
    }
}

#[test]
fn a_latched_sample_reaches_a_subscriber_that_comes_late() {
    let b = bench(false);
    until("connected", || b.live.node().is_some());
    let topic = "/lab/bench3/robot_description";
    let urdf = hephaestus_ros2::msgs::StringMsg {
        data: "<robot name=\"hephaestus\"/>".into(),
    };
    let latched = hephaestus_ros2::topics::ROBOT_DESCRIPTION.qos;
    assert!(latched.transient_local);
    b.live.outlet().put(
        topic,
        hephaestus_ros2::msgs::StringMsg::TYPE,
        latched,
        0,
        &urdf.to_cdr(),
    );
    std::thread::sleep(Duration::from_millis(500));
    let got: Arc<Mutex<Vec<Vec<u8>>>> = Arc::default();
    let into = got.clone();
    let key = keys::data_key(7, topic, hephaestus_ros2::msgs::StringMsg::TYPE);
    let _sub = (b.ros.declare_subscriber(key))
        .callback(move |s| into.lock().unwrap().push(s.payload().to_bytes().to_vec()))
        .wait()
        .unwrap();
    until("the URDF again", || !got.lock().unwrap().is_empty());
    let first = got.lock().unwrap()[0].clone();
    assert_eq!(hephaestus_ros2::msgs::StringMsg::from_cdr(&first).unwrap(), urdf);
}

fn publish(ros: &zenoh::Session, topic: &str, ty: &'static str, cdr: Vec<u8>) {
    let key = keys::data_key(7, topic, ty);
    let attachment = keys::attachment(1, 0, &[9; 16]).to_vec();
    ros.put(key, cdr).attachment(attachment).wait().unwrap();
}

#[test]
fn a_stop_is_always_honoured_and_trajectories_are_checked_before_they_are_taken() {
    let b = bench(true);
    std::thread::sleep(Duration::from_millis(500));
    // Malformed, or no Empty at all: a stop all the same.
    publish(&b.ros, "/lab/bench3/hephaestus/stop", Empty::TYPE, vec![1, 2, 3]);
    until("the stop", || b.stop.load(Ordering::SeqCst));
    let topic = "/lab/bench3/hephaestus/joint_trajectory";
    let point = |q: [f64; 3], s: i32| TrajectoryPoint {
        positions: q.to_vec(),
        time_from_start: Time { sec: s, nanosec: 0 },
        ..TrajectoryPoint::default()
    };
    let good = JointTrajectory {
        joint_names: ["base_yaw", "shoulder", "elbow"].map(String::from).to_vec(),
        points: vec![point([0.0, 0.5, 1.0], 2), point([0.1, 0.5, 1.0], 3)],
        ..JointTrajectory::default()
    };
    for bad in [
        JointTrajectory {
            points: vec![point([f64::NAN, 0.0, 0.0], 1)],
            ..good.clone()
        },
        JointTrajectory {
            points: vec![point([0.0, 0.0, 0.0], 2), point([0.0, 0.0, 0.0], 1)],
            ..good.clone()
        },
        JointTrajectory {
            points: (0..1001).map(|k| point([0.0; 3], k + 1)).collect(),
            ..good.clone()
        },
    ] {
        publish(&b.ros, topic, JointTrajectory::TYPE, bad.to_cdr());
    }
    publish(
        &b.ros,
        topic,
        JointTrajectory::TYPE,
        vec![0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f],
    );
    // The right bytes under another type's hash: another definition, refused.
    let key = keys::data_key(7, topic, JointTrajectory::TYPE);
    let wrong = format!("{}/RIHS01_{}", key.rsplit_once('/').unwrap().0, "ab".repeat(32));
    let attachment = keys::attachment(1, 0, &[9; 16]).to_vec();
    b.ros
        .put(wrong, good.to_cdr())
        .attachment(attachment)
        .wait()
        .unwrap();
    publish(&b.ros, topic, JointTrajectory::TYPE, good.to_cdr());
    let taken = b.trajectories.recv_timeout(Duration::from_secs(10)).unwrap();
    assert_eq!(taken, good);
    assert!(b.trajectories.try_recv().is_err(), "only the good one");
    let said = b.said.lock().unwrap().join("\n");
    assert_eq!(said.matches("was refused").count(), 5, "{said}");
    assert!(said.contains("another JointTrajectory"), "{said}");
    assert!(
        said.contains("finite") && said.contains("increase") && said.contains("1001 points"),
        "{said}"
    );
}

#[test]
fn an_absent_router_is_said_once_then_its_coming_and_going_once_each() {
    let said = Arc::new(Mutex::new(Vec::new()));
    let kept = said.clone();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let options = LiveOptions {
        endpoint: endpoint.clone(),
        domain: 0,
        namespace: String::new(),
        node: hephaestus_ros2::keys::NODE,
        commands: false,
    };
    let live = Session::open(
        &options,
        Commands {
            stop: Some(Arc::new(AtomicBool::new(false))),
            trajectories: None,
            say: Arc::new(move |line| kept.lock().unwrap().push(line)),
        },
    )
    .unwrap();
    let count = |what: &str| said.lock().unwrap().iter().filter(|l| l.contains(what)).count();
    // Samples meanwhile are dropped, never waited on: the puts end (bounded like `until`).
    let mut outlet = live.outlet();
    let (done, ended) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for _ in 0..5000 {
            outlet.put(
                "/joint_states",
                JointState::TYPE,
                Qos::reliable(10),
                0,
                &JointState::default().to_cdr(),
            );
        }
        done.send(()).unwrap();
    });
    ended.recv_timeout(Duration::from_secs(10)).unwrap();
    until("the absent router said", || count("no zenoh router answers") == 1);
    // Tried again each second: said once however long it stays away.
    std::thread::sleep(Duration::from_millis(2500));
    assert_eq!(count("no zenoh router answers"), 1, "{:?}", said.lock().unwrap());
    let router = session("router", &endpoint);
    until("the router's coming said", || {
        count("connected to the zenoh router") == 1
    });
    drop(router);
    until("the router's going said", || {
        count("no zenoh router answers") == 2
    });
    assert_eq!(count("connected to the zenoh router"), 1);
}
