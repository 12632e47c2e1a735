//! The emulators validate every packet as real hardware would and never die from one: random
//! and poisoned packets first, then the emulator must still answer correctly.

use std::io::Write;
use std::time::Duration;

use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_link::lx224::{Command, Lx224Bus};
use hephaestus_link::{Packet, command};
use hephaestus_sim::{FaultPlan, VirtualBus, VirtualFirmware};
use proptest::prelude::*;

const IDS: [u32; 8] = [
    command::SET_SETPOINT,
    command::GET_POSITIONS,
    command::GET_VELOCITIES,
    command::GET_PID,
    command::SET_PID,
    command::SET_VELOCITY,
    command::GRIPPER,
    7,
];

/// A float a hostile sender picks: NaN, the infinities, the extremes, or anything.
fn hostile_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::MAX),
        Just(-f32::MAX),
        Just(3.4e38),
        any::<f32>(),
        -400.0f32..400.0,
    ]
}

/// A packet with a known command id (or not) and hostile values, or plain random bytes.
fn hostile_packet() -> impl Strategy<Value = Packet> {
    prop_oneof![
        (
            prop::sample::select(IDS.to_vec()),
            prop::collection::vec(hostile_f32(), 15)
        )
            .prop_map(|(id, v)| Packet::with_floats(id, &v)),
        prop::collection::vec(any::<u8>(), 64).prop_map(|b| Packet::decode(&b).expect("64 bytes")),
    ]
}

fn positions(fw: &mut VirtualFirmware, t: Duration) -> [f32; 7] {
    let reply = fw.respond(&Packet::new(command::GET_POSITIONS), t);
    assert_eq!(reply.id(), command::GET_POSITIONS);
    std::array::from_fn(|i| reply.float(i))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn the_firmware_survives_any_packets_and_still_moves(packets in prop::collection::vec(hostile_packet(), 1..30)) {
        let model = ArmModel::hephaestus();
        let mut fw = VirtualFirmware::new(model.limits(), JointVector::zeros(), Duration::ZERO, FaultPlan::new(&[], 1));
        let mut t = Duration::ZERO;
        for p in &packets {
            t += Duration::from_millis(5);
            let (replies, _) = fw.handle(p, t);
            // The board answers every packet.
            prop_assert_eq!(replies.len(), 1);
        }
        t += Duration::from_secs(40);
        fw.advance_to(t);
        prop_assert!(fw.true_position().iter().all(|q| q.is_finite()), "{:?}", fw.true_position());
        prop_assert!(positions(&mut fw, t).iter().all(|v| v.is_finite()));
        // Still obeys: speed caps lifted, a move of a second, then it is there.
        fw.respond(&Packet::with_floats(command::SET_VELOCITY, &[0.0, 0.0, 0.0]), t);
        fw.respond(&Packet::with_floats(command::SET_SETPOINT, &[1000.0, 0.0, 20.0, 30.0, -10.0]), t);
        t += Duration::from_secs(3);
        let p = positions(&mut fw, t);
        for (k, goal) in [20.0f32, 30.0, -10.0].iter().enumerate() {
            prop_assert!((p[2 + 2 * k] - goal).abs() < 1.0, "joint {}: {:?}", k + 1, p);
        }
    }
}

/// A frame a servo must refuse: an empty or off-scale range, a voltage range upside down.
fn poisoned_frame() -> impl Strategy<Value = Vec<u8>> {
    let cmd = prop_oneof![
        (0u16..1000, 0u16..1000)
            .prop_filter("empty", |(a, b)| a >= b)
            .prop_map(|(min, max)| Command::AngleLimitWrite { min, max }),
        (0u16..1000, 1001u16..u16::MAX).prop_map(|(min, max)| Command::AngleLimitWrite { min, max }),
        (5000u16..12000, 0u16..5000).prop_map(|(min_mv, max_mv)| Command::VinLimitWrite { min_mv, max_mv }),
    ];
    (cmd, 1u8..=3).prop_map(|(c, id)| c.frame(id).to_bytes())
}

proptest! {
    // Each case is a bus on a pseudo-terminal at the real byte time: few of them.
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn the_servo_bus_survives_noise_and_poisoned_frames(
        noise in prop::collection::vec(any::<u8>(), 0..1500),
        frames in prop::collection::vec(poisoned_frame(), 0..6),
        tail in prop::collection::vec(any::<u8>(), 0..6),
    ) {
        let bus = VirtualBus::spawn(FaultPlan::new(&[], 3)).unwrap();
        {
            let mut wire = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(bus.path())
                .unwrap();
            // Raw, so the terminal passes every byte as it is.
            let mut t = nix::sys::termios::tcgetattr(&wire).unwrap();
            nix::sys::termios::cfmakeraw(&mut t);
            nix::sys::termios::tcsetattr(&wire, nix::sys::termios::SetArg::TCSANOW, &t).unwrap();
            wire.write_all(&noise).unwrap();
            for f in &frames {
                wire.write_all(f).unwrap();
            }
            // Half a header, or any few bytes, left hanging.
            wire.write_all(&[0x55, 0x55]).unwrap();
            wire.write_all(&tail).unwrap();
            // Until the bus has echoed it all at 115200 baud.
            std::thread::sleep(Duration::from_millis(100 + noise.len() as u64 / 10));
        }
        let mut host = Lx224Bus::open(bus.path()).unwrap();
        let found = host.scan(1..=3).unwrap();
        prop_assert_eq!(found.iter().map(|(id, _)| *id).collect::<Vec<_>>(), vec![1, 2, 3]);
        // Moves still obey the unchanged 0–1000 range.
        host.write(2, Command::MoveTimeWrite { position: 700, time_ms: 100 }).unwrap();
        std::thread::sleep(Duration::from_millis(400));
        let p = host.position(2).unwrap();
        prop_assert!((p - 700).abs() <= 2, "{}", p);
    }
}
