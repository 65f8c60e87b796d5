//! One simulated vehicle: plant + controller + trajectory + energy meter, stepped in lockstep.
//! The only place that owns both the plant and the controller; [`crate::sim`] composes it with
//! the autopilot, the fault schedule and the log.

use nalgebra::UnitQuaternion;

use crate::config::Config;
use crate::control::{Controller, Pose, Trajectory};
use crate::model::energy::{EnergyMeter, total_power};
use crate::model::{N, Vec3};
use crate::msg::{ActuatorCommand, Fault, Phase, Reference, Telemetry};
use crate::physics::{Plant, PlantState};
use crate::time::SimTime;
use crate::world::World;

/// Time constant of the open-loop spool-up before the controller takes over, s.
const SPOOL_TIME_S: f64 = 0.15;
/// Rotor idle speed when armed on the ground, as a fraction of the hover speed.
const IDLE_FRACTION: f64 = 0.3;
/// Time on the ground with a reference that does not climb before the controller lets go, s.
const SETTLE_ON_GROUND_S: f64 = 1.0;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(
        "this simulator flies hexarotors: vehicle.rotor_count must be {N}, got {0} (the identify tool accepts any n)"
    )]
    RotorCount(usize),
    #[error("trajectory rejected: {0}")]
    InvalidTrajectory(&'static str),
}

/// A vehicle in its world, advanced one physics tick at a time.
#[derive(Clone, Debug)]
pub struct SimVehicle {
    config: Config,
    plant: Plant,
    controller: Controller,
    trajectory: Trajectory,
    time: SimTime,
    tick: u64,
    dt_ns: u64,
    control_every: u64,
    cmd: ActuatorCommand,
    energy: EnergyMeter,
    phase: Phase,
    ground_since: Option<SimTime>,
    reference: Reference,
    /// A reference set from outside every tick (the MAVLink autopilot); replaces `trajectory`.
    external_reference: Option<Reference>,
}

impl SimVehicle {
    fn build(config: &Config, initial: PlantState, phase: Phase) -> Result<SimVehicle, SimError> {
        if config.vehicle.rotor_count != N {
            return Err(SimError::RotorCount(config.vehicle.rotor_count));
        }
        let world = World::from_config(&config.world);
        let setup = config.controller.setup;
        // The plant is the truth: the vehicle file with the truth-only errors of [plant.unmodelled];
        // the controller gets its own model (the vehicle file or a --model file, plus [model]).
        let truth = &config.plant.unmodelled;
        let plant = Plant::new(
            &truth.true_vehicle(&config.vehicle),
            world.clone(),
            setup.plant_has_proximity(),
            initial,
        )
        .with_unmodelled(truth, config.sim.seed);
        let controller = Controller::new(config.controller_vehicle(), &config.controller, world)
            .with_model_effects(&config.model.effects);
        let pose = Pose {
            p: initial.p_w,
            r: *initial.q_wb.to_rotation_matrix().matrix(),
        };
        let dt_ns = config.sim.dt_ns();
        Ok(SimVehicle {
            control_every: (config.sim.physics_rate_hz / config.sim.control_rate_hz.max(1)).max(1),
            config: config.clone(),
            plant,
            controller,
            trajectory: Trajectory::hold(pose),
            time: SimTime::ZERO,
            tick: 0,
            dt_ns,
            cmd: ActuatorCommand::default(),
            energy: EnergyMeter::new(N),
            phase,
            ground_since: None,
            reference: Reference::hold(pose.p, pose.r),
            external_reference: None,
        })
    }

    /// A vehicle hovering at `pose` with Omega = Omega_rest and alpha = 0, controller engaged
    /// (the initial condition of the thesis flights).
    pub fn hovering(config: &Config, pose: Pose) -> Result<SimVehicle, SimError> {
        let rest = crate::model::Geometry::from_config(&config.vehicle).omega_rest();
        let initial = PlantState {
            p_w: pose.p,
            v_w: Vec3::zeros(),
            q_wb: UnitQuaternion::from_matrix(&pose.r),
            omega_b: Vec3::zeros(),
            omega_sq: [rest; N],
            alpha: [0.0; N],
            landed: false,
        };
        Self::build(config, initial, Phase::Flying)
    }

    /// A vehicle in an arbitrary initial plant state with the controller engaged (for tests and
    /// studies of off-nominal starts, e.g. a rotor near standstill).
    pub fn flying_from(config: &Config, initial: PlantState) -> Result<SimVehicle, SimError> {
        Self::build(config, initial, Phase::Flying)
    }

    /// A disarmed vehicle standing on whatever is below (x, y), heading `yaw` rad.
    pub fn on_ground(config: &Config, x: f64, y: f64, yaw: f64) -> Result<SimVehicle, SimError> {
        let world = World::from_config(&config.world);
        let z = world.support_height(x, y, f64::INFINITY) + config.vehicle.landing_gear_height_m;
        let initial = PlantState {
            p_w: Vec3::new(x, y, z),
            v_w: Vec3::zeros(),
            q_wb: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            omega_b: Vec3::zeros(),
            omega_sq: [0.0; N],
            alpha: [0.0; N],
            landed: true,
        };
        Self::build(config, initial, Phase::Disarmed)
    }

    pub fn config(&self) -> &Config {
        &self.config
    }
    pub fn time(&self) -> SimTime {
        self.time
    }
    pub fn dt_ns(&self) -> u64 {
        self.dt_ns
    }
    pub fn phase(&self) -> Phase {
        self.phase
    }
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }
    pub fn world(&self) -> &World {
        &self.plant.world
    }

    /// Replaces the trajectory (times are sim time in seconds). A trajectory with a non-finite
    /// pose or time, or a negative duration, is refused and the current one kept.
    pub fn set_trajectory(&mut self, trajectory: Trajectory) -> Result<(), SimError> {
        trajectory.validate().map_err(SimError::InvalidTrajectory)?;
        self.trajectory = trajectory;
        self.external_reference = None;
        Ok(())
    }

    /// Tracks `reference` from the next control tick on, until the next call or
    /// [`SimVehicle::set_trajectory`]. For guidance that generates its own C^3 reference.
    pub fn set_reference(&mut self, reference: Reference) {
        self.external_reference = Some(reference);
    }

    /// The rotor speeds (rad/s) and tilts (rad) the last command asks for one control period
    /// ahead: the measured state advanced by the commanded rates.
    pub fn commanded_actuators(&self) -> ([f64; N], [f64; N]) {
        let dt = self.dt_ns as f64 * 1e-9 * self.control_every as f64;
        let s = &self.plant.state;
        (
            std::array::from_fn(|i| {
                (s.omega_sq[i] + self.cmd.omega_sq_rate[i] * dt)
                    .max(0.0)
                    .sqrt()
            }),
            std::array::from_fn(|i| s.alpha[i] + self.cmd.tilt_rate[i] * dt),
        )
    }

    /// Breaks an actuator now. The plant obeys at once; the controller is told at once too, as
    /// the ESC or servo telemetry of a real vehicle would report it.
    pub fn inject_fault(&mut self, fault: Fault) {
        let mut health = self.plant.health;
        match fault {
            Fault::RotorFailure { rotor } => health.rotor_failed[rotor] = true,
            Fault::TiltStuck { rotor, angle_rad } => {
                health.tilt_stuck[rotor] = true;
                if let Some(a) = angle_rad {
                    let l = &self.plant.limits;
                    self.plant.state.alpha[rotor] = a.clamp(l.tilt_min, l.tilt_max);
                }
            }
        }
        tracing::warn!(t = %self.time, %fault, "actuator fault injected");
        self.plant.health = health;
        self.controller.set_actuator_health(health);
    }

    /// The most balanced vertical thrust the working rotors can give, over the weight (out of
    /// ground effect, [`crate::model::failure`]): below 1 no controller can hold a hover.
    pub fn hover_margin(&self) -> f64 {
        let g = &self.plant.geom;
        let working: Vec<bool> = self.plant.health.rotor_failed.iter().map(|f| !f).collect();
        let thrust_max = g.c_f * self.plant.limits.omega_sq_max;
        crate::model::failure::max_balanced_thrust(&g.rotor_pos_b, thrust_max, &working)
            / (g.mass_kg * g.gravity)
    }

    /// Rotor energy since the start (5.13), J.
    pub fn energy_j(&self) -> f64 {
        self.energy.total_j
    }

    /// Total rotor power now (5.12), W.
    pub fn power_w(&self) -> f64 {
        total_power(self.plant.geom.c_tau, &self.plant.state.omega_sq)
    }

    /// The current pose of the vehicle (truth).
    pub fn pose(&self) -> Pose {
        let s = &self.plant.state;
        Pose {
            p: s.p_w,
            r: *s.q_wb.to_rotation_matrix().matrix(),
        }
    }

    /// Arms: the rotors spin at idle; the controller engages when the reference climbs.
    pub fn arm(&mut self) {
        if self.phase == Phase::Disarmed {
            self.phase = if self.plant.state.landed {
                Phase::Idle
            } else {
                Phase::Flying
            };
        }
    }

    /// Disarms: the controller stops and the rotors spin down.
    pub fn disarm(&mut self) {
        if self.phase != Phase::Fault {
            self.phase = Phase::Disarmed;
        }
    }

    pub fn is_armed(&self) -> bool {
        matches!(self.phase, Phase::Idle | Phase::SpoolUp | Phase::Flying)
    }

    /// Rates that drive every rotor towards `omega_sq` and every tilt to zero in `tau` seconds.
    fn open_loop_towards(&self, omega_sq: f64, tau: f64) -> ActuatorCommand {
        let s = &self.plant.state;
        ActuatorCommand {
            omega_sq_rate: s.omega_sq.map(|w| (omega_sq - w) / tau),
            tilt_rate: s.alpha.map(|a| -a / tau),
        }
    }

    fn reference_climbs(&self) -> bool {
        self.reference.p.z > self.plant.state.p_w.z + 0.02
    }

    /// Chooses the actuator command for this control tick.
    fn control(&mut self) {
        let t = self.time.as_secs_f64();
        self.reference = self
            .external_reference
            .unwrap_or_else(|| self.trajectory.sample(t));
        let rest = self.controller.geometry().omega_rest();
        match self.phase {
            Phase::Disarmed | Phase::Fault => self.cmd = self.open_loop_towards(0.0, 0.05),
            Phase::Idle => {
                self.cmd = self.open_loop_towards(rest * IDLE_FRACTION * IDLE_FRACTION, 0.2);
                if self.reference_climbs() {
                    self.phase = Phase::SpoolUp;
                }
            }
            Phase::SpoolUp => {
                self.cmd = self.open_loop_towards(rest, SPOOL_TIME_S);
                if self.plant.state.omega_sq.iter().all(|w| *w >= 0.9 * rest) {
                    self.phase = Phase::Flying;
                }
            }
            Phase::Flying => {
                let est = self.plant.estimate();
                self.cmd = self.controller.step(&est, &self.reference);
                let finite = self
                    .cmd
                    .omega_sq_rate
                    .iter()
                    .chain(&self.cmd.tilt_rate)
                    .all(|x| x.is_finite());
                if !finite {
                    tracing::error!(t = %self.time, "controller output is not finite; stopping the rotors");
                    self.phase = Phase::Fault;
                    self.cmd = self.open_loop_towards(0.0, 0.05);
                    return;
                }
                if est.landed && !self.reference_climbs() {
                    let since = *self.ground_since.get_or_insert(self.time);
                    if self.time.saturating_sub(since).as_secs_f64() >= SETTLE_ON_GROUND_S {
                        self.phase = Phase::Idle;
                        self.ground_since = None;
                    }
                } else {
                    self.ground_since = None;
                }
            }
        }
    }

    /// Advances one physics tick; the controller runs every `physics_rate / control_rate` ticks.
    pub fn step(&mut self) {
        if self.tick.is_multiple_of(self.control_every) {
            self.control();
        }
        let before = self.plant.state;
        let dt = self.dt_ns as f64 * 1e-9;
        self.plant.step(&self.cmd, dt);
        self.tick += 1;
        self.time = self.time + self.dt_ns;
        if self.state_is_finite() {
            let after = &self.plant.state.omega_sq;
            self.energy
                .add_step(self.plant.geom.c_tau, &before.omega_sq, after, dt);
        } else {
            // Never let NaN reach telemetry or logs: keep the last finite state and stop.
            tracing::error!(t = %self.time, "plant state became non-finite; stopping");
            self.plant.reset_state(before);
            self.phase = Phase::Fault;
        }
    }

    fn state_is_finite(&self) -> bool {
        self.plant.state.is_finite()
    }

    /// Steps until sim time reaches `t`.
    pub fn run_until(&mut self, t: SimTime) {
        while self.time < t {
            self.step();
        }
    }

    pub fn telemetry(&self) -> Telemetry {
        let s = &self.plant.state;
        let d = &self.plant.last_derivative;
        let env = &self.plant.env;
        let cutoff = self.plant.law.cutoff_height_m;
        let rotor_surface =
            std::array::from_fn(|i| env.below[i].surface.filter(|_| env.height[i] < cutoff));
        Telemetry {
            time: self.time,
            phase: self.phase,
            p_w: s.p_w,
            v_w: s.v_w,
            a_w: d.v_dot,
            specific_force_b: self.plant.last_imu.specific_force_b,
            gyro_b: self.plant.last_imu.omega_b,
            q_wb: s.q_wb,
            omega_b: s.omega_b,
            rotor_speed_rad_s: s.omega_sq.map(|w| w.max(0.0).sqrt()),
            alpha: s.alpha,
            lambda: env.lambda,
            rotor_height_m: env.height,
            rotor_surface,
            distance_below_m: self.plant.world.distance_below(&s.p_w),
            power_w: self.power_w(),
            energy_j: self.energy_j(),
            energy_per_rotor_j: std::array::from_fn(|i| self.energy.per_rotor_j[i]),
            reference: self.reference,
            controller: self.controller.last,
            landed: s.landed,
        }
    }
}
