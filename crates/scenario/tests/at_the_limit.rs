//! The arm at its limit: sorts whose moves follow their paths as fast as the joints allow,
//! checked for what the emulated servos make of them.

use hephaestus_arm::Profile;
use hephaestus_scenario::*;

/// The emulated servos' lag fed forward (s): their first-order time constant (30 ms) and the
/// firmware's planner, which takes a setpoint up within its 15 ms period (of 30 to 50 ms, this
/// tracks best: BENCHMARKS, the arm at its limit).
const LEAD_S: f64 = hephaestus_arm::DEFAULT_LEAD_S;

/// A block of evaluation scenes (a seed no other test uses) sorted with the polynomials, with
/// the fastest profile, and with it and the servos' lag fed forward: every ball sorted each way,
/// the fastest profile quicker and nearer its bound, and, led, the emulated servos within 2 mm
/// of the plan at the tool over every tick of every move (unled, the servos lag the setpoint of
/// the same tick by 16–17 mm at speed, either way).
#[test]
#[ignore = "slow: twelve simulated sorts three times"]
fn the_fastest_profile_sorts_nearer_its_bound_and_led_tracks_within_2_mm() {
    let run = |profile: Profile, lead_s: f64| {
        let mut setup = SimSetup::default();
        setup.arm.profile = profile;
        setup.arm.lead_s = lead_s;
        let (mut time, mut bound, mut sorted, mut worst) = (0.0, 0.0, 0, 0.0f64);
        for k in 0..12 {
            let seed = scene_seed(777_001, k);
            let scene = evaluation_scene(seed, &setup.sorter);
            let r = simulate(&scene, &setup, renderer(evaluation_frame(seed)), &mut ()).unwrap();
            assert!(r.success(), "seed {seed}: {:#?}", r.balls);
            assert!(
                r.worst_grasp_mm <= 3.0,
                "seed {seed}: a grasp {} mm off",
                r.worst_grasp_mm
            );
            (time, bound, sorted) = (
                time + r.sim_time_s,
                bound + r.time.bound.total(),
                sorted + r.sorted,
            );
            worst = worst.max(r.worst_tracking_mm);
        }
        (time / sorted as f64, bound / sorted as f64, worst)
    };
    let fastest = Profile::Fastest {
        smoothing_s: hephaestus_arm::DEFAULT_SMOOTHING_S,
    };
    let (slow, slow_bound, slow_worst) = run(Profile::Polynomial, 0.0);
    let (fast, fast_bound, fast_worst) = run(fastest, 0.0);
    let (led, led_bound, led_worst) = run(fastest, LEAD_S);
    eprintln!(
        "polynomial: {slow:.3} s a ball, bound {slow_bound:.3}, worst tracking {slow_worst:.2} mm; \
         fastest: {fast:.3} s, bound {fast_bound:.3}, worst {fast_worst:.2} mm; \
         fastest led {LEAD_S} s: {led:.3} s, bound {led_bound:.3}, worst {led_worst:.2} mm"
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
    assert!(led_worst <= 2.0, "led, the tool {led_worst} mm off its plan");
    assert!(
        led / led_bound < 1.15,
        "{led} s a ball against its bound {led_bound}"
    );
}
