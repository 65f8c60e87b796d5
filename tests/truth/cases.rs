//! The benchmark cases (24 hexarotor flights over a box, 5 quadrotor fan-wind flights), the
//! effects each one expects `tiltsim identify` to name, and the flight loop that makes a log.

use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::control::{Controller, Sensed};
use super::effects::{self, Effects};
use super::log::{self, Row};
use super::plant::{self, Plant};
use super::proximity::{Surface, World};
use super::trajectory::{Trajectory, rotation_zyx};
use super::vehicle::Vehicle;

/// Which vehicle and flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Hexarotor,
    QuadFanWind,
}

/// One benchmark case.
#[derive(Clone, Debug)]
pub struct Case {
    pub name: String,
    pub kind: Kind,
    pub effects: Effects,
    pub trajectory_seed: u64,
    pub noise_seed: u64,
    pub duration_s: f64,
    /// Expected effects in identify's names, with 1-based rotor numbers.
    pub expected: Vec<(String, Option<usize>)>,
    /// Names that are not counted as false labels if they come with the expected ones.
    pub companions: Vec<String>,
    /// A parameter the named effect must carry, derived by hand from the truth.
    pub expected_parameter: Option<ExpectedParameter>,
}

/// `effect.parameter` must lie within `relative_tolerance` of `value`.
#[derive(Clone, Debug)]
pub struct ExpectedParameter {
    pub effect: &'static str,
    pub parameter: &'static str,
    pub value: f64,
    pub relative_tolerance: f64,
}

/// The files of one case.
pub struct Files {
    pub log_csv: String,
    pub vehicle_toml: String,
    pub world_toml: String,
    /// Largest position tracking error over the logged part, m (a diverged flight shows here).
    pub max_tracking_error_m: f64,
    /// Share of controller steps with a rotor speed at a limit.
    pub saturated_share: f64,
}

/// The box world of the hexarotor cases: top at z = 0 over |x|, |y| < 4 m, ground at -10 m.
pub fn box_world() -> World {
    World {
        ground_z_m: -10.0,
        surfaces: vec![Surface {
            name: "box".into(),
            center_m: [0.0, 0.0, -5.0],
            size_m: [8.0, 8.0, 10.0],
        }],
    }
}

fn hex(name: &str, seed: u64, effects: Effects, expected: &[(&str, Option<usize>)]) -> Case {
    Case {
        name: name.into(),
        kind: Kind::Hexarotor,
        effects,
        trajectory_seed: seed,
        noise_seed: 1000 + seed,
        duration_s: 75.0,
        expected: expected.iter().map(|(n, r)| (n.to_string(), *r)).collect(),
        companions: vec![],
        expected_parameter: None,
    }
}

/// `case` with the hand-derived value one of its named effects must carry (within 5 %).
fn with_parameter(
    mut case: Case,
    effect: &'static str,
    parameter: &'static str,
    value: f64,
) -> Case {
    case.expected_parameter = Some(ExpectedParameter {
        effect,
        parameter,
        value,
        relative_tolerance: 0.05,
    });
    case
}

/// The 24 hexarotor cases.
pub fn hexarotor_cases() -> Vec<Case> {
    let e = Effects::default;
    let drag = ["rotor_drag", "body_drag", "inflow"]
        .map(String::from)
        .to_vec();
    let mut wind = hex(
        "wind-rotor-drag",
        11,
        Effects {
            wind_w_m_s: Some(Vector3::new(2.4, 1.8, 0.0)),
            rotor_drag: Some(4.9e-4),
            ..e()
        },
        &[("wind", None)],
    );
    wind.companions = drag;
    vec![
        hex("none-a", 1, e(), &[]),
        hex("none-b", 2, e(), &[]),
        hex("none-c", 3, e(), &[]),
        hex(
            "mass",
            4,
            Effects {
                mass_factor: Some(1.1),
                ..e()
            },
            &[("mass", None)],
        ),
        hex(
            "thrust-coefficient",
            5,
            Effects {
                thrust_coefficient_factor: Some(0.92),
                ..e()
            },
            &[("thrust_coefficient", None)],
        ),
        hex(
            "rotor3-thrust-loss",
            6,
            Effects {
                rotor_thrust_factor: Some((2, 0.85)),
                ..e()
            },
            &[("rotor_thrust_loss", Some(3))],
        ),
        hex(
            "com-offset",
            7,
            Effects {
                com_offset_m: Some(Vector3::new(0.03, -0.02, 0.0)),
                ..e()
            },
            &[("com_offset", None)],
        ),
        hex(
            "rotor-drag",
            8,
            Effects {
                rotor_drag: Some(4.9e-4),
                ..e()
            },
            &[("rotor_drag", None)],
        ),
        with_parameter(
            hex(
                "body-drag",
                9,
                Effects {
                    body_drag: Some(0.05),
                    ..e()
                },
                &[("body_drag", None)],
            ),
            "body_drag",
            "coefficient",
            0.05,
        ),
        wind,
        hex(
            "ground-law-cb",
            12,
            Effects {
                cheeseman_bennett: true,
                ..e()
            },
            &[("ground_effect_law", None)],
        ),
        hex(
            "ceiling",
            13,
            Effects {
                ceiling_z_m: Some(2.0),
                ..e()
            },
            &[("ceiling_effect", None)],
        ),
        hex(
            "motor-lag",
            14,
            Effects {
                motor_lag_s: Some(0.040),
                ..e()
            },
            &[("motor_lag", None)],
        ),
        hex(
            "tilt-lag-r2",
            15,
            Effects {
                tilt_lag: Some((1, 0.060)),
                ..e()
            },
            &[("tilt_lag", Some(2))],
        ),
        // a slow servo: the commanded tilts reach 0.22 rad/s, the limit binds at their peaks
        with_parameter(
            hex(
                "tilt-rate-limit-r3",
                24,
                Effects {
                    tilt_rate_limit: Some((2, 0.12)),
                    ..e()
                },
                &[("tilt_lag", Some(3))],
            ),
            "tilt_lag",
            "rate_limit_rad_s",
            0.12,
        ),
        with_parameter(
            hex(
                "inflow",
                25,
                Effects {
                    inflow: Some(0.003),
                    ..e()
                },
                &[("inflow", None)],
            ),
            "inflow",
            "coefficient",
            0.003,
        ),
        hex(
            "tilt-bias-r5",
            16,
            Effects {
                tilt_bias: Some((4, 0.05)),
                ..e()
            },
            &[("tilt_bias", Some(5))],
        ),
        hex(
            "tilt-backlash-r4",
            17,
            Effects {
                tilt_backlash: Some((3, 0.05)),
                ..e()
            },
            &[("tilt_backlash", Some(4))],
        ),
        hex(
            "accel-bias",
            18,
            Effects {
                accel_bias_m_s2: Some(Vector3::new(0.3, -0.2, 0.1)),
                ..e()
            },
            &[("accel_bias", None)],
        ),
        hex(
            "outside-translational-lift",
            19,
            Effects {
                translational_lift: Some(0.05 / 9.0),
                ..e()
            },
            &[],
        ),
        with_parameter(
            hex(
                "thrust-curve-2.3",
                20,
                Effects {
                    thrust_exponent: Some(2.3),
                    ..e()
                },
                &[("thrust_curve", None)],
            ),
            "thrust_curve",
            "rotor_speed_exponent",
            2.3,
        ),
        // Not outside the library: each hub's -c |v_i| v_i, with v_i = v + w x r_i ~ v at the
        // angular rates flown, sums to the body drag -n c |v| v of n = 6 hubs. Only the yaw
        // damping of the hubs' own motion (w x r_i) is outside: the residual must follow omega_z.
        with_parameter(
            hex(
                "hub-quadratic-drag",
                21,
                Effects {
                    hub_quadratic_drag: Some(0.01),
                    ..e()
                },
                &[("body_drag", None)],
            ),
            "body_drag",
            "coefficient",
            6.0 * 0.01,
        ),
        hex(
            "outside-blade-flapping",
            22,
            Effects {
                blade_flapping: Some(6e-6),
                ..e()
            },
            &[],
        ),
        hex(
            "outside-rate-damping",
            23,
            Effects {
                rate_damping: Some(0.02),
                ..e()
            },
            &[],
        ),
    ]
}

/// The four fan-wind quadrotor flights: calm, 4.2, 6.1 and 8.5 m/s along world +x, drag
/// -c_D |v_air| v_air (c_D = 0.04 N s^2/m^2) plus rotor drag (k = 1.2e-4 N/(rad/s m/s)).
pub fn quad_cases() -> Vec<Case> {
    [0.0, 4.2, 6.1, 8.5]
        .iter()
        .enumerate()
        .map(|(k, &u)| Case {
            name: format!("quad-fan-{u:.1}"),
            kind: Kind::QuadFanWind,
            effects: Effects {
                wind_w_m_s: Some(Vector3::new(u, 0.0, 0.0)),
                body_drag: Some(0.04),
                rotor_drag: Some(1.2e-4),
                ..Effects::default()
            },
            trajectory_seed: 0,
            noise_seed: 2000 + k as u64,
            duration_s: 60.0,
            expected: if u > 0.0 {
                vec![("wind".into(), None)]
            } else {
                vec![]
            },
            // The truth has drag in calm air too (0.3 N at the figure eight's 1.25 m/s), so a drag
            // law is a true effect on every flight; only "wind" must stay off the calm one.
            companions: ["rotor_drag", "body_drag", "inflow"]
                .map(String::from)
                .to_vec(),
            expected_parameter: None,
        })
        .collect()
}

/// The calm fan flight of a quadrotor whose thrust line leans 0.03 rad toward +x and 0.02 rad
/// toward -y: what a velocity-only log shows as a constant body-frame force.
pub fn leaning_quad_case() -> Case {
    let mut case = quad_cases().remove(0);
    case.name = "quad-calm-lean".into();
    case.noise_seed = 2100;
    case.effects.thrust_line_lean_rad = Some((0.03, -0.02));
    case.expected = vec![("thrust_axis_tilt".into(), None)];
    with_parameter(case, "thrust_axis_tilt", "lean_toward_x_rad", 0.03)
}

pub fn all_cases() -> Vec<Case> {
    let mut c = hexarotor_cases();
    c.extend(quad_cases());
    c.push(leaning_quad_case());
    c
}

/// Tilt servo truth: the acting tilt of each rotor after lag, backlash and bias.
fn acting_tilts(e: &Effects, prev: &[f64], cmd: &[f64], dt_s: f64) -> Vec<f64> {
    let mut out = cmd.to_vec();
    if let Some((i, tau)) = e.tilt_lag {
        out[i] = effects::first_order_step(prev[i], cmd[i], tau, dt_s);
    }
    if let Some((i, rate)) = e.tilt_rate_limit {
        out[i] = effects::rate_limited_step(prev[i], cmd[i], rate, dt_s);
    }
    if let Some((i, w)) = e.tilt_backlash {
        out[i] = effects::backlash_step(prev[i], cmd[i], w);
    }
    out
}

/// Fly one case. `lambda_columns`: add lambda_i and d_surface_i computed by our lambda.
pub fn fly(case: &Case, lambda_columns: bool) -> Files {
    let quad = case.kind == Kind::QuadFanWind;
    let (vehicle, world, traj) = if quad {
        let far = World {
            ground_z_m: -100.0,
            surfaces: vec![],
        };
        (Vehicle::quad_x(), far, Trajectory::figure_eight())
    } else {
        (
            Vehicle::thesis_hexarotor(),
            box_world(),
            Trajectory::hexarotor(case.trajectory_seed),
        )
    };
    let plant = Plant::new(vehicle.clone(), world.clone(), case.effects.clone());
    let mut ctrl = if quad {
        Controller::new(1.0, 0.0, 900.0)
    } else {
        Controller::new(0.3, 1.0, 120.0)
    };
    let n = vehicle.rotor_count();
    let dt_s = 1e-3;
    let warmup_steps = 2000usize;
    let steps = warmup_steps + (case.duration_s / dt_s).round() as usize;
    let log_every = if quad { 20 } else { 10 };
    let mut rng = ChaCha8Rng::seed_from_u64(case.noise_seed);
    let accel_noise = Normal::new(0.0, 0.05).unwrap();
    let gyro_noise = Normal::new(0.0, 0.005).unwrap();
    let pos_noise = Normal::new(0.0, 0.001).unwrap();
    let vel_noise = Normal::new(0.0, 0.01).unwrap();

    let r0 = traj.at(0.0);
    let q0 = UnitQuaternion::from_rotation_matrix(&rotation_zyx(
        r0.yaw_rad,
        r0.swing_rad.1,
        r0.swing_rad.0,
    ));
    let mut s = plant::pack(&r0.p, &r0.v, &q0, &Vector3::zeros());
    let hover = vehicle.omega_sq_hover().sqrt();
    let mut w_act = vec![hover; n];
    let mut a_act: Vec<f64> = if quad {
        vec![0.0; n]
    } else {
        r0.alpha_rad.clone()
    };
    let mut rows = Vec::with_capacity(steps / log_every + 1);
    let (mut max_err, mut saturated) = (0.0f64, 0usize);
    for k in 0..steps {
        let t = k as f64 * dt_s;
        let r = traj.at(t);
        let (p, v, q, w) = (
            plant::position(&s),
            plant::velocity(&s),
            plant::attitude(&s),
            plant::rates(&s),
        );
        let rot = q.to_rotation_matrix();
        let sensed = Sensed { p, v, rot, w };
        let cmd = if quad {
            ctrl.quadrotor(&vehicle, &r, &sensed, dt_s)
        } else {
            ctrl.hexarotor(&vehicle, &r, &sensed, dt_s)
        };
        if k >= warmup_steps {
            max_err = max_err.max((r.p - p).norm());
            let (lo, hi) = if quad { (10.0, 900.0) } else { (2.0, 120.0) };
            saturated += cmd
                .rotor_speed_rad_s
                .iter()
                .any(|w| *w <= lo + 1e-9 || *w >= hi - 1e-9) as usize;
        }
        w_act = match case.effects.motor_lag_s {
            Some(tau) => w_act
                .iter()
                .zip(&cmd.rotor_speed_rad_s)
                .map(|(x, u)| effects::first_order_step(*x, *u, tau, dt_s))
                .collect(),
            None => cmd.rotor_speed_rad_s.clone(),
        };
        let unbiased: Vec<f64> = match case.effects.tilt_bias {
            Some((i, b)) => a_act
                .iter()
                .enumerate()
                .map(|(j, a)| if j == i { a - b } else { *a })
                .collect(),
            None => a_act.clone(),
        };
        a_act = acting_tilts(&case.effects, &unbiased, &cmd.alpha_rad, dt_s);
        if let Some((i, b)) = case.effects.tilt_bias {
            a_act[i] += b;
        }
        if k >= warmup_steps && (k - warmup_steps).is_multiple_of(log_every) {
            let noisy = |d: &Normal<f64>, x: Vector3<f64>, rng: &mut ChaCha8Rng| {
                x + Vector3::new(d.sample(rng), d.sample(rng), d.sample(rng))
            };
            let mut row = Row {
                t_s: t - warmup_steps as f64 * dt_s,
                p,
                v,
                q,
                w: noisy(&gyro_noise, w, &mut rng),
                accel: None,
                rotor_speed_rad_s: None,
                thrust_n: None,
                alpha_rad: None,
                lambda: None,
                d_surface_m: None,
            };
            if quad {
                row.p = noisy(&pos_noise, p, &mut rng);
                row.v = noisy(&vel_noise, v, &mut rng);
                row.thrust_n = Some(vec![cmd.collective_thrust_n / n as f64; n]);
            } else {
                let f_b = plant.specific_force_b(&s, &w_act, &a_act);
                let bias = case.effects.accel_bias_m_s2.unwrap_or_else(Vector3::zeros);
                row.accel = Some(noisy(&accel_noise, f_b + bias, &mut rng));
                row.rotor_speed_rad_s = Some(cmd.rotor_speed_rad_s.clone());
                row.alpha_rad = Some(cmd.alpha_rad.clone());
                if lambda_columns {
                    let surf = plant.rotor_surfaces(&s);
                    row.lambda = Some(
                        (0..n)
                            .map(|i| plant.lambda_of(i, &s, cmd.alpha_rad[i], surf[i]))
                            .collect(),
                    );
                    row.d_surface_m = Some(
                        (0..n)
                            .map(|i| {
                                let hub = p + rot * plant.hub_b(i);
                                hub.z - world.top_under_point(&hub)
                            })
                            .collect(),
                    );
                }
            }
            rows.push(row);
        }
        s = plant.rk4_step(&s, &w_act, &a_act, dt_s);
    }
    Files {
        log_csv: log::to_csv(&rows, &case.name),
        vehicle_toml: vehicle.to_toml(),
        world_toml: world.to_toml(),
        max_tracking_error_m: max_err,
        saturated_share: saturated as f64 / (steps - warmup_steps) as f64,
    }
}
