//! End to end over the real transports: the UDP driver against the UDP emulator, the serial
//! driver against the emulated LX-224 bus on a pty, and every injected fault's typed error.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_link::lx224::{Command, Lx224Bus, Reply};
use hephaestus_link::{
    ArmLink, GripperOpening, Interpolation, LinkError, Lx224Link, Lx224LinkConfig, Packet, PacketLink,
    RetryPolicy, UdpTransport, WallClock, command,
};
use hephaestus_sim::{Fault, FaultPlan, FirmwareServer, VirtualBus, VirtualFirmware};

fn limits() -> [hephaestus_kinematics::JointLimits; 3] {
    ArmModel::hephaestus().limits()
}

fn udp_arm(
    faults: &[Fault],
) -> (
    FirmwareServer,
    PacketLink<UdpTransport>,
    Arc<Mutex<VirtualFirmware>>,
) {
    let clock = Arc::new(WallClock::new());
    let fw = Arc::new(Mutex::new(VirtualFirmware::new(
        limits(),
        JointVector::zeros(),
        Duration::ZERO,
        FaultPlan::new(faults, 7),
    )));
    let server = FirmwareServer::spawn("127.0.0.1:0", fw.clone(), clock).unwrap();
    let link = PacketLink::new(
        UdpTransport::connect(&server.addr().to_string()).unwrap(),
        limits(),
        RetryPolicy::default(),
    );
    (server, link, fw)
}

#[test]
fn udp_moves_and_reports() {
    let (_server, mut link, fw) = udp_arm(&[]);
    let goal = JointVector::new(0.3, 0.5, -0.4);
    link.interpolate_jp(&goal, Duration::from_millis(300), Interpolation::Sinusoidal)
        .unwrap();
    assert!((link.goal_js().unwrap() - goal).norm() < 1e-9);
    let t0 = Instant::now();
    let mut moving = false;
    loop {
        let m = link.measured_js().unwrap();
        moving |= m.velocity.norm() > 0.1;
        if (m.position - goal).norm() < 0.5f64.to_radians() {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(3),
            "did not arrive: {:?}",
            m.position
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(moving, "velocities were reported while moving");
    let sp = link.setpoint_js().unwrap();
    assert!((sp.position - goal).norm() < 1e-3);
    link.set_gripper(GripperOpening::new(90).unwrap()).unwrap();
    assert_eq!(fw.lock().unwrap().gripper(), 90);
    link.close_gripper().unwrap();
    assert_eq!(fw.lock().unwrap().gripper(), 0);
}

#[test]
fn unknown_command_is_a_typed_error() {
    let (_server, mut link, _) = udp_arm(&[]);
    assert_eq!(
        link.exchange(&Packet::new(4242)),
        Err(LinkError::UnknownCommand { id: 4242 })
    );
    assert!(link.exchange(&Packet::new(command::GET_PID)).is_ok());
}

#[test]
fn targets_outside_limits_are_refused_before_sending() {
    let (_server, mut link, fw) = udp_arm(&[]);
    let err = link.servo_jp(&JointVector::new(0.0, 2.0, 0.0)).unwrap_err();
    assert!(
        matches!(&err, LinkError::OutsideLimits { violation, .. } if violation.joint == 1),
        "{err}"
    );
    std::thread::sleep(Duration::from_millis(50));
    assert!(fw.lock().unwrap().true_position().norm() < 1e-9);
    assert!(GripperOpening::new(181).is_err());
}

#[test]
fn udp_survives_drops_and_garbage_within_its_retries() {
    let (_server, link, _) = udp_arm(&[Fault::Drop(0.2), Fault::Garbage(0.5)]);
    // Six attempts: a reply is lost six times running with probability 0.2⁶ = 6e-5.
    let mut link = PacketLink::new(
        link.into_transport(),
        limits(),
        RetryPolicy {
            timeout: Duration::from_millis(20),
            attempts: 6,
        },
    );
    for _ in 0..40 {
        // Every reading is the arm at rest at zero (within the emulator's sensor noise): a
        // garbled datagram is never taken for a reply.
        let js = link.measured_js().unwrap();
        assert!(js.position.iter().all(|q| q.abs() < 0.01), "{:?}", js.position);
    }
}

#[test]
fn udp_faults_end_in_timeouts() {
    for faults in [
        vec![Fault::Drop(1.0)],
        vec![Fault::Corrupt(1.0)],
        vec![Fault::Delay(Duration::from_millis(60))],
        vec![Fault::SilentAll],
    ] {
        let (_server, mut link, _) = udp_arm(&faults);
        let t0 = Instant::now();
        match link.measured_js() {
            Err(LinkError::Timeout { attempts: 3, .. }) => {}
            other => panic!("{faults:?}: {other:?}"),
        }
        // Bounded: three attempts of 20 ms, never a hang.
        assert!(t0.elapsed() < Duration::from_millis(500));
    }
}

fn bus(faults: &[Fault]) -> (VirtualBus, Lx224Bus<serialport::TTYPort>) {
    let vbus = VirtualBus::spawn(FaultPlan::new(faults, 3)).unwrap();
    let bus = Lx224Bus::open(vbus.path()).unwrap();
    (vbus, bus)
}

#[test]
fn serial_driver_speaks_every_command_to_the_pty_bus() {
    let (vbus, mut bus) = bus(&[]);
    assert_eq!(bus.scan(0..6).unwrap(), vec![(1, 500), (2, 500), (3, 500)]);
    bus.write(
        2,
        Command::MoveTimeWrite {
            position: 600,
            time_ms: 100,
        },
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(150));
    assert_eq!(bus.position(2).unwrap(), 600);
    // Wait-write moves only on MOVE_START.
    bus.write(
        1,
        Command::MoveTimeWaitWrite {
            position: 300,
            time_ms: 0,
        },
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(bus.position(1).unwrap(), 500);
    bus.write(hephaestus_link::lx224::BROADCAST, Command::MoveStart)
        .unwrap();
    std::thread::sleep(Duration::from_millis(250));
    assert_eq!(bus.position(1).unwrap(), 300);
    bus.write(3, Command::AngleLimitWrite { min: 100, max: 900 })
        .unwrap();
    assert_eq!(
        bus.read(3, Command::AngleLimitRead).unwrap(),
        Reply::AngleLimit { min: 100, max: 900 }
    );
    bus.write(3, Command::AngleOffsetAdjust { offset: -20 }).unwrap();
    assert_eq!(
        bus.read(3, Command::AngleOffsetRead).unwrap(),
        Reply::AngleOffset(-20)
    );
    bus.write(3, Command::LoadWrite { torque: false }).unwrap();
    assert_eq!(bus.read(3, Command::LoadRead).unwrap(), Reply::Load(false));
    assert_eq!(bus.read(1, Command::VinRead).unwrap(), Reply::Vin(7400));
    assert!(matches!(bus.read(1, Command::TempRead).unwrap(), Reply::Temp(_)));
    bus.write(3, Command::IdWrite { new_id: 9 }).unwrap();
    assert_eq!(bus.read(9, Command::IdRead).unwrap(), Reply::Id(9));
    assert!(matches!(
        bus.position(3),
        Err(LinkError::ServoSilent { id: 3, .. })
    ));
    assert_eq!(vbus.servos.lock().unwrap()[2].id, 9);
    assert!(
        bus.write(
            1,
            Command::MoveTimeWrite {
                position: 1200,
                time_ms: 0
            }
        )
        .is_err(),
        "range is checked before sending"
    );
}

#[test]
fn serial_faults_end_in_typed_errors() {
    let (_v, mut b) = bus(&[Fault::Silent(2)]);
    assert_eq!(b.position(1).unwrap(), 500);
    assert_eq!(b.position(2), Err(LinkError::ServoSilent { id: 2, attempts: 3 }));
    let (_v, mut b) = bus(&[Fault::Corrupt(1.0)]);
    assert!(matches!(
        b.position(1),
        Err(LinkError::Corrupt { id: 1, frames: 3 })
    ));
    let (_v, mut b) = bus(&[Fault::Drop(1.0)]);
    assert!(matches!(b.position(1), Err(LinkError::ServoSilent { id: 1, .. })));
    // Later than the whole retry budget (3 × 20 ms) is silence.
    let (_v, mut b) = bus(&[Fault::Delay(Duration::from_millis(100))]);
    assert!(matches!(b.position(1), Err(LinkError::ServoSilent { id: 1, .. })));
    // Garbage between frames is skipped: the parser resynchronises.
    let (_v, mut b) = bus(&[Fault::Garbage(1.0)]);
    for _ in 0..10 {
        assert_eq!(b.position(3).unwrap(), 500);
    }
    assert!(b.rejected_frames < 50);
}

#[test]
fn host_planner_moves_the_bus_arm_and_stops_on_a_silent_servo() {
    let (vbus, b) = bus(&[]);
    let clock = Arc::new(WallClock::new());
    let mut link = Lx224Link::start(b, Lx224LinkConfig::hephaestus(limits()), clock).unwrap();
    let goal = JointVector::new(0.2, 0.4, -0.3);
    link.interpolate_jp(&goal, Duration::from_millis(200), Interpolation::Linear)
        .unwrap();
    let t0 = Instant::now();
    loop {
        let m = link.measured_js().unwrap();
        if (m.position - goal).norm() < 1f64.to_radians() {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", m.position);
        std::thread::sleep(Duration::from_millis(15));
    }
    assert!(link.cycles() > 10);
    // The loose wire: servo 2 stops answering; the planner stops, the link says why.
    vbus.faults.lock().unwrap().add(Fault::Silent(2));
    let t0 = Instant::now();
    while link.fault().is_none() {
        assert!(t0.elapsed() < Duration::from_secs(2), "fault not detected");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(link.fault(), Some(LinkError::ServoSilent { id: 2, attempts: 3 }));
    let err = link.servo_jp(&JointVector::zeros()).unwrap_err();
    assert!(err.to_string().contains("servo 2 does not answer"), "{err}");
}
