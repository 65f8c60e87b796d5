//! The one simulation loop. A [`Runner`] owns the vehicle, its pilot, the fault schedule, the
//! battery and the flight log, and steps them in one fixed order per physics tick:
//! due faults strike -> the pilot's failsafes and reference -> plant + controller -> battery ->
//! log row at the log rate. `tiltsim run`/`swarm` (with the autopilot), `scenario` and `bench`
//! (scripted trajectories) all step through it.

use std::io::{self, Write};

use super::fault::ScheduledFault;
use crate::autopilot::{Autopilot, Event, Refusal, VehicleCommand};
use crate::config::link::BatteryConfig;
use crate::log::FlightLogWriter;
use crate::msg::Fault;
use crate::physics::battery::Battery;
use crate::time::SimTime;
use crate::vehicle::SimVehicle;

/// Who decides the reference before each physics step.
pub trait Pilot {
    /// Failsafes and mode logic; hands the vehicle its reference. `battery_remaining` in [0, 1],
    /// `None` when the run has no battery model.
    fn before_step(&mut self, vehicle: &mut SimVehicle, battery_remaining: Option<f64>);
    /// An actuator fault has just struck the vehicle.
    fn on_fault(&mut self, fault: Fault, vehicle: &mut SimVehicle);
}

/// No pilot: the vehicle flies the trajectory it was given, and faults are only injected.
#[derive(Clone, Copy, Debug, Default)]
pub struct Scripted;

impl Pilot for Scripted {
    fn before_step(&mut self, _: &mut SimVehicle, _: Option<f64>) {}
    fn on_fault(&mut self, _: Fault, _: &mut SimVehicle) {}
}

impl Pilot for Autopilot {
    fn before_step(&mut self, vehicle: &mut SimVehicle, battery_remaining: Option<f64>) {
        self.check_failsafes(vehicle, battery_remaining);
        self.update(vehicle);
    }
    fn on_fault(&mut self, fault: Fault, vehicle: &mut SimVehicle) {
        Autopilot::on_fault(self, fault, vehicle);
    }
}

/// The log is flushed once per this much sim time, so a crash loses at most that much.
const FLUSH_EVERY_NS: u64 = 1_000_000_000;

/// One vehicle and everything stepped with it.
pub struct Runner<P: Pilot = Scripted, W: Write = io::Sink> {
    vehicle: SimVehicle,
    pilot: P,
    /// Faults still to strike, latest first.
    faults: Vec<ScheduledFault>,
    battery: Option<Battery>,
    battery_updated_at: SimTime,
    log: Option<FlightLogWriter<W>>,
    /// Flight log row interval, ns of sim time.
    log_period_ns: u64,
}

impl Runner {
    /// `vehicle` flying its own trajectory, no faults, no battery, no log.
    pub fn new(vehicle: SimVehicle) -> Runner {
        let log_period_ns = 1_000_000_000 / vehicle.config().sim.log_rate_hz.max(1);
        Runner {
            vehicle,
            pilot: Scripted,
            faults: Vec::new(),
            battery: None,
            battery_updated_at: SimTime::ZERO,
            log: None,
            log_period_ns,
        }
    }
}

impl<P: Pilot, W: Write> Runner<P, W> {
    /// The same runner with `pilot` deciding the reference.
    pub fn with_pilot<Q: Pilot>(self, pilot: Q) -> Runner<Q, W> {
        Runner {
            vehicle: self.vehicle,
            pilot,
            faults: self.faults,
            battery: self.battery,
            battery_updated_at: self.battery_updated_at,
            log: self.log,
            log_period_ns: self.log_period_ns,
        }
    }

    /// The same runner writing a row to `log` at the log rate (none when `None`).
    pub fn with_log<V: Write>(self, log: Option<FlightLogWriter<V>>) -> Runner<P, V> {
        Runner {
            vehicle: self.vehicle,
            pilot: self.pilot,
            faults: self.faults,
            battery: self.battery,
            battery_updated_at: self.battery_updated_at,
            log,
            log_period_ns: self.log_period_ns,
        }
    }

    /// Draws the rotor energy from a battery pack (what BATTERY_STATUS reports and the battery
    /// failsafe watches).
    pub fn with_battery(mut self, config: &BatteryConfig) -> Self {
        self.battery = Some(Battery::new(config));
        self
    }

    /// Actuator faults to strike at their sim times.
    pub fn schedule_faults(&mut self, faults: &[ScheduledFault]) {
        self.faults.extend_from_slice(faults);
        self.faults.sort_by_key(|f| std::cmp::Reverse(f.at));
    }

    pub fn vehicle(&self) -> &SimVehicle {
        &self.vehicle
    }
    pub fn pilot(&self) -> &P {
        &self.pilot
    }
    pub fn battery(&self) -> Option<&Battery> {
        self.battery.as_ref()
    }
    pub fn time(&self) -> SimTime {
        self.vehicle.time()
    }
    pub fn is_logging(&self) -> bool {
        self.log.is_some()
    }

    /// True when sim time is on the log grid (a row was or will be written for it).
    pub fn is_log_tick(&self) -> bool {
        self.vehicle.time().0.is_multiple_of(self.log_period_ns)
    }

    /// Breaks an actuator now and tells the pilot.
    pub fn strike(&mut self, fault: Fault) {
        self.vehicle.inject_fault(fault);
        self.pilot.on_fault(fault, &mut self.vehicle);
    }

    /// One physics tick. An error is the flight log's; the log is then dropped and the next
    /// ticks run without it.
    pub fn step(&mut self) -> io::Result<()> {
        while let Some(f) = self.faults.pop_if(|f| f.at <= self.vehicle.time()) {
            self.strike(f.fault);
        }
        let remaining = self.battery.as_ref().map(Battery::remaining);
        self.pilot.before_step(&mut self.vehicle, remaining);
        self.vehicle.step();
        if let Some(b) = &mut self.battery {
            let now = self.vehicle.time();
            let dt = now.saturating_sub(self.battery_updated_at).as_secs_f64();
            self.battery_updated_at = now;
            b.update(self.vehicle.energy_j(), self.vehicle.power_w(), dt);
        }
        if self.log.is_some() && self.is_log_tick() {
            self.record()?;
        }
        Ok(())
    }

    /// Writes a flight-log row for the present state (the log rate does it in [`Runner::step`];
    /// this is for a row at t = 0).
    pub fn record(&mut self) -> io::Result<()> {
        let Some(log) = &mut self.log else {
            return Ok(());
        };
        let (omega_cmd, alpha_cmd) = self.vehicle.commanded_actuators();
        let ns = self.vehicle.time().0;
        let written = log
            .write_row(&self.vehicle.telemetry(), &omega_cmd, &alpha_cmd)
            .and_then(|()| match ns.is_multiple_of(FLUSH_EVERY_NS) && ns > 0 {
                true => log.flush(),
                false => Ok(()),
            });
        if written.is_err() {
            self.log = None;
        }
        written
    }

    /// Steps until sim time reaches `t`.
    pub fn run_until(&mut self, t: SimTime) -> io::Result<()> {
        while self.vehicle.time() < t {
            self.step()?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.log.as_mut().map_or(Ok(()), FlightLogWriter::flush)
    }
}

impl<W: Write> Runner<Autopilot, W> {
    pub fn autopilot(&self) -> &Autopilot {
        &self.pilot
    }

    /// Carries out a command: the battery takes its part of new settings, faults strike through
    /// [`Runner::strike`], everything else is the autopilot's.
    pub fn handle(&mut self, command: VehicleCommand) -> Result<(), Refusal> {
        match command {
            VehicleCommand::InjectFaults(faults) => {
                for f in faults {
                    self.strike(f);
                }
                Ok(())
            }
            VehicleCommand::Configure(settings) => {
                if let Some(b) = &mut self.battery {
                    b.reconfigure(&settings.battery);
                }
                self.pilot
                    .handle(VehicleCommand::Configure(settings), &mut self.vehicle)
            }
            c => self.pilot.handle(c, &mut self.vehicle),
        }
    }

    /// What the autopilot reported since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        self.pilot.take_events()
    }

    /// Pre-arm checks of the autopilot on this vehicle; `None` when it may arm.
    pub fn prearm_failure(&self) -> Option<&'static str> {
        self.pilot.prearm_failure(&self.vehicle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::autopilot::{AutopilotParams, FlightMode};
    use crate::config::default_config;
    use crate::control::{Pose, Trajectory};
    use crate::model::Vec3;

    #[test]
    fn a_scheduled_fault_strikes_at_its_time_and_the_pilot_hears_of_it() {
        let c = default_config().unwrap();
        let hold = Pose::level(Vec3::new(0.0, 0.0, 5.0), 0.0);
        let v = SimVehicle::hovering(&c, hold).unwrap();
        let ap = Autopilot::new(&c, AutopilotParams::default(), v.pose());
        let mut r = Runner::new(v).with_pilot(ap);
        r.schedule_faults(&[
            "rotor4@t=0.2s".parse().unwrap(),
            "rotor3@t=0.1s".parse().unwrap(),
        ]);
        r.run_until(SimTime::from_secs_f64(0.15)).unwrap();
        assert_eq!(r.vehicle().plant().health.rotor_failed[2..4], [true, false]);
        r.run_until(SimTime::from_secs_f64(0.25)).unwrap();
        assert_eq!(
            r.autopilot().mode(),
            FlightMode::Land,
            "two adjacent rotors lost"
        );
        let texts: Vec<Event> = r.take_events();
        assert!(texts.contains(&Event::Critical("Fault: rotor 3 failed".into())));
        assert!(texts.contains(&Event::Critical(
            "Cannot hover (thrust 83% of weight): landing".into()
        )));
    }

    #[test]
    fn a_scripted_run_logs_at_the_log_rate() {
        let c = default_config().unwrap();
        let start = Pose::level(Vec3::new(0.0, 0.0, 2.0), 0.0);
        let mut v = SimVehicle::hovering(&c, start).unwrap();
        v.set_trajectory(Trajectory::hold(start)).unwrap();
        let log = FlightLogWriter::new(Vec::new(), &[]).unwrap();
        let mut r = Runner::new(v).with_log(Some(log));
        r.record().unwrap();
        r.run_until(SimTime::from_secs_f64(0.1)).unwrap();
        assert!(r.battery().is_none());
        let Some(log) = r.log.take() else {
            panic!("the log is kept")
        };
        let text = String::from_utf8(log.into_inner()).unwrap();
        let rows = text.lines().filter(|l| !l.starts_with('#')).count();
        // header + t = 0 + 10 rows at 100 Hz
        assert_eq!(rows, 12, "{text}");
    }
}
