//! Vehicle descriptions: the thesis hexarotor (Table 5.1, `config/vehicle.toml`) and a
//! 2.6 kg quadrotor X for the fan-wind flights, with the rotor geometry of eq. 2.1-2.2.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// A multirotor whose rotor i sits at arm angle beta_i and tilts about its arm axis.
#[derive(Clone, Debug)]
pub struct Vehicle {
    pub mass_kg: f64,
    pub inertia_kg_m2: Vector3<f64>,
    pub arm_length_m: f64,
    pub arm_angles_rad: Vec<f64>,
    pub rotor_radius_m: f64,
    pub thrust_coefficient: f64,
    pub torque_coefficient: f64,
    pub spin: Vec<f64>,
    pub gravity_m_s2: f64,
    /// Thesis K_1 of eq. 3.4.
    pub k1: f64,
    pub min_distance_m: f64,
    pub full_influence_height_m: f64,
    pub cutoff_height_m: f64,
    /// Tilting rotors (false: alpha is always 0 and not logged).
    pub tilting: bool,
}

const INCH_M: f64 = 0.0254;

impl Vehicle {
    /// Table 5.1 of the thesis: n = 6, m = 2 kg, J = diag(0.04), L = 0.5 m, D = 12 in,
    /// c_f = 1e-3, c_tau = 1e-6, spins + - + - + -, K1 = 10; arm angles (i-1) 360/n (eq. 2.2).
    pub fn thesis_hexarotor() -> Vehicle {
        let n = 6;
        let r = 12.0 * INCH_M / 2.0;
        Vehicle {
            mass_kg: 2.0,
            inertia_kg_m2: Vector3::new(0.04, 0.04, 0.04),
            arm_length_m: 0.5,
            arm_angles_rad: (0..n)
                .map(|i| i as f64 * 2.0 * std::f64::consts::PI / n as f64)
                .collect(),
            rotor_radius_m: r,
            thrust_coefficient: 1.0e-3,
            torque_coefficient: 1.0e-6,
            spin: vec![1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
            gravity_m_s2: 9.81,
            k1: 10.0,
            min_distance_m: r / 4.0,
            full_influence_height_m: 5.0 * r,
            cutoff_height_m: 10.0 * r,
            tilting: true,
        }
    }

    /// A 2.6 kg quadrotor X with 10-inch propellers on 0.25 m arms (a typical 650-size frame):
    /// J = diag(0.035, 0.035, 0.06) kg m^2 (2.6 kg, mostly battery and arms), c_f = 2.6e-5
    /// N/(rad/s)^2 (hover at 495 rad/s = 4700 rpm, usual for a 10x4.5 propeller on 4S),
    /// c_tau = 0.016 c_f. Rotor 1 front-left at 45 deg, counter-clockwise, spins + - + -.
    pub fn quad_x() -> Vehicle {
        let r = 10.0 * INCH_M / 2.0;
        Vehicle {
            mass_kg: 2.6,
            inertia_kg_m2: Vector3::new(0.035, 0.035, 0.06),
            arm_length_m: 0.25,
            arm_angles_rad: [45.0f64, 135.0, 225.0, 315.0]
                .iter()
                .map(|d| d.to_radians())
                .collect(),
            rotor_radius_m: r,
            thrust_coefficient: 2.6e-5,
            torque_coefficient: 2.6e-5 * 0.016,
            spin: vec![1.0, -1.0, 1.0, -1.0],
            gravity_m_s2: 9.81,
            k1: 10.0,
            min_distance_m: r / 4.0,
            full_influence_height_m: 5.0 * r,
            cutoff_height_m: 10.0 * r,
            tilting: false,
        }
    }

    pub fn rotor_count(&self) -> usize {
        self.arm_angles_rad.len()
    }

    pub fn inertia(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.inertia_kg_m2)
    }

    /// Eq. 2.2: O_Pi = R_Z(beta_i) [L, 0, 0]^T, in B.
    pub fn rotor_pos_b(&self, i: usize) -> Vector3<f64> {
        let b = self.arm_angles_rad[i];
        Vector3::new(b.cos(), b.sin(), 0.0) * self.arm_length_m
    }

    /// Eq. 2.1: Z_Pi = R_Z(beta_i) R_X(alpha_i) e3 = R_Z(beta_i) [0, -sin a, cos a]^T, in B.
    pub fn rotor_axis_b(&self, i: usize, alpha_rad: f64) -> Vector3<f64> {
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), self.arm_angles_rad[i]);
        rz * Vector3::new(0.0, -alpha_rad.sin(), alpha_rad.cos())
    }

    /// Eq. 4.18 / 5.6: hover Omega = m g / (n c_f) at zero tilt.
    pub fn omega_sq_hover(&self) -> f64 {
        self.mass_kg * self.gravity_m_s2 / (self.rotor_count() as f64 * self.thrust_coefficient)
    }

    /// The `[vehicle]` TOML of this vehicle in the simulator's schema (`config/vehicle.toml`,
    /// `config/quad-x.toml` keys).
    pub fn to_toml(&self) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let deg: Vec<f64> = self.arm_angles_rad.iter().map(|a| a.to_degrees()).collect();
        let spins: Vec<String> = self.spin.iter().map(|s| format!("{}", *s as i32)).collect();
        let mut s =
            String::from("# Written by tests/truth (independent truth plant).\n[vehicle]\n");
        s += &format!("rotor_count = {}\n", self.rotor_count());
        s += &format!("mass_kg = {:?}\n", self.mass_kg);
        s += &format!(
            "inertia_kg_m2 = [{}]\n",
            list(self.inertia_kg_m2.as_slice())
        );
        s += &format!("arm_length_m = {:?}\n", self.arm_length_m);
        s += &format!("arm_angles_deg = [{}]\n", list(&deg));
        s += &format!(
            "propeller_diameter_in = {:?}\n",
            2.0 * self.rotor_radius_m / INCH_M
        );
        s += &format!("thrust_coefficient = {:?}\n", self.thrust_coefficient);
        s += &format!("torque_coefficient = {:?}\n", self.torque_coefficient);
        s += &format!("spin_directions = [{}]\n", spins.join(", "));
        s += &format!("gravity_m_s2 = {:?}\n", self.gravity_m_s2);
        if !self.tilting {
            s += "landing_gear_height_m = 0.08\n\n[vehicle.limits]\nrotor_speed_max_rad_s = 900.0\n\
                  rotor_accel_max_rad2_s3 = 2.0e6\ntilt_min_rad = 0.0\ntilt_max_rad = 0.0001\n\
                  tilt_rate_max_rad_s = 0.0001\n";
        }
        s
    }
}
