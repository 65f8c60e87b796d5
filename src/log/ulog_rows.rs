//! PX4 ULog topics -> the in-memory [`FlightLog`] that `identify` reads (W/B frames, SI units).
//!
//! * Time base: the samples of `vehicle_attitude` inside the span where every essential topic
//!   (attitude, angular velocity, local position, rotors) has data; t = 0 at the first one.
//! * Every other topic is interpolated linearly onto it (quaternions: normalised linear
//!   interpolation on the short arc). A topic whose two samples around a row are further apart
//!   than 2.5 of its median intervals leaves that row without data: the row is excluded with
//!   the reason, and its cells are NaN (never invented).
//! * Rows are also excluded where PX4 flags the estimate invalid (`xy_valid`, `v_xy_valid`,
//!   `z_valid`, `v_z_valid` of `vehicle_local_position`: both samples around the row must be
//!   valid) and while `vehicle_land_detected.landed` is set (ground contact is not modelled).
//! * Frames: NED/FRD -> W/B by [`crate::frames`] only.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Quaternion, Vector3};

use super::FlightLog;
use super::ulog::{UlogError, read_file};
use super::ulog_series::{GAP_INTERVALS, Series};
use super::ulog_vehicle::{thrust_map_from_hover, vehicle_from_params};
use crate::config::VehicleConfig;
use crate::frames;

/// Topics the reader uses.
const TOPICS: [&str; 11] = [
    "vehicle_local_position",
    "vehicle_attitude",
    "vehicle_angular_velocity",
    "sensor_combined",
    "vehicle_acceleration",
    "esc_status",
    "actuator_motors",
    "actuator_outputs",
    "battery_status",
    "vehicle_land_detected",
    "hover_thrust_estimate",
];

/// What the ULog reader did, for the report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct UlogInfo {
    pub file: String,
    /// "PX4 ULog".
    pub source_format: String,
    /// `sys_name`, `ver_hw` of the log.
    pub system: String,
    /// Topic -> (samples, mean rate Hz) of the topics used.
    pub topics_used: BTreeMap<String, (usize, f64)>,
    /// The time base and resampling, as a sentence.
    pub resampling: String,
    pub rows: usize,
    /// Excluded rows by reason.
    pub excluded_by_reason: BTreeMap<String, usize>,
    /// Where the rotor columns come from, as a sentence.
    pub actuators: String,
    /// Where the specific force comes from.
    pub acceleration: String,
    /// How the rotor geometry was set, as a sentence.
    pub geometry: String,
    /// How the thrust map was set, if it was derived from the log.
    pub thrust_map: Option<String>,
    /// The vehicle the log's parameters give (geometry from CA_ROTOR*, the rest from the file).
    #[serde(skip)]
    pub vehicle: VehicleConfig,
}

/// Reads the ULog at `path` into a [`FlightLog`] for `vehicle`, whose geometry (and thrust map,
/// if the file has none) the log's parameters may set: see [`UlogInfo::vehicle`].
pub fn read_ulog(path: &Path, vehicle: &VehicleConfig) -> Result<(FlightLog, UlogInfo), UlogError> {
    let u = read_file(path, &TOPICS)?;
    let file = u.file.clone();
    let missing = |topic: &str, why: &str| UlogError::Topic {
        file: file.clone(),
        topic: topic.to_string(),
        why: why.to_string(),
    };
    let (mut veh, geometry) = vehicle_from_params(&u, vehicle)?;
    let n = veh.rotor_count;
    let t0_us = u
        .topics
        .get("vehicle_attitude")
        .and_then(|t| t.t_us.first().copied())
        .ok_or_else(|| missing("vehicle_attitude", "is missing: the attitude is required"))?;
    let series = |name: &'static str| Series::new(&u, name, t0_us);
    let att = series("vehicle_attitude")
        .ok_or_else(|| missing("vehicle_attitude", "has fewer than 2 samples"))?;
    let pos = series("vehicle_local_position").ok_or_else(|| {
        missing(
            "vehicle_local_position",
            "is missing or has fewer than 2 samples",
        )
    })?;
    // angular velocity: vehicle_angular_velocity, else the rates of older vehicle_attitude
    let (rate, rate_fields) = match series("vehicle_angular_velocity") {
        Some(s) => (s, ["xyz[0]", "xyz[1]", "xyz[2]"]),
        None => (
            series("vehicle_attitude")
                .filter(|s| s.topic.field("rollspeed").is_some())
                .ok_or_else(|| {
                    missing(
                        "vehicle_angular_velocity",
                        "is missing (and vehicle_attitude has no rollspeed)",
                    )
                })?,
            ["rollspeed", "pitchspeed", "yawspeed"],
        ),
    };
    // rotors: esc rpm, else normalised motor commands, else PWM outputs
    let esc = series("esc_status").filter(|s| {
        s.topic
            .field("esc_count")
            .is_some_and(|c| c.iter().all(|&k| k as usize >= n))
            && s.topic.field(&format!("esc[{}].esc_rpm", n - 1)).is_some()
    });
    let motors = series("actuator_motors")
        .filter(|s| s.topic.field(&format!("control[{}]", n - 1)).is_some());
    let outputs = series("actuator_outputs")
        .filter(|s| s.topic.field(&format!("output[{}]", n - 1)).is_some());
    let (rotor, prefix, rotor_note) = if let Some(s) = esc {
        (
            s,
            "omega",
            "omega_i = |esc_status.esc[i-1].esc_rpm| 2 pi / 60 (ESC i-1 of the log = rotor i)"
                .to_string(),
        )
    } else if let Some(s) = motors {
        (
            s,
            "u",
            "u_i = actuator_motors.control[i-1] (normalised thrust command 0..1)".to_string(),
        )
    } else if let Some(s) = outputs {
        (s, "u", "u_i = (actuator_outputs.output[i-1] - PWM_MAIN_MINi) / (PWM_MAIN_MAXi - PWM_MAIN_MINi)".to_string())
    } else {
        return Err(missing(
            "esc_status / actuator_motors / actuator_outputs",
            &format!("missing: one of them with {n} rotors is needed for the rotor columns"),
        ));
    };
    let accel = series("sensor_combined")
        .map(|s| (s, "accelerometer_m_s2"))
        .or_else(|| series("vehicle_acceleration").map(|s| (s, "xyz")));
    let battery = series("battery_status");
    let land = series("vehicle_land_detected");

    // the time base: attitude samples where every essential topic has begun and not ended
    let essential = [&att, &pos, &rate, &rotor];
    let start = essential
        .iter()
        .map(|s| s.span().0)
        .fold(f64::MIN, f64::max);
    let end = essential
        .iter()
        .map(|s| s.span().1)
        .fold(f64::MAX, f64::min);
    let mut t: Vec<f64> = att
        .t
        .iter()
        .copied()
        .filter(|&x| x >= start && x <= end)
        .collect();
    let before_dedup = t.len();
    t.dedup_by(|b, a| *b <= *a);
    if t.len() < 2 {
        return Err(missing(
            "vehicle_attitude",
            &format!(
                "has fewer than 2 samples in {start:.2}..{end:.2} s, where all essential topics overlap"
            ),
        ));
    }
    let rows = t.len();
    let mut excluded: Vec<(usize, String)> = Vec::new();
    let mut why: Vec<Option<String>> = vec![None; rows];
    let mut note = |k: usize, reason: String| {
        why[k].get_or_insert(reason);
    };
    let interp = |s: &Series, c: &[f64]| -> Vec<f64> { t.iter().map(|&x| s.at(c, x)).collect() };

    // attitude: nlerp on the short arc, then FRD->NED to B->W
    let qc = [
        att.col("q[0]", &file)?,
        att.col("q[1]", &file)?,
        att.col("q[2]", &file)?,
        att.col("q[3]", &file)?,
    ];
    let mut q_out = vec![Vec::new(); 4];
    for (k, &x) in t.iter().enumerate() {
        let q = att.bracket(x).map(|(a, b, w)| {
            let qa = Quaternion::new(qc[0][a], qc[1][a], qc[2][a], qc[3][a]);
            let mut qb = Quaternion::new(qc[0][b], qc[1][b], qc[2][b], qc[3][b]);
            if qa.dot(&qb) < 0.0 {
                qb = -qb;
            }
            let q = qa * (1.0 - w) + qb * w;
            frames::q_wb_from_q_ned_frd(&(q / q.norm()))
        });
        let q = q.filter(|q| q.norm().is_finite()).unwrap_or_else(|| {
            note(k, "vehicle_attitude: no sample within tolerance".into());
            Quaternion::new(f64::NAN, f64::NAN, f64::NAN, f64::NAN)
        });
        for (c, v) in q_out.iter_mut().zip([q.w, q.i, q.j, q.k]) {
            c.push(v);
        }
    }
    // NED / FRD triples -> W / B
    let triple = |s: &Series, f: [&str; 3], to: fn(&Vector3<f64>) -> Vector3<f64>| {
        let c = [
            s.col(f[0], &file)?,
            s.col(f[1], &file)?,
            s.col(f[2], &file)?,
        ]
        .map(|c| interp(s, c));
        let v: Vec<Vector3<f64>> = (0..rows)
            .map(|k| to(&Vector3::new(c[0][k], c[1][k], c[2][k])))
            .collect();
        Ok::<_, UlogError>([0, 1, 2].map(|i| v.iter().map(|x| x[i]).collect::<Vec<f64>>()))
    };
    let mut p = triple(&pos, ["x", "y", "z"], frames::world_from_ned)?;
    let mut v = triple(&pos, ["vx", "vy", "vz"], frames::world_from_ned)?;
    let w = triple(&rate, rate_fields, frames::body_from_frd)?;
    let flags = ["xy_valid", "v_xy_valid", "z_valid", "v_z_valid"];
    let flag_cols: Vec<Option<&[f64]>> = flags.iter().map(|f| pos.topic.field(f)).collect();
    // with an accelerometer the residual needs no horizontal motion: rows without a horizontal
    // estimate are kept with it set to 0, and the log says so (velocity-dependent candidates
    // are then left out by identify)
    let mut horizontal_unknown = vec![false; rows];
    for (k, &x) in t.iter().enumerate() {
        for (f, c) in flags.iter().zip(&flag_cols) {
            // not bracketed: reported below as "no sample within tolerance"
            let ok = c.is_none_or(|c| pos.flag(c, x).unwrap_or(true));
            if !ok && accel.is_some() && (*f == "xy_valid" || *f == "v_xy_valid") {
                let cols = if *f == "xy_valid" {
                    &mut p[..2]
                } else {
                    &mut v[..2]
                };
                cols.iter_mut().for_each(|c| c[k] = 0.0);
                horizontal_unknown[k] = true;
                continue;
            }
            if !ok {
                let (cols, what): (&mut [Vec<f64>], &str) = match *f {
                    "xy_valid" => (
                        &mut p[..2],
                        "horizontal position invalid (xy_valid = 0: no GPS fix?)",
                    ),
                    "v_xy_valid" => (
                        &mut v[..2],
                        "horizontal velocity invalid (v_xy_valid = 0: no GPS fix?)",
                    ),
                    "z_valid" => (&mut p[2..], "vertical position invalid (z_valid = 0)"),
                    _ => (&mut v[2..], "vertical velocity invalid (v_z_valid = 0)"),
                };
                cols.iter_mut().for_each(|c| c[k] = f64::NAN);
                note(k, format!("vehicle_local_position: {what}"));
            }
        }
        if p.iter().chain(&v).any(|c| c[k].is_nan()) {
            note(
                k,
                "vehicle_local_position: no sample within tolerance".into(),
            );
        }
        if w.iter().any(|c| c[k].is_nan()) {
            note(k, format!("{}: no sample within tolerance", rate.name));
        }
        // on the ground the contact force carries the vehicle: not in the model. PX4 raises
        // ground_contact and maybe_landed before landed (and clears them after it on takeoff)
        if let Some(l) = &land
            && let Some(flag) = ["landed", "maybe_landed", "ground_contact"]
                .into_iter()
                .find(|f| {
                    l.topic
                        .field(f)
                        .is_some_and(|c| l.held(c, x).is_some_and(|v| v >= 0.5))
                })
        {
            note(
                k,
                format!(
                    "on the ground (vehicle_land_detected.{flag} = 1): ground contact is not modelled"
                ),
            );
        }
    }
    let mut columns: Vec<(String, Vec<f64>)> = vec![("t".into(), t.clone())];
    for (name, c) in ["x", "y", "z"]
        .iter()
        .zip(p)
        .chain(["vx", "vy", "vz"].iter().zip(v))
    {
        columns.push((name.to_string(), c));
    }
    for (name, c) in ["qw", "qx", "qy", "qz"]
        .iter()
        .zip(q_out)
        .chain(["wx", "wy", "wz"].iter().zip(w))
    {
        columns.push((name.to_string(), c));
    }
    let acceleration = match &accel {
        Some((s, f)) => {
            let names = [0, 1, 2].map(|i| format!("{f}[{i}]"));
            let a = triple(
                s,
                names.each_ref().map(String::as_str),
                frames::body_from_frd,
            )?;
            for (name, c) in ["ax", "ay", "az"].iter().zip(a) {
                columns.push((name.to_string(), c));
            }
            format!("accelerometer {}.{f} (FRD -> B), interpolated", s.name)
        }
        None => "none in the log: identify differentiates the velocity".into(),
    };
    for i in 0..n {
        let raw = match prefix {
            "omega" => interp(&rotor, rotor.col(&format!("esc[{i}].esc_rpm"), &file)?)
                .into_iter()
                .map(|r| r.abs() * std::f64::consts::TAU / 60.0)
                .collect(),
            _ if rotor.name == "actuator_outputs" => {
                let pwm = |k: &str| {
                    u.params
                        .get(&format!("PWM_MAIN_{k}{}", i + 1))
                        .or(u.params.get(&format!("PWM_MAIN_{k}")))
                        .copied()
                };
                let (Some(lo), Some(hi)) = (pwm("MIN"), pwm("MAX")) else {
                    return Err(missing(
                        "actuator_outputs",
                        "is the only rotor source but the log has no PWM_MAIN_MIN/MAX parameters",
                    ));
                };
                interp(&rotor, rotor.col(&format!("output[{i}]"), &file)?)
                    .into_iter()
                    .map(|x| ((x - lo) / (hi - lo)).clamp(0.0, 1.0))
                    .collect()
            }
            _ => interp(&rotor, rotor.col(&format!("control[{i}]"), &file)?),
        };
        let raw: Vec<f64> = raw;
        for (k, x) in raw.iter().enumerate() {
            if !x.is_finite() {
                note(k, format!("{}: no sample within tolerance", rotor.name));
            }
        }
        columns.push((format!("{prefix}_{}", i + 1), raw));
    }
    if let Some(b) = &battery {
        for (f, name) in [("voltage_v", "voltage"), ("current_a", "current")] {
            if let Ok(c) = b.col(f, &file) {
                columns.push((name.into(), interp(b, c)));
            }
        }
    }
    let thrust_map = if prefix == "u" && veh.thrust_map.is_none() {
        let (map, sentence) = thrust_map_from_hover(&u, &veh)?;
        veh.thrust_map = Some(map);
        Some(sentence)
    } else {
        None
    };
    let mut excluded_by_reason = BTreeMap::new();
    for (k, r) in why.into_iter().enumerate() {
        if let Some(r) = r {
            *excluded_by_reason.entry(r.clone()).or_insert(0) += 1;
            excluded.push((k, r));
        }
    }
    let mut used: Vec<&Series> = vec![&att, &pos, &rate, &rotor];
    used.extend(accel.as_ref().map(|(s, _)| s));
    used.extend(battery.as_ref());
    used.extend(land.as_ref());
    let topics_used = used
        .iter()
        .map(|s| {
            let (a, b) = s.span();
            (
                s.name.to_string(),
                (s.t.len(), (s.t.len() - 1) as f64 / (b - a).max(1e-9)),
            )
        })
        .collect();
    let rate_hz = (rows - 1) as f64 / (t[rows - 1] - t[0]);
    let resampling = format!(
        "time base: the {rows} vehicle_attitude samples ({rate_hz:.1} Hz) in {:.2}..{:.2} s after the first attitude sample (boot time {:.2} s), where attitude, angular velocity, local position and {} all have data{}; every other topic linearly interpolated onto it (attitude: normalised quaternion interpolation), a gap longer than {GAP_INTERVALS} of a topic's median intervals leaves a row without data (excluded)",
        t[0],
        t[rows - 1],
        t0_us as f64 * 1e-6,
        rotor.name,
        if before_dedup > rows {
            format!(" ({} repeated timestamps dropped)", before_dedup - rows)
        } else {
            String::new()
        },
    );
    let system = ["sys_name", "ver_hw"]
        .iter()
        .filter_map(|k| u.info.get(*k).cloned())
        .collect::<Vec<_>>()
        .join(" ");
    let mut metadata = vec![
        ("source".to_string(), format!("PX4 ULog {file}")),
        ("resampling".to_string(), resampling.clone()),
    ];
    let unknown = horizontal_unknown.iter().filter(|u| **u).count();
    if unknown > 0 {
        metadata.push((
            crate::log::HORIZONTAL_MOTION_KEY.to_string(),
            format!(
                "unknown in {unknown} of {rows} rows (xy_valid or v_xy_valid = 0: no GPS fix); set to 0 there"
            ),
        ));
    }
    let log = FlightLog::from_columns(&file, metadata, columns, excluded)?;
    let info = UlogInfo {
        file,
        source_format: "PX4 ULog".into(),
        system,
        topics_used,
        resampling,
        rows,
        excluded_by_reason,
        actuators: rotor_note,
        acceleration,
        geometry,
        thrust_map,
        vehicle: veh,
    };
    Ok((log, info))
}
