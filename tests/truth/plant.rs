//! RK4 rigid-body plant (eq. 2.3): m p'' = R f - m g e3, J w' = tau - w x J w, with the rotor
//! wrench of eq. 2.4-2.7 and 5.1 (thrust c_f w^2 lambda along the tilted axis, drag torque
//! k_i c_tau w^2 along it, thrust moments about the true CoM) plus the truth-only effects.

use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};

use super::effects::{self, Effects};
use super::proximity::{self, World};
use super::vehicle::Vehicle;

/// p (W), v (W), q = (w, x, y, z) body to world, omega (B).
pub type State = SVector<f64, 13>;

pub fn pack(
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    q: &UnitQuaternion<f64>,
    w: &Vector3<f64>,
) -> State {
    let mut s = State::zeros();
    s.fixed_rows_mut::<3>(0).copy_from(p);
    s.fixed_rows_mut::<3>(3).copy_from(v);
    s[6] = q.w;
    s[7] = q.i;
    s[8] = q.j;
    s[9] = q.k;
    s.fixed_rows_mut::<3>(10).copy_from(w);
    s
}

pub fn position(s: &State) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}
pub fn velocity(s: &State) -> Vector3<f64> {
    Vector3::new(s[3], s[4], s[5])
}
pub fn attitude(s: &State) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(s[6], s[7], s[8], s[9]))
}
pub fn rates(s: &State) -> Vector3<f64> {
    Vector3::new(s[10], s[11], s[12])
}

/// The truth: vehicle as flown, its world and effects.
pub struct Plant {
    pub vehicle: Vehicle,
    pub world: World,
    pub effects: Effects,
    /// Declared hover speed w_h (for the non-quadratic thrust curve).
    pub hover_speed_rad_s: f64,
}

/// Per-rotor proximity inputs found once per step: (surface top z, coverage mu).
pub type RotorSurfaces = Vec<(f64, f64)>;

impl Plant {
    pub fn new(vehicle: Vehicle, world: World, effects: Effects) -> Plant {
        let hover_speed_rad_s = vehicle.omega_sq_hover().sqrt();
        Plant {
            vehicle,
            world,
            effects,
            hover_speed_rad_s,
        }
    }

    pub fn mass_kg(&self) -> f64 {
        self.vehicle.mass_kg * self.effects.mass_factor.unwrap_or(1.0)
    }
    pub fn thrust_coefficient(&self) -> f64 {
        self.vehicle.thrust_coefficient * self.effects.thrust_coefficient_factor.unwrap_or(1.0)
    }
    /// Rotor hub relative to the true CoM, in B: O_Pi - delta.
    pub fn hub_b(&self, i: usize) -> Vector3<f64> {
        self.vehicle.rotor_pos_b(i) - self.effects.com_offset_m.unwrap_or_else(Vector3::zeros)
    }
    pub fn taper(&self, h_m: f64) -> f64 {
        proximity::taper(
            h_m,
            self.vehicle.full_influence_height_m,
            self.vehicle.cutoff_height_m,
        )
    }

    /// Which surface each rotor sees and its coverage (once per step, docs/model.md).
    pub fn rotor_surfaces(&self, s: &State) -> RotorSurfaces {
        let r = attitude(s).to_rotation_matrix();
        (0..self.vehicle.rotor_count())
            .map(|i| {
                let hub = position(s) + r * self.hub_b(i);
                self.world
                    .surface_below(&hub, self.vehicle.rotor_radius_m, |h| self.taper(h))
            })
            .collect()
    }

    /// Thesis lambda of rotor i (eq. 5.2 with the documented deviations).
    pub fn lambda_of(&self, i: usize, s: &State, alpha_rad: f64, surf: (f64, f64)) -> f64 {
        let r = attitude(s).to_rotation_matrix();
        let hub = position(s) + r * self.hub_b(i);
        self.lambda_at(hub.z, (r * self.vehicle.rotor_axis_b(i, alpha_rad)).z, surf)
    }

    /// lambda from the hub height in W and cos(phi) = (R a_i) . e3.
    pub fn lambda_at(&self, hub_z_m: f64, cos_phi: f64, surf: (f64, f64)) -> f64 {
        let v = &self.vehicle;
        proximity::lambda(
            hub_z_m - surf.0,
            cos_phi,
            surf.1,
            v.rotor_radius_m,
            v.k1,
            v.min_distance_m,
            v.full_influence_height_m,
            v.cutoff_height_m,
        )
    }

    /// Thrust magnitude before any ratio: c_f w^2 (eq. 2.4) or the non-quadratic curve.
    fn base_thrust(&self, w_rad_s: f64) -> f64 {
        match self.effects.thrust_exponent {
            Some(p) => effects::thrust_power_law(
                self.thrust_coefficient(),
                w_rad_s,
                self.hover_speed_rad_s,
                p,
            ),
            None => self.thrust_coefficient() * w_rad_s * w_rad_s,
        }
    }

    /// Body force and torque (B) about the true CoM at the acting rotor speeds and tilts.
    pub fn body_wrench(
        &self,
        s: &State,
        w_rad_s: &[f64],
        alpha_rad: &[f64],
        surf: &RotorSurfaces,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let e = &self.effects;
        let r = attitude(s).to_rotation_matrix();
        let omega = rates(s);
        let wind = e.wind_w_m_s.unwrap_or_else(Vector3::zeros);
        let v_air_b = r.transpose() * (velocity(s) - wind);
        let (mut f, mut tau) = (Vector3::zeros(), Vector3::zeros());
        let radius = self.vehicle.rotor_radius_m;
        for i in 0..self.vehicle.rotor_count() {
            let mut a = self.vehicle.rotor_axis_b(i, alpha_rad[i]);
            if let Some((x, y)) = e.thrust_line_lean_rad {
                a = effects::lean_rotation(x, y) * a;
            }
            let hub_b = self.hub_b(i);
            let hub_w = position(s) + r * hub_b;
            let v_hub_b = v_air_b + omega.cross(&hub_b);
            let mut ratio = self.lambda_at(hub_w.z, (r * a).z, surf[i]);
            if let Some((k, factor)) = e.rotor_thrust_factor
                && k == i
            {
                ratio *= factor;
            }
            if e.cheeseman_bennett {
                ratio *= effects::cheeseman_bennett(
                    radius,
                    hub_w.z - self.world.top_under_point(&hub_w),
                );
            }
            if let Some(zc) = e.ceiling_z_m {
                ratio *= effects::cheeseman_bennett(radius, zc - hub_w.z);
            }
            if let Some(k) = e.translational_lift {
                ratio *= effects::translational_lift_ratio(k, &a, &v_hub_b);
            }
            let mut fi = a * (self.base_thrust(w_rad_s[i]) * ratio);
            if let Some(k) = e.inflow {
                fi += a * effects::inflow_thrust_change(k, w_rad_s[i], &a, &v_hub_b);
            }
            if let Some(k) = e.rotor_drag {
                fi += effects::rotor_drag_force(k, w_rad_s[i], &a, &v_hub_b);
            }
            if let Some(c) = e.hub_quadratic_drag {
                fi += effects::quadratic_drag(c, &v_hub_b);
            }
            f += fi;
            let drag_torque = a
                * (self.vehicle.spin[i]
                    * self.vehicle.torque_coefficient
                    * w_rad_s[i]
                    * w_rad_s[i]);
            tau += hub_b.cross(&fi) + drag_torque;
            if let Some(k) = e.blade_flapping {
                tau += effects::blade_flapping_moment(k, w_rad_s[i], &a, &v_hub_b);
            }
        }
        if let Some(c) = e.body_drag {
            f += effects::quadratic_drag(c, &v_air_b);
        }
        if let Some(k) = e.rate_damping {
            tau -= omega * k;
        }
        (f, tau)
    }

    /// Eq. 2.3 with the quaternion kinematics q' = q (0, w) / 2.
    pub fn derivative(
        &self,
        s: &State,
        w_rad_s: &[f64],
        alpha_rad: &[f64],
        surf: &RotorSurfaces,
    ) -> State {
        let q = attitude(s);
        let r = q.to_rotation_matrix();
        let omega = rates(s);
        let (f, tau) = self.body_wrench(s, w_rad_s, alpha_rad, surf);
        let g = self.vehicle.gravity_m_s2;
        let acc = r * f / self.mass_kg() - Vector3::z() * g;
        let j: Matrix3<f64> = self.vehicle.inertia();
        let j_inv = Matrix3::from_diagonal(&self.vehicle.inertia_kg_m2.map(|x| 1.0 / x));
        let omega_dot = j_inv * (tau - omega.cross(&(j * omega)));
        let qd = Quaternion::new(s[6], s[7], s[8], s[9])
            * Quaternion::new(0.0, omega.x, omega.y, omega.z)
            * 0.5;
        let mut d = State::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&velocity(s));
        d.fixed_rows_mut::<3>(3).copy_from(&acc);
        d[6] = qd.w;
        d[7] = qd.i;
        d[8] = qd.j;
        d[9] = qd.k;
        d.fixed_rows_mut::<3>(10).copy_from(&omega_dot);
        d
    }

    /// One classic RK4 step with the actuators held; the quaternion is renormalised.
    pub fn rk4_step(&self, s: &State, w_rad_s: &[f64], alpha_rad: &[f64], dt_s: f64) -> State {
        let surf = self.rotor_surfaces(s);
        let k1 = self.derivative(s, w_rad_s, alpha_rad, &surf);
        let k2 = self.derivative(&(s + k1 * (dt_s / 2.0)), w_rad_s, alpha_rad, &surf);
        let k3 = self.derivative(&(s + k2 * (dt_s / 2.0)), w_rad_s, alpha_rad, &surf);
        let k4 = self.derivative(&(s + k3 * dt_s), w_rad_s, alpha_rad, &surf);
        let mut n = s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt_s / 6.0);
        let qn = attitude(&n);
        n[6] = qn.w;
        n[7] = qn.i;
        n[8] = qn.j;
        n[9] = qn.k;
        n
    }

    /// Accelerometer specific force in B: R^T (p'' + g e3) = f / m (no gravity in it).
    pub fn specific_force_b(&self, s: &State, w_rad_s: &[f64], alpha_rad: &[f64]) -> Vector3<f64> {
        let surf = self.rotor_surfaces(s);
        let d = self.derivative(s, w_rad_s, alpha_rad, &surf);
        let acc = Vector3::new(d[3], d[4], d[5]) + Vector3::z() * self.vehicle.gravity_m_s2;
        attitude(s).to_rotation_matrix().transpose() * acc
    }
}
