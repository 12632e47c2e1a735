//! Every effect the evaluation renders (the light's, the lens's, other benches' tables and what
//! lies on them), alone and all at once, with lime and with dark green balls, in 800×600 and
//! 1920×1080 frames: the detector, knowing a ball's size at each pixel from the camera's
//! calibration as the sorter does (here the true one), gives every ball on the table its right
//! colour within 1.5 px of where it truly is (3 px when a distractor may hide part of it), and
//! nothing else; over-exposed, a ball with no hue left is said to be clipped.
//! A ball that touches a bin in the image (within a bin's height of its footprint: the box's
//! walls reach out in perspective) is left out here: a ball against a bin of its own or a
//! neighbouring colour is one region with it, which a single frame may not carve apart; the sort
//! finds it on a later look (the simulated sorts and `sim-eval` cover that).
#![allow(clippy::unwrap_used)]

use hephaestus_camera::{BoardPose, BoardToRobot, WorkspaceGeometry};
use hephaestus_scenario::{Effect, evaluation_effect, evaluation_scene, renderer, vision_for};
use hephaestus_sim::{FrameSize, GreenShade, Renderer, World};
use hephaestus_vision::{Detector, RejectReason, VisionConfig};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3};

/// The board's true pose as the simulated camera sees it (board → camera): the renderer's pose
/// after the scenes' board → robot.
fn true_board_pose(r: &Renderer) -> BoardPose {
    let m = r.pose.to_homogeneous() * BoardToRobot::default().to_matrix();
    let rotation = Rotation3::from_matrix_unchecked(m.fixed_view::<3, 3>(0, 0).into_owned());
    IsometryMatrix3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rotation)
}

/// The first `n` evaluation seeds from `from` that show `effect`.
fn seeds(effect: Effect, from: u64, n: usize) -> Vec<u64> {
    (from..)
        .filter(|&s| evaluation_effect(s) == effect)
        .take(n)
        .collect()
}

#[test]
fn every_effect_gives_every_ball_its_colour_within_1_5_px() {
    // Seeds 7000085 and 7000167 once lost balls: two balls against a bin of another colour, and
    // the board's white squares clipped under a strong cast.
    let mut all: Vec<u64> = Effect::ALL
        .iter()
        .flat_map(|&e| seeds(e, 1_000_000, 2).into_iter().chain(seeds(e, 7_000_000, 2)))
        .collect();
    all.extend([7_000_085, 7_000_167]);
    let (checked, greens) = check(FrameSize::Svga, &all);
    assert!(checked > 100, "{checked}");
    assert!(
        greens.iter().all(|&n| n >= 5),
        "green balls checked (lime, dark): {greens:?}"
    );
}

#[test]
fn every_effect_holds_in_1920_by_1080_frames() {
    // One scene of each effect with each green (the greens change every `Effect::ALL.len()`
    // seeds).
    let next = 2_000_000 + Effect::ALL.len() as u64;
    let all: Vec<u64> = Effect::ALL
        .iter()
        .flat_map(|&e| seeds(e, 2_000_000, 1).into_iter().chain(seeds(e, next, 1)))
        .collect();
    let (checked, greens) = check(FrameSize::FullHd, &all);
    assert!(checked > 40, "{checked}");
    assert!(
        greens.iter().all(|&n| n >= 3),
        "green balls checked (lime, dark): {greens:?}"
    );
}

#[test]
fn the_vision_filter_maps_to_1080p_frames_as_the_lens_does() {
    let mut v = VisionConfig::default();
    v.filter.roi = vec![[400.0, 300.0], [0.0, 75.0], [800.0, 525.0]];
    let hd = vision_for(&v, FrameSize::FullHd);
    // Radii and the noise area scale with the frame's width, in the detector.
    let [r0, r1] = v.filter.radius_px;
    let at_hd = hd.filter.at_width(1920);
    assert_eq!(at_hd.radius_px, [2.4 * r0, 2.4 * r1]);
    assert_eq!(
        at_hd.noise_area_px,
        (f64::from(v.filter.noise_area_px) * 5.76).round() as u32
    );
    // The 800×600 view's centre, and the corners of its middle band, are the 1080p frame's.
    assert_eq!(hd.filter.roi, vec![[960.0, 540.0], [0.0, 0.0], [1920.0, 1080.0]]);
    assert_eq!(vision_for(&v, FrameSize::Svga), v);
    // A ball's truth projects 2.4 times as far from the image centre in the 1080p frame.
    let (sd, hd_r) = (renderer(FrameSize::Svga), renderer(FrameSize::FullHd));
    let p = nalgebra::Vector3::new(120.0, 30.0, 12.0);
    let (a, b) = (sd.project(&p).unwrap(), hd_r.project(&p).unwrap());
    let mapped = FrameSize::FullHd.from_svga([a.x, a.y]);
    assert!(
        (b.x - mapped[0]).hypot(b.y - mapped[1]) < 1e-6,
        "{b:?} vs {mapped:?}"
    );
}

/// Render each scene of `seeds` in frames of `size` and check every ball; the balls checked,
/// and the green ones of each shade.
fn check(size: FrameSize, seeds: &[u64]) -> (usize, [usize; 2]) {
    let shared = renderer(size);
    let detector = Detector::new(vision_for(&VisionConfig::default(), size)).unwrap();
    let (geometry, pose) = (WorkspaceGeometry::default(), true_board_pose(&shared));
    let ball_size = geometry.ball_size(&shared.camera, &pose);
    let mut checked = 0;
    // Green balls checked of each shade (the course's lime, another workstation's dark green).
    let mut greens = [0usize; 2];
    for &seed in seeds {
        let spec = evaluation_scene(seed, &Default::default());
        let world = World::new(&spec, shared.clone());
        let found = detector.detect_expecting(&shared.render(&world.scene(), seed), &ball_size);
        let effect = evaluation_effect(seed);
        let mut expected = 0;
        for b in &world.balls {
            let against_bin = world.bins.iter().any(|bin| {
                (b.center.x - bin.center_mm[0]).abs() < bin.half_size_mm + b.radius + bin.height_mm
                    && (b.center.y - bin.center_mm[1]).abs() < bin.half_size_mm + b.radius + bin.height_mm
            });
            if against_bin {
                continue;
            }
            expected += 1;
            let at = shared.project(&b.center).unwrap();
            // A ball touching a distractor (a cap, a foam ball) may be hidden in part behind it
            // in the oblique view: found, its colour right, its centre within 3 px.
            let hidden = world
                .clutter
                .iter()
                .any(|d| (d.center - b.center).norm() < d.radius + b.radius + 1.0);
            let tolerance = if hidden { 3.0 } else { 1.5 };
            let seen = found
                .balls
                .iter()
                .find(|f| (f.pixel[0] - at.x).hypot(f.pixel[1] - at.y) < tolerance);
            let Some(seen) = seen else {
                // Over-exposed, a ball whose channels sit at the ceiling has no hue left: the
                // right answer is that it is clipped, never a colour.
                let clipped = effect == Effect::OverExposed
                    && found.rejected.iter().any(|r| {
                        matches!(r.why, RejectReason::Clipped { .. })
                            && (r.pixel[0] - at.x).hypot(r.pixel[1] - at.y) < 3.0
                    });
                assert!(
                    clipped,
                    "seed {seed} ({effect:?}, {}): the {} ball at {at:?} not found: {found:#?}",
                    size.name(),
                    b.color
                );
                expected -= 1;
                continue;
            };
            assert_eq!(
                seen.color,
                b.color,
                "seed {seed} ({effect:?}, {} green): {seen:#?}",
                spec.green.name()
            );
            checked += 1;
            if b.color == "green" {
                greens[usize::from(spec.green == GreenShade::Dark)] += 1;
            }
        }
        assert!(
            found.balls.len() <= world.balls.len() && found.balls.len() >= expected,
            "seed {seed} ({effect:?}): a ball where none is: {:?} (truth {:?})",
            found
                .balls
                .iter()
                .map(|b| (b.color.as_str(), b.pixel))
                .collect::<Vec<_>>(),
            world
                .balls
                .iter()
                .map(|b| (b.color.as_str(), shared.project(&b.center)))
                .collect::<Vec<_>>()
        );
    }
    (checked, greens)
}

#[test]
fn under_a_warm_lamp_over_bright_balls_red_stays_red_and_no_colour_is_guessed() {
    // Balls exposed up to the ceiling under white light (1.8 × the light), then a warm lamp's
    // red × 1.25: red clips on every warm ball. More red only makes a red ball redder, so it is
    // found; an orange or a yellow ball could truly be another colour and is said to be clipped,
    // with its own colour among the candidates; none is given a wrong colour.
    let shared = renderer(FrameSize::Svga);
    let detector = Detector::new(vision_for(&VisionConfig::default(), FrameSize::Svga)).unwrap();
    let (mut reds, mut unsure) = (0, 0);
    for seed in 0..12u64 {
        let mut spec = evaluation_scene(seed, &Default::default());
        spec.lighting = hephaestus_sim::Lighting::normal();
        (spec.lighting.intensity, spec.lighting.tint) = (1.8, [1.25, 1.0, 1.0]);
        let world = World::new(&spec, shared.clone());
        let found = detector.detect(&shared.render(&world.scene(), seed));
        for b in &world.balls {
            let at = shared.project(&b.center).unwrap();
            let near = |p: [f64; 2]| (p[0] - at.x).hypot(p[1] - at.y) < 3.0;
            if let Some(seen) = found.balls.iter().find(|f| near(f.pixel)) {
                assert_eq!(seen.color, b.color, "seed {seed}: {seen:#?}");
                reds += usize::from(b.color == "red");
                continue;
            }
            assert_ne!(
                b.color, "red",
                "seed {seed}: the red ball at {at:?} lost: {found:#?}"
            );
            let candidates = found.rejected.iter().find_map(|r| match &r.why {
                RejectReason::Clipped { candidates } if near(r.pixel) => Some(candidates),
                _ => None,
            });
            let candidates =
                candidates.unwrap_or_else(|| panic!("seed {seed}: {} ball: {found:#?}", b.color));
            assert!(
                candidates.len() >= 2 && candidates.iter().any(|c| c.color == b.color),
                "seed {seed}: {} ball, candidates {candidates:?}",
                b.color
            );
            unsure += 1;
        }
    }
    assert!(
        reds >= 8 && unsure >= 5,
        "reds found {reds}, clipped and unsure {unsure}"
    );
}
