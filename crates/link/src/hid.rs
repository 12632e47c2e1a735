//! SimplePacketComs over USB HID through Linux hidraw: no libusb, no libudev. The device is
//! found by VID/PID in sysfs; reports are 64 bytes without a report id (written with a leading
//! zero byte, read without one).

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::time::Duration;

use nix::poll::{PollFd, PollFlags, PollTimeout, poll};

use crate::{LinkError, PACKET_LEN, Packet, PacketTransport};

/// The arm board's USB vendor id.
pub const HEPHAESTUS_VID: u16 = 0x16c0;
/// The arm board's USB product id.
pub const HEPHAESTUS_PID: u16 = 0x0486;

/// The `/dev/hidrawN` of the first device with `vid:pid`, looking under `sys_class_hidraw`
/// (normally `/sys/class/hidraw`), whose entries' `device/uevent` hold `HID_ID=bus:vid:pid`.
pub fn find_hidraw(sys_class_hidraw: &Path, vid: u16, pid: u16) -> Result<PathBuf, LinkError> {
    let entries = std::fs::read_dir(sys_class_hidraw).map_err(|_| LinkError::NoDevice { vid, pid })?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    for name in names {
        let Ok(uevent) = std::fs::read_to_string(sys_class_hidraw.join(&name).join("device/uevent")) else {
            continue;
        };
        let matches = uevent
            .lines()
            .filter_map(|l| l.strip_prefix("HID_ID="))
            .any(|id| {
                let parts: Vec<&str> = id.split(':').collect();
                parts.len() == 3
                    && u32::from_str_radix(parts[1], 16).ok() == Some(vid as u32)
                    && u32::from_str_radix(parts[2], 16).ok() == Some(pid as u32)
            });
        if matches {
            return Ok(Path::new("/dev").join(name));
        }
    }
    Err(LinkError::NoDevice { vid, pid })
}

/// Whether `path` is a hidraw node: a character device whose sysfs class is `hidraw` (where
/// sysfs tells; a container without it is left to the first exchange).
fn check_hidraw(path: &Path) -> Result<(), LinkError> {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let name = path.display().to_string();
    let meta = std::fs::metadata(path).map_err(|e| LinkError::open(&name, e))?;
    let t = meta.file_type();
    let what = if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_block_device() {
        "a block device"
    } else {
        let rdev = meta.rdev();
        let (major, minor) = (nix::sys::stat::major(rdev), nix::sys::stat::minor(rdev));
        let class = std::fs::read_link(format!("/sys/dev/char/{major}:{minor}/subsystem"));
        match class
            .ok()
            .and_then(|c| c.file_name().map(|n| n.to_string_lossy().into_owned()))
        {
            Some(c) if c != "hidraw" => {
                return Err(crate::BadArgument::NotADevice {
                    path: name,
                    what: if c == "mem" {
                        "a memory device (/dev/null, /dev/zero…)"
                    } else {
                        "a character device of another kind"
                    },
                }
                .into());
            }
            _ => return Ok(()),
        }
    };
    Err(crate::BadArgument::NotADevice { path: name, what }.into())
}

/// SimplePacketComs over USB HID: 64-byte reports on `/dev/hidraw*`.
pub struct HidTransport {
    file: File,
    path: String,
}

impl HidTransport {
    /// Open the Hephaestus arm's hidraw device.
    pub fn open_arm() -> Result<Self, LinkError> {
        let path = find_hidraw(Path::new("/sys/class/hidraw"), HEPHAESTUS_VID, HEPHAESTUS_PID)?;
        Self::open(&path)
    }

    /// The HID device at `path`: a character device of the hidraw kind, looked at before it is
    /// opened, so a regular file (a typo for `--config`), a FIFO or another device (`/dev/null`,
    /// a terminal) is refused before a byte is written to it.
    pub fn open(path: &Path) -> Result<Self, LinkError> {
        check_hidraw(path)?;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(|e| LinkError::open(&path.display().to_string(), e))?;
        Ok(Self::from_file(file, &path.display().to_string()))
    }

    /// Any file with packet semantics (a hidraw node, or a socket in tests).
    pub fn from_file(file: File, name: &str) -> Self {
        HidTransport {
            file,
            path: name.to_owned(),
        }
    }
}

impl PacketTransport for HidTransport {
    fn send(&mut self, packet: &Packet) -> Result<(), LinkError> {
        let mut report = [0u8; PACKET_LEN + 1];
        report[1..].copy_from_slice(&packet.bytes);
        self.file
            .write_all(&report)
            .map_err(|e| LinkError::io(&self.path, e))
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, LinkError> {
        let ready = {
            let mut fds = [PollFd::new(self.file.as_fd(), PollFlags::POLLIN)];
            let ms = timeout.as_millis().clamp(1, u128::from(u16::MAX)) as u16;
            match poll(&mut fds, PollTimeout::from(ms)) {
                // A signal (Ctrl-C, noticed by the caller between commands): nothing read yet.
                Err(nix::errno::Errno::EINTR) => 0,
                other => other.map_err(|e| LinkError::io(&self.path, e))?,
            }
        };
        if ready == 0 {
            return Ok(None);
        }
        let mut buf = [0u8; 256];
        let n = self
            .file
            .read(&mut buf)
            .map_err(|e| LinkError::io(&self.path, e))?;
        Ok(Some(buf[..n].to_vec()))
    }

    fn describe(&self) -> String {
        format!("the arm at {}", self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::net::UnixDatagram;

    #[test]
    fn finds_the_arm_by_vid_pid_in_sysfs() {
        let scratch = tempfile::tempdir().unwrap();
        let root = scratch.path().to_owned();
        for (name, id) in [
            ("hidraw0", "0003:0000046D:0000C52B"),
            ("hidraw3", "0003:000016C0:00000486"),
        ] {
            std::fs::create_dir_all(root.join(name).join("device")).unwrap();
            std::fs::write(
                root.join(name).join("device/uevent"),
                format!("DRIVER=hid-generic\nHID_ID={id}\nHID_NAME=x\n"),
            )
            .unwrap();
        }
        assert_eq!(
            find_hidraw(&root, HEPHAESTUS_VID, HEPHAESTUS_PID).unwrap(),
            Path::new("/dev/hidraw3")
        );
        assert_eq!(
            find_hidraw(&root, 0x1234, 0x5678),
            Err(LinkError::NoDevice {
                vid: 0x1234,
                pid: 0x5678
            })
        );
        assert!(find_hidraw(&root.join("absent"), HEPHAESTUS_VID, HEPHAESTUS_PID).is_err());
        std::fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn reports_go_out_with_a_zero_report_id_and_come_back_bare() {
        // A datagram socket pair has hidraw's one-report-per-read semantics.
        let (ours, device) = UnixDatagram::pair().unwrap();
        let file = File::from(std::os::fd::OwnedFd::from(ours));
        let mut t = HidTransport::from_file(file, "test");
        let p = Packet::with_floats(1910, &[1.0]);
        t.send(&p).unwrap();
        let mut buf = [0u8; 100];
        let n = device.recv(&mut buf).unwrap();
        assert_eq!(n, 65);
        assert_eq!(buf[0], 0);
        assert_eq!(&buf[1..65], &p.bytes);
        assert_eq!(t.recv(Duration::from_millis(5)).unwrap(), None);
        device.send(&p.bytes).unwrap();
        assert_eq!(
            t.recv(Duration::from_millis(100)).unwrap(),
            Some(p.bytes.to_vec())
        );
    }
}
