//! Commands from ROS 2 as the console takes them (the zenoh side is the ros2 crate's): a joint
//! trajectory followed through every move's checks on the emulated workstation, refused when a
//! joint is past its limit, too fast, named wrong, or while a client holds control; the stop
//! flag given out holds a long move where it is.

#![allow(clippy::unwrap_used)]

mod common;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use common::{Bench, Setup, bench};
use hephaestus_ros2::msgs::{JointTrajectory, Time, TrajectoryPoint};

fn trajectory(points: &[([f64; 3], f64)]) -> JointTrajectory {
    JointTrajectory {
        joint_names: ["base_yaw", "shoulder", "elbow"].map(String::from).to_vec(),
        points: points
            .iter()
            .map(|(q, t)| TrajectoryPoint {
                positions: q.iter().map(|d| d.to_radians()).collect(),
                time_from_start: Time::from_nanos((t * 1e9) as u64),
                ..TrajectoryPoint::default()
            })
            .collect(),
        ..JointTrajectory::default()
    }
}

fn narrative(b: &Bench) -> String {
    b.state()["sort"]["narrative"].to_string()
}

fn until(b: &Bench, what: &str) -> String {
    let t = Instant::now();
    loop {
        let n = narrative(b);
        if n.contains(what) {
            return n;
        }
        assert!(t.elapsed() < Duration::from_secs(30), "no `{what}` in {n}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn truth_deg(b: &Bench) -> [f64; 3] {
    let t = b.truth();
    [0, 1, 2].map(|i| t["arm"]["joints_deg"][i].as_f64().unwrap())
}

#[test]
fn a_trajectory_is_followed_through_every_check_and_refused_while_a_client_controls() {
    let mut b = bench(Setup::default());
    let to = b.console.take_trajectories().unwrap();
    // Names in another order than the arm's: each position goes to its joint.
    let mut good = trajectory(&[([10.0, 30.0, -20.0], 1.5), ([20.0, 25.0, -30.0], 2.5)]);
    good.joint_names.swap(0, 2);
    for p in &mut good.points {
        p.positions.swap(0, 2);
    }
    to.send(good).unwrap();
    until(&b, "the joint_trajectory from ROS is done");
    let q = truth_deg(&b);
    for (got, want) in q.iter().zip([20.0, 25.0, -30.0]) {
        assert!((got - want).abs() < 1.0, "{q:?}");
    }
    for (bad, why) in [
        (trajectory(&[([0.0, 0.0, 170.0], 3.0)]), "limit"),
        (trajectory(&[([-90.0, 25.0, -30.0], 0.05)]), "more than its limit"),
        (
            JointTrajectory {
                joint_names: vec!["base_yaw".into(), "shoulder".into(), "wrist".into()],
                ..trajectory(&[([0.0, 0.0, 0.0], 2.0)])
            },
            "joint_names",
        ),
    ] {
        to.send(bad).unwrap();
        let n = until(&b, why);
        assert!(n.contains("was refused"), "{n}");
    }
    // Nothing refused moved the arm.
    let still = truth_deg(&b);
    assert!(still.iter().zip(q).all(|(a, b)| (a - b).abs() < 0.5), "{still:?}");
    // A client in control: the console is its, not ROS's.
    assert!(b.secret("page").is_some());
    to.send(trajectory(&[([0.0, 30.0, -20.0], 2.0)])).unwrap();
    let n = until(&b, "controls the arm");
    assert!(n.contains("page"), "{n}");
    assert!(truth_deg(&b).iter().zip(q).all(|(a, b)| (a - b).abs() < 0.5));
}

#[test]
fn the_stop_flag_given_out_holds_a_long_move_where_it_is() {
    let mut b = bench(Setup::default());
    let to = b.console.take_trajectories().unwrap();
    let stop = b.console.stop_flag();
    let start = truth_deg(&b);
    to.send(trajectory(&[([60.0, 20.0, -10.0], 6.0)])).unwrap();
    until(&b, "a joint_trajectory from ROS: 1 point\"");
    std::thread::sleep(Duration::from_millis(1500));
    stop.store(true, Ordering::SeqCst);
    let n = until(&b, "ended early");
    assert!(n.contains("stopped"), "{n}");
    let held = truth_deg(&b);
    std::thread::sleep(Duration::from_millis(500));
    let later = truth_deg(&b);
    // Moved, held short of the target, and still.
    assert!((held[0] - start[0]).abs() > 1.0, "{start:?} → {held:?}");
    assert!(held[0] < 50.0, "{held:?}");
    assert!((later[0] - held[0]).abs() < 0.5, "{held:?} → {later:?}");
}
