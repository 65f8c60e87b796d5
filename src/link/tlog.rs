//! `.tlog`: the recording format of QGroundControl and MAVProxy. Each record is the wall-clock
//! time in µs since the Unix epoch (u64, big-endian) followed by one raw MAVLink frame.

use std::io::{self, Write};

pub struct TlogWriter<W: Write> {
    out: W,
}

impl<W: Write> TlogWriter<W> {
    pub fn new(out: W) -> TlogWriter<W> {
        TlogWriter { out }
    }

    pub fn record(&mut self, unix_us: u64, frame: &[u8]) -> io::Result<()> {
        self.out.write_all(&unix_us.to_be_bytes())?;
        self.out.write_all(frame)
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// Microseconds since the Unix epoch, now.
pub fn unix_now_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_timestamp_then_frame() {
        let mut w = TlogWriter::new(Vec::new());
        w.record(0x0102_0304_0506_0708, &[0xFD, 9]).unwrap();
        assert_eq!(w.out, vec![1, 2, 3, 4, 5, 6, 7, 8, 0xFD, 9]);
    }
}
