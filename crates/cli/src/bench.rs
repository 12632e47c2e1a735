//! The real bench as the commands open it (`hephaestus-bench`), and the exit status each of its
//! failures deserves.

use hephaestus_arm::{Arm, ArmError};
use hephaestus_bench::BenchError;
use hephaestus_config::files::FileError;
use hephaestus_config::{Config, ConfigError};
use hephaestus_link::{ArmLink, LinkError, LinkSpec};
use hephaestus_webcam::{CameraSource, OpenCamera, WebcamError};

use crate::output::Failure;

/// The arm behind `link`: from its first move on, Ctrl-C or SIGTERM stops it where it is, then
/// `[link] on_stop` applies.
pub fn open_arm(config: &Config, link: &LinkSpec) -> Result<Arm<Box<dyn ArmLink>>, Failure> {
    hephaestus_bench::open_arm(config, link, Some(hephaestus_bench::stop_on_signals()))
        .map_err(|e| bench_failure(e, Some(link)))
}

/// Open a camera for frames of `size`, a webcam with the `[webcam]` controls set.
pub fn open_camera(source: &CameraSource, size: [u32; 2], config: &Config) -> Result<OpenCamera, Failure> {
    hephaestus_bench::open_camera(source, size, &config.webcam).map_err(|e| bench_failure(e, None))
}

/// A camera that is there but gives no frames is unmet (3); a wrong name or size bad input (2).
fn camera_failure(e: WebcamError) -> Failure {
    match e {
        WebcamError::Timeout(_) | WebcamError::Stream(_) | WebcamError::Network { .. } => Failure::unmet(e),
        _ => Failure::bad_input(e),
    }
}

/// Bad input (2) for what the user gave wrong — a file, a section, a network address, a device
/// that is not a camera; unmet (3) for a bench that is there but does not answer (a device
/// absent or silent) or cannot do the job. `link` is the link the job opened, if any.
pub fn bench_failure(e: BenchError, link: Option<&LinkSpec>) -> Failure {
    match e {
        BenchError::Link(e) => match (link, &e) {
            (_, LinkError::Invalid { .. } | LinkError::UnknownLink(_) | LinkError::BadArgument(_))
            | (Some(LinkSpec::Udp(_)), LinkError::Open { .. }) => Failure::bad_input(e),
            _ => Failure::unmet(e),
        },
        BenchError::Camera(e) => camera_failure(e),
        BenchError::Arm(e) => arm_failure(e),
        BenchError::Config(e @ ConfigError::Read(FileError::Write { .. })) => Failure::Output(e.to_string()),
        BenchError::File(e @ FileError::Write { .. }) => Failure::Output(e.to_string()),
        e @ (BenchError::CannotGrasp { .. } | BenchError::ArmByCamera(_)) => Failure::unmet(e),
        e @ BenchError::Interrupted => Failure::Interrupted {
            report: None,
            why: e.to_string(),
        },
        e => Failure::bad_input(e),
    }
}

/// The exit an arm error deserves: bad input, a stop the user asked for (130), else unmet.
pub fn arm_failure(e: ArmError) -> Failure {
    match e {
        ArmError::Ik(hephaestus_kinematics::IkError::NotFinite { .. }) => Failure::bad_input(e),
        ArmError::Interrupted => Failure::Interrupted {
            report: None,
            why: e.to_string(),
        },
        _ => Failure::unmet(e),
    }
}
