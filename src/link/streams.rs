//! Per-link telemetry streams: which messages, how often (in sim time), and
//! SET/GET_MESSAGE_INTERVAL (spec sec. 3, 9).

use crate::config::link::STREAM_KEYS;
use crate::time::SimTime;

/// A periodically sent telemetry stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stream {
    Heartbeat,
    SysStatus,
    SystemTime,
    BatteryStatus,
    GpsRawInt,
    GlobalPositionInt,
    LocalPositionNed,
    Attitude,
    AttitudeQuaternion,
    ExtendedSysState,
    HomePosition,
    VfrHud,
    Altitude,
    MissionCurrent,
    PositionTargetLocalNed,
    AttitudeTarget,
    DistanceSensor,
    ActuatorOutputStatus,
    EscStatus,
    /// NAMED_VALUE_FLOAT energy_j, power_w, lambda_max.
    NamedValues,
    /// DEBUG_FLOAT_ARRAY "proximity": lambda_1..6, d_1..6, tilt_1..6.
    Proximity,
}

impl Stream {
    pub const ALL: [Stream; 21] = [
        Stream::Heartbeat,
        Stream::SysStatus,
        Stream::SystemTime,
        Stream::BatteryStatus,
        Stream::GpsRawInt,
        Stream::GlobalPositionInt,
        Stream::LocalPositionNed,
        Stream::Attitude,
        Stream::AttitudeQuaternion,
        Stream::ExtendedSysState,
        Stream::HomePosition,
        Stream::VfrHud,
        Stream::Altitude,
        Stream::MissionCurrent,
        Stream::PositionTargetLocalNed,
        Stream::AttitudeTarget,
        Stream::DistanceSensor,
        Stream::ActuatorOutputStatus,
        Stream::EscStatus,
        Stream::NamedValues,
        Stream::Proximity,
    ];

    /// The MAVLink message id (what SET_MESSAGE_INTERVAL names).
    pub fn message_id(self) -> u32 {
        match self {
            Stream::Heartbeat => 0,
            Stream::SysStatus => 1,
            Stream::SystemTime => 2,
            Stream::BatteryStatus => 147,
            Stream::GpsRawInt => 24,
            Stream::GlobalPositionInt => 33,
            Stream::LocalPositionNed => 32,
            Stream::Attitude => 30,
            Stream::AttitudeQuaternion => 31,
            Stream::ExtendedSysState => 245,
            Stream::HomePosition => 242,
            Stream::VfrHud => 74,
            Stream::Altitude => 141,
            Stream::MissionCurrent => 42,
            Stream::PositionTargetLocalNed => 85,
            Stream::AttitudeTarget => 83,
            Stream::DistanceSensor => 132,
            Stream::ActuatorOutputStatus => 375,
            Stream::EscStatus => 291,
            Stream::NamedValues => 251,
            Stream::Proximity => 350,
        }
    }

    /// The key in `[link.<name>.rates_hz]` (the config lists them in the order of [`Stream::ALL`]).
    pub fn key(self) -> &'static str {
        STREAM_KEYS[StreamTable::index(self)]
    }

    pub fn from_message_id(id: u32) -> Option<Stream> {
        Stream::ALL.into_iter().find(|s| s.message_id() == id)
    }
}

/// Interval of a stream, ns of sim time; `None` = off.
type Interval = Option<u64>;

fn interval_from_hz(hz: f64) -> Interval {
    (hz.is_finite() && hz > 0.0).then(|| (1e9 / hz).round().max(1.0) as u64)
}

/// The streams of one link.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamTable {
    defaults: Vec<Interval>,
    intervals: Vec<Interval>,
    next_due: Vec<SimTime>,
}

/// Why SET_MESSAGE_INTERVAL was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntervalError {
    /// Not a message this vehicle streams.
    UnknownMessage,
    /// Negative other than -1, or faster than 1 kHz.
    BadInterval,
}

impl StreamTable {
    /// `rates_hz` in the order of [`Stream::ALL`]; 0 = off.
    pub fn new(rates_hz: &[f64]) -> StreamTable {
        let defaults: Vec<Interval> = Stream::ALL
            .iter()
            .enumerate()
            .map(|(i, _)| interval_from_hz(rates_hz.get(i).copied().unwrap_or(0.0)))
            .collect();
        StreamTable {
            intervals: defaults.clone(),
            next_due: vec![SimTime::ZERO; defaults.len()],
            defaults,
        }
    }

    fn index(s: Stream) -> usize {
        Stream::ALL.iter().position(|x| *x == s).unwrap_or(0)
    }

    /// The streams due at `now`; each is rescheduled one interval later.
    pub fn due(&mut self, now: SimTime) -> Vec<Stream> {
        let mut out = Vec::new();
        for (i, s) in Stream::ALL.iter().enumerate() {
            let Some(iv) = self.intervals[i] else {
                continue;
            };
            if now >= self.next_due[i] {
                out.push(*s);
                // Catch up without bursts when the sim ran ahead.
                let next = self.next_due[i].0 + iv;
                self.next_due[i] = SimTime(if next <= now.0 { now.0 + iv } else { next });
            }
        }
        out
    }

    /// SET_MESSAGE_INTERVAL: 0 = default, -1 = off, > 0 = period in µs.
    pub fn set_interval_us(
        &mut self,
        message_id: u32,
        interval_us: f64,
        now: SimTime,
    ) -> Result<(), IntervalError> {
        let s = Stream::from_message_id(message_id).ok_or(IntervalError::UnknownMessage)?;
        let i = Self::index(s);
        self.intervals[i] = if interval_us == 0.0 {
            self.defaults[i]
        } else if interval_us == -1.0 {
            None
        } else if interval_us >= 1000.0 {
            Some((interval_us * 1000.0) as u64)
        } else {
            return Err(IntervalError::BadInterval);
        };
        self.next_due[i] = now;
        Ok(())
    }

    /// GET_MESSAGE_INTERVAL: µs, -1 when off, 0 when not a stream.
    pub fn interval_us(&self, message_id: u32) -> i32 {
        match Stream::from_message_id(message_id) {
            Some(s) => self.intervals[Self::index(s)]
                .map_or(-1, |ns| (ns / 1000).min(i32::MAX as u64) as i32),
            None => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stream_has_its_config_key() {
        assert_eq!(Stream::ALL.len(), STREAM_KEYS.len());
        assert_eq!(Stream::GlobalPositionInt.key(), "global_position_int");
        assert_eq!(Stream::Proximity.key(), "debug_float_array");
    }

    #[test]
    fn rates_are_kept_in_sim_time_and_changeable() {
        let mut rates = vec![0.0; Stream::ALL.len()];
        rates[0] = 1.0; // heartbeat
        rates[5] = 10.0; // global position
        let mut t = StreamTable::new(&rates);
        let mut count = [0usize; 2];
        for ms in 0..2000 {
            for s in t.due(SimTime::from_millis(ms)) {
                match s {
                    Stream::Heartbeat => count[0] += 1,
                    Stream::GlobalPositionInt => count[1] += 1,
                    other => panic!("{other:?} is off"),
                }
            }
        }
        assert_eq!(count, [2, 20]);
        t.set_interval_us(33, 20_000.0, SimTime::from_millis(2000))
            .unwrap();
        assert_eq!(t.interval_us(33), 20_000);
        let n = (2000..3000)
            .filter(|ms| {
                t.due(SimTime::from_millis(*ms))
                    .contains(&Stream::GlobalPositionInt)
            })
            .count();
        assert_eq!(n, 50);
        t.set_interval_us(33, -1.0, SimTime::ZERO).unwrap();
        assert_eq!(t.interval_us(33), -1);
        t.set_interval_us(33, 0.0, SimTime::ZERO).unwrap();
        assert_eq!(t.interval_us(33), 100_000);
        assert_eq!(
            t.set_interval_us(264, 1e6, SimTime::ZERO),
            Err(IntervalError::UnknownMessage)
        );
        assert_eq!(
            t.set_interval_us(33, 10.0, SimTime::ZERO),
            Err(IntervalError::BadInterval)
        );
    }
}
