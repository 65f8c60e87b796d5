//! Effects beyond the thesis model (eq. 2.3-2.7 with lambda): aerodynamic wrench terms, actuator
//! dynamics, battery and IMU errors. The same schema describes two different things:
//!
//! * `[plant.unmodelled]` (see [`super::plant`]): what the simulated *truth* does and the
//!   controller does not know;
//! * `[model]` (see [`super::model`]): what the controller's nominal model has been told, e.g. by
//!   `tiltsim identify`.
//!
//! Every quantity is SI; frames are W (x North, y West, z Up) and B (x Forward, y Left, z Up).
//! A zero coefficient (or `law = "none"`) switches a term off.

use super::reader::Section;

/// A ground-effect law other than the thesis' lambda (eq. 3.4): a thrust ratio per rotor as a
/// function of the rotor's height h above the surface below it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "law", rename_all = "kebab-case")]
pub enum GroundEffectLaw {
    None,
    /// Cheeseman and Bennett (1955): T/T_inf = 1 / (1 - k (r / 4h)^2); k = 1 is the original.
    CheesemanBennett {
        /// k, 1.
        strength: f64,
    },
    /// Sanchez-Cuevas, Heredia and Ollero (2017), eq. 4, with the neighbour images of every other
    /// rotor and the body-lift (fountain) term.
    SanchezCuevas {
        /// K_b, 1 (about 2 for their quadrotor).
        body_lift: f64,
    },
}

/// A horizontal ceiling above the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CeilingConfig {
    /// Height of the ceiling plane in W, m.
    pub height_m: f64,
    /// k_c in T/T_inf = 1 / (1 - k_c (r / 4 h_c)^2), h_c the rotor's distance to the ceiling; 1.
    pub strength: f64,
}

/// Aerodynamic and thrust terms (body wrench or per-rotor thrust ratio).
#[derive(Clone, Debug, PartialEq)]
pub struct AeroTermsConfig {
    /// Factor on c_f per rotor (a damaged or mismatched propeller); empty means all 1.
    pub rotor_thrust_factors: Vec<f64>,
    /// k_rd, N/(rad/s * m/s): rotor drag f_i = -k_rd w_i (I - a_i a_i^T) v_air,i (per rotor, in B).
    pub rotor_drag_coefficient: f64,
    /// c_bd, N s^2/m^2: parasitic body drag f = -c_bd |v_air| v_air (in B).
    pub body_drag_coefficient: f64,
    /// k_in, N/(rad/s * m/s): axial-inflow thrust loss dT_i = -k_in w_i (a_i . v_air,i).
    pub inflow_coefficient: f64,
    pub ground_effect: GroundEffectLaw,
    /// None when there is no ceiling (strength 0).
    pub ceiling: Option<CeilingConfig>,
    /// Mean wind in W, m/s. It acts only through the drag and inflow terms (air-relative speed).
    pub wind_w_m_s: [f64; 3],
    /// p of the thrust curve T = c_f w_h^2 (w / w_h)^p, w_h the nominal hover speed (2 = the
    /// thesis' quadratic thrust).
    pub thrust_curve_exponent: f64,
    /// Lean of the thrust line against body z, [toward +x, toward +y], rad.
    pub thrust_axis_lean_rad: [f64; 2],
}

impl AeroTermsConfig {
    /// Factor on c_f of rotor i (1 when not given).
    pub fn thrust_factor(&self, i: usize) -> f64 {
        self.rotor_thrust_factors.get(i).copied().unwrap_or(1.0)
    }
}

/// Faults of one tilt servo (the true tilt lags, is rate limited, has backlash or a bias).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltServoConfig {
    /// Index of the arm, 0-based; `None` when no servo is faulty.
    pub rotor: Option<usize>,
    /// First-order lag of the true tilt behind the commanded one, s (0 = none).
    pub time_constant_s: f64,
    /// Rate limit of the true tilt, rad/s (0 = none beyond the vehicle's own).
    pub rate_limit_rad_s: f64,
    /// Total width of the dead band, rad.
    pub backlash_rad: f64,
    /// True minus commanded tilt, rad.
    pub bias_rad: f64,
}

/// Battery voltage sag: commanded rotor speeds are reached only at the nominal voltage; the true
/// squared speed is Omega_cmd (V / V_nom)^2 with V = V_nom - sag E (E = rotor energy, eq. 5.13).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoltageSagConfig {
    /// V per J of energy drawn (0 = no sag).
    pub sag_v_per_j: f64,
    /// V_nom, V.
    pub nominal_voltage_v: f64,
}

/// IMU errors (deterministic: seeded from `sim.seed`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuConfig {
    /// Constant accelerometer bias in B, m/s^2.
    pub accel_bias_m_s2: [f64; 3],
    /// White-noise standard deviation per sample, m/s^2.
    pub accel_noise_m_s2: f64,
    /// White-noise standard deviation per sample, rad/s.
    pub gyro_noise_rad_s: f64,
}

/// The schema shared by `[plant.unmodelled]` and `[model]`.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectsConfig {
    pub aero: AeroTermsConfig,
    /// First-order lag of the true rotor speeds behind the commanded ones, s (0 = none).
    pub motor_time_constant_s: f64,
    pub tilt_servo: TiltServoConfig,
    pub battery: VoltageSagConfig,
    pub imu: ImuConfig,
}

impl EffectsConfig {
    /// Nothing beyond the thesis model.
    pub fn none() -> EffectsConfig {
        EffectsConfig {
            aero: AeroTermsConfig {
                rotor_thrust_factors: Vec::new(),
                rotor_drag_coefficient: 0.0,
                body_drag_coefficient: 0.0,
                inflow_coefficient: 0.0,
                ground_effect: GroundEffectLaw::None,
                ceiling: None,
                wind_w_m_s: [0.0; 3],
                thrust_curve_exponent: 2.0,
                thrust_axis_lean_rad: [0.0; 2],
            },
            motor_time_constant_s: 0.0,
            tilt_servo: TiltServoConfig {
                rotor: None,
                time_constant_s: 0.0,
                rate_limit_rad_s: 0.0,
                backlash_rad: 0.0,
                bias_rad: 0.0,
            },
            battery: VoltageSagConfig {
                sag_v_per_j: 0.0,
                nominal_voltage_v: 14.8,
            },
            imu: ImuConfig {
                accel_bias_m_s2: [0.0; 3],
                accel_noise_m_s2: 0.0,
                gyro_noise_rad_s: 0.0,
            },
        }
    }
}

/// Reads the shared schema from section `s`; `rotor_count` checks the per-rotor lists.
pub(crate) fn read_effects(s: &mut Section, rotor_count: usize) -> EffectsConfig {
    let aero = read_aero(s, rotor_count);
    let motor_time_constant_s = {
        let mut m = s.section("motor");
        let tau = m.non_negative("time_constant_s");
        m.finish();
        tau
    };
    let tilt_servo = {
        let mut t = s.section("tilt_servo");
        let arm = t.u64("rotor") as usize;
        if arm > rotor_count {
            t.problem(
                "rotor",
                format!("must be 0 (none) or an arm 1..{rotor_count}, got {arm}"),
            );
        }
        let c = TiltServoConfig {
            rotor: arm.checked_sub(1),
            time_constant_s: t.non_negative("time_constant_s"),
            rate_limit_rad_s: t.non_negative("rate_limit_rad_s"),
            backlash_rad: t.non_negative("backlash_rad"),
            bias_rad: t.f64("bias_rad"),
        };
        t.finish();
        c
    };
    let battery = {
        let mut b = s.section("battery");
        let c = VoltageSagConfig {
            sag_v_per_j: b.non_negative("sag_v_per_j"),
            nominal_voltage_v: b.positive("nominal_voltage_v"),
        };
        b.finish();
        c
    };
    let imu = {
        let mut i = s.section("imu");
        let c = ImuConfig {
            accel_bias_m_s2: i.vec3("accel_bias_m_s2"),
            accel_noise_m_s2: i.non_negative("accel_noise_m_s2"),
            gyro_noise_rad_s: i.non_negative("gyro_noise_rad_s"),
        };
        i.finish();
        c
    };
    EffectsConfig {
        aero,
        motor_time_constant_s,
        tilt_servo,
        battery,
        imu,
    }
}

fn read_aero(s: &mut Section, rotor_count: usize) -> AeroTermsConfig {
    let rotor_thrust_factors = s.f64_array("rotor_thrust_factors");
    if !rotor_thrust_factors.is_empty() && rotor_thrust_factors.len() != rotor_count {
        s.problem(
            "rotor_thrust_factors",
            format!(
                "needs one factor per rotor ({rotor_count}) or none, found {}",
                rotor_thrust_factors.len()
            ),
        );
    }
    if rotor_thrust_factors.iter().any(|k| *k < 0.0) {
        s.problem("rotor_thrust_factors", "every factor must be >= 0");
    }
    let rotor_drag_coefficient = s.non_negative("rotor_drag_coefficient");
    let body_drag_coefficient = s.non_negative("body_drag_coefficient");
    let inflow_coefficient = s.non_negative("inflow_coefficient");
    let wind_w_m_s = s.vec3("wind_w_m_s");
    let thrust_curve_exponent = s.f64("thrust_curve_exponent");
    if thrust_curve_exponent.is_finite() && !(1.0..=3.0).contains(&thrust_curve_exponent) {
        s.problem(
            "thrust_curve_exponent",
            format!("must lie in [1, 3] (2 = quadratic), got {thrust_curve_exponent}"),
        );
    }
    let lean = s.f64_array("thrust_axis_lean_rad");
    let thrust_axis_lean_rad = match lean[..] {
        [x, y] if x.abs() < 0.5 && y.abs() < 0.5 => [x, y],
        _ => {
            if s.has("thrust_axis_lean_rad") {
                s.problem(
                    "thrust_axis_lean_rad",
                    format!("expected 2 angles in rad, each below 0.5, found {lean:?}"),
                );
            }
            [f64::NAN; 2]
        }
    };
    let ground_effect = {
        let mut g = s.section("ground_effect");
        let law = g.string("law");
        let strength = g.non_negative("strength");
        let body_lift = g.non_negative("body_lift");
        let parsed = match law.as_str() {
            "none" => GroundEffectLaw::None,
            "cheeseman-bennett" => GroundEffectLaw::CheesemanBennett { strength },
            "sanchez-cuevas" => GroundEffectLaw::SanchezCuevas { body_lift },
            other => {
                if g.has("law") {
                    g.problem(
                        "law",
                        format!(
                            "unknown law \"{other}\"; expected none, cheeseman-bennett or sanchez-cuevas"
                        ),
                    );
                }
                GroundEffectLaw::None
            }
        };
        g.finish();
        parsed
    };
    let ceiling = {
        let mut c = s.section("ceiling");
        let height_m = c.f64("height_m");
        let strength = c.non_negative("strength");
        c.finish();
        (strength > 0.0).then_some(CeilingConfig { height_m, strength })
    };
    AeroTermsConfig {
        rotor_thrust_factors,
        rotor_drag_coefficient,
        body_drag_coefficient,
        inflow_coefficient,
        ground_effect,
        ceiling,
        wind_w_m_s,
        thrust_curve_exponent,
        thrust_axis_lean_rad,
    }
}

/// The shared schema as TOML (the inverse of [`read_effects`]), for files written by tools.
pub fn effects_to_toml(e: &EffectsConfig) -> toml::Table {
    use toml::Value;
    let num = |x: f64| Value::Float(x);
    let arr = |xs: &[f64]| Value::Array(xs.iter().map(|x| Value::Float(*x)).collect());
    let table = |pairs: Vec<(&str, Value)>| {
        Value::Table(pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
    };
    let a = &e.aero;
    let (law, strength, body_lift) = match a.ground_effect {
        GroundEffectLaw::None => ("none", 1.0, 2.0),
        GroundEffectLaw::CheesemanBennett { strength } => ("cheeseman-bennett", strength, 2.0),
        GroundEffectLaw::SanchezCuevas { body_lift } => ("sanchez-cuevas", 1.0, body_lift),
    };
    let (ceiling_h, ceiling_k) = a.ceiling.map_or((0.0, 0.0), |c| (c.height_m, c.strength));
    let t = &e.tilt_servo;
    let mut out = toml::Table::new();
    for (k, v) in [
        ("rotor_thrust_factors", arr(&a.rotor_thrust_factors)),
        ("rotor_drag_coefficient", num(a.rotor_drag_coefficient)),
        ("body_drag_coefficient", num(a.body_drag_coefficient)),
        ("inflow_coefficient", num(a.inflow_coefficient)),
        ("wind_w_m_s", arr(&a.wind_w_m_s)),
        ("thrust_curve_exponent", num(a.thrust_curve_exponent)),
        ("thrust_axis_lean_rad", arr(&a.thrust_axis_lean_rad)),
        (
            "ground_effect",
            table(vec![
                ("law", Value::String(law.into())),
                ("strength", num(strength)),
                ("body_lift", num(body_lift)),
            ]),
        ),
        (
            "ceiling",
            table(vec![
                ("height_m", num(ceiling_h)),
                ("strength", num(ceiling_k)),
            ]),
        ),
        (
            "motor",
            table(vec![("time_constant_s", num(e.motor_time_constant_s))]),
        ),
        (
            "tilt_servo",
            table(vec![
                ("rotor", Value::Integer(t.rotor.map_or(0, |r| r as i64 + 1))),
                ("time_constant_s", num(t.time_constant_s)),
                ("rate_limit_rad_s", num(t.rate_limit_rad_s)),
                ("backlash_rad", num(t.backlash_rad)),
                ("bias_rad", num(t.bias_rad)),
            ]),
        ),
        (
            "battery",
            table(vec![
                ("sag_v_per_j", num(e.battery.sag_v_per_j)),
                ("nominal_voltage_v", num(e.battery.nominal_voltage_v)),
            ]),
        ),
        (
            "imu",
            table(vec![
                ("accel_bias_m_s2", arr(&e.imu.accel_bias_m_s2)),
                ("accel_noise_m_s2", num(e.imu.accel_noise_m_s2)),
                ("gyro_noise_rad_s", num(e.imu.gyro_noise_rad_s)),
            ]),
        ),
    ] {
        out.insert(k.to_string(), v);
    }
    out
}
