//! End-to-end sorts in virtual time, through the emulated firmware and the rendered camera.

use std::time::Duration;

use hephaestus_scenario::*;
use hephaestus_sim::{Fault, Lighting, Renderer, SceneSpec, SimBall, World};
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
        green: hephaestus_sim::GreenShade::default(),
        surroundings: Default::default(),
        bins: hephaestus_sorter::SorterConfig::default().bins_on_table(),
    }
}

fn setup() -> SimSetup {
    SimSetup::default()
}

/// The sorter's eye on `world` as a user's calibration makes it: from rendered board photos.
fn calibrated(s: &SimSetup, renderer: &Renderer, world: &mut World) -> Perception {
    let (camera, pose) = calibrate_sim(renderer, world, &s.geometry).expect("the rendered photos calibrate");
    Perception {
        detector: hephaestus_vision::Detector::new(s.vision.clone()).expect("the built-in vision is valid"),
        camera,
        pose,
        geometry: s.geometry,
    }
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
    let renderer = renderer(hephaestus_sim::FrameSize::Svga);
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
    assert!(transitions.iter().zip(&r.transitions).all(|(a, b)| *a == b));
    let mut last_t = 0.0;
    let (mut moves, mut flowing, mut looks, mut closes) = (0, 0, 0, 0);
    for e in events {
        let t = match e {
            SortEvent::Transition(tr) => tr.t,
            SortEvent::Moved { t, report } => {
                moves += 1;
                flowing += usize::from(!report.via_s.is_empty());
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
    // The direct sequence: down to each ball in one flowing move, up and over to its bin in
    // another, two looks to confirm it.
    assert!(
        moves >= 4 * 2 && flowing >= 4 * 2 && looks >= 4 * 2 && closes >= 4,
        "{moves} moves ({flowing} flowing), {looks} looks, {closes} grasps"
    );
}

#[test]
fn a_ball_out_of_reach_is_skipped_and_the_rest_sorted() {
    let renderer = renderer(hephaestus_sim::FrameSize::Svga);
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
    let renderer = renderer(hephaestus_sim::FrameSize::Svga);
    let mut world = World::new(&spec(5, Lighting::normal()), renderer.clone());
    world.missed_grasps = 1;
    let r = simulate_world(world, 5, &setup(), renderer, &mut ()).unwrap();
    assert!(r.balls.iter().all(|b| b.sorted), "{:#?}", r.balls);
    assert!(r.balls.iter().any(|b| b.attempts == 2), "{:#?}", r.balls);
    assert!(r.transitions.iter().any(|t| t.why.contains("grasp missed")));
}

#[test]
fn a_link_fault_mid_move_ends_in_a_safe_stop() {
    let renderer = renderer(hephaestus_sim::FrameSize::Svga);
    let world = World::new(&spec(6, Lighting::normal()), renderer.clone());
    // The arm stops answering 6 s into the sort, in the middle of the work.
    world
        .firmware
        .lock()
        .unwrap()
        .scheduled_faults
        .push((Duration::from_secs(6), Fault::SilentAll));
    let r = simulate_world(world, 6, &setup(), renderer, &mut ()).unwrap();
    assert_eq!(r.final_state, "stopped");
    assert!(
        r.transitions.last().unwrap().why.contains("no reply"),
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
    let world = World::new(
        &spec(3, Lighting::normal()),
        renderer(hephaestus_sim::FrameSize::Svga),
    );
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
    let world = World::new(
        &spec(3, Lighting::normal()),
        renderer(hephaestus_sim::FrameSize::Svga),
    );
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

/// Down onto a ball past the point above it without stopping there, inside the corridor over
/// the ball; up and over to a bin the same way, above the safe height; a passage whose
/// corridor no flowing path keeps is made stop by stop.
#[test]
fn passages_flow_through_their_via_points_where_it_is_safe() {
    use hephaestus_arm::{Arm, ArmSettings};
    let world = World::new(
        &spec(3, Lighting::normal()),
        renderer(hephaestus_sim::FrameSize::Svga),
    );
    let new_arm = || {
        Arm::new(
            world.model.clone(),
            world.link(),
            world.clock.clone(),
            ArmSettings::default(),
        )
    };
    let mut arm = new_arm();
    let cfg = SorterConfig::default();
    let home = Vector3::from(cfg.home_mm);
    let look = hephaestus_kinematics::JointVector::from(cfg.look_deg.map(f64::to_radians));
    arm.move_jp(&look).unwrap();
    let ball = Vector3::new(130.0, 30.0, 12.0);
    let above = ball + Vector3::new(0.0, 0.0, cfg.approach_mm);
    let tool = |arm: &Arm<_>, q: [f64; 3]| arm.model().forward(&Vector3::from(q));
    let pick = Passage {
        points: vec![above, ball],
        ball,
        clear: false,
    };
    let moves = move_through(&mut arm, &pick, &home).unwrap();
    assert_eq!(moves.len(), 1, "one flowing move");
    let m = &moves[0];
    assert_eq!(m.via_s.len(), 1);
    let via = m.via_s[0];
    let passing = m
        .samples
        .iter()
        .min_by(|a, b| (a.t - via).abs().total_cmp(&(b.t - via).abs()))
        .unwrap();
    let speed = Vector3::from(passing.planned.qd).norm();
    assert!(
        speed > 0.3,
        "the joints pass the point above the ball at {speed} rad/s"
    );
    assert!((tool(&arm, passing.planned.q) - above).norm() < 2.0);
    for s in m.samples.iter().filter(|s| s.t >= via) {
        let p = tool(&arm, s.planned.q);
        assert!(p.z >= ball.z - 1.0, "below the ball: {p}");
        if p.z < above.z - 0.5 {
            assert!(
                (p.xy() - ball.xy()).norm() <= CORRIDOR_MM,
                "off the vertical: {p}"
            );
        }
    }
    assert!((arm.measured_cp().unwrap() - ball).norm() < 2.0);
    let flowing = m.elapsed_s;
    // The same two points stop by stop take longer.
    let mut stopping = new_arm();
    stopping.move_jp(&look).unwrap();
    let stops: f64 = [above, ball]
        .iter()
        .map(|x| move_within_slack(&mut stopping, x).unwrap().elapsed_s)
        .sum();
    assert!(flowing < stops - 0.05, "flowing {flowing} s, stopping {stops} s");

    // Up and over to a bin: one move, kept above the safe height past the point above the ball.
    let bin = Vector3::new(75.0, -140.0, 70.0);
    let carry = Passage {
        points: vec![above, bin],
        ball,
        clear: true,
    };
    let moves = move_through(&mut arm, &carry, &home).unwrap();
    assert_eq!(moves.len(), 1);
    let via = moves[0].via_s[0];
    for s in moves[0].samples.iter() {
        let p = tool(&arm, s.planned.q);
        if s.t < via && p.z < above.z - 0.5 {
            assert!(
                (p.xy() - ball.xy()).norm() <= CORRIDOR_MM,
                "off the vertical: {p}"
            );
        }
        if s.t > via + 0.011 {
            assert!(p.z >= SAFE_HEIGHT_MM, "low over the table: {p}");
        }
    }
    assert!((arm.measured_cp().unwrap() - bin).norm() < 2.0);

    // A "point above" 40 mm to the side of the ball: no flowing path keeps to the corridor.
    arm.move_jp(&look).unwrap();
    let skewed = Passage {
        points: vec![above + Vector3::new(40.0, 0.0, 0.0), ball],
        ball,
        clear: false,
    };
    let moves = move_through(&mut arm, &skewed, &home).unwrap();
    assert_eq!(moves.len(), 2, "stop by stop");
    assert!(moves.iter().all(|m| m.via_s.is_empty()));
    // An unreachable point is refused before anything moves.
    let before = arm.measured_jp().unwrap();
    let far = Passage {
        points: vec![Vector3::new(400.0, 0.0, 57.0), Vector3::new(400.0, 0.0, 12.0)],
        ball: Vector3::new(400.0, 0.0, 12.0),
        clear: false,
    };
    assert!(matches!(
        move_through(&mut arm, &far, &home),
        Err(hephaestus_arm::ArmError::Ik(_))
    ));
    assert!((arm.measured_jp().unwrap() - before).norm() < 1e-3);
}

/// What the sorter thinks the arm hides agrees with what the camera sees: over a bin the arm
/// hides no ball and every ball is found; above a ball it hides that ball.
#[test]
fn the_arm_hides_a_ball_only_when_it_stands_between_it_and_the_camera() {
    use hephaestus_arm::{Arm, ArmSettings};
    let s = setup();
    let mut world = World::new(
        &spec(3, Lighting::normal()),
        renderer(hephaestus_sim::FrameSize::Svga),
    );
    let (camera, pose) = calibrate_sim(
        &renderer(hephaestus_sim::FrameSize::Svga),
        &mut world,
        &s.geometry,
    )
    .unwrap();
    let perception = Perception {
        detector: hephaestus_vision::Detector::new(s.vision.clone()).unwrap(),
        camera,
        pose,
        geometry: s.geometry,
    };
    let balls: Vec<Vector3<f64>> = world.balls.iter().map(|b| b.center).collect();
    let mut arm = Arm::new(
        world.model.clone(),
        world.link(),
        world.clock.clone(),
        ArmSettings::default(),
    );
    for bin in &s.sorter.bins {
        arm.move_cp(&Vector3::from(bin.drop_mm)).unwrap();
        let q = arm.measured_jp().unwrap();
        assert!(
            !perception.hides(arm.model(), &q, &balls),
            "over the {} bin",
            bin.color
        );
        let seen = perception.locate(&world.frame());
        for b in &balls {
            assert!(
                seen.iter().any(|s| (s.robot.xy() - b.xy()).norm() < 5.0),
                "over the {} bin the ball at {b} is not seen: {seen:?}",
                bin.color
            );
        }
        // Anything else seen is in a bin (the arm cuts a bin's image into pieces), which the
        // sort never picks from.
        let in_bins = |p: &Vector3<f64>| {
            s.sorter
                .bins
                .iter()
                .any(|bin| (p.xy() - Vector3::from(bin.drop_mm).xy()).norm() <= BIN_KEEP_OUT_MM)
        };
        let extra = seen
            .iter()
            .filter(|s| !balls.iter().any(|b| (s.robot.xy() - b.xy()).norm() < 5.0));
        for e in extra {
            assert!(
                in_bins(&e.robot),
                "over the {} bin, a ball where none is: {e:?}",
                bin.color
            );
        }
    }
    for b in &balls {
        arm.move_cp(&(b + Vector3::new(0.0, 0.0, 45.0))).unwrap();
        let q = arm.measured_jp().unwrap();
        assert!(perception.hides(arm.model(), &q, &[*b]), "above the ball at {b}");
    }
}

/// Three times the light: every ball clips. None is sorted as a guess (the clipped pixels' hue
/// would put a yellow ball in the green bin); each is said, with what it may be.
#[test]
fn over_exposed_balls_are_left_and_said_never_sorted_as_a_guess_but_a_red_clipped_only_in_red() {
    let lighting = Lighting {
        intensity: 3.0,
        tint: [1.0; 3],
        ..Lighting::normal()
    };
    let r = simulate(
        &spec(3, lighting),
        &setup(),
        renderer(hephaestus_sim::FrameSize::Svga),
        &mut (),
    )
    .unwrap();
    assert_eq!(r.total, 4);
    // Three times the light clips red on every warm ball. More red light only makes the red ball
    // redder: it is sorted, into its own bin. The others could truly be another colour: left.
    for b in &r.balls {
        match b.color.as_str() {
            "red" => assert_eq!(b.bin.as_ref().map(|c| c.as_str()), Some("red"), "{r}"),
            _ => assert!(b.bin.is_none(), "{r}"),
        }
    }
    assert_eq!(r.unsure.len(), 3, "{r}");
    assert!(
        r.unsure
            .iter()
            .all(|u| u.contains("over-exposed") && u.contains("lower the exposure")),
        "{r}"
    );
    assert!(r.to_string().contains("left on the board: over-exposed"), "{r}");
}

#[test]
fn a_pink_foam_ball_beside_the_balls_is_no_target_and_is_left_alone() {
    let renderer = renderer(hephaestus_sim::FrameSize::Svga);
    let mut spec = spec(5, Lighting::normal());
    spec.distractor = true;
    let mut world = World::new(&spec, renderer.clone());
    assert!(world.clutter.iter().any(|c| c.color == "pink"));
    // As the camera sees it: recognised, rejected with its reason, and no fifth ball.
    let detector = hephaestus_vision::Detector::new(setup().vision).unwrap();
    let found = detector.detect(&world.frame());
    let pink: Vec<_> = found
        .rejected
        .iter()
        .filter(|r| matches!(r.why, hephaestus_vision::RejectReason::NotATarget { .. }))
        .collect();
    assert_eq!(pink.len(), 1, "{:#?}", found.rejected);
    assert_eq!(pink[0].color, "pink");
    assert!(
        found.balls.iter().all(|b| b.color != "pink"),
        "{:#?}",
        found.balls
    );
    // The sort takes the four balls and never the foam one.
    let r = simulate(&spec, &setup(), renderer, &mut ()).unwrap();
    all_sorted(&r);
}

/// A camera that renders warm hues lower: the orange ball's pixels turned 13° towards red
/// (23° → 10°, inside red's band, 14° from the red ball), as one real bench reads them. With the red ball in view its
/// colour comes from the frame's order, and it is offered first: once the red ball has gone
/// to its bin, nothing would tell it from a red one.
#[test]
fn a_ball_coloured_by_the_frames_order_is_offered_first() {
    let s = setup();
    let svga = renderer(hephaestus_sim::FrameSize::Svga);
    let mut world = World::new(&spec(3, Lighting::normal()), svga.clone());
    let perception = calibrated(&s, &svga, &mut world);
    let mut frame = world.frame();
    let before = perception.detector.detect(&frame);
    assert_ne!(
        before.balls[0].color, "orange",
        "the orange ball is not first anyway"
    );
    let orange = before.balls.iter().find(|b| b.color == "orange").unwrap();
    let ([u, v], r) = (orange.pixel, orange.radius_px + 2.0);
    for (x, y, p) in frame.enumerate_pixels_mut() {
        if (x as f64 - u).hypot(y as f64 - v) <= r {
            let turned = hephaestus_vision::synthetic::rotate_hue(p.0, -13.0);
            *p = image::Rgb(turned.map(|v| v.round().clamp(0.0, 255.0) as u8));
        }
    }
    let (located, _) = perception.look(&frame);
    assert_eq!(located.len(), 4);
    assert_eq!(located[0].color, "orange");
    assert!((located[0].pixel - nalgebra::Vector2::new(u, v)).norm() < 3.0);
    let found = perception.detector.detect(&frame);
    let b = found.balls.iter().find(|b| b.color == "orange").unwrap();
    assert!(b.color_from_frame && b.hue_deg < 17.0, "{b:?}");
}

/// One ball and three lit LEDs, two of whose glows read as round red balls of one size: the
/// frame alone cannot say which size is the kit's, so the detector by itself reports them; the
/// sorter's perception knows a ball's size at each pixel from its calibration and leaves them,
/// and the ball is sorted.
#[test]
fn a_lone_ball_among_lit_leds_is_sorted_and_the_leds_left() {
    let s = setup();
    let svga = renderer(hephaestus_sim::FrameSize::Svga);
    let mut spec = spec(7, Lighting::normal());
    spec.balls = 1;
    spec.colors = vec!["yellow".into()];
    spec.surroundings.leds = 3;
    let mut world = World::new(&spec, svga.clone());
    assert_eq!(world.props.len(), 3);
    let perception = calibrated(&s, &svga, &mut world);
    let frame = world.frame();
    let alone = perception.detector.detect(&frame);
    assert_eq!(alone.balls.len(), 3, "{:#?}", alone.balls);
    let (located, _) = perception.look(&frame);
    assert_eq!(located.len(), 1, "{located:?}");
    assert_eq!(located[0].color, "yellow");
    let sized = perception.detector.detect_expecting(
        &frame,
        &s.geometry.ball_size(&perception.camera, &perception.pose),
    );
    let glows = sized
        .rejected
        .iter()
        .filter(|r| matches!(r.why, hephaestus_vision::RejectReason::WrongSize { .. }))
        .count();
    assert_eq!(glows, alone.balls.len() - 1, "{:#?}", sized.rejected);
    let r = simulate(&spec, &s, svga, &mut ()).unwrap();
    assert_eq!((r.sorted, r.total), (1, 1), "{r}");
}

/// The bound of a two-ball sort in the paper's sequence, by hand: every move there is a
/// straight line in joint space from rest to rest, whose least time is the trapezoid (or the
/// triangle) of the one scalar along it; each grasp and drop the gripper's configured time; the
/// looks none of the arm's time; the confirmation's wait no part of it.
#[test]
fn the_bound_of_a_two_ball_sort_is_its_moves_trapezoids_and_its_gripper() {
    let mut s = setup();
    s.sorter.sequence = Sequence::Paper;
    let mut scene = spec(4, Lighting::normal());
    scene.balls = 2;
    let mut events: Vec<SortEvent> = Vec::new();
    let r = simulate(&scene, &s, renderer(hephaestus_sim::FrameSize::Svga), &mut events).unwrap();
    assert_eq!((r.sorted, r.total), (2, 2), "{:#?}", r.transitions);
    let joints = s.model.joints();
    let mut moving = 0.0;
    let mut moves = 0;
    for e in &events {
        let SortEvent::Moved { report, .. } = e else {
            continue;
        };
        let (q0, q1) = (
            report.samples[0].planned.q,
            report.samples.last().unwrap().planned.q,
        );
        let d: [f64; 3] = std::array::from_fn(|j| q1[j] - q0[j]);
        let length = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if length < 1e-9 {
            continue;
        }
        // Straight: every sample on the segment from start to goal.
        for sample in &report.samples {
            let q = sample.planned.q;
            let along = (0..3).map(|j| (q[j] - q0[j]) * d[j]).sum::<f64>() / (length * length);
            let off = (0..3)
                .map(|j| (q[j] - q0[j] - along * d[j]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(off < 1e-9, "a move off its straight line by {off} rad");
        }
        // Along s ∈ [0, 1]: ṡ ≤ min v/|d|, s̈ ≤ min a/|d|.
        let (v, a) = (0..3)
            .filter(|&j| d[j] != 0.0)
            .fold((f64::INFINITY, f64::INFINITY), |(v, a), j| {
                (
                    v.min(joints[j].max_velocity / d[j].abs()),
                    a.min(joints[j].max_acceleration / d[j].abs()),
                )
            });
        moving += if a > v * v {
            1.0 / v + v / a
        } else {
            2.0 / a.sqrt()
        };
        moves += 1;
    }
    assert!(moves >= 12, "{moves} moves");
    let bound = &r.time.bound;
    assert!(
        (bound.moving_s - moving).abs() < 0.005 * moving,
        "{} s against {moving} s by hand",
        bound.moving_s
    );
    // Two balls: a grasp and a drop each, and the gripper's commands (a link call each, a
    // millisecond of arm time).
    let gripper = 4.0 * s.sorter.gripper_s;
    assert!((gripper..gripper + 0.01).contains(&bound.grasping_s), "{bound:?}");
    assert_eq!((bound.looking_s, bound.waiting_s), (0.0, 0.0));
    // What was spent adds up to the sort's arm time, the confirmations' waits in it.
    let spent = &r.time.spent;
    assert!((spent.total() - r.sim_time_s).abs() < 1e-9);
    assert!(spent.waiting_s >= 2.0 * s.sorter.confirm_s - 1e-9, "{spent:?}");
    assert!(spent.moving_s > bound.moving_s);
    let [first, second] = r.time.balls.as_slice() else {
        panic!("{} balls timed", r.time.balls.len());
    };
    for ball in [first, second] {
        assert!(
            ball.bound.total() > 0.0 && ball.bound.total() < ball.spent.total(),
            "{ball:?}"
        );
    }
}

/// The next ball is chosen and confirmed from frames taken while the arm carries the one
/// before: one that rolls 20 mm during that carry is taken where it rolled to (a grasp where it
/// was would close 20 mm off it and miss), and no stop is made to look for it.
#[test]
fn looks_on_the_move_find_a_ball_that_rolled_20_mm_during_the_carry() {
    let renderer = renderer(hephaestus_sim::FrameSize::Svga);
    let mut world = World::new(
        &SceneSpec {
            balls: 0,
            ..spec(11, Lighting::normal())
        },
        renderer.clone(),
    );
    for (color, x, y) in [("yellow", 150.0, -50.0), ("red", 150.0, 40.0)] {
        world.balls.push(SimBall {
            color: color.into(),
            rgb: hephaestus_sim::ball_rgb(color),
            center: Vector3::new(x, y, 12.0),
            radius: 12.0,
        });
        world.places.push(hephaestus_sim::BallPlace::OnTable);
    }
    // The red goes first (from the look at -90°, 105° to it and 44° from its bin to the yellow,
    // against 72° and 95° the other way); the yellow rolls in the middle of its carry.
    world.roll = Some(hephaestus_sim::Roll {
        ball: 0,
        by_mm: Vector3::new(-20.0, 0.0, 0.0),
        after_s: 0.8,
    });
    let r = simulate_world(world, 11, &setup(), renderer, &mut ()).unwrap();
    assert!(
        r.success(),
        "{:#?}\n{:#?}",
        r.balls,
        r.transitions
            .iter()
            .map(|t| format!("{:.2} {} -> {}: {}", t.t, t.from, t.to, t.why))
            .collect::<Vec<_>>()
    );
    assert!(r.worst_grasp_mm <= 3.0, "{} mm", r.worst_grasp_mm);
    assert!(r.transitions.iter().all(|t| !t.why.contains("grasp missed")));
    // Red first, then the yellow, seen where it rolled to.
    let approaches: Vec<&str> = r
        .transitions
        .iter()
        .filter(|t| t.to == "approach")
        .map(|t| t.why.as_str())
        .collect();
    assert_eq!(approaches.len(), 2, "{approaches:#?}");
    let seen = r
        .transitions
        .iter()
        .find_map(|t| t.why.split("saw a yellow ball at (").nth(1))
        .unwrap();
    let xy: Vec<f64> = seen
        .split(&[',', ')'])
        .take(2)
        .map(|v| v.trim().parse().unwrap())
        .collect();
    assert!((xy[0] - 130.0).hypot(xy[1] + 50.0) <= 3.0, "seen at {xy:?}");
    // After the yellow's drop the board is found empty from over its bin: what the arm hides
    // there the carry's looks had in view, so no move is made just to look (the time between
    // is the link's round trips).
    let last_drop = r.transitions.iter().rposition(|t| t.from == "recall").unwrap();
    let end = r.transitions.last().unwrap();
    assert_eq!(end.to, "done");
    assert!(
        end.t - r.transitions[last_drop].t < 0.05,
        "{:.3} s from the drop to done",
        end.t - r.transitions[last_drop].t
    );
    // The red's drop straight to the yellow's approach (or its confirmation): no search.
    let after_drop = r.transitions.iter().find(|t| t.from == "recall").unwrap();
    assert!(
        after_drop.to == "approach" || after_drop.to == "confirm",
        "{after_drop:?}"
    );
}
