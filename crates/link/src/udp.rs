//! SimplePacketComs over UDP: one packet a datagram.

use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use crate::{LinkError, Packet, PacketTransport};

/// SimplePacketComs over UDP: one 64-byte datagram each way.
pub struct UdpTransport {
    socket: UdpSocket,
    peer: SocketAddr,
}

impl UdpTransport {
    /// Talk to the board (or emulator) at `addr`, e.g. `127.0.0.1:1865`.
    pub fn connect(addr: &str) -> Result<Self, LinkError> {
        let open = |e| LinkError::open(addr, e);
        let peer = addr.to_socket_addrs().map_err(open)?.next().ok_or_else(|| {
            open(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "the name has no address",
            ))
        })?;
        if peer.port() == 0 {
            return Err(crate::BadArgument::PortZero(addr.to_owned()).into());
        }
        let local = if peer.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
        let socket = UdpSocket::bind(local).map_err(open)?;
        socket.connect(peer).map_err(open)?;
        Ok(UdpTransport { socket, peer })
    }
}

impl PacketTransport for UdpTransport {
    fn send(&mut self, packet: &Packet) -> Result<(), LinkError> {
        match self.socket.send(&packet.bytes) {
            Ok(_) => Ok(()),
            // Nobody listening yet answers with ICMP; the next recv times out and we retry.
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(LinkError::io(&self.describe(), e)),
        }
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, LinkError> {
        // A signal (Ctrl-C, which the caller notices between commands) interrupts a recv with a
        // read timeout even under SA_RESTART: wait out the rest of the timeout instead of
        // calling it a link fault.
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 1500];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            self.socket
                .set_read_timeout(Some(left.max(Duration::from_micros(1))))
                .map_err(|e| LinkError::io(&self.describe(), e))?;
            match self.socket.recv(&mut buf) {
                Ok(n) => return Ok(Some(buf[..n].to_vec())),
                Err(e) if e.kind() == ErrorKind::Interrupted && !left.is_zero() => {}
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock
                            | ErrorKind::TimedOut
                            | ErrorKind::ConnectionRefused
                            | ErrorKind::Interrupted
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) => return Err(LinkError::io(&self.describe(), e)),
            }
        }
    }

    fn describe(&self) -> String {
        format!("the arm at udp://{}", self.peer)
    }
}
