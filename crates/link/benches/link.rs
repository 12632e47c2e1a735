//! `cargo bench -p hephaestus-link`: codec speed, a full bus cycle against the emulated
//! 115200-baud bus, and a firmware round trip over loopback UDP.
// criterion's macros define public functions of their own.
#![allow(missing_docs)]

use std::hint::black_box;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_link::lx224::{BROADCAST, Command, FrameParser, Lx224Bus, Reply};
use hephaestus_link::{Packet, PacketLink, RetryPolicy, UdpTransport, WallClock, command};
use hephaestus_sim::{FaultPlan, FirmwareServer, VirtualBus, VirtualFirmware};

fn bench(c: &mut Criterion) {
    // One POS_READ exchange through the codec: the host encodes, the servo decodes and encodes
    // its answer, the host decodes that.
    let mut parser = FrameParser::new();
    c.bench_function("lx224_pos_read_codec", |b| {
        b.iter(|| {
            let (req, n) = Command::PosRead.frame(black_box(2)).encode();
            parser.push(&req[..n]);
            let f = parser.next_frame().and_then(Result::ok).expect("request parses");
            let cmd = Command::from_frame(&f).expect("a command");
            debug_assert_eq!(cmd, Command::PosRead);
            let (rep, m) = Reply::Position(black_box(512)).frame(f.id).encode();
            parser.push(&rep[..m]);
            let f = parser.next_frame().and_then(Result::ok).expect("reply parses");
            Reply::from_frame(&f).expect("a reply")
        })
    });

    let vbus = VirtualBus::spawn(FaultPlan::default()).expect("pty bus");
    let mut bus = Lx224Bus::open(vbus.path()).expect("open pty");
    let mut group = c.benchmark_group("lx224_bus");
    group.sample_size(30).measurement_time(Duration::from_secs(6));
    let targets: Vec<(u8, Command)> = (1..=3)
        .map(|id| {
            (
                id,
                Command::MoveTimeWaitWrite {
                    position: 500,
                    time_ms: 15,
                },
            )
        })
        .collect();
    let with_start: Vec<(u8, Command)> = targets
        .iter()
        .copied()
        .chain([(BROADCAST, Command::MoveStart)])
        .collect();
    for (name, burst) in [
        ("cycle_read3_write3", &targets),
        ("cycle_read3_write3_move_start", &with_start),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                for id in 1..=3 {
                    black_box(bus.position(id).expect("servo answers"));
                }
                bus.write_batch(burst).expect("write burst");
            })
        });
    }
    group.finish();

    let model = ArmModel::hephaestus();
    let fw = Arc::new(Mutex::new(VirtualFirmware::new(
        model.limits(),
        JointVector::zeros(),
        Duration::ZERO,
        FaultPlan::default(),
    )));
    let server = FirmwareServer::spawn("127.0.0.1:0", fw, Arc::new(WallClock::new())).expect("udp server");
    let mut link = PacketLink::new(
        UdpTransport::connect(&server.addr().to_string()).expect("socket"),
        model.limits(),
        RetryPolicy::default(),
    );
    let request = Packet::new(command::GET_POSITIONS);
    c.bench_function("udp_firmware_round_trip", |b| {
        b.iter(|| link.exchange(black_box(&request)).expect("reply"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
