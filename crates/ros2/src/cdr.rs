//! CDR as ROS 2 puts it on the wire (XCDR1, little-endian, as Fast-CDR writes it): a 4-byte
//! encapsulation header `00 01 00 00`, then each primitive aligned to its own size (8 at most)
//! counted from the byte after the header; a string is its length with the NUL, its bytes and
//! the NUL; a sequence its count and its elements; a fixed array its elements alone.
//!
//! Written by hand: the handful of messages here need a writer of about a hundred lines that
//! takes a frame's JPEG bytes in one copy, where a serde-based crate makes a call per byte.

/// The encapsulation header: CDR, little-endian, no options.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A message being written.
#[derive(Debug, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Writer::new()
    }
}

impl Writer {
    /// An empty message: its header alone.
    pub fn new() -> Writer {
        Writer::with_capacity(64)
    }

    /// An empty message with room for `bytes`.
    pub fn with_capacity(bytes: usize) -> Writer {
        let mut buf = Vec::with_capacity(bytes + HEADER.len());
        buf.extend_from_slice(&HEADER);
        Writer { buf }
    }

    fn align(&mut self, n: usize) {
        let at = self.buf.len() - HEADER.len();
        let pad = (n - at % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// A `bool`.
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.buf.push(u8::from(v));
        self
    }

    /// A `uint8`.
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `float32`.
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `string`.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.count(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// A sequence's count (its elements follow).
    pub fn count(&mut self, n: usize) -> &mut Self {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX))
    }

    /// A `uint8[]`: its count and its bytes in one copy.
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.count(b.len());
        self.buf.extend_from_slice(b);
        self
    }

    /// A `float64[]`.
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        self.count(v.len());
        for &x in v {
            self.f64(x);
        }
        self
    }

    /// A `string[]`.
    pub fn strings<S: AsRef<str>>(&mut self, v: &[S]) -> &mut Self {
        self.count(v.len());
        for s in v {
            self.string(s.as_ref());
        }
        self
    }

    /// The message's bytes, header first.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Why bytes are no message of the type read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CdrError {
    /// Not the little-endian CDR encapsulation.
    #[error("not little-endian CDR (the header is {0:02x?}, not 00 01 00 00)")]
    Header(Vec<u8>),
    /// The bytes end before the message does.
    #[error("the message ends {0} bytes in, in the middle of a field")]
    Short(usize),
    /// A string that is no UTF-8 or lacks its NUL.
    #[error("a string at byte {0} is not NUL-terminated UTF-8")]
    BadString(usize),
    /// A count larger than the bytes left could hold: poisoned, not allocated.
    #[error("a sequence of {count} at byte {at} is longer than the {left} bytes left")]
    Count {
        /// The count read.
        count: u32,
        /// Where.
        at: usize,
        /// Bytes left after it.
        left: usize,
    },
}

/// A message being read; every count is checked against the bytes left before anything is
/// allocated, so a poisoned one costs nothing.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A message's bytes, header first.
    pub fn new(buf: &'a [u8]) -> Result<Reader<'a>, CdrError> {
        if buf.len() < HEADER.len() || buf[..2] != HEADER[..2] {
            return Err(CdrError::Header(buf.iter().take(4).copied().collect()));
        }
        Ok(Reader {
            buf,
            at: HEADER.len(),
        })
    }

    fn align(&mut self, n: usize) {
        let at = self.at - HEADER.len();
        self.at += (n - at % n) % n;
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.buf.len());
        let end = end.ok_or(CdrError::Short(self.buf.len()))?;
        let s = &self.buf[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let mut out = [0; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// A `bool`.
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        Ok(self.take(1)?[0] != 0)
    }

    /// A `uint8`.
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1)?[0])
    }

    /// An `int32`.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.align(4);
        Ok(i32::from_le_bytes(self.array()?))
    }

    /// A `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.align(4);
        Ok(u32::from_le_bytes(self.array()?))
    }

    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.align(8);
        Ok(f64::from_le_bytes(self.array()?))
    }

    /// A sequence's count, when `each` bytes (at least) an element could be there.
    pub fn count(&mut self, each: usize) -> Result<usize, CdrError> {
        let at = self.at;
        let n = self.u32()?;
        let left = self.buf.len() - self.at;
        if (n as usize).saturating_mul(each.max(1)) > left {
            return Err(CdrError::Count { count: n, at, left });
        }
        Ok(n as usize)
    }

    /// A `string`.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let at = self.at;
        let n = self.count(1)?;
        let bytes = self.take(n)?;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_owned)
                .map_err(|_| CdrError::BadString(at)),
            _ => Err(CdrError::BadString(at)),
        }
    }

    /// A `float64[]`.
    pub fn f64s(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// A `string[]`.
    pub fn strings(&mut self) -> Result<Vec<String>, CdrError> {
        let n = self.count(5)?;
        (0..n).map(|_| self.string()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        let mut w = Writer::new();
        w.u8(1).f64(2.0);
        let b = w.finish();
        // One byte, seven of padding, the f64: offsets from the byte after the header.
        assert_eq!(b.len(), 4 + 8 + 8);
        assert_eq!(&b[4..12], &[1, 0, 0, 0, 0, 0, 0, 0]);
        let mut r = Reader::new(&b).unwrap();
        assert_eq!((r.u8().unwrap(), r.f64().unwrap()), (1, 2.0));
    }

    #[test]
    fn a_poisoned_count_is_an_error_not_an_allocation() {
        let mut w = Writer::new();
        w.u32(u32::MAX);
        let b = w.finish();
        let err = Reader::new(&b).unwrap().f64s().unwrap_err();
        assert!(matches!(err, CdrError::Count { count: u32::MAX, .. }), "{err}");
        assert!(Reader::new(&[0, 0, 0, 0]).is_err(), "big-endian CDR is refused");
        let mut short = Writer::new();
        short.string("abc");
        let mut b = short.finish();
        b.pop();
        assert!(Reader::new(&b).unwrap().string().is_err());
    }
}
