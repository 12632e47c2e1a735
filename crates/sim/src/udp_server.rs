//! The emulated firmware over UDP: one datagram in, its answer (and any injected faults) out.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use hephaestus_kinematics::ArmModel;
use hephaestus_link::{Clock, WallClock};

use crate::faults::FaultPlan;

use crate::firmware::{VirtualFirmware, as_packet};

/// A running UDP emulator; stops when dropped.
pub struct FirmwareServer {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl FirmwareServer {
    /// The firmware of the arm `model`, at its homing pose with `faults`, served on `addr` on
    /// the wall clock: what `hephaestus emulate --udp` runs.
    pub fn emulate(addr: &str, model: &ArmModel, faults: FaultPlan) -> std::io::Result<Self> {
        let start = model.to_actuator(&model.homing_pose());
        let firmware = VirtualFirmware::new(model.limits(), start, Duration::ZERO, faults);
        Self::spawn(addr, Arc::new(Mutex::new(firmware)), Arc::new(WallClock::new()))
    }

    /// Serve `firmware` on `addr` (port 0 picks a free one), on the wall `clock`.
    pub fn spawn(
        addr: &str,
        firmware: Arc<Mutex<VirtualFirmware>>,
        clock: Arc<dyn Clock>,
    ) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_read_timeout(Some(Duration::from_millis(20)))?;
        let addr = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("firmware-udp".into())
                .spawn(move || {
                    let mut buf = [0u8; 1500];
                    while !stop.load(Ordering::Relaxed) {
                        let (n, peer) = match socket.recv_from(&mut buf) {
                            Ok(x) => x,
                            Err(_) => {
                                // Keep the servos moving between requests.
                                if let Ok(mut fw) = firmware.lock() {
                                    fw.advance_to(clock.now());
                                }
                                continue;
                            }
                        };
                        let Some(request) = as_packet(&buf[..n]) else {
                            continue;
                        };
                        let (replies, delay) = match firmware.lock() {
                            Ok(mut fw) => fw.handle(&request, clock.now()),
                            Err(_) => return,
                        };
                        if !delay.is_zero() {
                            std::thread::sleep(delay);
                        }
                        for r in replies {
                            let _ = socket.send_to(&r, peer);
                        }
                    }
                })?
        };
        Ok(FirmwareServer {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serve until the process ends.
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for FirmwareServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
