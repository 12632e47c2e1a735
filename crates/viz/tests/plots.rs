//! Each chart is the size it says, draws something, and draws its data where its probes say:
//! the probed pixel (or one next to it) has the series' colour.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use hephaestus_camera::Board;
use hephaestus_camera::BoardToRobot;
use hephaestus_kinematics::ArmModel;
use hephaestus_motion::{MotionState, PolynomialTrajectory, Trajectory};
use hephaestus_viz::*;
use hephaestus_workspace::Bin;
use image::RgbImage;
use nalgebra::{Vector2, Vector3};

fn quintic() -> PolynomialTrajectory<3> {
    PolynomialTrajectory::quintic(
        &MotionState::at_rest([0.0, 0.2, -0.3]),
        &MotionState::at_rest([0.8, 0.6, 0.3]),
        1.6,
    )
    .unwrap()
}

/// The probes' colours are in the image where they say, and the image is not blank.
fn check(plot: &Plot, size: (u32, u32)) {
    let img: &RgbImage = &plot.image;
    assert_eq!(img.dimensions(), size);
    let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(inked > 1000, "only {inked} pixels drawn");
    assert!(!plot.probes.is_empty());
    let drawn_in = |pixel: (i32, i32), rgb: [u8; 3]| {
        (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
            .any(|(dx, dy)| {
                let (x, y) = (pixel.0 + dx, pixel.1 + dy);
                x >= 0
                    && y >= 0
                    && (x as u32) < img.width()
                    && (y as u32) < img.height()
                    && img
                        .get_pixel(x as u32, y as u32)
                        .0
                        .iter()
                        .zip(rgb)
                        .all(|(a, b)| (i32::from(*a) - i32::from(b)).abs() <= 12)
            })
    };
    let mut own = 0;
    for p in &plot.probes {
        // Where series cross (three joints all at rest at t = 0), the one drawn last shows.
        let overdrawn = plot.probes.iter().any(|o| {
            (o.pixel.0 - p.pixel.0).abs() <= 2
                && (o.pixel.1 - p.pixel.1).abs() <= 2
                && drawn_in(o.pixel, o.rgb)
        });
        own += usize::from(drawn_in(p.pixel, p.rgb));
        assert!(drawn_in(p.pixel, p.rgb) || overdrawn, "{p:?} is not drawn there");
    }
    assert!(
        own * 4 >= plot.probes.len() * 3,
        "most probes show their own colour: {own} of {}",
        plot.probes.len()
    );
}

#[test]
fn joint_trajectory_plot_draws_the_trajectory() {
    let traj = quintic();
    let series = JointSeries::from_trajectory(&traj, 200);
    // The data are the trajectory's.
    assert_eq!(series.len(), 200);
    for (t, s) in series.t.iter().zip(&series.planned) {
        assert_eq!(*s, traj.sample(*t));
    }
    assert_eq!(*series.t.last().unwrap(), 1.6);
    let plot = joint_trajectories(&series, "quintic").unwrap();
    check(&plot, (1200, 1050));
    // Probes carry the trajectory's values, in degrees.
    let q2 = plot.probes.iter().find(|p| p.series == "position q2").unwrap();
    let expected = traj.sample(q2.value.0).q[1].to_degrees();
    assert!((q2.value.1 - expected).abs() < 1e-9);
    // The CSV holds the same numbers.
    let csv = series.to_csv();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .take(10)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(row[0], 0.0);
    assert!((row[2] - 0.2f64.to_degrees()).abs() < 1e-5);
}

#[test]
fn a_measured_run_gets_a_tracking_error_panel_and_legends_beside_the_data() {
    let traj = quintic();
    let mut series = JointSeries::from_trajectory(&traj, 200);
    // The arm lags 0.05 s behind the plan.
    series.measured = series
        .t
        .iter()
        .map(|&t| Some(traj.sample((t - 0.05).max(0.0)).q))
        .collect();
    let plot = joint_trajectories(&series, "lagging").unwrap();
    check(&plot, (1200, 1380));
    let errors: Vec<_> = plot
        .probes
        .iter()
        .filter(|p| p.series == "tracking error q1")
        .collect();
    assert!(!errors.is_empty());
    for p in errors {
        let t = p.value.0;
        let expected = (traj.sample((t - 0.05).max(0.0)).q[0] - traj.sample(t).q[0]).to_degrees();
        assert!((p.value.1 - expected).abs() < 1e-9, "{p:?}");
        // The lag makes the error negative (q1 rises) while the joint moves.
        if t > 0.2 && t < 1.5 {
            assert!(p.value.1 < 0.0, "{p:?}");
        }
    }
    // No data drawn in the legend column: every probe sits left of it.
    assert!(
        plot.probes.iter().all(|p| p.pixel.0 < 1200 - 215),
        "a probe in the legend column"
    );
}

#[test]
fn tool_path_plot_shows_both_projections() {
    let model = ArmModel::hephaestus();
    let series = JointSeries::from_trajectory(&quintic(), 100);
    let (planned, measured) = series.tool_path(&model);
    assert!(measured.is_empty());
    assert!((planned[99] - model.forward(&nalgebra::Vector3::new(0.8, 0.6, 0.3))).norm() < 1e-9);
    let plot = tool_path(&planned, &planned[..50], "tool").unwrap();
    check(&plot, (1200, 620));
    assert!(plot.probes.iter().any(|p| p.series.starts_with("top view")));
    assert!(plot.probes.iter().any(|p| p.series.starts_with("side view")));
}

#[test]
fn calibration_charts() {
    let views = vec![
        ("a.png".to_owned(), 0.21, true),
        ("b.png".to_owned(), 0.34, true),
        ("c.png".to_owned(), 0.71, false),
        ("d.png".to_owned(), 0.26, true),
    ];
    let plot = error_histogram(&views).unwrap();
    check(&plot, (1000, 480));
    assert!(plot.probes.iter().any(|p| p.series == "rejected"));
    let photo = RgbImage::from_pixel(640, 480, image::Rgb([128, 128, 128]));
    let detected: Vec<Vector2<f64>> = (0..20)
        .map(|k| Vector2::new(100.0 + 20.0 * k as f64, 200.0))
        .collect();
    let reprojected: Vec<Vector2<f64>> = detected.iter().map(|p| p + Vector2::new(0.4, -0.3)).collect();
    let plot = reprojection(&photo, &detected, &reprojected).unwrap();
    check(&plot, (640, 480));
    assert!(error_histogram(&[]).is_err());
}

#[test]
fn top_view_places_the_balls() {
    let view = TopView {
        board: Some((
            Board {
                cols: 9,
                rows: 6,
                square_mm: 25.0,
            },
            BoardToRobot::default(),
        )),
        located: vec![
            ("red".into(), Vector3::new(120.0, -40.0, 12.0)),
            ("green".into(), Vector3::new(90.0, 60.0, 12.0)),
        ],
        truth: vec![("red".into(), Vector3::new(121.0, -41.0, 12.0))],
        bins: vec![Bin::at_drop("red".into(), [60.0, -150.0, 40.0])],
        ball_radius_mm: 12.0,
    };
    let plot = top_view(&view).unwrap();
    // The chart square, its legend in a column beside it.
    check(&plot, (1115, 900));
    assert_eq!(plot.probes.len(), 3);
    // The board's corner (0, 0) is drawn where the board-to-robot transform puts it (the
    // chart's axes are the robot's y across and x up).
    let corner = &plot.probes[0];
    let p = BoardToRobot::default().apply(&Vector3::zeros());
    assert_eq!(corner.series, "board corner (0, 0)");
    assert_eq!(corner.value, (p.y, p.x));
    // Robot x grows up the page, y to the left.
    let (red, green) = (&plot.probes[1], &plot.probes[2]);
    assert!(red.pixel.0 > green.pixel.0, "red is at smaller y: further right");
    assert!(red.pixel.1 < green.pixel.1, "red is at larger x: higher up");
}
