//! The identification report: `report.json` (machine-readable), `report.md` (for people) and
//! `identified.toml` (the vehicle model with the effects added, for `tiltsim scenario --model`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::Identification;
use super::candidates::{Signal, Term};
use super::residual::AXES;
use super::select::FittedTerm;
use super::signals::{AccelerationSource, ActuatorSource, ExcludedRows, ProximitySource};
use crate::config::effects::effects_to_toml;
use crate::config::{
    CeilingConfig, EffectsConfig, GroundEffectLaw, VehicleConfig, vehicle_to_toml,
};

/// Nominal battery voltage assumed when converting a thrust loss per joule to volts per joule
/// (the default of `[plant.unmodelled.battery]`), V.
pub const ASSUMED_NOMINAL_VOLTAGE_V: f64 = 14.8;

/// Smallest |correlation| of the remaining residual with a signal worth reporting.
const CORRELATION_REPORTED: f64 = 0.3;

/// Per-axis values, named fx .. tz.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PerAxis {
    pub fx: f64,
    pub fy: f64,
    pub fz: f64,
    pub tx: f64,
    pub ty: f64,
    pub tz: f64,
}

impl PerAxis {
    pub fn from_array(a: [f64; 6]) -> PerAxis {
        PerAxis {
            fx: a[0],
            fy: a[1],
            fz: a[2],
            tx: a[3],
            ty: a[4],
            tz: a[5],
        }
    }

    pub fn to_array(&self) -> [f64; 6] {
        [self.fx, self.fy, self.fz, self.tx, self.ty, self.tz]
    }
}

/// One identified effect.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EffectEntry {
    pub name: String,
    /// 1-based rotor index, or null.
    pub rotor: Option<usize>,
    pub form: Option<String>,
    pub parameters: BTreeMap<String, f64>,
    pub std_errors: BTreeMap<String, f64>,
    pub units: BTreeMap<String, String>,
    /// Share of the nominal model's held-out sum of squares this effect removes, %.
    pub heldout_share_pct: f64,
    /// Alternatives that explain this data as well: they cannot be told apart here.
    pub ambiguous_with: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogEntry {
    pub file: String,
    pub rows: usize,
    pub duration_s: f64,
    pub median_rate_hz: f64,
    pub rotors: usize,
    pub actuators: ActuatorSource,
    pub acceleration: AccelerationSource,
    pub tilt_columns: bool,
    pub surface_distance_columns: bool,
    pub lambda_columns: bool,
    /// Where the declared model's lambda_i and hub heights come from.
    pub proximity: ProximitySource,
    pub proximity_source: String,
    pub excluded_rows: ExcludedRows,
    /// "tiltsim CSV" or "PX4 ULog" (set by the reader, see [`LogEntry::set_source`]).
    pub source_format: String,
    /// How a converted log was put on one time base (None for a CSV log, which has one).
    pub resampling: Option<String>,
    /// What else the conversion decided (actuators, geometry, thrust map).
    pub source_notes: Vec<String>,
}

impl LogEntry {
    /// Records that this log was converted from another format.
    pub fn set_source(&mut self, format: &str, resampling: &str, notes: Vec<String>) {
        self.source_format = format.to_string();
        self.resampling = Some(resampling.to_string());
        self.source_notes = notes;
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unexplained {
    /// Signals the remaining residual still follows, e.g. "fz ~ v_z (body) (r = +0.41)".
    pub correlates_with: Vec<String>,
    /// Generic terms the selection kept (no named effect explains that part).
    pub generic_terms: Vec<String>,
    /// Remaining held-out RMSE over the noise level of each axis (1 = noise only).
    pub remaining_over_noise: PerAxis,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseEntry {
    pub accel_m_s2: Option<[f64; 3]>,
    pub gyro_rad_s: [f64; 3],
    pub residual: PerAxis,
}

/// A re-flight with the identified model (filled in by the caller that can fly).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClosedLoop {
    pub mission: String,
    pub setup: String,
    pub rms_position_error_m_before: f64,
    pub rms_position_error_m_after: f64,
    pub max_attitude_error_deg_before: f64,
    pub max_attitude_error_deg_after: f64,
    pub energy_j_before: f64,
    pub energy_j_after: f64,
}

/// `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub tool: String,
    pub vehicle_rotors: usize,
    pub logs: Vec<LogEntry>,
    /// "no unmodelled effect found", or a one-line summary.
    pub conclusion: String,
    pub effects: Vec<EffectEntry>,
    /// Axes the log cannot inform, left out of the selection and of the RMSE: (axis, reason).
    pub axes_not_informed: Vec<(String, String)>,
    pub rmse_before: PerAxis,
    pub rmse_after: PerAxis,
    pub rmse_reduction_pct: PerAxis,
    pub heldout: String,
    pub unexplained: Unexplained,
    pub noise: NoiseEntry,
    pub selection_steps: Vec<super::select::Step>,
    pub rejected: Vec<(String, String)>,
    pub collinear: Vec<(String, String, f64)>,
    pub smoother: String,
    pub fit_points: usize,
    pub elapsed_s: f64,
    pub closed_loop: Option<ClosedLoop>,
}

fn rmse(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n.max(1) as f64).sqrt()
}

/// Merges component terms (accel_bias x/y/z, com_offset x/y/z) into one entry per effect.
fn effect_entries(id: &Identification) -> Vec<EffectEntry> {
    let total = id.selection.heldout_sse_nominal.max(1e-300);
    let mut out: Vec<EffectEntry> = Vec::new();
    for f in &id.selection.named {
        let rotor = f.term.rotor().map(|i| i + 1);
        let entry = match out.iter_mut().position(|e| {
            e.name == f.term.effect() && e.rotor == rotor && e.form.as_deref() == f.term.form()
        }) {
            Some(i) => &mut out[i],
            None => {
                out.push(EffectEntry {
                    name: f.term.effect().to_string(),
                    rotor,
                    form: f.term.form().map(str::to_string),
                    parameters: BTreeMap::new(),
                    std_errors: BTreeMap::new(),
                    units: BTreeMap::new(),
                    heldout_share_pct: 0.0,
                    ambiguous_with: Vec::new(),
                });
                out.last_mut().expect("just pushed")
            }
        };
        for (p, se) in f.params.iter().zip(&f.param_se) {
            entry.parameters.insert(p.name.clone(), p.value);
            entry.std_errors.insert(p.name.clone(), *se);
            entry.units.insert(p.name.clone(), p.unit.to_string());
        }
        if f.term == Term::VoltageSag {
            let v = f.params[0].value * ASSUMED_NOMINAL_VOLTAGE_V / 2.0;
            let se =
                f.param_se.first().copied().unwrap_or(f64::NAN) * ASSUMED_NOMINAL_VOLTAGE_V / 2.0;
            entry.parameters.insert("sag_v_per_j_at_14.8_v".into(), v);
            entry.std_errors.insert("sag_v_per_j_at_14.8_v".into(), se);
            entry
                .units
                .insert("sag_v_per_j_at_14.8_v".into(), "V/J".into());
        }
        entry.heldout_share_pct += 100.0 * f.heldout_gain / total;
        for a in &f.ambiguous_with {
            if !entry.ambiguous_with.contains(a) {
                entry.ambiguous_with.push(a.clone());
            }
        }
    }
    if let Some((w, se)) = id.selection.wind {
        let mut e = EffectEntry {
            name: "wind".into(),
            rotor: None,
            form: Some("mean wind through the drag terms".into()),
            parameters: BTreeMap::new(),
            std_errors: BTreeMap::new(),
            units: BTreeMap::new(),
            heldout_share_pct: 0.0,
            ambiguous_with: Vec::new(),
        };
        for (name, v, s) in [("north_m_s", w.x, se.x), ("west_m_s", w.y, se.y)] {
            e.parameters.insert(name.into(), v);
            e.std_errors.insert(name.into(), s);
            e.units.insert(name.into(), "m/s".into());
        }
        out.push(e);
    }
    out
}

/// Signals the remaining residual follows, strongest first.
fn correlates(id: &Identification, remaining_over_noise: &[f64; 6]) -> Vec<String> {
    let y = &id.data.y;
    let pred = &id.selection.heldout_prediction;
    let mut found: Vec<(f64, String)> = Vec::new();
    for a in 0..6 {
        if remaining_over_noise[a] < 1.5 {
            continue; // noise only: nothing to explain
        }
        let e: Vec<f64> = y.iter().zip(pred).map(|(y, p)| y[a] - p[a]).collect();
        let mean = e.iter().sum::<f64>() / e.len().max(1) as f64;
        if mean.abs() > 0.3 * rmse(e.iter().copied()) {
            found.push((1.0, format!("{} ~ constant (mean {mean:+.4})", AXES[a])));
        }
        for sig in Signal::ALL {
            let s = id.library.signal(sig);
            if s.len() != e.len() {
                continue;
            }
            let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
            for (x, v) in s.iter().zip(&e) {
                let v = v - mean;
                sxy += x * v;
                sxx += x * x;
                syy += v * v;
            }
            let r = sxy / (sxx * syy).sqrt().max(1e-300);
            if r.abs() >= CORRELATION_REPORTED {
                found.push((
                    r.abs(),
                    format!("{} ~ {} (r = {r:+.2})", AXES[a], sig.name()),
                ));
            }
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found.into_iter().take(10).map(|f| f.1).collect()
}

/// Builds the report of an identification.
pub fn build(id: &Identification) -> Report {
    let data = id.data;
    let y = &data.y;
    let pred = &id.selection.heldout_prediction;
    // axes the log cannot inform are left out (NaN, null in report.json; the reason is listed)
    let informed = |a: usize, x: f64| if data.axes[a].informed { x } else { f64::NAN };
    let before: [f64; 6] = std::array::from_fn(|a| informed(a, rmse(y.iter().map(|v| v[a]))));
    let after: [f64; 6] =
        std::array::from_fn(|a| informed(a, rmse(y.iter().zip(pred).map(|(v, p)| v[a] - p[a]))));
    let reduction: [f64; 6] = std::array::from_fn(|a| {
        if before[a] > 0.0 {
            100.0 * (1.0 - after[a] / before[a])
        } else {
            0.0
        }
    });
    let remaining: [f64; 6] = std::array::from_fn(|a| after[a] / data.noise_scale[a]);
    let effects = effect_entries(id);
    let generic_terms: Vec<String> = id
        .selection
        .generic
        .iter()
        .map(|g| g.term.label())
        .collect();
    let correlates_with = correlates(id, &remaining);
    let conclusion = if effects.is_empty() {
        if correlates_with.is_empty() && generic_terms.is_empty() {
            "no unmodelled effect found".to_string()
        } else {
            "no unmodelled effect found among the named effects; the residual follows other signals (see unexplained)".to_string()
        }
    } else {
        let names: Vec<String> = effects
            .iter()
            .map(|e| match e.rotor {
                Some(r) => format!("{} (rotor {r})", e.name),
                None => e.name.clone(),
            })
            .collect();
        format!("found: {}", names.join(", "))
    };
    let block_s = data.duration_s() / data.blocks.len().max(1) as f64;
    let heldout = format!(
        "contiguous-block cross-validation: {} blocks of about {:.1} s over {} log(s); every block is predicted by the model fitted on the other blocks (the selection is scored the same way; nonlinear parameters are searched on all data, their coefficients cross-validated)",
        data.blocks.len(),
        block_s,
        id.signals.len()
    );
    let logs = id
        .signals
        .iter()
        .map(|s| {
            let dt = s.median_dt();
            LogEntry {
                file: s.file.clone(),
                rows: s.len(),
                duration_s: s.t.last().copied().unwrap_or(0.0)
                    - s.t.first().copied().unwrap_or(0.0),
                median_rate_hz: 1.0 / dt,
                rotors: s.n,
                actuators: s.actuators,
                acceleration: s.acceleration,
                tilt_columns: s.has_tilt,
                surface_distance_columns: s.has_surface_distance,
                lambda_columns: s.has_lambda,
                proximity: s.proximity.clone(),
                proximity_source: s.proximity.describe(),
                excluded_rows: s.excluded.clone(),
                source_format: "tiltsim CSV".into(),
                resampling: None,
                source_notes: Vec::new(),
            }
        })
        .collect();
    Report {
        tool: format!("tiltsim {} identify", env!("CARGO_PKG_VERSION")),
        vehicle_rotors: id.vehicle.rotor_count,
        logs,
        conclusion,
        effects,
        axes_not_informed: data
            .axes
            .iter()
            .zip(super::residual::AXES)
            .filter_map(|(i, name)| i.reason.clone().map(|r| (name.to_string(), r)))
            .collect(),
        rmse_before: PerAxis::from_array(before),
        rmse_after: PerAxis::from_array(after),
        rmse_reduction_pct: PerAxis::from_array(reduction),
        heldout,
        unexplained: Unexplained {
            correlates_with,
            generic_terms,
            remaining_over_noise: PerAxis::from_array(remaining),
        },
        noise: NoiseEntry {
            accel_m_s2: data.noise.accel_m_s2,
            gyro_rad_s: data.noise.gyro_rad_s,
            residual: PerAxis::from_array(data.noise.residual),
        },
        selection_steps: id.selection.steps.clone(),
        rejected: id.selection.rejected.clone(),
        collinear: id.selection.collinear.clone(),
        smoother: format!(
            "local quadratic least-squares derivative over +-{} samples (+-{:.3} s at the median rate) with its integral-consistent smoothing kernel; fit points every {} samples",
            data.half_window,
            data.half_window as f64 * id.signals.first().map_or(0.0, |s| s.median_dt()),
            data.stride
        ),
        fit_points: data.len(),
        elapsed_s: id.elapsed_s,
        closed_loop: None,
    }
}

/// The fitted parameter `name` of `f` (NaN when the term has none of that name, which the
/// config reader then rejects).
fn param(f: &FittedTerm, name: &str) -> f64 {
    f.params
        .iter()
        .find(|p| p.name == name)
        .map_or(f64::NAN, |p| p.value)
}

/// The vehicle model with the identified effects: `[vehicle]` with mass, c_f and CoM offset
/// identified, `[model]` with the other terms.
pub fn identified_model(id: &Identification) -> (VehicleConfig, EffectsConfig) {
    let mut v = id.vehicle.clone();
    let mut e = EffectsConfig::none();
    let n = v.rotor_count;
    for f in &id.selection.named {
        match f.term {
            Term::ThrustCoefficient => v.thrust_coefficient = param(f, "thrust_coefficient"),
            Term::Mass => v.mass_kg = param(f, "mass_kg"),
            Term::ComOffset => {
                for (a, axis) in ["x_m", "y_m", "z_m"].iter().enumerate() {
                    v.com_offset_m[a] += param(f, axis);
                }
            }
            Term::AccelBias => {
                for (a, axis) in ["bias_x_m_s2", "bias_y_m_s2", "bias_z_m_s2"]
                    .iter()
                    .enumerate()
                {
                    e.imu.accel_bias_m_s2[a] = param(f, axis);
                }
            }
            Term::RotorThrustLoss(i) => {
                if e.aero.rotor_thrust_factors.len() != n {
                    e.aero.rotor_thrust_factors = vec![1.0; n];
                }
                e.aero.rotor_thrust_factors[i] = param(f, "thrust_factor");
            }
            Term::RotorDrag => e.aero.rotor_drag_coefficient = param(f, "coefficient"),
            Term::BodyDrag => e.aero.body_drag_coefficient = param(f, "coefficient"),
            Term::Inflow => e.aero.inflow_coefficient = param(f, "coefficient"),
            Term::GroundCheesemanBennett => {
                e.aero.ground_effect = GroundEffectLaw::CheesemanBennett {
                    strength: param(f, "strength"),
                }
            }
            Term::GroundSanchezCuevas => {
                e.aero.ground_effect = GroundEffectLaw::SanchezCuevas {
                    body_lift: param(f, "body_lift"),
                }
            }
            Term::Ceiling => {
                e.aero.ceiling = Some(CeilingConfig {
                    height_m: param(f, "height_m"),
                    strength: param(f, "strength"),
                })
            }
            Term::MotorLag => e.motor_time_constant_s = param(f, "time_constant_s"),
            Term::TiltLag(i) => {
                e.tilt_servo.rotor = Some(i);
                e.tilt_servo.time_constant_s = param(f, "time_constant_s");
            }
            Term::TiltRateLimit(i) => {
                e.tilt_servo.rotor = Some(i);
                e.tilt_servo.rate_limit_rad_s = param(f, "rate_limit_rad_s");
            }
            Term::TiltBacklash(i) => {
                e.tilt_servo.rotor = Some(i);
                e.tilt_servo.backlash_rad = param(f, "width_rad");
            }
            Term::TiltBias(i) => {
                e.tilt_servo.rotor = Some(i);
                e.tilt_servo.bias_rad = param(f, "bias_rad");
            }
            Term::VoltageSag => {
                e.battery.sag_v_per_j = param(f, "relative_sag_per_j") * ASSUMED_NOMINAL_VOLTAGE_V;
                e.battery.nominal_voltage_v = ASSUMED_NOMINAL_VOLTAGE_V;
            }
            Term::ThrustCurve => e.aero.thrust_curve_exponent = param(f, "rotor_speed_exponent"),
            Term::ThrustAxisTilt => {
                e.aero.thrust_axis_lean_rad =
                    [param(f, "lean_toward_x_rad"), param(f, "lean_toward_y_rad")];
            }
            Term::Generic(_) => {}
        }
    }
    if let Some((w, _)) = id.selection.wind {
        e.aero.wind_w_m_s = [w.x, w.y, w.z];
    }
    (v, e)
}

/// `identified.toml`: a model file for `tiltsim scenario --model`.
pub fn identified_toml(id: &Identification, report: &Report) -> String {
    let (v, e) = identified_model(id);
    let mut doc = toml::Table::new();
    doc.insert("vehicle".into(), toml::Value::Table(vehicle_to_toml(&v)));
    let mut model = effects_to_toml(&e);
    let files: Vec<&str> = report.logs.iter().map(|l| l.file.as_str()).collect();
    model.insert(
        "source".into(),
        toml::Value::String(format!(
            "{} from {}: {}",
            report.tool,
            files.join(", "),
            report.conclusion
        )),
    );
    doc.insert("model".into(), toml::Value::Table(model));
    let body = toml::to_string(&doc).unwrap_or_default();
    format!(
        "# The vehicle model identified by {} (see report.md next to this file).\n\
         # Load it for the controller with: tiltsim scenario MISSION --model identified.toml\n\
         # [vehicle] carries identified mass, thrust coefficient and CoM offset; [model] the other terms.\n{body}",
        report.tool
    )
}

fn fmt_axes(p: &PerAxis, digits: usize) -> String {
    p.to_array()
        .iter()
        .map(|x| format!("{x:.digits$}"))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// `report.md`.
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Identification report\n\n{}\n", r.tool);
    let _ = writeln!(s, "**Conclusion: {}.**\n", r.conclusion);
    let _ = writeln!(
        s,
        "## Logs\n\n| file | rows | duration [s] | rate [Hz] | rotors | actuators | acceleration | tilt | d_surface | excluded rows |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for l in &r.logs {
        let excluded = if l.excluded_rows.count == 0 {
            "0".to_string()
        } else {
            let lines: Vec<String> = l
                .excluded_rows
                .first
                .iter()
                .take(5)
                .map(|(line, why)| format!("line {line}: {why}"))
                .collect();
            format!("{} ({})", l.excluded_rows.count, lines.join("; "))
        };
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} | {} | {:?} | {:?} | {} | {} | {} |",
            l.file,
            l.rows,
            l.duration_s,
            l.median_rate_hz,
            l.rotors,
            l.actuators,
            l.acceleration,
            l.tilt_columns,
            l.surface_distance_columns,
            excluded
        );
    }
    let _ = writeln!(
        s,
        "\nDeclared proximity effect (part of the nominal model, not a discovery):\n"
    );
    for l in &r.logs {
        let _ = writeln!(s, "* {}: {}", l.file, l.proximity_source);
    }
    for l in r.logs.iter().filter(|l| l.resampling.is_some()) {
        let _ = writeln!(s, "\n{} ({}):\n", l.file, l.source_format);
        for line in l.resampling.iter().chain(&l.source_notes) {
            let _ = writeln!(s, "- {line}");
        }
    }
    let _ = writeln!(s, "\n## Effects\n");
    if r.effects.is_empty() {
        let _ = writeln!(
            s,
            "No unmodelled effect found: no named effect beat the noise and the best generic term on held-out data.\n"
        );
    } else {
        let _ = writeln!(
            s,
            "| effect | rotor | form | parameters (± standard error) | share of held-out residual removed | cannot be told apart from |\n|---|---|---|---|---|---|"
        );
        for e in &r.effects {
            let params: Vec<String> = e
                .parameters
                .iter()
                .map(|(k, v)| {
                    let se = e.std_errors.get(k).copied().unwrap_or(f64::NAN);
                    let unit = e.units.get(k).map_or("", String::as_str);
                    format!("{k} = {v:.5} ± {se:.5} {unit}")
                })
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.1} % | {} |",
                e.name,
                e.rotor.map_or("-".to_string(), |r| r.to_string()),
                e.form.as_deref().unwrap_or("-"),
                params.join("<br>"),
                e.heldout_share_pct,
                if e.ambiguous_with.is_empty() {
                    "-".to_string()
                } else {
                    e.ambiguous_with.join(", ")
                }
            );
        }
        for e in r.effects.iter().filter(|e| !e.ambiguous_with.is_empty()) {
            let _ = writeln!(
                s,
                "\n**{} cannot be told apart from {} on this data**: each explains the residual as well as the other. \
                 The parameters above assume {}; a flight that excites them differently (for example thrust or attitude changes) would separate them.",
                e.name,
                e.ambiguous_with.join(" or "),
                e.name
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Held-out RMSE of the residual wrench\n\n{}\n",
        r.heldout
    );
    for (axis, why) in &r.axes_not_informed {
        let _ = writeln!(
            s,
            "Axis {axis} is left out of the selection and the RMSE: {why}.\n"
        );
    }
    let _ = writeln!(
        s,
        "| | fx [N] | fy [N] | fz [N] | tx [N m] | ty [N m] | tz [N m] |\n|---|---|---|---|---|---|---|"
    );
    let _ = writeln!(s, "| nominal model | {} |", fmt_axes(&r.rmse_before, 5));
    let _ = writeln!(s, "| with the effects | {} |", fmt_axes(&r.rmse_after, 5));
    let _ = writeln!(
        s,
        "| reduction [%] | {} |",
        fmt_axes(&r.rmse_reduction_pct, 1)
    );
    let _ = writeln!(s, "| noise level | {} |", fmt_axes(&r.noise.residual, 5));
    let _ = writeln!(s, "\n## What remains unexplained\n");
    let _ = writeln!(
        s,
        "Remaining held-out RMSE / noise per axis: {} (1 = noise only).\n",
        fmt_axes(&r.unexplained.remaining_over_noise, 2)
    );
    if r.unexplained.correlates_with.is_empty() && r.unexplained.generic_terms.is_empty() {
        let _ = writeln!(
            s,
            "The remaining residual follows none of the generic signals (|r| < {CORRELATION_REPORTED}) where it is above the noise."
        );
    } else {
        for c in &r.unexplained.correlates_with {
            let _ = writeln!(s, "- correlates with: {c}");
        }
        for g in &r.unexplained.generic_terms {
            let _ = writeln!(
                s,
                "- generic term kept by the selection (no named effect explains it): {g}"
            );
        }
    }
    if !r.collinear.is_empty() {
        let _ = writeln!(s, "\n## Collinear terms\n");
        for (a, b, c) in &r.collinear {
            let _ = writeln!(
                s,
                "- {a} and {b}: |cos| = {c:.3}; their parameters are poorly separated."
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Selection\n\n| step | added | held-out SSE before | after |\n|---|---|---|---|"
    );
    for (k, st) in r.selection_steps.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} |",
            k + 1,
            st.added,
            st.heldout_sse_before,
            st.heldout_sse_after
        );
    }
    if !r.rejected.is_empty() {
        let _ = writeln!(s, "\nRejected although they improved the fit:\n");
        for (l, why) in &r.rejected {
            let _ = writeln!(s, "- {l}: {why}");
        }
    }
    let _ = writeln!(
        s,
        "\n## Noise and method\n\nAccelerometer noise [m/s^2]: {}; gyro noise [rad/s]: {:.5?}.\n\nSmoother: {}. {} fit points; fit took {:.2} s.\n",
        r.noise
            .accel_m_s2
            .map_or("no accelerometer columns".to_string(), |a| format!(
                "{a:.5?}"
            )),
        r.noise.gyro_rad_s,
        r.smoother,
        r.fit_points,
        r.elapsed_s
    );
    if let Some(c) = &r.closed_loop {
        let _ = writeln!(s, "## Closing the loop: {} in {}\n", c.mission, c.setup);
        let _ = writeln!(
            s,
            "| controller model | RMS position error [m] | max attitude error [deg] | energy [J] |\n|---|---|---|---|"
        );
        let _ = writeln!(
            s,
            "| nominal | {:.5} | {:.3} | {:.4} |",
            c.rms_position_error_m_before, c.max_attitude_error_deg_before, c.energy_j_before
        );
        let _ = writeln!(
            s,
            "| identified (`--model identified.toml`) | {:.5} | {:.3} | {:.4} |",
            c.rms_position_error_m_after, c.max_attitude_error_deg_after, c.energy_j_after
        );
    }
    let _ = writeln!(
        s,
        "\nFigures: `residual_time.png` (residual over time, before and after), `effect_*.png` (residual against each effect's explaining signal, before and after)."
    );
    s
}

/// Writes `report.json`, `report.md` and `identified.toml` into `dir`.
pub fn write_files(
    id: &Identification,
    report: &Report,
    dir: &Path,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    write_report(report, dir)?;
    let path = dir.join("identified.toml");
    std::fs::write(&path, identified_toml(id, report))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(())
}

/// Writes `report.json` and `report.md` (again, e.g. after a closed-loop section was added).
pub fn write_report(
    report: &Report,
    dir: &Path,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let json = serde_json::to_string_pretty(report)?;
    for (name, text) in [("report.json", json), ("report.md", markdown(report))] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
