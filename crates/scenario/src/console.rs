//! The bench console on the simulated workstation: the emulated firmware and camera served on
//! loopback (reached through the real link and camera client, as a real bench is), the
//! simulated person's hands to hold the board up and put balls down, and the camera calibrated
//! by them as a person would calibrate it. What `hephaestus console` runs with no bench named.

use std::sync::Arc;

use hephaestus_config::Config;
use hephaestus_console::{Console, ConsoleError, ConsoleOptions, Hands};
use hephaestus_webcam::CameraSource;
use hephaestus_workstation::{Workstation, WorkstationError, WorkstationOptions};

/// Why the simulated bench's console could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimulatedConsoleError {
    /// The emulated workstation did not start.
    #[error(transparent)]
    Workstation(#[from] WorkstationError),
    /// The console did not.
    #[error(transparent)]
    Console(#[from] ConsoleError),
    /// The `[arm]` section describes no arm.
    #[error("the arm: {0}")]
    Model(#[from] hephaestus_kinematics::ModelError),
}

/// The simulated person at the emulated bench.
pub struct SimulatedHands(pub Arc<Workstation>);

impl Hands for SimulatedHands {
    fn hold_board_up(&self) {
        self.0.hold_board_up();
    }

    fn lay_board_down(&self) {
        self.0.lay_board_down();
    }

    fn put_balls(&self, n: usize, seed: u64) -> usize {
        self.0.put_balls(n, seed)
    }

    fn put_in_gripper(&self, color: &hephaestus_vision::BallColor) -> bool {
        self.0.put_in_gripper(color)
    }
}

/// A console on the emulated workstation, and the workstation (whose `/truth` says where the
/// arm and the balls really are).
pub struct SimulatedConsole {
    /// The console.
    pub console: Console,
    /// The emulated workstation it drives.
    pub workstation: Arc<Workstation>,
}

/// Start the emulated workstation (seeded by `seed`, the arm and bins of `config`) and a
/// console over it, its link, camera and hands the workstation's, the rest of its options as
/// `set` puts them (where it listens, its token, the configuration file, …).
pub fn simulated_console(
    config: Config,
    seed: u64,
    set: impl FnOnce(&mut ConsoleOptions),
) -> Result<SimulatedConsole, SimulatedConsoleError> {
    let workstation = Arc::new(Workstation::spawn(WorkstationOptions {
        udp: "127.0.0.1:0".into(),
        http: "127.0.0.1:0".into(),
        seed,
        model: config.arm_model()?,
        faults: Default::default(),
        bins: config.sorter.bins_on_table(),
        board_to_robot: None,
        zero_error: Default::default(),
    })?);
    let link = hephaestus_link::LinkSpec::Udp(workstation.udp_addr().to_string());
    let mut options = ConsoleOptions::new(config, link);
    set(&mut options);
    options.camera = Some(CameraSource::Url(format!(
        "http://{}/frame.jpg",
        workstation.http_addr()
    )));
    options.hands = Some(Box::new(SimulatedHands(workstation.clone())));
    let console = Console::spawn(options)?;
    Ok(SimulatedConsole { console, workstation })
}
