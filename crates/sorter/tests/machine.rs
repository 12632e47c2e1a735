//! Every transition of the state machine, as a pure function.

use hephaestus_sorter::*;
use nalgebra::{Vector2, Vector3};

/// The paper's sequence, which most of these tests walk through.
fn cfg() -> SorterConfig {
    SorterConfig {
        sequence: Sequence::Paper,
        ..SorterConfig::default()
    }
}

fn ball(color: &str, x: f64, y: f64) -> Located {
    Located {
        color: color.into(),
        pixel: Vector2::zeros(),
        radius_px: 20.0,
        robot: Vector3::new(x, y, 12.0),
        color_from_frame: false,
    }
}

fn moving(t: f64, seen: Vec<Located>, place_in_view: bool) -> MovingLook {
    MovingLook {
        t,
        seen,
        place_in_view,
    }
}

fn target(attempts: u32) -> Target {
    let p = Vector3::new(120.0, 30.0, 12.0);
    Target {
        color: "red".into(),
        position: p,
        first_seen: p,
        attempts,
    }
}

#[test]
fn search_sees_confirms_and_approaches() {
    let c = cfg();
    let s = transition(&State::Search { empty_looks: 0 }, &Event::Start, &c, &[]);
    assert_eq!(s.state, State::Search { empty_looks: 0 });
    assert_eq!(s.actions, vec![Action::MoveToLook, Action::Look]);
    let s = transition(&s.state, &Event::Seen(vec![ball("red", 120.0, 30.0)]), &c, &[]);
    let State::Confirm { target: t, .. } = &s.state else {
        panic!("{:?}", s.state)
    };
    assert_eq!(s.actions, vec![Action::Wait(c.confirm_s), Action::Look]);
    // The same ball, moved by noise of a few mm: confirmed, approach above it with the gripper open.
    let s = transition(&s.state, &Event::Seen(vec![ball("red", 122.0, 29.0)]), &c, &[]);
    assert!(matches!(s.state, State::Approach { .. }));
    assert_eq!(s.actions[0], Action::OpenGripper);
    assert_eq!(
        s.actions[1],
        Action::MoveTo(Vector3::new(122.0, 29.0, 12.0 + c.approach_mm))
    );
    assert_eq!(t.attempts, 0);
}

#[test]
fn a_ball_lost_on_the_second_look_goes_back_to_search() {
    let c = cfg();
    let s = transition(
        &State::Confirm {
            target: target(0),
            waited_s: 0.0,
        },
        &Event::Seen(vec![ball("red", 170.0, -60.0)]),
        &c,
        &[],
    );
    assert_eq!(s.state, State::Search { empty_looks: 0 });
    assert!(s.why.contains("lost"));
}

#[test]
fn empty_looks_end_the_sort() {
    let c = cfg();
    let s = transition(&State::Search { empty_looks: 0 }, &Event::Seen(vec![]), &c, &[]);
    assert_eq!(s.state, State::Search { empty_looks: 1 });
    let s = transition(&s.state, &Event::Seen(vec![]), &c, &[]);
    assert_eq!(s.state, State::Done);
    assert!(s.actions.is_empty());
}

#[test]
fn balls_without_a_bin_or_given_up_are_ignored() {
    let c = cfg();
    let skipped = [Vector3::new(120.0, 30.0, 12.0)];
    let s = transition(
        &State::Search { empty_looks: 0 },
        &Event::Seen(vec![ball("purple", 100.0, 0.0), ball("red", 121.0, 31.0)]),
        &c,
        &skipped,
    );
    assert_eq!(s.state, State::Search { empty_looks: 1 });
    // Nor is anything seen in a bin (the red bin's drop point is (75, -140)): sorted already,
    // or a piece of the bin; a ball just outside the keep-out is taken.
    let in_bin = ball("red", 75.0 + BIN_KEEP_OUT_MM * 0.9, -140.0);
    let s = transition(
        &State::Search { empty_looks: 0 },
        &Event::Seen(vec![in_bin]),
        &c,
        &[],
    );
    assert_eq!(s.state, State::Search { empty_looks: 1 });
    let outside = ball("red", 75.0 + BIN_KEEP_OUT_MM * 1.1, -140.0);
    let s = transition(
        &State::Search { empty_looks: 0 },
        &Event::Seen(vec![outside]),
        &c,
        &[],
    );
    assert!(matches!(s.state, State::Confirm { .. }), "{:?}", s.state);
}

#[test]
fn the_pick_and_place_sequence() {
    let c = cfg();
    let t = target(0);
    let seq = [
        (State::Approach { target: t.clone() }, "descend"),
        (State::Descend { target: t.clone() }, "grasp"),
        (State::Grasp { target: t.clone() }, "lift"),
        (State::Lift { target: t.clone() }, "verify"),
        (State::CarryHome { target: t.clone() }, "to-bin"),
        (State::ToBin { target: t.clone() }, "release"),
    ];
    for (s, next) in seq {
        assert_eq!(
            transition(&s, &Event::ActionsDone, &c, &[]).state.name(),
            next,
            "from {}",
            s.name()
        );
    }
    assert_eq!(
        entry(&State::Grasp { target: t.clone() }, &c)[0],
        Action::CloseGripper
    );
    assert_eq!(
        entry(&State::ToBin { target: t.clone() }, &c),
        vec![Action::MoveTo(Vector3::new(75.0, -140.0, 70.0))]
    );
    let s = transition(
        &State::Release { target: t.clone() },
        &Event::ActionsDone,
        &c,
        &[],
    );
    assert_eq!(s.state, State::ReturnHome);
    assert_eq!(
        s.outcome,
        Some(Outcome::Sorted {
            target: t,
            bin: "red".into()
        })
    );
    assert_eq!(s.actions, vec![Action::MoveTo(Vector3::new(100.0, 0.0, 140.0))]);
    assert_eq!(
        transition(&State::ReturnHome, &Event::ActionsDone, &c, &[]).state,
        State::Search { empty_looks: 0 }
    );
}

#[test]
fn verify_catches_a_missed_grasp_and_retries_then_skips() {
    let c = cfg();
    let still_there = Event::Seen(vec![ball("red", 121.0, 30.0)]);
    let s = transition(&State::Verify { target: target(0) }, &still_there, &c, &[]);
    let State::Approach { target: t } = &s.state else {
        panic!("{:?}", s.state)
    };
    assert_eq!(t.attempts, 1);
    let s = transition(
        &State::Verify {
            target: target(c.max_attempts - 1),
        },
        &still_there,
        &c,
        &[],
    );
    assert_eq!(s.state, State::Search { empty_looks: 0 });
    assert!(
        matches!(s.outcome, Some(Outcome::Skipped { ref reason, .. }) if reason.contains("grasp failed"))
    );
    // Gone from the board: carried home.
    let s = transition(
        &State::Verify { target: target(0) },
        &Event::Seen(vec![]),
        &c,
        &[],
    );
    assert!(matches!(s.state, State::CarryHome { .. }));
}

#[test]
fn unreachable_balls_are_skipped_with_the_reason() {
    let c = cfg();
    let s = transition(
        &State::Approach { target: target(0) },
        &Event::Refused("out of reach by 30 mm".into()),
        &c,
        &[],
    );
    assert_eq!(s.state, State::Search { empty_looks: 0 });
    assert!(
        matches!(s.outcome, Some(Outcome::Skipped { ref reason, .. }) if reason.contains("out of reach"))
    );
}

#[test]
fn faults_and_timeouts_stop_the_arm() {
    let c = cfg();
    for s in [
        State::Search { empty_looks: 0 },
        State::Lift { target: target(0) },
        State::ToBin { target: target(0) },
    ] {
        let f = transition(&s, &Event::Fault("servo 2 does not answer".into()), &c, &[]);
        assert!(matches!(f.state, State::Stopped { ref reason } if reason.contains("servo 2")));
        assert!(f.actions.is_empty());
        let t = transition(&s, &Event::Timeout, &c, &[]);
        assert!(matches!(t.state, State::Stopped { ref reason } if reason.contains("timed out")));
    }
}

#[test]
fn the_direct_sequence_flows_and_verifies_after_the_drop() {
    let c = SorterConfig::default();
    assert_eq!(c.sequence, Sequence::Direct);
    let s = transition(
        &State::Search { empty_looks: 0 },
        &Event::Seen(vec![ball("red", 120.0, 30.0)]),
        &c,
        &[],
    );
    assert!(matches!(s.state, State::Confirm { .. }));
    assert_eq!(s.actions, vec![Action::Wait(DIRECT_CONFIRM_S), Action::Look]);
    // Confirmed: open, and down past the point above the ball in one passage.
    let t = target(0);
    let above = t.position + Vector3::new(0.0, 0.0, c.approach_mm);
    let s = transition(
        &State::Confirm {
            target: t.clone(),
            waited_s: 0.0,
        },
        &Event::Seen(vec![ball("red", 120.0, 30.0)]),
        &c,
        &[],
    );
    assert!(matches!(s.state, State::Approach { .. }));
    assert_eq!(
        s.actions,
        vec![
            Action::OpenGripper,
            Action::MoveThrough(Passage {
                points: vec![above, t.position],
                ball: t.position,
                clear: false,
            })
        ]
    );
    let s = transition(&s.state, &Event::ActionsDone, &c, &[]);
    assert_eq!(s.state, State::Grasp { target: t.clone() });
    // Closed: up and over to the bin in one passage kept above the table.
    let s = transition(&s.state, &Event::ActionsDone, &c, &[]);
    assert_eq!(s.state, State::ToBin { target: t.clone() });
    assert_eq!(
        s.actions,
        vec![Action::MoveThrough(Passage {
            points: vec![above, Vector3::new(75.0, -140.0, 70.0)],
            ball: t.position,
            clear: true,
        })]
    );
    let s = transition(&s.state, &Event::ActionsDone, &c, &[]);
    assert_eq!(s.state, State::Release { target: t.clone() });
    // Dropped: the looks taken on the carry say whether the grasp held; no outcome until then.
    let s = transition(&s.state, &Event::ActionsDone, &c, &[]);
    assert_eq!(s.state, State::Recall { target: t.clone() });
    assert_eq!(s.outcome, None);
    assert_eq!(s.actions, vec![Action::RecallLooks]);
    // Where the arm hid the ball's place all the way, the look that verifies the grasp is taken
    // from over the bin if the arm hides nothing there, else from out of its way.
    let hidden = Event::LookedOnTheMove(vec![moving(0.4, vec![], false)]);
    let s = transition(&s.state, &hidden, &c, &[]);
    assert_eq!(s.state, State::Verify { target: t.clone() });
    assert_eq!(s.outcome, None);
    assert_eq!(s.actions, vec![Action::ClearView(t.position), Action::Look]);
    // Gone from the board: sorted, and the same look shows the next ball.
    let next = transition(&s.state, &Event::Seen(vec![ball("green", 90.0, -60.0)]), &c, &[]);
    assert!(matches!(next.outcome, Some(Outcome::Sorted { .. })));
    assert!(
        matches!(&next.state, State::Confirm { target, .. } if target.color == "green"),
        "{:?}",
        next.state
    );
    assert!(next.why.contains("left the board"), "{}", next.why);
    // Nothing else in view: that look counts as the first empty one.
    let none = transition(&s.state, &Event::Seen(vec![]), &c, &[]);
    assert!(matches!(none.outcome, Some(Outcome::Sorted { .. })));
    assert_eq!(none.state, State::Search { empty_looks: 1 });
    // Still on the board: the grasp missed; try again, no ball recorded.
    let missed = transition(&s.state, &Event::Seen(vec![ball("red", 121.0, 30.0)]), &c, &[]);
    assert!(matches!(&missed.state, State::Approach { target } if target.attempts == 1));
    assert_eq!(missed.outcome, None);
    // A stop while verifying still records the ball dropped over its bin.
    let stopped = transition(&s.state, &Event::Fault("interrupted".into()), &c, &[]);
    assert!(matches!(stopped.state, State::Stopped { .. }));
    assert!(matches!(stopped.outcome, Some(Outcome::Sorted { .. })));
    // The confirmation wait is never longer than asked.
    let quick = SorterConfig {
        confirm_s: 0.05,
        ..SorterConfig::default()
    };
    assert_eq!(
        entry(
            &State::Confirm {
                target: target(0),
                waited_s: 0.0
            },
            &quick
        )[0],
        Action::Wait(0.05)
    );
}

#[test]
fn a_direct_confirmation_looks_again_until_two_looks_agree_within_the_bound() {
    let c = SorterConfig::default();
    let mut state = State::Confirm {
        target: target(0),
        waited_s: 0.0,
    };
    // A ball that rolls 15 mm between looks (beyond match_mm) never gets two agreeing looks.
    let mut x = 120.0;
    let mut confirms = 0;
    loop {
        x += 15.0;
        let s = transition(&state, &Event::Seen(vec![ball("red", x, 30.0)]), &c, &[]);
        match &s.state {
            State::Confirm { target, waited_s } => {
                confirms += 1;
                assert_eq!(
                    target.position.x, x,
                    "the newest sighting is the one to agree with"
                );
                assert!(*waited_s <= c.confirm_s + 1e-9);
                assert_eq!(s.actions, vec![Action::Wait(DIRECT_CONFIRM_S), Action::Look]);
                state = s.state.clone();
            }
            State::Search { .. } => break,
            other => panic!("{other:?}"),
        }
    }
    // 1 s in steps of 0.2 s: the first look's wait and four more.
    assert_eq!(confirms, 4);
    // Once it stops: the next look agrees with the last, and the approach begins.
    let rolled = State::Confirm {
        target: Target {
            position: Vector3::new(150.0, 30.0, 12.0),
            ..target(0)
        },
        waited_s: 0.4,
    };
    let s = transition(&rolled, &Event::Seen(vec![ball("red", 151.0, 30.0)]), &c, &[]);
    assert!(matches!(s.state, State::Approach { .. }), "{:?}", s.state);
    // The paper's sequence gives up at the first disagreement.
    let s = transition(&rolled, &Event::Seen(vec![ball("red", 170.0, 30.0)]), &cfg(), &[]);
    assert_eq!(s.state, State::Search { empty_looks: 0 });
}

#[test]
fn the_reason_names_the_ball_in_english() {
    let c = cfg();
    let search = State::Search { empty_looks: 0 };
    let orange = transition(&search, &Event::Seen(vec![ball("orange", 120.0, 30.0)]), &c, &[]);
    assert_eq!(orange.why, "saw an orange ball at (120.0, 30.0) mm");
    let red = transition(&search, &Event::Seen(vec![ball("red", 120.0, 30.0)]), &c, &[]);
    assert_eq!(red.why, "saw a red ball at (120.0, 30.0) mm");
}

#[test]
fn looks_on_the_move_verify_the_grasp_and_confirm_the_next_ball() {
    let c = SorterConfig::default();
    let recall = State::Recall { target: target(0) };
    let after = |looks: Vec<MovingLook>| transition(&recall, &Event::LookedOnTheMove(looks), &c, &[]);
    // The place left empty, and the next ball seen twice 0.4 s apart: sorted, straight to it,
    // where the last look saw it.
    let s = after(vec![
        moving(0.2, vec![], false),
        moving(0.4, vec![ball("green", 90.0, -60.0)], true),
        moving(0.8, vec![ball("green", 91.0, -60.0)], true),
    ]);
    assert!(
        matches!(s.outcome, Some(Outcome::Sorted { .. })),
        "{:?}",
        s.outcome
    );
    assert!(
        matches!(&s.state, State::Approach { target } if target.color == "green" && target.position.x == 91.0),
        "{:?}",
        s.state
    );
    assert!(s.why.contains("confirmed on the way"), "{}", s.why);
    // Seen twice but only 0.1 s apart: not yet confirmed; confirmed from where the arm is.
    let s = after(vec![
        moving(0.7, vec![ball("green", 90.0, -60.0)], true),
        moving(0.8, vec![ball("green", 90.0, -60.0)], true),
    ]);
    assert!(
        matches!(&s.state, State::Confirm { target, waited_s } if target.color == "green" && *waited_s == 0.0)
    );
    assert_eq!(s.actions, vec![Action::Wait(DIRECT_CONFIRM_S), Action::Look]);
    // It rolled 20 mm between the looks: the one the last look saw is to be confirmed, not the
    // one where it was.
    let s = after(vec![
        moving(0.4, vec![ball("green", 90.0, -60.0)], true),
        moving(0.8, vec![ball("green", 110.0, -60.0)], true),
    ]);
    assert!(
        matches!(&s.state, State::Confirm { target, .. } if target.position.x == 110.0),
        "{:?}",
        s.state
    );
    // Still on the board in the last look that had its place in view (the later one did not):
    // the grasp missed, try again, nothing recorded.
    let s = after(vec![
        moving(0.4, vec![ball("red", 121.0, 30.0)], true),
        moving(0.8, vec![], false),
    ]);
    assert!(
        matches!(&s.state, State::Approach { target } if target.attempts == 1),
        "{:?}",
        s.state
    );
    assert_eq!(s.outcome, None);
    // Nothing left in view: sorted, and a search from where the arm is unless it hides a place.
    let s = after(vec![moving(0.8, vec![], true)]);
    assert!(matches!(s.outcome, Some(Outcome::Sorted { .. })));
    assert_eq!(s.state, State::Search { empty_looks: 0 });
    assert_eq!(s.actions, vec![Action::ClearBoard, Action::Look]);
    // Of two balls, the first of the order that turns the base least from the red bin (at
    // -62°): the orange at -22° (40°, then 40° from its bin at +62° to the yellow at +22°), not
    // the yellow listed first (84°, then 58° from its bin at -80° to the orange).
    let two = vec![ball("yellow", 150.0, 60.0), ball("orange", 150.0, -60.0)];
    let s = after(vec![
        moving(0.4, two.clone(), true),
        moving(0.8, two.clone(), true),
    ]);
    assert!(
        matches!(&s.state, State::Approach { target } if target.color == "orange"),
        "{:?}",
        s.state
    );
    // But a ball whose colour the others told goes first, while they are there to tell it.
    let mut told = two.clone();
    told[0].color_from_frame = true;
    let s = after(vec![moving(0.4, told.clone(), true), moving(0.8, told, true)]);
    assert!(
        matches!(&s.state, State::Approach { target } if target.color == "yellow"),
        "{:?}",
        s.state
    );
    // Three balls: the order searched whole. From the look (at -90°), the red at -35° first
    // (55°), then from its bin (-62°) the yellow at -29° (33°), then from its bin (-80°) the
    // green at -42° (38°): 126° in all; the nearest first, the green (48°), would send the base
    // to its bin at +80° and back (195° at best).
    let three = vec![
        ball("green", 100.0, -90.0),
        ball("red", 130.0, -90.0),
        ball("yellow", 160.0, -90.0),
    ];
    let s = transition(&State::Search { empty_looks: 0 }, &Event::Seen(three), &c, &[]);
    assert!(
        matches!(&s.state, State::Confirm { target, .. } if target.color == "red"),
        "{:?}",
        s.state
    );
    // A stop here still records the ball dropped over its bin.
    let s = transition(&recall, &Event::Fault("interrupted".into()), &c, &[]);
    assert!(matches!(s.state, State::Stopped { .. }));
    assert!(matches!(s.outcome, Some(Outcome::Sorted { .. })));
}
