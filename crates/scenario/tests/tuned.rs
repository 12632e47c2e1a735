//! `vision tune` as a user runs it on the real bench: on a crop of the real workspace photo
//! (four balls, no board in most of it), then the regression gate with the tuned classes.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use hephaestus_scenario::{SimSetup, evaluate};
use hephaestus_vision::{propose_classes, widened, with_untuned};

/// Slow in debug builds (16 simulated sorts); CI runs it. Measured bands are ±10° around one
/// photo's balls: taken as they are, the simulated scenes' light moves hues out of them (12/16
/// sorted); widening the configured bands instead keeps the gate (16/16 when this was written).
#[test]
#[ignore]
fn tuning_on_a_real_crop_keeps_the_simulated_scenes_sorted() {
    let Some(path) = hephaestus_realdata::path("workspace/undistorted-balls-and-bins.png") else {
        return;
    };
    let photo = image::open(&path).unwrap().to_rgb8();
    let crop = image::imageops::crop_imm(&photo, 500, 280, 450, 280).to_image();
    let mut setup = SimSetup::default();
    let names = ["red", "orange", "yellow", "green"];
    let tuned = propose_classes(crop.as_raw(), crop.width(), crop.height(), &names, &setup.vision).unwrap();
    let classes = widened(tuned, &setup.vision)
        .into_iter()
        .map(|t| t.class)
        .collect();
    setup.vision.classes = with_untuned(classes, &setup.vision);
    let report = evaluate(&setup, 16, 1, 2, &|| {});
    assert!(report.scenes_ok >= 15, "{report}");
}
