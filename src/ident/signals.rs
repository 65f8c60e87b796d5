//! The signals of one flight log that identification needs, at the log's own rate, with the
//! actuator columns turned into squared rotor speeds and every row that cannot be used marked
//! (with its reason, for the report; a row is never dropped silently).

use nalgebra::{Quaternion, UnitQuaternion};

use super::{DeclaredWorld, IdentError};
use crate::config::VehicleConfig;
use crate::log::FlightLog;
use crate::model::energy::total_power;
use crate::model::proximity::ProximityLaw;
use crate::model::{Geometry, Mat3, Vec3};
use crate::world::SurfaceBelow;

/// Where the rotor thrusts come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorSource {
    /// `omega_i`, rad/s: Omega_i = omega_i^2.
    RotorSpeed,
    /// `thrust_i`, N: Omega_i = T_i / c_f.
    Thrust,
    /// `u_i` in [0, 1] with the vehicle's thrust map: Omega_i = T(u_i) / c_f.
    Command,
}

/// Where the specific force comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelerationSource {
    /// `ax`, `ay`, `az`.
    Accelerometer,
    /// d/dt of `vx`, `vy`, `vz` by the local quadratic fit of [`super::smoother`].
    DifferentiatedVelocity,
}

/// Where the declared model's proximity ratio lambda_i and hub heights come from.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ProximitySource {
    /// The log's `lambda_i` (and `d_surface_i`) columns.
    LogColumns,
    /// Computed with the simulator's proximity model (eq. 5.1-5.10) from the logged pose and
    /// tilts over the world of this file.
    WorldFile(String),
    /// No world: lambda = 1, heights above z = 0.
    None,
}

impl ProximitySource {
    /// A sentence for the report.
    pub fn describe(&self) -> String {
        match self {
            ProximitySource::LogColumns => "lambda_i from the log's columns".into(),
            ProximitySource::WorldFile(f) => format!(
                "lambda_i computed with the simulator's proximity model (eq. 5.1-5.10) from the logged pose and tilts over the world of {f}"
            ),
            ProximitySource::None => {
                "no world given and no lambda_i columns: lambda = 1 (no proximity effect declared), heights above z = 0".into()
            }
        }
    }
}

/// Rows that cannot be used, with the reason of the first few.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ExcludedRows {
    pub count: usize,
    /// (file line, reason) of the first rows excluded.
    pub first: Vec<(usize, String)>,
}

/// Speed, thrust share (of the weight) and idle thrust share below which a run of rows at the
/// start or end of a log is taken as standing on the ground.
const GROUND_REST_M_S: f64 = 0.2;
const GROUND_THRUST_SHARE: f64 = 0.9;
const GROUND_IDLE_SHARE: f64 = 0.5;

/// How many excluded rows are listed by line.
const LISTED_EXCLUSIONS: usize = 20;

/// One log's signals. Per-rotor arrays are flat: sample k, rotor i at `k * n + i`.
#[derive(Clone, Debug)]
pub struct Signals {
    pub file: String,
    /// Number of rotors.
    pub n: usize,
    pub lines: Vec<usize>,
    /// Time, s.
    pub t: Vec<f64>,
    pub p_w: Vec<Vec3>,
    pub v_w: Vec<Vec3>,
    /// R_B^W.
    pub r_wb: Vec<Mat3>,
    /// Gyro, rad/s in B.
    pub omega_b: Vec<Vec3>,
    /// Accelerometer, m/s^2 in B, when the log has it.
    pub specific_force_b: Option<Vec<Vec3>>,
    /// Omega_i, (rad/s)^2.
    pub omega_sq: Vec<f64>,
    /// alpha_i, rad (0 for fixed rotors without tilt columns).
    pub alpha: Vec<f64>,
    /// The thesis lambda_i as the log recorded it (1 when absent).
    pub lambda: Vec<f64>,
    /// Hub height above the surface below, m (`d_surface_i`, or the hub's z above z = 0).
    pub height: Vec<f64>,
    /// Hub z in W, m.
    pub hub_z: Vec<f64>,
    /// Energy since start, J (`energy`, or the integral of sum c_tau w^3).
    pub energy_j: Vec<f64>,
    pub voltage: Option<Vec<f64>>,
    pub usable: Vec<bool>,
    pub excluded: ExcludedRows,
    pub actuators: ActuatorSource,
    pub acceleration: AccelerationSource,
    /// The log has tilt columns.
    pub has_tilt: bool,
    /// The log has `d_surface_i` columns.
    pub has_surface_distance: bool,
    /// The log has `lambda_i` columns.
    pub has_lambda: bool,
    /// Where lambda_i and the hub heights come from.
    pub proximity: ProximitySource,
    /// Whether the horizontal position and velocity are known (a ULog without a GPS fix has
    /// them only vertically).
    pub horizontal_motion_known: bool,
    /// When lambda_i comes from the world: the surface below each hub (flat like the rotor
    /// arrays) and the law, so that a term that changes a tilt can recompute lambda_i.
    below: Option<(Vec<SurfaceBelow>, ProximityLaw)>,
}

impl Signals {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Per-rotor slice of sample k.
    pub fn rotors<'a>(&self, v: &'a [f64], k: usize) -> &'a [f64] {
        &v[k * self.n..(k + 1) * self.n]
    }

    /// lambda_i of sample k with rotor i at tilt `alpha`: recomputed over the world when the
    /// declared model's lambda came from one (a tilt error changes the proximity effect too),
    /// else the logged value.
    pub fn lambda_at(&self, geom: &Geometry, k: usize, i: usize, alpha: f64) -> f64 {
        let j = k * self.n + i;
        match &self.below {
            Some((below, law)) => {
                let cos_phi = (self.r_wb[k] * geom.rotor_axis_b(i, alpha)).z;
                below[j].proximity(law, self.hub_z[j], cos_phi).lambda
            }
            None => self.lambda[j],
        }
    }

    /// Median sample interval, s.
    pub fn median_dt(&self) -> f64 {
        let mut dts: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        if dts.is_empty() {
            return f64::NAN;
        }
        let mid = dts.len() / 2;
        *dts.select_nth_unstable_by(mid, f64::total_cmp).1
    }

    /// Reads the signals of `log` for `vehicle` (with geometry `geom`).
    pub fn from_log(
        log: &FlightLog,
        vehicle: &VehicleConfig,
        geom: &Geometry,
        world: Option<&DeclaredWorld>,
    ) -> Result<Signals, IdentError> {
        let n = vehicle.rotor_count;
        let rows = log.len();
        let missing = |column: String, why: &str| IdentError::MissingColumn {
            file: log.file.clone(),
            line: log.header_line,
            column,
            why: why.to_string(),
        };
        for prefix in ["omega", "thrust", "u", "alpha"] {
            if log.column(&format!("{prefix}_{}", n + 1)).is_some() {
                return Err(IdentError::RotorCount {
                    file: log.file.clone(),
                    line: log.header_line,
                    column: format!("{prefix}_{}", n + 1),
                    vehicle_rotors: n,
                });
            }
        }
        // actuators: rotor speeds, else thrusts, else commands
        let complete = |prefix: &str| -> Result<Option<Vec<&[f64]>>, IdentError> {
            if log.column(&format!("{prefix}_1")).is_none() {
                return Ok(None);
            }
            match log.first_missing_rotor_column(prefix, n) {
                Some(c) => Err(missing(
                    c,
                    &format!("the log has {prefix}_1 but not one column per rotor ({n})"),
                )),
                None => Ok(log.rotor_columns(prefix, n)),
            }
        };
        let (actuators, actuator_columns) = if let Some(c) = complete("omega")? {
            (ActuatorSource::RotorSpeed, c)
        } else if let Some(c) = complete("thrust")? {
            (ActuatorSource::Thrust, c)
        } else if let Some(c) = complete("u")? {
            if vehicle.thrust_map.is_none() {
                return Err(IdentError::NoThrustMap {
                    file: log.file.clone(),
                });
            }
            (ActuatorSource::Command, c)
        } else {
            return Err(missing(
                "omega_1".into(),
                "one actuator kind is needed: omega_i, thrust_i or u_i for every rotor",
            ));
        };
        let tilt = complete("alpha")?;
        let lambda_cols = complete("lambda")?;
        let surface_cols = complete("d_surface")?;
        let accel: Option<Vec<&[f64]>> = ["ax", "ay", "az"].iter().map(|c| log.column(c)).collect();

        let col = |name: &'static str| log.required(name);
        let (t, x, y, z) = (col("t"), col("x"), col("y"), col("z"));
        let (vx, vy, vz) = (col("vx"), col("vy"), col("vz"));
        let (qw, qx, qy, qz) = (col("qw"), col("qx"), col("qy"), col("qz"));
        let (wx, wy, wz) = (col("wx"), col("wy"), col("wz"));

        let mut s = Signals {
            file: log.file.clone(),
            n,
            lines: log.lines.clone(),
            t: t.to_vec(),
            p_w: (0..rows).map(|k| Vec3::new(x[k], y[k], z[k])).collect(),
            v_w: (0..rows).map(|k| Vec3::new(vx[k], vy[k], vz[k])).collect(),
            r_wb: (0..rows)
                .map(|k| {
                    let q = Quaternion::new(qw[k], qx[k], qy[k], qz[k]);
                    *UnitQuaternion::from_quaternion(q)
                        .to_rotation_matrix()
                        .matrix()
                })
                .collect(),
            omega_b: (0..rows).map(|k| Vec3::new(wx[k], wy[k], wz[k])).collect(),
            specific_force_b: accel.as_ref().map(|a| {
                (0..rows)
                    .map(|k| Vec3::new(a[0][k], a[1][k], a[2][k]))
                    .collect()
            }),
            omega_sq: vec![0.0; rows * n],
            alpha: vec![0.0; rows * n],
            lambda: vec![1.0; rows * n],
            height: vec![0.0; rows * n],
            hub_z: vec![0.0; rows * n],
            energy_j: vec![0.0; rows],
            voltage: log.column("voltage").map(|v| v.to_vec()),
            usable: vec![true; rows],
            excluded: ExcludedRows::default(),
            actuators,
            acceleration: if accel.is_some() {
                AccelerationSource::Accelerometer
            } else {
                AccelerationSource::DifferentiatedVelocity
            },
            has_tilt: tilt.is_some(),
            has_surface_distance: surface_cols.is_some(),
            has_lambda: lambda_cols.is_some(),
            below: None,
            horizontal_motion_known: !log
                .metadata
                .iter()
                .any(|(k, _)| k == crate::log::HORIZONTAL_MOTION_KEY),
            proximity: match (&lambda_cols, world) {
                (Some(_), _) => ProximitySource::LogColumns,
                (None, Some(w)) => ProximitySource::WorldFile(w.source.clone()),
                (None, None) => ProximitySource::None,
            },
        };
        let law = ProximityLaw::new(&vehicle.proximity, geom.radius_m);
        let recompute = world.filter(|_| !s.has_lambda);
        let mut below = Vec::new();
        let c_f = geom.c_f;
        let thrust_map = vehicle.thrust_map;
        for k in 0..rows {
            let mut reason: Option<String> = None;
            let mut note = |what: &str, i: usize| {
                if reason.is_none() {
                    reason = Some(format!("{what}_{} not measured", i + 1));
                }
            };
            let up = s.r_wb[k].row(2).transpose();
            for i in 0..n {
                let raw = actuator_columns[i][k];
                let omega_sq = match actuators {
                    ActuatorSource::RotorSpeed => raw * raw,
                    ActuatorSource::Thrust => raw.max(0.0) / c_f,
                    ActuatorSource::Command => {
                        thrust_map.map_or(f64::NAN, |m| m.thrust_n(raw).max(0.0)) / c_f
                    }
                };
                if !omega_sq.is_finite() {
                    note(
                        match actuators {
                            ActuatorSource::RotorSpeed => "omega",
                            ActuatorSource::Thrust => "thrust",
                            ActuatorSource::Command => "u",
                        },
                        i,
                    );
                }
                s.omega_sq[k * n + i] = omega_sq;
                if let Some(a) = &tilt {
                    s.alpha[k * n + i] = a[i][k];
                    if !a[i][k].is_finite() {
                        note("alpha", i);
                    }
                }
                if let Some(l) = &lambda_cols {
                    s.lambda[k * n + i] = l[i][k];
                    if !l[i][k].is_finite() {
                        note("lambda", i);
                    }
                }
                let hub_z = s.p_w[k].z + up.dot(&geom.rotor_pos_b[i]);
                s.hub_z[k * n + i] = hub_z;
                let declared = world
                    .filter(|_| !(s.has_lambda && s.has_surface_distance))
                    .map(|w| {
                        let hub_w = s.p_w[k] + s.r_wb[k] * geom.rotor_pos_b[i];
                        let cos_phi = (s.r_wb[k] * geom.rotor_axis_b(i, s.alpha[k * n + i])).z;
                        let b = w.world.surface_below(&hub_w, law.radius_m, &law);
                        if recompute.is_some() {
                            below.push(b);
                        }
                        b.proximity(&law, hub_w.z, cos_phi)
                    });
                if let (None, Some(p)) = (&lambda_cols, declared) {
                    s.lambda[k * n + i] = p.lambda;
                }
                s.height[k * n + i] = match (&surface_cols, declared) {
                    (Some(d), _) => {
                        if !d[i][k].is_finite() {
                            note("d_surface", i);
                        }
                        d[i][k]
                    }
                    (None, Some(p)) => p.height_m,
                    (None, None) => hub_z,
                };
            }
            if let Some(a) = &s.specific_force_b
                && !a[k].iter().all(|v| v.is_finite())
            {
                reason.get_or_insert_with(|| "ax, ay or az not measured".into());
            }
            // rows the source (e.g. the ULog reader) marked unusable, with its reason
            if let Ok(i) = log.excluded.binary_search_by_key(&k, |(row, _)| *row) {
                reason = Some(log.excluded[i].1.clone());
            }
            if let Some(r) = reason {
                s.usable[k] = false;
                s.excluded.count += 1;
                if s.excluded.first.len() < LISTED_EXCLUSIONS {
                    s.excluded.first.push((log.lines[k], r));
                }
            }
        }
        if recompute.is_some() {
            s.below = Some((below, law));
        }
        s.exclude_standing_on_the_ground(geom);
        s.energy_j = match log.column("energy") {
            Some(e) if e.iter().all(|x| x.is_finite()) => e.to_vec(),
            _ => s.integrated_energy(geom.c_tau),
        };
        Ok(s)
    }

    /// Rows where the vehicle stands on the ground before takeoff or after landing: the runs from
    /// the log's first (last) row while the vehicle is at rest with less rotor thrust than
    /// [`GROUND_THRUST_SHARE`] of the weight, when the run begins (ends) with the rotors nearly
    /// idle (below [`GROUND_IDLE_SHARE`]). The ground then carries the rest, a contact force
    /// the model does not have. A land detector that clears early, or a log without one, would
    /// otherwise leave the spool-up in; a hover with a thrust-scale error never starts idle.
    fn exclude_standing_on_the_ground(&mut self, geom: &Geometry) {
        let weight = geom.mass_kg * geom.gravity;
        let thrust = |s: &Signals, k: usize| {
            geom.body_wrench(
                s.rotors(&s.omega_sq, k),
                s.rotors(&s.alpha, k),
                s.rotors(&s.lambda, k),
            )
            .0
            .norm()
        };
        let standing = |s: &Signals, k: usize| {
            s.v_w[k].norm() < GROUND_REST_M_S && thrust(s, k) < GROUND_THRUST_SHARE * weight
        };
        let n = self.len();
        let forward: Vec<usize> = (0..n).collect();
        let backward: Vec<usize> = (0..n).rev().collect();
        for order in [forward, backward] {
            let Some(&first) = order.first() else {
                continue;
            };
            if thrust(self, first) >= GROUND_IDLE_SHARE * weight {
                continue;
            }
            let run: Vec<usize> = order
                .iter()
                .copied()
                .take_while(|k| standing(self, *k))
                .collect();
            for k in run {
                if !self.usable[k] {
                    continue;
                }
                let share = 100.0 * thrust(self, k) / weight;
                self.usable[k] = false;
                self.excluded.count += 1;
                if self.excluded.first.len() < LISTED_EXCLUSIONS {
                    self.excluded.first.push((
                        self.lines[k],
                        format!(
                            "standing on the ground (at rest from the log's {} on, thrust {share:.0} % of the weight): ground contact is not modelled",
                            if k == first || first == 0 { "start" } else { "end" }
                        ),
                    ));
                }
            }
        }
    }

    /// E(t) = integral of sum_i c_tau w_i^3 (eq. 5.12-5.13), trapezoidal, over usable rows.
    fn integrated_energy(&self, c_tau: f64) -> Vec<f64> {
        let mut e = vec![0.0; self.len()];
        let mut last: Option<(f64, f64)> = None;
        for k in 0..self.len() {
            let p = total_power(c_tau, self.rotors(&self.omega_sq, k));
            let acc = match (last, self.usable[k]) {
                (Some((t0, p0)), true) => {
                    e[k.saturating_sub(1)] + 0.5 * (p0 + p) * (self.t[k] - t0)
                }
                (_, _) => e[k.saturating_sub(1)],
            };
            e[k] = acc;
            if self.usable[k] {
                last = Some((self.t[k], p));
            }
        }
        e
    }
}
