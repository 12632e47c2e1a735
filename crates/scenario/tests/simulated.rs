//! End-to-end sorts in virtual time, through the emulated firmware and the rendered camera.

use std::time::Duration;

use hephaestus_scenario::*;
use hephaestus_sim::{Fault, Lighting, SceneSpec, SimBall, World};
use hephaestus_sorter::*;
use nalgebra::Vector3;

fn spec(seed: u64, lighting: Lighting) -> SceneSpec {
    SceneSpec {
        seed,
        colors: ["red", "orange", "yellow", "green"]
            .map(hephaestus_vision::BallColor::from)
            .to_vec(),
        balls: 4,
        lighting,
        touching: false,
        distractor: false,
    }
}

fn setup() -> SimSetup {
    SimSetup::default()
}

fn all_sorted(r: &SimReport) {
    assert_eq!(r.total, 4);
    for b in &r.balls {
        assert!(b.sorted, "{b:?}\n{:#?}", r.transitions);
        assert_eq!(b.bin.as_deref(), Some(b.color.as_str()));
    }
    assert_eq!(r.final_state, "done");
    // Worst over the whole board, far corners included, in any light.
    assert!(
        r.calibration_error_mm < 2.0,
        "estimated calibration off by {} mm",
        r.calibration_error_mm
    );
}

#[test]
fn four_balls_sorted_under_normal_dim_and_bright_light() {
    let renderer = renderer();
    for (seed, light) in [
        (1, Lighting::normal()),
        (2, Lighting::dim()),
        (3, Lighting::bright()),
    ] {
        let mut events: Vec<SortEvent> = Vec::new();
        let r = simulate(&spec(seed, light), &setup(), renderer.clone(), &mut events).unwrap();
        all_sorted(&r);
        assert!(r.sim_time_s > 10.0, "virtual time passes: {}", r.sim_time_s);
        observed_everything(&r, &events);
    }
}

/// The observer heard every transition, every move with its samples, every look with the truth.
fn observed_everything(r: &SimReport, events: &[SortEvent]) {
    let transitions: Vec<&Transition> = events
        .iter()
        .filter_map(|e| match e {
            SortEvent::Transition(t) => Some(t),
            _ => None,
        })
        .collect();
    assert_eq!(transitions.len(), r.transitions.len());
    assert!(
        transitions
            .iter()
            .zip(&r.transitions)
            .all(|(a, b)| a.to == b.2 && a.why == b.3)
    );
    let mut last_t = 0.0;
    let (mut moves, mut looks, mut closes) = (0, 0, 0);
    for e in events {
        let t = match e {
            SortEvent::Transition(tr) => tr.t,
            SortEvent::Moved { t, report } => {
                moves += 1;
                assert!(report.samples.len() >= 2 && report.samples.iter().all(|s| s.measured.is_some()));
                *t
            }
            SortEvent::Gripper { t, closed } => {
                closes += usize::from(*closed);
                *t
            }
            SortEvent::Looked {
                t,
                frame,
                seen,
                truth,
                ..
            } => {
                looks += 1;
                assert_eq!(frame.dimensions(), (800, 600));
                assert!(seen.len() <= truth.len() + 1);
                assert_eq!(truth.len(), 4);
                *t
            }
        };
        assert!(t >= last_t, "events in time order");
        last_t = t;
    }
    assert!(
        moves >= 4 * 6 && looks >= 4 * 2 && closes >= 4,
        "{moves} moves, {looks} looks, {closes} grasps"
    );
}

#[test]
fn a_ball_out_of_reach_is_skipped_and_the_rest_sorted() {
    let renderer = renderer();
    let mut world = World::new(&spec(4, Lighting::normal()), renderer.clone());
    // On the board's far corner, beyond the arm's 200 mm.
    world.balls.push(SimBall {
        color: "green".into(),
        rgb: hephaestus_sim::ball_rgb("green"),
        center: Vector3::new(195.0, 118.0, 12.0),
        radius: 12.0,
    });
    world.places.push(hephaestus_sim::BallPlace::OnTable);
    let r = simulate_world(world, 4, &setup(), renderer, &mut ()).unwrap();
    let far = r.balls.last().unwrap();
    assert!(!far.reachable && !far.sorted);
    assert!(
        far.error.as_deref().is_some_and(|e| e.contains("reach")),
        "{far:?}"
    );
    assert!(
        r.balls.iter().filter(|b| b.reachable).all(|b| b.sorted),
        "{:#?}",
        r.balls
    );
    assert!(r.success());
}

#[test]
fn a_missed_grasp_is_seen_and_retried() {
    let renderer = renderer();
    let mut world = World::new(&spec(5, Lighting::normal()), renderer.clone());
    world.missed_grasps = 1;
    let r = simulate_world(world, 5, &setup(), renderer, &mut ()).unwrap();
    assert!(r.balls.iter().all(|b| b.sorted), "{:#?}", r.balls);
    assert!(r.balls.iter().any(|b| b.attempts == 2), "{:#?}", r.balls);
    assert!(r.transitions.iter().any(|t| t.3.contains("grasp missed")));
}

#[test]
fn a_link_fault_mid_move_ends_in_a_safe_stop() {
    let renderer = renderer();
    let world = World::new(&spec(6, Lighting::normal()), renderer.clone());
    // The arm stops answering 12 s into the sort, in the middle of the work.
    world
        .firmware
        .lock()
        .unwrap()
        .scheduled_faults
        .push((Duration::from_secs(12), Fault::SilentAll));
    let r = simulate_world(world, 6, &setup(), renderer, &mut ()).unwrap();
    assert_eq!(r.final_state, "stopped");
    assert!(
        r.transitions.last().unwrap().3.contains("no reply"),
        "{:?}",
        r.transitions.last()
    );
    assert!(!r.success());
    assert!(
        r.balls
            .iter()
            .any(|b| b.error.as_deref().is_some_and(|e| e.contains("sort stopped")))
    );
}

/// A target just past the joint limits (the shoulder at its limit, half a millimetre further
/// along the base's radius) is refused by plain IK and reached within the sorter's slack; one
/// ten millimetres past is refused by both.
#[test]
fn a_target_at_the_edge_of_the_reach_is_reached_within_the_slack() {
    use hephaestus_arm::{Arm, ArmSettings};
    use hephaestus_kinematics::IkSolver;
    let world = World::new(&spec(3, Lighting::normal()), renderer());
    let model = world.model.clone();
    let mut q = model.homing_pose();
    q[1] = model.limits()[1].max - 1e-9;
    let edge = model.forward(&q);
    let radial = Vector3::new(edge.x, edge.y, 0.0).normalize();
    let solve = |x: &Vector3<f64>| model.solve_ik(x, &model.homing_pose(), &IkSolver::Analytic);
    // The side of the edge the limit is on: where half a millimetre more is refused.
    let out = [radial, -radial]
        .into_iter()
        .find(|d| solve(&(edge + d * 0.5)).is_err())
        .expect("one side of the shoulder's limit is out of reach");
    let mut arm = Arm::new(
        model.clone(),
        world.link(),
        world.clock.clone(),
        ArmSettings::default(),
    );
    arm.home().unwrap();
    let target = edge + out * 0.5;
    let reached = move_within_slack(&mut arm, &target).unwrap();
    assert!(model.within_limits(&reached.goal), "{:?}", reached.goal);
    let off = (model.forward(&reached.goal) - target).norm();
    assert!(
        off > 0.4 && off <= REACH_SLACK_MM + 0.5,
        "{off} mm from the target"
    );
    assert!(move_within_slack(&mut arm, &(edge + out * 10.0)).is_err());
}

/// From low over the board to a bin: by way of home (the straight joint path would pass the
/// held ball low over the table); from high above, straight.
#[test]
fn a_move_too_low_over_the_table_goes_by_way_of_home() {
    use hephaestus_arm::{Arm, ArmSettings};
    let world = World::new(&spec(3, Lighting::normal()), renderer());
    let mut arm = Arm::new(
        world.model.clone(),
        world.link(),
        world.clock.clone(),
        ArmSettings::default(),
    );
    let cfg = SorterConfig::default();
    let (home, bin) = (Vector3::from(cfg.home_mm), Vector3::new(75.0, -140.0, 70.0));
    arm.move_cp(&Vector3::new(150.0, 60.0, 20.0)).unwrap();
    let low = move_clear(&mut arm, &bin, &home).unwrap();
    assert_eq!(low.len(), 2, "by way of home");
    assert!((arm.model().forward(&low[0].goal) - home).norm() < 1.0);
    assert!((arm.measured_cp().unwrap() - bin).norm() < 2.0);
    // The legs taken straight stay above the safe height all the way.
    let from_home = move_clear(&mut arm, &Vector3::new(75.0, 140.0, 70.0), &home).unwrap();
    assert_eq!(from_home.len(), 1, "the bins' height to another bin is clear");
    for leg in low[1..].iter().chain(&from_home) {
        let lowest = leg
            .samples
            .iter()
            .map(|s| arm.model().forward(&nalgebra::Vector3::from(s.planned.q)).z)
            .fold(f64::INFINITY, f64::min);
        assert!(lowest >= SAFE_HEIGHT_MM - 1.0, "a leg dips to {lowest} mm");
    }
}
