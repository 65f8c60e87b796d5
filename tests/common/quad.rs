//! Flight logs of a plain quadrotor X (config/quad-x.toml) for the identification tests,
//! synthesised by inverse dynamics instead of a closed-loop simulation (the simulator flies the
//! thesis hexarotor only): a smooth position and yaw trajectory fixes the attitude (thrust along
//! body z, differential flatness), the body rates follow from the attitude, and the rotor speeds
//! solve eq. 2.6-2.7 for the force and torque that eq. 2.3 needs once the truth's extra wrench
//! is taken away. Sensors get seeded white noise. The log is written as CSV and read back.

use nalgebra::{Matrix4, Rotation3, UnitQuaternion, Vector4};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tiltsim::config::{EffectsConfig, VehicleConfig};
use tiltsim::log::FlightLog;
use tiltsim::model::terms::{AeroTerms, TermContext};
use tiltsim::model::{Geometry, Mat3, Vec3};

/// What the synthetic quadrotor's truth adds to the nominal model.
#[derive(Clone, Copy, Debug, Default)]
pub struct QuadTruth {
    /// Rotor drag k_rd, N/(rad/s m/s) (a named effect).
    pub rotor_drag: f64,
    /// Accelerometer bias in B, m/s^2 (a named effect).
    pub accel_bias: [f64; 3],
    /// Translational lift: extra body-z force k (v_bx^2 + v_by^2), N s^2/m^2. Not in the
    /// identification library: the tool must not give it a wrong name.
    pub translational_lift: f64,
    pub accel_noise: f64,
    pub gyro_noise: f64,
    pub seed: u64,
    /// Leave out the accelerometer columns (identification then differentiates velocity).
    pub no_accelerometer: bool,
}

/// Which actuator columns the log carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Actuators {
    /// omega_i, rad/s.
    RotorSpeed,
    /// u_i with the vehicle's thrust map T = c2 u^2.
    Command,
    /// thrust_i, N.
    Thrust,
}

/// Position of the trajectory and its first two derivatives at t: a figure of sines over
/// about 4 m x 3 m x 1 m with speeds up to ~2.5 m/s.
fn trajectory(t: f64) -> (Vec3, Vec3, Vec3, f64) {
    let (a, b, c) = (2.0, 1.5, 0.5);
    let (w1, w2, w3) = (0.9, 1.3, 0.7);
    let p = Vec3::new(
        a * (w1 * t).sin(),
        b * (w2 * t).sin(),
        1.5 + c * (w3 * t).sin(),
    );
    let v = Vec3::new(
        a * w1 * (w1 * t).cos(),
        b * w2 * (w2 * t).cos(),
        c * w3 * (w3 * t).cos(),
    );
    let acc = Vec3::new(
        -a * w1 * w1 * (w1 * t).sin(),
        -b * w2 * w2 * (w2 * t).sin(),
        -c * w3 * w3 * (w3 * t).sin(),
    );
    let yaw = 0.8 * (0.4 * t).sin();
    (p, v, acc, yaw)
}

/// R_B^W with body z along `z_b` and heading `yaw`.
fn attitude(z_b: Vec3, yaw: f64) -> Mat3 {
    let x_c = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
    let y_b = z_b.cross(&x_c).normalize();
    let x_b = y_b.cross(&z_b);
    Mat3::from_columns(&[x_b, y_b, z_b])
}

fn vee(m: &Mat3) -> Vec3 {
    Vec3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

#[derive(Clone, Copy)]
struct Instant {
    p: Vec3,
    v: Vec3,
    acc: Vec3,
    r: Mat3,
    omega_sq: [f64; 4],
    omega: Vec3,
    omega_dot: Vec3,
}

/// Synthesises `duration` s of log at `rate_hz` for `vehicle` with the extra effects of `truth`.
pub fn quad_log(
    vehicle: &VehicleConfig,
    truth: &QuadTruth,
    duration: f64,
    rate_hz: f64,
    actuators: Actuators,
) -> FlightLog {
    let geom = Geometry::from_config(vehicle);
    assert_eq!(geom.rotor_count(), 4);
    let mut effects = EffectsConfig::none().aero;
    effects.rotor_drag_coefficient = truth.rotor_drag;
    let aero = AeroTerms::new(&effects, &geom);
    let m = geom.mass_kg;
    let g = geom.gravity;
    let j = geom.inertia;
    // allocation of eq. 2.9 for upright rotors: rows thrust (z), tau_x, tau_y, tau_z
    let mut alloc = Matrix4::zeros();
    for i in 0..4 {
        let (f, t) = geom.wrench_column(i, 0.0, 1.0);
        alloc[(0, i)] = f.z;
        alloc[(1, i)] = t.x;
        alloc[(2, i)] = t.y;
        alloc[(3, i)] = t.z;
    }
    let alloc_inv = alloc
        .try_inverse()
        .expect("quadrotor X allocation is invertible");
    let hover = geom.omega_rest();
    let extra = |r: &Mat3, v: &Vec3, omega: &Vec3, omega_sq: &[f64; 4]| {
        let axes = [Vec3::z(); 4];
        let ones = [1.0; 4];
        let far = [f64::INFINITY; 4];
        let ctx = TermContext {
            geom: &geom,
            r_wb: r,
            v_air_b: r.transpose() * v,
            omega_b: *omega,
            omega_sq,
            axes_b: &axes,
            lambda: &ones,
            height_below_m: &far,
            hub_z_w: &far,
        };
        let mut w = aero.extra_wrench(&ctx);
        let vb = ctx.v_air_b;
        w.force_b.z += truth.translational_lift * (vb.x * vb.x + vb.y * vb.y);
        w
    };
    // fine grid: attitude from the force the rotors must give (fixed point on the extra force,
    // which depends on the rotor speeds and rates), then rates and rotor speeds; two passes so
    // that attitude, rates and speeds agree
    let dt = 1e-3;
    let steps = (duration / dt).round() as usize + 5;
    let mut grid: Vec<Instant> = (0..steps)
        .map(|k| {
            let (p, v, acc, _) = trajectory(k as f64 * dt);
            Instant {
                p,
                v,
                acc,
                r: Mat3::identity(),
                omega_sq: [hover; 4],
                omega: Vec3::zeros(),
                omega_dot: Vec3::zeros(),
            }
        })
        .collect();
    let rate = |grid: &[Instant], k: usize| {
        vee(&(grid[k].r.transpose() * (grid[k + 1].r - grid[k - 1].r) / (2.0 * dt)))
    };
    for _pass in 0..2 {
        let mut r = Mat3::identity();
        for (k, now) in grid.iter_mut().enumerate() {
            let yaw = trajectory(k as f64 * dt).3;
            for _ in 0..4 {
                let f_extra = extra(&r, &now.v, &now.omega, &now.omega_sq).force_b;
                let f_rotors_w = (now.acc + Vec3::new(0.0, 0.0, g)) * m
                    - r * Vec3::new(f_extra.x, f_extra.y, 0.0);
                r = attitude(f_rotors_w.normalize(), yaw);
            }
            now.r = r;
        }
        for k in 2..grid.len() - 2 {
            let omega = rate(&grid, k);
            let omega_dot = (rate(&grid, k + 1) - rate(&grid, k - 1)) / (2.0 * dt);
            let now = grid[k];
            let mut w_sq = now.omega_sq;
            for _ in 0..3 {
                let e = extra(&now.r, &now.v, &omega, &w_sq);
                let f_b = now.r.transpose() * ((now.acc + Vec3::new(0.0, 0.0, g)) * m);
                let thrust = f_b.z - e.force_b.z;
                let tau = j * omega_dot + omega.cross(&(j * omega)) - e.torque_b;
                let sol = alloc_inv * Vector4::new(thrust, tau.x, tau.y, tau.z);
                w_sq = [sol[0], sol[1], sol[2], sol[3]];
            }
            grid[k].omega_sq = w_sq;
            grid[k].omega = omega;
            grid[k].omega_dot = omega_dot;
        }
    }
    let every = (1.0 / (rate_hz * dt)).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(truth.seed);
    let mut noise = |s: f64| -> f64 {
        let n: f64 = StandardNormal.sample(&mut rng);
        s * n
    };
    let mut csv = String::from(
        "# source: synthetic quadrotor X (tests/common/quad.rs)\nt,x,y,z,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz",
    );
    if !truth.no_accelerometer {
        csv.push_str(",ax,ay,az");
    }
    let prefix = match actuators {
        Actuators::RotorSpeed => "omega",
        Actuators::Command => "u",
        Actuators::Thrust => "thrust",
    };
    for i in 1..=4 {
        csv.push_str(&format!(",{prefix}_{i}"));
    }
    csv.push('\n');
    let thrust_map = vehicle.thrust_map.expect("quad-x.toml has a thrust map");
    for k in (2..grid.len() - 2).step_by(every) {
        let now = grid[k];
        let omega = now.omega;
        let t = (k - 2) as f64 * dt;
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(now.r));
        let q = q.quaternion();
        let spec =
            now.r.transpose() * (now.acc + Vec3::new(0.0, 0.0, g)) + Vec3::from(truth.accel_bias);
        let mut row = vec![
            t,
            now.p.x,
            now.p.y,
            now.p.z,
            now.v.x,
            now.v.y,
            now.v.z,
            q.w,
            q.i,
            q.j,
            q.k,
            omega.x + noise(truth.gyro_noise),
            omega.y + noise(truth.gyro_noise),
            omega.z + noise(truth.gyro_noise),
        ];
        if !truth.no_accelerometer {
            row.extend([
                spec.x + noise(truth.accel_noise),
                spec.y + noise(truth.accel_noise),
                spec.z + noise(truth.accel_noise),
            ]);
        }
        for w in now.omega_sq {
            row.push(match actuators {
                Actuators::RotorSpeed => w.max(0.0).sqrt(),
                // T = c2 u^2 = c_f Omega
                Actuators::Command => (geom.c_f * w.max(0.0) / thrust_map.coefficients_n[2]).sqrt(),
                Actuators::Thrust => geom.c_f * w.max(0.0),
            });
        }
        let line: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
        csv.push_str(&line.join(","));
        csv.push('\n');
    }
    FlightLog::parse("quad.csv", csv.as_bytes()).expect("synthetic log reads")
}
