//! LX-224 frames on the wire: `0x55 0x55 ID LEN CMD P1..Pn CHK`, LEN = n + 3,
//! CHK = ~(ID + LEN + CMD + ΣP) & 0xFF; [`FrameParser`] finds them in a byte stream with garbage
//! between them.

/// Each frame starts with two of these.
pub const HEADER: u8 = 0x55;
/// The broadcast id: every servo obeys, none answers.
pub const BROADCAST: u8 = 0xFE;
/// Longest frame: header 2 + id + len + cmd + 4 params + checksum.
pub const MAX_FRAME: usize = 10;

/// A raw frame: id, command code and up to four parameter bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// The servo's bus id.
    pub id: u8,
    /// The command code.
    pub cmd: u8,
    params: [u8; 4],
    len: u8,
}

impl Frame {
    /// A frame to servo `id`.
    pub fn new(id: u8, cmd: u8, params: &[u8]) -> Frame {
        let mut p = [0u8; 4];
        let n = params.len().min(4);
        p[..n].copy_from_slice(&params[..n]);
        Frame {
            id,
            cmd,
            params: p,
            len: n as u8,
        }
    }

    /// Its parameter bytes.
    pub fn params(&self) -> &[u8] {
        &self.params[..self.len as usize]
    }

    /// The bytes on the wire.
    pub fn encode(&self) -> ([u8; MAX_FRAME], usize) {
        let mut b = [0u8; MAX_FRAME];
        let n = self.len as usize;
        b[0] = HEADER;
        b[1] = HEADER;
        b[2] = self.id;
        b[3] = n as u8 + 3;
        b[4] = self.cmd;
        b[5..5 + n].copy_from_slice(self.params());
        b[5 + n] = checksum(&b[2..5 + n]);
        (b, 6 + n)
    }

    /// Its bytes on the wire, header and checksum included.
    pub fn to_bytes(&self) -> Vec<u8> {
        let (b, n) = self.encode();
        b[..n].to_vec()
    }

    pub(crate) fn u16_at(&self, i: usize) -> u16 {
        u16::from_le_bytes([self.params[i], self.params[i + 1]])
    }
}

/// `~(ID + LEN + CMD + ΣP) & 0xFF` over the bytes from ID to the last parameter.
pub fn checksum(id_to_params: &[u8]) -> u8 {
    !id_to_params.iter().fold(0u8, |a, &b| a.wrapping_add(b))
}

/// Why bytes are not a valid frame or command.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodecError {
    /// A frame whose checksum does not match.
    #[error("bad checksum in frame for servo {id}: got {got:#04x}, expected {expected:#04x}")]
    Checksum {
        /// The id byte of the frame.
        id: u8,
        /// The checksum it carries.
        got: u8,
        /// The checksum of its bytes.
        expected: u8,
    },
    /// A length byte outside 3–7.
    #[error("bad length byte {len} (3–7 allowed)")]
    Length {
        /// The length byte.
        len: u8,
    },
    /// A command with the wrong number of parameter bytes.
    #[error("command {cmd} with {params} parameter bytes is not a valid {what}")]
    Shape {
        /// The command code.
        cmd: u8,
        /// Parameter bytes given.
        params: usize,
        /// What the command is.
        what: &'static str,
    },
    /// A command code the protocol does not have.
    #[error("unknown command code {0}")]
    UnknownCommand(u8),
    /// A parameter out of its range.
    #[error("parameter out of range: {0}")]
    Range(String),
}

/// Finds frames in a byte stream: skips garbage up to a header, rejects bad lengths and
/// checksums (and resynchronises one byte further on), never panics on any input.
#[derive(Debug, Default)]
pub struct FrameParser {
    buf: Vec<u8>,
    /// Bytes thrown away while hunting for a header.
    pub skipped: usize,
}

impl FrameParser {
    /// An empty parser.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes as they arrive.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Forget what was pushed.
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// Length of a complete frame with a good checksum at the start of `b`.
    fn valid_at(b: &[u8]) -> Option<usize> {
        if b.len() < 6 || b[0] != HEADER || b[1] != HEADER || !(3..=7).contains(&b[3]) {
            return None;
        }
        let total = b[3] as usize + 3;
        (b.len() >= total && checksum(&b[2..total - 1]) == b[total - 1]).then_some(total)
    }

    /// The next complete frame, an error for a broken one, or `None` until more bytes come.
    pub fn next_frame(&mut self) -> Option<Result<Frame, CodecError>> {
        loop {
            let start = self.buf.windows(2).position(|w| w == [HEADER, HEADER]);
            match start {
                None => {
                    // Keep a trailing 0x55: it may begin a header.
                    let keep = usize::from(self.buf.last() == Some(&HEADER));
                    self.skipped += self.buf.len() - keep;
                    self.buf.drain(..self.buf.len() - keep);
                    return None;
                }
                Some(s) if s > 0 => {
                    self.skipped += s;
                    self.buf.drain(..s);
                }
                Some(_) => {}
            }
            if self.buf.len() < 4 {
                return None;
            }
            let (id, len) = (self.buf[2], self.buf[3]);
            if !(3..=7).contains(&len) {
                self.buf.drain(..1);
                self.skipped += 1;
                return Some(Err(CodecError::Length { len }));
            }
            let total = len as usize + 3;
            if self.buf.len() < total {
                // The header may be garbage that happens to look like one (a stray 0x55 just
                // before a real frame): take a complete, valid frame further on instead of
                // waiting for bytes that may never come.
                let later =
                    (1..self.buf.len().saturating_sub(5)).find(|&p| Self::valid_at(&self.buf[p..]).is_some());
                if let Some(p) = later {
                    self.skipped += p;
                    self.buf.drain(..p);
                    continue;
                }
                return None;
            }
            let expected = checksum(&self.buf[2..total - 1]);
            let got = self.buf[total - 1];
            if got != expected {
                self.buf.drain(..1);
                self.skipped += 1;
                return Some(Err(CodecError::Checksum { id, got, expected }));
            }
            let frame = Frame::new(id, self.buf[4], &self.buf[5..total - 1]);
            self.buf.drain(..total);
            return Some(Ok(frame));
        }
    }
}
