//! A signal that lands while the link waits for a reply is not a link fault: Ctrl-C is noticed by
//! the caller between commands, so the wait it interrupted goes on until its own timeout.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use std::net::UdpSocket;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, mpsc};
use std::time::Duration;

use hephaestus_link::{Packet, PacketTransport, UdpTransport};
use nix::sys::pthread::{pthread_kill, pthread_self};
use nix::sys::signal::Signal;

#[test]
fn a_signal_during_a_udp_wait_is_waited_out() {
    // A handler, as the sort installs for SIGINT; SIGUSR1 so the test harness is not stopped.
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, Arc::new(AtomicBool::new(false))).unwrap();
    let board = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut transport = UdpTransport::connect(&board.local_addr().unwrap().to_string()).unwrap();
    transport.send(&Packet::new(1)).unwrap();
    let mut buf = [0u8; 64];
    let (_, driver) = board.recv_from(&mut buf).unwrap();

    let (tx, rx) = mpsc::channel();
    let waiting = std::thread::spawn(move || {
        tx.send(pthread_self()).unwrap();
        transport.recv(Duration::from_secs(5))
    });
    let thread = rx.recv().unwrap();
    std::thread::sleep(Duration::from_millis(150));
    pthread_kill(thread, Signal::SIGUSR1).unwrap();
    std::thread::sleep(Duration::from_millis(150));
    board.send_to(&Packet::new(1).bytes, driver).unwrap();

    let answer = waiting.join().unwrap().unwrap();
    assert_eq!(answer.as_deref(), Some(&Packet::new(1).bytes[..]));
}
