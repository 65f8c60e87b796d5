//! The vehicle a ULog's parameters describe: rotor geometry from PX4's control allocation
//! parameters (`CA_ROTOR_COUNT`, `CA_ROTOR{i}_PX/PY/PZ`, `_AX/AY/AZ`, `_KM`), and a thrust map
//! from the hover throttle when the vehicle file has none. Mass, inertia, c_f and c_tau are never
//! in a ULog: they stay as the vehicle file gives them.

use nalgebra::Vector3;

use super::ulog::{UlogError, UlogFile};
use crate::config::{ThrustMap, VehicleConfig};
use crate::frames;

/// `vehicle` with the rotor geometry of the log's `CA_ROTOR*` parameters where present, and a
/// sentence saying what was taken from where.
pub fn vehicle_from_params(
    u: &UlogFile,
    vehicle: &VehicleConfig,
) -> Result<(VehicleConfig, String), UlogError> {
    let param = |name: String| u.params.get(&name).copied();
    let Some(count) = param("CA_ROTOR_COUNT".into()) else {
        return Ok((
            vehicle.clone(),
            format!(
                "no CA_ROTOR* parameters in the log (older PX4): the {} rotors' arm angles, arm length and spin directions are the vehicle file's",
                vehicle.rotor_count
            ),
        ));
    };
    let n = count as usize;
    if n == 0 || count.fract() != 0.0 {
        return Err(UlogError::Vehicle {
            file: u.file.clone(),
            why: format!("parameter CA_ROTOR_COUNT = {count} is not a rotor count"),
        });
    }
    let mut pos_b = Vec::with_capacity(n);
    let mut spin = Vec::with_capacity(n);
    let mut tilted = Vec::new();
    let mut placeholder = true;
    for i in 0..n {
        let get = |k: &str, default: Option<f64>| {
            param(format!("CA_ROTOR{i}_{k}"))
                .or(default)
                .ok_or_else(|| UlogError::Vehicle {
                    file: u.file.clone(),
                    why: format!("CA_ROTOR_COUNT = {n} but parameter CA_ROTOR{i}_{k} is missing"),
                })
        };
        let p_frd = Vector3::new(get("PX", None)?, get("PY", None)?, get("PZ", Some(0.0))?);
        let axis_frd = Vector3::new(
            get("AX", Some(0.0))?,
            get("AY", Some(0.0))?,
            get("AZ", Some(-1.0))?,
        );
        let km = get("KM", None)?;
        placeholder &= [p_frd.x, p_frd.y]
            .iter()
            .all(|c| c.abs() == 1.0 || *c == 0.0);
        // PX4's rotor drag moment is -KM T axis (FRD); tiltsim's is k T/c_f c_tau Z_Pi in B.
        let axis_b = frames::body_from_frd(&axis_frd).normalize();
        let moment_b = frames::body_from_frd(&(axis_frd * -km));
        spin.push(if moment_b.dot(&axis_b) >= 0.0 {
            1.0
        } else {
            -1.0
        });
        if (axis_b - Vector3::z()).norm() > 1e-3 {
            tilted.push(i);
        }
        pos_b.push(frames::body_from_frd(&p_frd));
    }
    let centroid = pos_b.iter().sum::<Vector3<f64>>() / n as f64;
    let rel: Vec<Vector3<f64>> = pos_b.iter().map(|p| p - centroid).collect();
    let angles: Vec<f64> = rel
        .iter()
        .map(|p| p.y.atan2(p.x).rem_euclid(std::f64::consts::TAU))
        .collect();
    let lengths: Vec<f64> = rel.iter().map(|p| p.xy().norm()).collect();
    let mut v = vehicle.clone();
    let mut notes = Vec::new();
    if n != vehicle.rotor_count {
        notes.push(format!(
            "the log has {n} rotors, the vehicle file {}: the log's count is used",
            vehicle.rotor_count
        ));
    }
    v.rotor_count = n;
    v.arm_angles_rad = angles.clone();
    v.spin_directions = spin.clone();
    if placeholder {
        notes.push(format!(
            "CA_ROTOR*_PX/PY are PX4's unit placeholders (only the directions mean something): arm length {} m and centre of mass offset from the vehicle file",
            vehicle.arm_length_m
        ));
    } else {
        let mean = lengths.iter().sum::<f64>() / n as f64;
        let spread = lengths.iter().map(|l| (l - mean).abs()).fold(0.0, f64::max);
        if spread > 0.02 * mean {
            notes.push(format!(
                "arm lengths differ by up to {spread:.3} m: their mean is used"
            ));
        }
        v.arm_length_m = mean;
        v.com_offset_m = (-centroid).into();
    }
    if !tilted.is_empty() {
        notes.push(format!(
            "rotors {tilted:?} (0-based) have tilted CA_ROTOR*_A axes, which tiltsim's fixed-rotor model ignores"
        ));
    }
    let deg: Vec<String> = angles
        .iter()
        .map(|a| format!("{:.0}", a.to_degrees()))
        .collect();
    let sentence = format!(
        "from CA_ROTOR_COUNT = {n} and CA_ROTOR0..{}_PX/PY/PZ/KM (FRD -> B): arm angles [{}] deg, spin directions {:?} (KM > 0 = counter-clockwise from above = -1 here), arm length {:.3} m{}{}",
        n - 1,
        deg.join(", "),
        spin,
        v.arm_length_m,
        if notes.is_empty() { "" } else { "; " },
        notes.join("; "),
    );
    Ok((v, sentence))
}

/// A thrust map T(u) = T_max (f u^2 + (1 - f) u) from PX4's thrust model factor f =
/// `THR_MDL_FAC` and the hover throttle u_h (the median of `hover_thrust_estimate.hover_thrust`
/// where valid, else `MPC_THR_HOVER`), scaled so that n T(u_h) = m g with the vehicle file's mass.
pub fn thrust_map_from_hover(
    u: &UlogFile,
    v: &VehicleConfig,
) -> Result<(ThrustMap, String), UlogError> {
    let estimate = u.topics.get("hover_thrust_estimate").and_then(|t| {
        let h = t.field("hover_thrust")?;
        let valid = t.field("valid");
        let mut ok: Vec<f64> = (0..h.len())
            .filter(|&k| valid.is_none_or(|c| c[k] >= 0.5) && h[k].is_finite() && h[k] > 0.0)
            .map(|k| h[k])
            .collect();
        ok.sort_by(f64::total_cmp);
        (!ok.is_empty()).then(|| (ok[ok.len() / 2], ok.len()))
    });
    let (u_h, source) = match (estimate, u.params.get("MPC_THR_HOVER")) {
        (Some((h, k)), _) => (
            h,
            format!("median of {k} valid hover_thrust_estimate samples"),
        ),
        (None, Some(&h)) => (h, "parameter MPC_THR_HOVER".to_string()),
        (None, None) => {
            return Err(UlogError::Vehicle {
                file: u.file.clone(),
                why: "the rotor columns are motor commands u_i, the vehicle file has no [vehicle.thrust_map] and the log has neither hover_thrust_estimate nor MPC_THR_HOVER to derive one".into(),
            });
        }
    };
    let f = u.params.get("THR_MDL_FAC").copied().unwrap_or(0.0);
    let n = v.rotor_count as f64;
    let per_u = f * u_h * u_h + (1.0 - f) * u_h;
    if !(per_u > 0.0 && u_h <= 1.0) {
        return Err(UlogError::Vehicle {
            file: u.file.clone(),
            why: format!("hover throttle {u_h} ({source}) cannot scale a thrust map"),
        });
    }
    let t_max = v.mass_kg * v.gravity_m_s2 / (n * per_u);
    let map = ThrustMap {
        coefficients_n: [0.0, t_max * (1.0 - f), t_max * f],
    };
    let mpc = u
        .params
        .get("MPC_THR_HOVER")
        .map_or(String::new(), |h| format!(", MPC_THR_HOVER = {h:.3}"));
    let sentence = format!(
        "derived, the vehicle file has none: T(u) = T_max (f u^2 + (1 - f) u) with f = THR_MDL_FAC = {f}, hover throttle u_h = {u_h:.3} ({source}{mpc}) and {n} T(u_h) = m g with the vehicle file's m = {} kg: T_max = {t_max:.2} N per rotor, coefficients_n = [0, {:.3}, {:.3}]",
        v.mass_kg, map.coefficients_n[1], map.coefficients_n[2],
    );
    Ok((map, sentence))
}
