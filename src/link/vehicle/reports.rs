//! What the link reports on its own, from the telemetry and its counters: entering and leaving a
//! surface's influence, a numerical fault, and the input it dropped.

use std::io::Write;

use super::{MavVehicle, Piloted};
use crate::msg::{Phase, Telemetry};
use crate::time::SimTime;

/// Input that was dropped or refused, reported in a STATUSTEXT and the log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadInput {
    /// Datagrams with bytes that were not a valid frame (noise, CRC, truncation, unknown ids).
    pub malformed: u32,
    /// CRC-valid frames the dialect could not decode.
    pub undecodable: u32,
    /// Messages and commands addressed to another system.
    pub other_system: u32,
    /// Offboard setpoints refused (NaN, frame, range).
    pub bad_setpoints: u32,
    /// Commands with invalid parameters.
    pub bad_commands: u32,
    /// Mission uploads refused or timed out.
    pub bad_missions: u32,
    /// Unsigned frames refused while signing is on (not on the allow-unsigned list).
    pub unsigned: u32,
    /// Frames with a wrong signature, or a replayed or too old timestamp.
    pub bad_signature: u32,
}

/// Enter/leave hysteresis of the proximity STATUSTEXT, on lambda_max.
const PROXIMITY_ENTER: f64 = 1.02;
const PROXIMITY_LEAVE: f64 = 1.01;
/// Bad-input reports at most this often, s of sim time.
const BAD_INPUT_REPORT_S: f64 = 2.0;

#[derive(Clone, Debug, Default)]
pub(super) struct Reports {
    pub bad: BadInput,
    bad_reported: BadInput,
    bad_reported_at: SimTime,
    /// The surface (or "the ground") the rotors are in the influence of.
    in_proximity: Option<String>,
    fault_phase_reported: bool,
}

impl MavVehicle {
    /// This tick's reports, after the events.
    pub(super) fn report<W: Write>(&mut self, tel: &Telemetry, runner: &Piloted<W>) {
        self.watch_proximity(tel, runner);
        self.report_bad_input(tel.time);
        if runner.vehicle().phase() == Phase::Fault && !self.reports.fault_phase_reported {
            self.reports.fault_phase_reported = true;
            self.critical_all("Numerical fault: rotors stopped");
        }
    }

    /// STATUSTEXT when the vehicle enters or leaves a surface's influence (lambda_max with
    /// hysteresis; the surface named is the one under the rotors, or the ground).
    fn watch_proximity<W: Write>(&mut self, tel: &Telemetry, runner: &Piloted<W>) {
        let lambda_max = tel.lambda.iter().copied().fold(1.0, f64::max);
        let threshold = if self.reports.in_proximity.is_some() {
            PROXIMITY_LEAVE
        } else {
            PROXIMITY_ENTER
        };
        let now = (lambda_max > threshold && !tel.landed).then(|| {
            match tel.rotor_surface.iter().flatten().next() {
                Some(i) => runner
                    .vehicle()
                    .world()
                    .surfaces
                    .get(*i)
                    .map_or("a surface".to_string(), |s| s.name.clone()),
                None => "the ground".to_string(),
            }
        });
        if now == self.reports.in_proximity {
            return;
        }
        if let Some(old) = self.reports.in_proximity.take() {
            self.text_all(false, &format!("Proximity: leaving {old}"));
        }
        if let Some(name) = &now {
            self.text_all(
                false,
                &format!("Proximity: entering {name} (lambda {lambda_max:.3})"),
            );
        }
        self.reports.in_proximity = now;
    }

    fn report_bad_input(&mut self, now: SimTime) {
        let r = &self.reports;
        if r.bad == r.bad_reported
            || now.saturating_sub(r.bad_reported_at).as_secs_f64() < BAD_INPUT_REPORT_S
        {
            return;
        }
        let b = r.bad;
        tracing::warn!(?b, "bad input dropped or refused");
        let text = format!(
            "Dropped: {} bad frames, {} unsigned, {} other sys, {} setp, {} cmd, {} mis",
            b.malformed + b.undecodable,
            b.unsigned + b.bad_signature,
            b.other_system,
            b.bad_setpoints,
            b.bad_commands,
            b.bad_missions
        );
        self.text_all(true, &text);
        self.reports.bad_reported = b;
        self.reports.bad_reported_at = now;
    }
}
