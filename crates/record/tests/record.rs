//! A short simulated sort, recorded to a file and read back: every part of the picture is in it.

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;

use hephaestus_camera::Board;
use hephaestus_record::{Recorder, Sink, Workspace};
use hephaestus_scenario::{SimSetup, renderer, simulate};
use hephaestus_sim::{Lighting, SceneSpec, World};

#[test]
fn a_recorded_sort_holds_the_arm_the_scene_the_camera_and_the_plots() {
    let scratch = tempfile::tempdir().unwrap();
    let path = scratch.path().join("sort.rrd");
    let spec = SceneSpec {
        seed: 5,
        colors: vec!["red".into(), "green".into()],
        balls: 2,
        lighting: Lighting::normal(),
        touching: false,
        distractor: false,
        green: hephaestus_sim::GreenShade::default(),
        surroundings: Default::default(),
        bins: hephaestus_workspace::course_bins(),
    };
    let shared = renderer(hephaestus_sim::FrameSize::Svga);
    let world = World::new(&spec, shared.clone());
    let workspace = Workspace {
        model: world.model.clone(),
        board: Board::printed(),
        board_to_robot: Default::default(),
        bins: world.bins.clone(),
        ball_radius_mm: 12.0,
    };
    let setup = SimSetup::default();
    let mut recorder = Recorder::start(Sink::File(path.clone()), workspace).unwrap();
    let report = simulate(&spec, &setup, shared, &mut recorder).unwrap();
    assert!(report.success(), "{:?}", report.balls);
    recorder.camera(report.camera, report.pose);
    let (summary, _keep) = recorder.finish().unwrap();
    // Every transition, and for each ball at least two moves, a grasp and a release.
    let least = report.transitions.len() + 4 * report.total;
    assert!(
        summary.events >= least,
        "{} events, at least {least} expected",
        summary.events
    );

    // Rows per entity, as the file has them.
    let mut rows: BTreeMap<String, usize> = BTreeMap::new();
    let mut components: BTreeSet<String> = BTreeSet::new();
    let file = BufReader::new(std::fs::File::open(&path).unwrap());
    for msg in re_log_encoding::DecoderApp::decode_lazy(file) {
        if let rerun::external::re_log_types::LogMsg::ArrowMsg(_, arrow) = msg.unwrap() {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
            let entity = chunk.entity_path().to_string().trim_start_matches('/').to_owned();
            *rows.entry(entity).or_default() += chunk.num_rows();
            components.extend(chunk.component_descriptors().map(|d| d.to_string()));
        }
    }
    let expected = [
        "world",
        "world/board",
        "world/bins",
        "world/arm/links",
        "world/arm/frame0",
        "world/arm/frame3",
        "world/tool_path",
        "world/camera",
        "world/camera/image",
        "world/camera/image/detections",
        "world/balls/located",
        "world/balls/true",
        "joints/q1/planned",
        "joints/q3/measured",
        "tracking/error_deg",
        "gripper/closed",
        "log/state",
        "timings/perception_ms",
        "timings/move_s",
    ];
    for e in expected {
        assert!(
            rows.contains_key(e),
            "{e} missing from the file: {:?}",
            rows.keys()
        );
        assert!(summary.entities.contains(e), "{e} missing from the summary");
    }
    // One text line per transition of the state machine; the arm at every 100 Hz setpoint.
    assert_eq!(rows["log/state"], report.transitions.len());
    assert!(
        rows["world/arm/links"] > 100 * report.sim_time_s as usize / 2,
        "{rows:?}"
    );
    assert!(rows["world/camera/image"] >= 4);
    for archetype in [
        "Capsules3D",
        "Boxes3D",
        "Pinhole",
        "EncodedImage",
        "TextLog",
        "Scalars",
        "LineStrips3D",
    ] {
        assert!(
            components.iter().any(|c| c.contains(archetype)),
            "no {archetype}: {components:?}"
        );
    }
    let _ = std::fs::remove_file(&path);
}
