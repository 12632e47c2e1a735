//! The poses: the probes, fixed over the workspace, and the rest planned from a first fit.

use hephaestus_camera::{BoardToRobot, WorkspaceGeometry};
use hephaestus_config::Config;
use hephaestus_kinematics::units::deg;
use hephaestus_kinematics::{IkSolver, JointVector};
use hephaestus_sorter::Perception;
use hephaestus_vision::Detector;
use nalgebra::{Point3, Vector2, Vector3};

use super::{CLEARANCE_MM, EDGE_MARGIN_PX, PlannedPose};
use crate::arm_fit::{FitProblem, choose_poses};
use crate::{BenchError, Calibration};

/// How many of the poses are probes: fixed poses over the workspace, where the held ball is
/// looked for in the whole frame. The configuration's board may be far from the truth (or
/// the extrinsics may have taken another corner of a board partly hidden for its origin), so
/// the rest are planned from a first fit to these.
pub const PROBES: usize = 6;

/// The probes: the held ball out over the workspace with the arm stretched (its forearm
/// behind the ball from wherever a camera looks down at the board), at two heights, reachable
/// and clear of the table and the bins.
pub fn probe_poses(config: &Config) -> Result<Vec<PlannedPose>, BenchError> {
    let model = config.arm_model()?;
    let floor = config.arm.min_tool_z_mm + config.workspace.ball_radius_mm + CLEARANCE_MM;
    let points = [
        [175.0, 0.0, floor],
        [160.0, -65.0, floor],
        [160.0, 65.0, floor],
        [150.0, -30.0, floor + 30.0],
        [150.0, 30.0, floor + 30.0],
        [185.0, 0.0, floor + 10.0],
    ];
    let clear = clear_of_bins(config);
    Ok(points
        .iter()
        .map(|p| Vector3::from(*p))
        .filter(|p| clear(p))
        .filter_map(|p| {
            Some((
                p,
                model
                    .solve_ik(&p, &model.homing_pose(), &IkSolver::Analytic)
                    .ok()?
                    .q,
            ))
        })
        .map(|(p, q)| PlannedPose {
            tool_mm: p.into(),
            q_deg: deg(q),
        })
        .collect())
}

/// Whether a held ball centred at a point keeps clear of the bins: of their walls, and far
/// enough aside that a bin's coloured face does not run into the ball in the camera's view.
pub(super) fn clear_of_bins(config: &Config) -> impl Fn(&Vector3<f64>) -> bool {
    let (bins, radius) = (config.sorter.bins_on_table(), config.workspace.ball_radius_mm);
    move |p| {
        bins.iter()
            .all(|b| b.distance_xy(p.x, p.y) >= radius + 2.0 * CLEARANCE_MM)
    }
}

/// `n` more poses, planned with the board at `board_to_robot` (nothing moves): spread over the
/// reach and the view (the held ball above the table and the bins' rims, in view, not hidden
/// by the arm), chosen to determine the fit, visited nearest first from `from`.
pub fn plan_poses(
    config: &Config,
    calibration: &Calibration,
    board_to_robot: BoardToRobot,
    n: usize,
    offsets: bool,
    taken: &[JointVector],
    from: Vector3<f64>,
) -> Result<Vec<PlannedPose>, BenchError> {
    let model = config.arm_model()?;
    let mut geometry = config.workspace;
    geometry.board_to_robot = board_to_robot;
    let perception = perception(config, calibration, geometry)?;
    let radius = geometry.ball_radius_mm;
    let floor = config.arm.min_tool_z_mm + radius + CLEARANCE_MM;
    let clear = clear_of_bins(config);
    let [w, h] = calibration.camera.image_size.map(f64::from);
    let mut candidates: Vec<(Vector3<f64>, JointVector)> = Vec::new();
    for x in (0..10).map(|k| 50.0 + 20.0 * f64::from(k)) {
        for y in (0..15).map(|k| -140.0 + 20.0 * f64::from(k)) {
            for z in [floor, floor + 35.0, floor + 75.0] {
                let p = Vector3::new(x, y, z);
                if !clear(&p) {
                    continue;
                }
                let Ok(sol) = model.solve_ik(&p, &model.homing_pose(), &IkSolver::Analytic) else {
                    continue;
                };
                let in_view = predicted_pixel(&perception, &p).is_some_and(|px| {
                    px.x > EDGE_MARGIN_PX
                        && px.y > EDGE_MARGIN_PX
                        && px.x < w - EDGE_MARGIN_PX
                        && px.y < h - EDGE_MARGIN_PX
                });
                if in_view && !perception.hides_held(&model, &sol.q) {
                    candidates.push((p, sol.q));
                }
            }
        }
    }
    if candidates.len() < n {
        return Err(BenchError::ArmByCamera(format!(
            "the camera sees the held ball at only {} of the poses the arm can reach above the table: ask for fewer poses, or turn the camera to the workspace",
            candidates.len()
        )));
    }
    let joints: Vec<JointVector> = candidates.iter().map(|c| c.1).collect();
    let problem = FitProblem {
        model: &model,
        camera: &calibration.camera,
        pose: &calibration.pose,
        start: board_to_robot,
        offsets,
        ball_radius_mm: 0.0,
        table_z_mm: Some(config.arm.min_tool_z_mm),
    };
    let mut chosen: Vec<(Vector3<f64>, JointVector)> = choose_poses(&problem, &joints, taken, n)
        .into_iter()
        .map(|i| candidates[i])
        .collect();
    let mut order = Vec::with_capacity(chosen.len());
    let mut at = from;
    while !chosen.is_empty() {
        let k = (0..chosen.len())
            .min_by(|&a, &b| (chosen[a].0 - at).norm().total_cmp(&(chosen[b].0 - at).norm()))
            .unwrap_or(0);
        let (p, q) = chosen.swap_remove(k);
        at = p;
        order.push(PlannedPose {
            tool_mm: p.into(),
            q_deg: deg(q),
        });
    }
    Ok(order)
}

/// The eye for a held ball: the configured classes, with a shape filter that takes a ball part
/// of which the gripper and the forearm hide (the detector then locates it by the circle
/// through the rest of its outline). The sizes stay the configured ones: wider, a bin's face
/// would pass for a ball.
pub(super) fn perception(
    config: &Config,
    calibration: &Calibration,
    geometry: WorkspaceGeometry,
) -> Result<Perception, BenchError> {
    let mut vision = config.vision.clone();
    let filter = &mut vision.filter;
    filter.min_circularity = filter.min_circularity.min(0.5);
    filter.max_aspect_ratio = filter.max_aspect_ratio.max(2.0);
    filter.min_fill_ratio *= 0.7;
    Ok(Perception {
        detector: Detector::new(vision)?,
        camera: calibration.camera,
        pose: calibration.pose,
        geometry,
    })
}

/// Where the configuration says a ball centred at robot point `p` is seen.
pub(super) fn predicted_pixel(perception: &Perception, p: &Vector3<f64>) -> Option<Vector2<f64>> {
    let board = perception.geometry.board_to_robot.inverse_apply(p);
    let in_camera = perception.pose.transform_point(&Point3::from(board)).coords;
    perception.camera.project(&in_camera)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm_fit::tests::pinhole;
    use hephaestus_camera::pose_from;

    #[test]
    fn the_probes_keep_above_the_table_and_clear_of_the_bins() {
        let config = Config::default();
        let probes = probe_poses(&config).unwrap();
        assert_eq!(probes.len(), PROBES);
        let clear = clear_of_bins(&config);
        for p in &probes {
            let at = Vector3::from(p.tool_mm);
            assert!(
                at.z - config.workspace.ball_radius_mm >= config.arm.min_tool_z_mm + CLEARANCE_MM,
                "{p:?}"
            );
            assert!(clear(&at), "{p:?}");
        }
    }

    #[test]
    fn a_camera_that_cannot_see_the_workspace_gets_no_poses() {
        let config = Config::default();
        // The board 300 mm behind the camera: no pose of the arm is in front of it.
        let away = Calibration {
            camera: pinhole(),
            pose: pose_from(&Vector3::zeros(), &Vector3::new(0.0, 0.0, -300.0)),
        };
        let home = Vector3::from(config.sorter.home_mm);
        let e = plan_poses(
            &config,
            &away,
            config.workspace.board_to_robot,
            6,
            false,
            &[],
            home,
        )
        .unwrap_err();
        assert!(e.to_string().contains("sees the held ball at only 0"), "{e}");
    }
}
