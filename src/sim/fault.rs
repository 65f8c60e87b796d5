//! Actuator faults injected at run time: a rotor that stops, a tilt servo that sticks.
//! Written on the command line as `rotor3@t=20s`, `tilt2@t=5s` (stuck where it is) or
//! `tilt2=10deg@t=5s` (stuck at 10 degrees); rotors are numbered from 1 as in the thesis.

use std::str::FromStr;

use crate::model::N;
use crate::time::SimTime;

pub use crate::msg::Fault;

/// A fault and the sim time at which it strikes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduledFault {
    pub at: SimTime,
    pub fault: Fault,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "bad fault \"{text}\": {reason} (expected e.g. rotor3@t=20s, tilt2@t=5s or tilt2=10deg@t=5s)"
)]
pub struct FaultParseError {
    pub text: String,
    pub reason: String,
}

fn parse_rotor(s: &str, text: &str) -> Result<usize, FaultParseError> {
    let err = |reason: String| FaultParseError {
        text: text.to_string(),
        reason,
    };
    let k: usize = s
        .parse()
        .map_err(|_| err(format!("\"{s}\" is not a rotor number")))?;
    if k == 0 || k > N {
        return Err(err(format!("rotor {k} does not exist (1..={N})")));
    }
    Ok(k - 1)
}

impl FromStr for ScheduledFault {
    type Err = FaultParseError;

    fn from_str(text: &str) -> Result<ScheduledFault, FaultParseError> {
        let err = |reason: &str| FaultParseError {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (what, when) = text
            .split_once('@')
            .ok_or_else(|| err("missing '@t=...'"))?;
        let seconds = when
            .strip_prefix("t=")
            .map(|t| t.strip_suffix('s').unwrap_or(t))
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|t| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| err("the time must look like t=20s and be >= 0"))?;
        let fault = if let Some(k) = what.strip_prefix("rotor") {
            Fault::RotorFailure {
                rotor: parse_rotor(k, text)?,
            }
        } else if let Some(rest) = what.strip_prefix("tilt") {
            let (k, angle) = match rest.split_once('=') {
                Some((k, a)) => {
                    let deg = a
                        .strip_suffix("deg")
                        .and_then(|d| d.parse::<f64>().ok())
                        .filter(|d| d.is_finite())
                        .ok_or_else(|| err("the angle must look like 10deg"))?;
                    (k, Some(deg.to_radians()))
                }
                None => (rest, None),
            };
            Fault::TiltStuck {
                rotor: parse_rotor(k, text)?,
                angle_rad: angle,
            }
        } else {
            return Err(err("the fault must start with rotor or tilt"));
        };
        Ok(ScheduledFault {
            at: SimTime::from_secs_f64(seconds),
            fault,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_forms() {
        let f: ScheduledFault = "rotor3@t=20s".parse().unwrap();
        assert_eq!(
            f,
            ScheduledFault {
                at: SimTime::from_secs_f64(20.0),
                fault: Fault::RotorFailure { rotor: 2 }
            }
        );
        let f: ScheduledFault = "tilt2=10deg@t=5.5".parse().unwrap();
        assert_eq!(f.at, SimTime::from_millis(5500));
        assert!(
            matches!(f.fault, Fault::TiltStuck { rotor: 1, angle_rad: Some(a) } if (a - 10f64.to_radians()).abs() < 1e-15)
        );
        let f: ScheduledFault = "tilt6@t=1s".parse().unwrap();
        assert_eq!(
            f.fault,
            Fault::TiltStuck {
                rotor: 5,
                angle_rad: None
            }
        );
    }

    #[test]
    fn refuses_nonsense_with_a_reason() {
        for (bad, why) in [
            ("rotor7@t=1s", "does not exist"),
            ("rotor0@t=1s", "does not exist"),
            ("rotor3", "missing '@t=...'"),
            ("rotor3@t=-1s", ">= 0"),
            ("rotor3@t=nans", ">= 0"),
            ("motor3@t=1s", "start with rotor or tilt"),
            ("tilt2=tens@t=1s", "10deg"),
        ] {
            let e = bad.parse::<ScheduledFault>().unwrap_err();
            assert!(e.to_string().contains(why), "{bad}: {e}");
        }
    }
}
