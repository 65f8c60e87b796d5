//! The jerk references of eq. 4.11 and 4.13 and the null-space gradient of eq. 4.19: small pure
//! functions of the reference, the (model- or sensor-derived) state and the gains.

use crate::config::ControllerConfig;
use crate::model::allocation::Vec12;
use crate::model::cost::CostParams;
use crate::model::{Mat3, N, Vec3};
use crate::msg::Reference;

use super::attitude_error;

/// Diagonal gains of one third-order error polynomial s^3 + k1 s^2 + k2 s + k3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorGains {
    /// On the second-derivative error (acceleration / angular acceleration).
    pub k1: [f64; 3],
    /// On the first-derivative error (velocity / angular velocity).
    pub k2: [f64; 3],
    /// On the error itself (position / attitude).
    pub k3: [f64; 3],
}

impl ErrorGains {
    /// K_p1, K_p2, K_p3 of eq. 4.11.
    pub fn position(c: &ControllerConfig) -> ErrorGains {
        ErrorGains {
            k1: c.k_p1,
            k2: c.k_p2,
            k3: c.k_p3,
        }
    }

    /// K_w1, K_w2, K_w3 of eq. 4.13.
    pub fn attitude(c: &ControllerConfig) -> ErrorGains {
        ErrorGains {
            k1: c.k_w1,
            k2: c.k_w2,
            k3: c.k_w3,
        }
    }
}

fn diag(k: [f64; 3], v: Vec3) -> Vec3 {
    Vec3::new(k[0] * v.x, k[1] * v.y, k[2] * v.z)
}

/// (4.11) p_dddot_r = p_dddot_d + K_p1 (p_ddot_d - p_ddot) + K_p2 (p_dot_d - p_dot) + K_p3 (p_d - p),
/// all in W.
pub fn position_jerk_reference(
    reference: &Reference,
    p: &Vec3,
    v: &Vec3,
    a: &Vec3,
    k: &ErrorGains,
) -> Vec3 {
    reference.j
        + diag(k.k1, reference.a - a)
        + diag(k.k2, reference.v - v)
        + diag(k.k3, reference.p - p)
}

/// (4.13) omega_ddot_r = omega_ddot_d + K_w1 (omega_dot_d - omega_dot) + K_w2 (omega_d - omega)
/// plus K_w3 e_R, in B. omega_d and its derivatives are given in the desired frame and mapped into
/// B with R^T R_d.
pub fn angular_jerk_reference(
    reference: &Reference,
    r_wb: &Mat3,
    omega_b: &Vec3,
    omega_dot_b: &Vec3,
    k: &ErrorGains,
) -> Vec3 {
    let r_bd = r_wb.transpose() * reference.r;
    r_bd * reference.omega_ddot
        + diag(k.k1, r_bd * reference.omega_dot - omega_dot_b)
        + diag(k.k2, r_bd * reference.omega - omega_b)
        + diag(k.k3, attitude_error(r_wb, &reference.r))
}

/// (4.19) z = -k_H [grad_Omega H(Omega); 0].
pub fn null_space_gradient(costs: &[CostParams; N], omega_sq: &[f64; N], k_h: f64) -> Vec12 {
    let mut z = Vec12::zeros();
    for i in 0..N {
        z[i] = -k_h * costs[i].dh(omega_sq[i]);
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> ErrorGains {
        ErrorGains {
            k1: [10.0; 3],
            k2: [70.0; 3],
            k3: [100.0; 3],
        }
    }

    #[test]
    fn position_jerk_by_hand() {
        // Hold at the origin; the vehicle is 0.1 m high, rising at 0.2 m/s, accelerating 0.5 m/s^2:
        // jerk_z = 10 (0 - 0.5) + 70 (0 - 0.2) + 100 (0 - 0.1) = -29
        let r = Reference::hold(Vec3::zeros(), Mat3::identity());
        let j = position_jerk_reference(
            &r,
            &Vec3::new(0.0, 0.0, 0.1),
            &Vec3::new(0.0, 0.0, 0.2),
            &Vec3::new(0.0, 0.0, 0.5),
            &gains(),
        );
        assert!((j - Vec3::new(0.0, 0.0, -29.0)).norm() < 1e-12);
    }

    #[test]
    fn angular_jerk_by_hand() {
        // Desired attitude rolled 0.1 rad, vehicle level and still: omega_ddot_r = K_w3 e_R,
        // e_R = (sin 0.1, 0, 0).
        let r_d = *nalgebra::Rotation3::from_euler_angles(0.1, 0.0, 0.0).matrix();
        let r = Reference::hold(Vec3::zeros(), r_d);
        let j = angular_jerk_reference(
            &r,
            &Mat3::identity(),
            &Vec3::zeros(),
            &Vec3::zeros(),
            &gains(),
        );
        assert!((j - Vec3::new(100.0 * 0.1f64.sin(), 0.0, 0.0)).norm() < 1e-12);
        // spinning at 0.2 rad/s about z on target: -K_w2 * 0.2 on z
        let r = Reference::hold(Vec3::zeros(), Mat3::identity());
        let j = angular_jerk_reference(
            &r,
            &Mat3::identity(),
            &Vec3::new(0.0, 0.0, 0.2),
            &Vec3::zeros(),
            &gains(),
        );
        assert!((j - Vec3::new(0.0, 0.0, -14.0)).norm() < 1e-12);
    }

    #[test]
    fn gradient_points_towards_rest() {
        let c = CostParams {
            k_h1: 1.0,
            k_h2: 1.0,
            omega_min: 9.0,
            omega_rest: 3270.0,
        };
        let z = null_space_gradient(
            &[c; N],
            &[3370.0, 3270.0, 3000.0, 3270.0, 3270.0, 3270.0],
            3.0,
        );
        assert!((z[0] + 3.0 * 200.0).abs() < 1e-9); // above rest: pushed down by k_H 2 (Omega - rest)
        assert_eq!(z[1], 0.0);
        assert!(z[2] > 0.0); // below rest: pushed up
        assert!(z.rows(N, N).iter().all(|x| *x == 0.0)); // no tilt component
    }
}
