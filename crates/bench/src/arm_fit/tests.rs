//! The fit against benches made up with a known truth.

use super::*;
use hephaestus_camera::{Distortion, pose_from};
use hephaestus_kinematics::IkSolver;
use nalgebra::{IsometryMatrix3, Point3};

/// A camera above the workspace as the bench mounts it, and the board's pose from it.
/// An 800×600 pinhole camera of the bench's focal length.
pub(crate) fn pinhole() -> Camera {
    Camera {
        image_size: [800, 600],
        fx: 540.0,
        fy: 540.0,
        cx: 400.0,
        cy: 300.0,
        distortion: Distortion::none_pinhole(),
    }
}

fn camera_and_pose(board: &BoardToRobot) -> (Camera, BoardPose) {
    let camera = pinhole();
    let eye = Vector3::new(235.0, 4.0, 265.0);
    let z = (Vector3::new(105.0, 0.0, 0.0) - eye).normalize();
    let x = Vector3::new(0.0, 0.0, -1.0).cross(&z).normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        x.transpose(),
        y.transpose(),
        z.transpose(),
    ]));
    let robot_to_camera = IsometryMatrix3::from_parts((-(r * eye)).into(), r);
    let m = board.to_matrix();
    let board_to_robot = IsometryMatrix3::from_parts(
        m.fixed_view::<3, 1>(0, 3).into_owned().into(),
        Rotation3::from_matrix_unchecked(m.fixed_view::<3, 3>(0, 0).into_owned()),
    );
    let _ = pose_from;
    (camera, robot_to_camera * board_to_robot)
}

/// The board alone fitted, from where the configuration puts it, on a flat table.
fn board_only<'a>(model: &'a ArmModel, camera: &'a Camera, pose: &'a BoardPose) -> FitProblem<'a> {
    FitProblem {
        model,
        camera,
        pose,
        start: BoardToRobot::default(),
        offsets: false,
        ball_radius_mm: 0.0,
        table_z_mm: Some(0.0),
    }
}

/// Joints reaching each of a spread of tool points.
fn spread(model: &ArmModel) -> Vec<JointVector> {
    let mut poses = Vec::new();
    for x in [90.0, 130.0, 170.0] {
        for y in [-80.0, 0.0, 80.0] {
            for z in [40.0, 90.0] {
                if let Ok(sol) =
                    model.solve_ik(&Vector3::new(x, y, z), &JointVector::zeros(), &IkSolver::Analytic)
                {
                    poses.push(sol.q);
                }
            }
        }
    }
    poses
}

/// What the camera sees of the ball held at `q`, on a bench whose board lies at `truth`
/// and whose shoulder and elbow read `zero_error` (rad) more than they are.
fn seen(
    model: &ArmModel,
    truth: &BoardToRobot,
    camera: &Camera,
    pose: &BoardPose,
    q: &JointVector,
    zero_error: [f64; 3],
) -> Sighting {
    let mut real = *q;
    for j in 0..3 {
        real[j] -= zero_error[j];
    }
    let p = truth.inverse_apply(&model.forward(&real));
    let in_camera = pose.transform_point(&Point3::from(p)).coords;
    Sighting {
        q: *q,
        pixel: camera.project(&in_camera).unwrap(),
        seen: OutlineSeen::ALL,
    }
}

#[test]
fn a_moved_board_and_a_bad_zero_are_found_again() {
    let model = ArmModel::hephaestus();
    let configured = BoardToRobot::default();
    let truth = configured.moved(12.0, -7.0, 3f64.to_radians());
    let (camera, pose) = camera_and_pose(&truth);
    let error = [0.0, (-1.5f64).to_radians(), 1f64.to_radians()];
    let sightings: Vec<Sighting> = spread(&model)
        .iter()
        .map(|q| seen(&model, &truth, &camera, &pose, q, error))
        .collect();
    let problem = FitProblem {
        model: &model,
        camera: &camera,
        pose: &pose,
        start: configured,
        offsets: true,
        ball_radius_mm: 0.0,
        table_z_mm: Some(0.0),
    };
    let fit = fit(&problem, &sightings, 1.5).unwrap();
    assert!(
        (fit.board_to_robot.to_matrix() - truth.to_matrix()).norm() < 1e-3,
        "{:?}",
        fit.board_to_robot
    );
    let changed = fit.offsets_changed_deg.unwrap();
    assert!(
        (changed[1] + 1.5).abs() < 1e-3 && (changed[2] - 1.0).abs() < 1e-3,
        "{changed:?}"
    );
    assert!(fit.rms_mm < 1e-3 && fit.residuals.iter().all(|r| r.left_out.is_none()));
    assert!(
        (fit.board_turned_deg - 3.0).abs() < 1e-3,
        "{}",
        fit.board_turned_deg
    );
    assert!(fit.condition < MAX_CONDITION);
}

#[test]
fn one_wrong_sighting_is_left_out_and_named() {
    let model = ArmModel::hephaestus();
    let truth = BoardToRobot::default().moved(-5.0, 9.0, -2f64.to_radians());
    let (camera, pose) = camera_and_pose(&truth);
    let mut sightings: Vec<Sighting> = spread(&model)
        .iter()
        .map(|q| seen(&model, &truth, &camera, &pose, q, [0.0; 3]))
        .collect();
    // Another ball 30 px away taken for the held one.
    sightings[4].pixel += Vector2::new(30.0, -10.0);
    let problem = board_only(&model, &camera, &pose);
    let fit = fit(&problem, &sightings, 1.5).unwrap();
    let left: Vec<usize> = fit
        .residuals
        .iter()
        .filter(|r| r.left_out.is_some())
        .map(|r| r.index)
        .collect();
    assert_eq!(left, [4]);
    assert!((fit.board_to_robot.to_matrix() - truth.to_matrix()).norm() < 1e-3);
}

#[test]
fn poses_on_a_line_do_not_determine_the_board() {
    let model = ArmModel::hephaestus();
    let (camera, pose) = camera_and_pose(&BoardToRobot::default());
    let line: Vec<JointVector> = (0..8)
        .filter_map(|k| {
            let p = Vector3::new(100.0 + 10.0 * f64::from(k), 0.0, 60.0);
            model
                .solve_ik(&p, &JointVector::zeros(), &IkSolver::Analytic)
                .ok()
                .map(|s| s.q)
        })
        .collect();
    let sightings: Vec<Sighting> = line
        .iter()
        .map(|q| seen(&model, &BoardToRobot::default(), &camera, &pose, q, [0.0; 3]))
        .collect();
    let problem = board_only(&model, &camera, &pose);
    assert!(matches!(
        fit(&problem, &sightings, 1.5),
        Err(FitError::Undetermined { .. })
    ));
    assert!(matches!(
        fit(&problem, &sightings[..3], 1.5),
        Err(FitError::TooFew { kept: 3, need: 4 })
    ));
}

#[test]
fn the_chosen_poses_determine_what_a_line_does_not() {
    let model = ArmModel::hephaestus();
    let (camera, pose) = camera_and_pose(&BoardToRobot::default());
    let candidates = spread(&model);
    let problem = FitProblem {
        model: &model,
        camera: &camera,
        pose: &pose,
        start: BoardToRobot::default(),
        offsets: true,
        ball_radius_mm: 0.0,
        table_z_mm: Some(0.0),
    };
    let chosen = choose_poses(&problem, &candidates, &[], 8);
    assert_eq!(chosen.len(), 8);
    let mut unique = chosen.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), 8, "no pose twice");
    let sightings: Vec<Sighting> = chosen
        .iter()
        .map(|&i| {
            seen(
                &model,
                &BoardToRobot::default(),
                &camera,
                &pose,
                &candidates[i],
                [0.0; 3],
            )
        })
        .collect();
    assert!(fit(&problem, &sightings, 1.5).unwrap().condition < MAX_CONDITION);
}

#[test]
fn a_ball_seen_in_part_is_centred_where_the_part_of_its_outline_puts_it() {
    // A ball high and to the side, where a pinhole sees its outline stretched away from the
    // image's centre; the jaws hide its top 40 %. The tangent circle on the sphere, projected:
    // the circle through its lower part is what the camera measures.
    let (camera, pose) = camera_and_pose(&BoardToRobot::default());
    let centre = BoardToRobot::default().inverse_apply(&Vector3::new(50.0, 60.0, 107.0));
    let r = 12.0;
    let p = pose.transform_point(&Point3::from(centre)).coords;
    let d = p.norm();
    let e1 = p.cross(&Vector3::y()).normalize();
    let e2 = p.normalize().cross(&e1);
    let rim: Vec<(f64, f64)> = (0..2000)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 2000.0;
            let on_sphere = p * (1.0 - r * r / (d * d))
                + (e1 * a.cos() + e2 * a.sin()) * r * (1.0 - r * r / (d * d)).sqrt();
            let px = camera.project(&on_sphere).unwrap();
            (px.x, px.y)
        })
        .collect();
    let (top, bottom) = rim.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(t, b), q| {
        (t.min(q.1), b.max(q.1))
    });
    let part: Vec<(f64, f64)> = rim
        .iter()
        .copied()
        .filter(|q| q.1 > top + 0.4 * (bottom - top))
        .collect();
    let ((cx, cy), _) = fit_circle(&part).unwrap();
    let seen = part
        .iter()
        .fold(OutlineSeen::default(), |s, q| s.with((q.1 - cy).atan2(q.0 - cx)));
    let measured = Vector2::new(cx, cy);
    let truth = camera.project(&p).unwrap();
    let by_part = measured + silhouette_shift(&camera, &pose, &centre, r, seen).unwrap();
    let by_whole = measured + silhouette_shift(&camera, &pose, &centre, r, OutlineSeen::ALL).unwrap();
    assert!(
        (by_part - truth).norm() < 0.05,
        "{} {} seen {}",
        by_part - truth,
        by_whole - truth,
        seen.count()
    );
    // The whole outline's correction would leave the part's circle off.
    assert!((by_whole - truth).norm() > 0.3, "{by_whole} against {truth}");
}
