//! Time single exchanges against the emulated bus and compare with the wire's own limit:
//! `cargo run --release -p hephaestus-link --example bus_timing`.

use std::time::{Duration, Instant};

use hephaestus_link::lx224::{Command, Lx224Bus, byte_time};
use hephaestus_sim::{FaultPlan, VirtualBus};

fn report(name: &str, bytes: u32, each: Duration) {
    let wire = byte_time() * bytes;
    println!(
        "{name}: {each:?} per exchange, wire limit {wire:?} ({:+.1} %)",
        100.0 * (each.as_secs_f64() / wire.as_secs_f64() - 1.0)
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let vbus = VirtualBus::spawn(FaultPlan::default())?;
    let mut bus = Lx224Bus::open(vbus.path())?;
    let n = 200;
    let t0 = Instant::now();
    for _ in 0..n {
        bus.position(1)?;
    }
    report("POS_READ (6 + 8 bytes)", 14, t0.elapsed() / n);
    let t0 = Instant::now();
    for _ in 0..n {
        bus.write(
            1,
            Command::MoveTimeWaitWrite {
                position: 500,
                time_ms: 15,
            },
        )?;
    }
    report("MOVE_TIME_WAIT_WRITE (10 bytes)", 10, t0.elapsed() / n);
    let burst: Vec<(u8, Command)> = (1..=3)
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
    let t0 = Instant::now();
    for _ in 0..n {
        for id in 1..=3 {
            bus.position(id)?;
        }
        bus.write_batch(&burst)?;
    }
    let each = t0.elapsed() / n;
    report(
        "cycle: 3 × POS_READ + 3 targets in one burst (72 bytes)",
        72,
        each,
    );
    println!(
        "control rate {:.0} Hz (wire limit {:.0} Hz)",
        1.0 / each.as_secs_f64(),
        1.0 / (byte_time() * 72).as_secs_f64()
    );
    Ok(())
}
