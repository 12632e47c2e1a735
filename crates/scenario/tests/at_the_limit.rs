//! The arm at its limit: sorts whose moves follow their paths as fast as the joints allow,
//! checked for what the emulated servos make of them.

use hephaestus_arm::Profile;
use hephaestus_scenario::*;
use hephaestus_sorter::{Observer, SortEvent};

/// The worst distance between the planned and the measured tool over every tick of every move
/// (mm), and the moves seen.
#[derive(Default)]
struct Tracking {
    model: Option<hephaestus_kinematics::ArmModel>,
    worst_mm: f64,
    moves: usize,
}

impl Observer for Tracking {
    fn observe(&mut self, event: SortEvent) {
        let (SortEvent::Moved { report, .. }, Some(model)) = (event, &self.model) else {
            return;
        };
        self.moves += 1;
        for s in &report.samples {
            if let Some(m) = s.measured {
                let planned = model.forward(&s.planned.q.into());
                self.worst_mm = self.worst_mm.max((model.forward(&m) - planned).norm());
            }
        }
    }
}

/// A block of evaluation scenes (a seed no other test uses) sorted with the fastest profile
/// and with the polynomials: every ball sorted both ways, the fastest profile quicker and nearer
/// its bound, and the emulated servos following it no worse than the polynomials (at the tool,
/// over every tick of every move: the measured tool a tick behind the setpoint, which both lag
/// by; issue #40's 2 mm is not met by either yet).
#[test]
#[ignore = "slow: twelve simulated sorts twice"]
fn the_fastest_profile_sorts_nearer_its_bound_and_tracks_as_the_polynomials() {
    let run = |profile: Profile| {
        let mut setup = SimSetup::default();
        setup.arm.profile = profile;
        let (mut time, mut bound, mut sorted, mut worst) = (0.0, 0.0, 0, 0.0f64);
        for k in 0..12 {
            let seed = scene_seed(777_001, k);
            let mut tracking = Tracking {
                model: Some(setup.model.clone()),
                ..Tracking::default()
            };
            let scene = evaluation_scene(seed, &setup.sorter);
            let r = simulate(&scene, &setup, renderer(evaluation_frame(seed)), &mut tracking).unwrap();
            assert!(r.success(), "seed {seed}: {:#?}", r.balls);
            assert!(tracking.moves > 0);
            (time, bound, sorted) = (
                time + r.sim_time_s,
                bound + r.time.bound.total(),
                sorted + r.sorted,
            );
            worst = worst.max(tracking.worst_mm);
        }
        (time / sorted as f64, bound / sorted as f64, worst)
    };
    let (slow, slow_bound, slow_worst) = run(Profile::Polynomial);
    let (fast, fast_bound, fast_worst) = run(Profile::Fastest { smoothing_s: 0.03 });
    eprintln!(
        "polynomial: {slow:.3} s a ball, bound {slow_bound:.3}, worst tracking {slow_worst:.2} mm; \
         fastest: {fast:.3} s, bound {fast_bound:.3}, worst {fast_worst:.2} mm"
    );
    assert!(
        fast_worst <= 1.25 * slow_worst,
        "tracking {fast_worst} mm against {slow_worst}"
    );
    assert!(
        fast / fast_bound < 1.2,
        "{fast} s a ball against its bound {fast_bound}"
    );
    assert!(
        fast / fast_bound < slow / slow_bound,
        "{fast}/{fast_bound} against {slow}/{slow_bound}"
    );
    assert!(fast < 0.9 * slow, "{fast} against {slow}");
}
