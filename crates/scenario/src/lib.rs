//! The simulated workstation put to work: the whole sort in simulation (the emulated arm, the
//! rendered camera, a calibration estimated from rendered photos, the real perception and state
//! machine), the randomised evaluation behind `sim-eval`, a picture of the scene, and the bench
//! console on the emulated workstation.
//!
//! Sits above the simulator and the sorter and joins them; neither knows of the other, and
//! nothing below this crate depends on the emulator.
//!
//! ```no_run
//! use hephaestus_scenario::{SimSetup, evaluation_scene, renderer, simulate};
//! let report = simulate(&evaluation_scene(1, &Default::default()), &SimSetup::default(), renderer(hephaestus_sim::FrameSize::Svga), &mut ())?;
//! assert_eq!(report.sorted, report.total);
//! # Ok::<(), hephaestus_scenario::ScenarioError>(())
//! ```

mod console;
mod evaluate;
mod overview;
mod simulate;

pub use console::{SimulatedConsole, SimulatedConsoleError, SimulatedHands, simulated_console};
pub use evaluate::{
    Counts, EffectStats, EvalFailure, EvalReport, FrameStats, GreenStats, evaluate, scene_seed,
};
pub use overview::{overview, viewer_camera};
pub use simulate::{
    Effect, ScenarioError, SimCamera, SimReport, SimSetup, calibrate_sim, evaluation_effect,
    evaluation_frame, evaluation_green, evaluation_scene, renderer, simulate, simulate_world, vision_for,
};
