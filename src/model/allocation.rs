//! Allocation matrices: the wrench map A_alpha (eq. 2.9-2.10) and the jerk-level allocation
//! A(alpha, Omega) with its drift b (eq. 4.8), the damped pseudo-inverse and the null-space
//! projection of eq. 4.9.

use nalgebra::{DMatrix, SMatrix, SVector};

use super::{Geometry, Mat3, N, Rotors, Vec3};

/// A(alpha, Omega), 6 x 2n: rows (p_dddot, omega_b_ddot), columns (Omega_dot, omega_alpha).
pub type JerkMatrix = SMatrix<f64, 6, { 2 * N }>;
/// A^+ (2n x 6).
pub type JerkPinv = SMatrix<f64, { 2 * N }, 6>;
pub type Vec6 = SVector<f64, 6>;
/// The actuator-rate vector [Omega_dot; omega_alpha] of eq. 4.9.
pub type Vec12 = SVector<f64, { 2 * N }>;

#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AllocError {
    #[error("A A^T is not positive definite (rank lost; smallest pivot {min_pivot:e})")]
    RankDeficient { min_pivot: f64 },
}

/// The rotor-side inputs of the allocation: tilt alpha_i (rad), squared speed Omega_i
/// ((rad/s)^2), and the proximity ratio lambda_i with its derivative d lambda_i / d alpha_i
/// (lambda = 1, derivative 0 for a controller that does not model the proximity effect).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorInputs {
    pub alpha: Rotors,
    pub omega_sq: Rotors,
    pub lambda: Rotors,
    pub dlambda_dalpha: Rotors,
}

/// (2.9)/(2.10) A_alpha = [F(alpha); tau(alpha)], 6 x n, with thrust scaled by lambda_i (5.1).
pub fn wrench_matrix(geom: &Geometry, alpha: &[f64], lambda: &[f64]) -> DMatrix<f64> {
    let n = geom.rotor_count();
    let mut a = DMatrix::zeros(6, n);
    for i in 0..n {
        let (f, t) = geom.wrench_column(i, alpha[i], lambda[i]);
        a.fixed_view_mut::<3, 1>(0, i).copy_from(&f);
        a.fixed_view_mut::<3, 1>(3, i).copy_from(&t);
    }
    a
}

/// d/d alpha_i of wrench column i: force c_f (lambda' a + lambda a'), torque likewise plus the
/// drag term k_i c_tau a'.
fn wrench_column_and_dalpha(
    geom: &Geometry,
    i: usize,
    (a, da): (Vec3, Vec3),
    lambda: f64,
    dlambda: f64,
) -> [Vec3; 4] {
    let o = &geom.rotor_pos_b[i];
    let k = geom.spin[i] * geom.c_tau;
    let f = a * (geom.c_f * lambda);
    let df = (a * dlambda + da * lambda) * geom.c_f;
    [f, o.cross(&f) + a * k, df, o.cross(&df) + da * k]
}

/// (4.8) A(alpha, Omega) = J_R [J_alpha(alpha), sum_i d j_i / d alpha_i Omega_i], with
/// J_R = blockdiag(R_B^W / m, J^-1).
pub fn jerk_matrix(
    geom: &Geometry,
    r_wb: &Mat3,
    inertia_inv: &Mat3,
    rotors: &RotorInputs,
) -> JerkMatrix {
    jerk_model(geom, r_wb, inertia_inv, rotors).0
}

/// [`jerk_matrix`] together with the body wrench (f_b, tau_b) = A_alpha Omega (eq. 2.10), which
/// the same wrench columns give for free.
pub fn jerk_model(
    geom: &Geometry,
    r_wb: &Mat3,
    inertia_inv: &Mat3,
    rotors: &RotorInputs,
) -> (JerkMatrix, Vec3, Vec3) {
    let axes = std::array::from_fn(|i| geom.rotor_axis_and_dalpha_b(i, rotors.alpha[i]));
    jerk_model_with_axes(geom, r_wb, inertia_inv, rotors, &axes)
}

/// [`jerk_model`] with each rotor's axis and its tilt derivative in B already known
/// ([`Geometry::rotor_axis_and_dalpha_b`] of `rotors.alpha`), so a caller that needs them too
/// evaluates sin and cos once.
pub fn jerk_model_with_axes(
    geom: &Geometry,
    r_wb: &Mat3,
    inertia_inv: &Mat3,
    rotors: &RotorInputs,
    axes: &[(Vec3, Vec3); N],
) -> (JerkMatrix, Vec3, Vec3) {
    let mut a = JerkMatrix::zeros();
    let (mut f_b, mut tau_b) = (Vec3::zeros(), Vec3::zeros());
    let r_over_m = r_wb / geom.mass_kg;
    for (i, &axis) in axes.iter().enumerate() {
        let [f, t, df, dt] =
            wrench_column_and_dalpha(geom, i, axis, rotors.lambda[i], rotors.dlambda_dalpha[i]);
        let w = rotors.omega_sq[i];
        f_b += f * w;
        tau_b += t * w;
        a.fixed_view_mut::<3, 1>(0, i).copy_from(&(r_over_m * f));
        a.fixed_view_mut::<3, 1>(3, i).copy_from(&(inertia_inv * t));
        a.fixed_view_mut::<3, 1>(0, N + i)
            .copy_from(&(r_over_m * df * w));
        a.fixed_view_mut::<3, 1>(3, N + i)
            .copy_from(&(inertia_inv * dt * w));
    }
    (a, f_b, tau_b)
}

/// (4.8) b = [R_dot F(alpha) Omega / m; 0], R_dot = R [omega_b]x. The thesis' simplified model
/// drops the gyroscopic term, so the angular block is zero.
pub fn jerk_drift(geom: &Geometry, r_wb: &Mat3, omega_b: &Vec3, f_b: &Vec3) -> Vec6 {
    let r_dot = r_wb * omega_b.cross_matrix();
    let lin = r_dot * f_b / geom.mass_kg;
    Vec6::new(lin.x, lin.y, lin.z, 0.0, 0.0, 0.0)
}

/// Cholesky factor of A A^T + damping I, or an error when A has lost rank.
fn damped_gram(
    a: &JerkMatrix,
    damping: f64,
) -> Result<nalgebra::Cholesky<f64, nalgebra::U6>, AllocError> {
    let mut aat = a * a.transpose();
    for k in 0..6 {
        aat[(k, k)] += damping;
    }
    let chol = nalgebra::Cholesky::new(aat).ok_or(AllocError::RankDeficient { min_pivot: 0.0 })?;
    let l = chol.l_dirty();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for k in 0..6 {
        lo = lo.min(l[(k, k)] * l[(k, k)]);
        hi = hi.max(l[(k, k)] * l[(k, k)]);
    }
    if lo > 1e-14 * hi {
        Ok(chol)
    } else {
        Err(AllocError::RankDeficient { min_pivot: lo })
    }
}

/// A^+ = A^T (A A^T + damping I)^-1. With damping 0 this is the Moore-Penrose inverse of a
/// full-row-rank A; a small damping keeps it bounded when A nears rank loss (Omega_i -> 0).
pub fn pseudo_inverse(a: &JerkMatrix, damping: f64) -> Result<JerkPinv, AllocError> {
    // A^+ = A^T X with (A A^T) X = I, solved as X^T = (A A^T)^-1 A (A A^T is symmetric).
    Ok(damped_gram(a, damping)?.solve(a).transpose())
}

/// (4.9) null-space term (I - A^+ A) z, without forming the 2n x 2n projector.
pub fn null_space_project(a: &JerkMatrix, a_pinv: &JerkPinv, z: &Vec12) -> Vec12 {
    z - a_pinv * (a * z)
}

/// (4.9) u = A^+ (rhs) + (I - A^+ A) z, solved in normalised actuator units.
///
/// The thesis writes the plain Moore-Penrose inverse. Its columns mix units: an Omega_dot of one
/// (rad/s)^2/s moves the output ~3000 times less than a tilt rate of one rad/s, so the minimum-norm
/// solution makes vertical jerk by tilting, with a gain that grows as 1 / sum(sin^2 alpha) and
/// destabilises the internal tilt mode at any finite control rate. We therefore solve for
/// (Omega_dot / omega_scale, omega_alpha) with omega_scale = Omega_rest, i.e. the weighted
/// pseudo-inverse A^+_W = W^-1 A^T (A W^-1 A^T)^-1, W = diag(omega_scale^-2 I, I).
/// A u = rhs still holds exactly and the null-space term still leaves the output unchanged.
pub fn solve_allocation(
    a: &JerkMatrix,
    rhs: &Vec6,
    z: &Vec12,
    omega_scale: f64,
    damping: f64,
) -> Result<Vec12, AllocError> {
    let (a_s, z_s) = normalise(a, z, omega_scale);
    // A^+ rhs + (I - A^+ A) z = z + A^T (A A^T)^-1 (rhs - A z): one 6x6 solve, no 12x6 inverse.
    let y = damped_gram(&a_s, damping)?.solve(&(rhs - a_s * z_s));
    let mut u = z_s + a_s.transpose() * y;
    for i in 0..N {
        u[i] *= omega_scale;
    }
    Ok(u)
}

/// A S and S^-1 z with S = diag(omega_scale I_n, I_n).
pub fn normalise(a: &JerkMatrix, z: &Vec12, omega_scale: f64) -> (JerkMatrix, Vec12) {
    let mut a_s = *a;
    let mut z_s = *z;
    for i in 0..N {
        for r in 0..6 {
            a_s[(r, i)] *= omega_scale;
        }
        z_s[i] /= omega_scale;
    }
    (a_s, z_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_config;

    fn thesis() -> Geometry {
        Geometry::from_config(&default_config().unwrap().vehicle)
    }

    #[test]
    fn wrench_matrix_at_zero_tilt_matches_hand_matrix() {
        // alpha = 0: every axis is e3. Force rows: (0, 0, c_f). Torque: O_i x e3 c_f + k_i c_tau e3
        // = (L sin b_i, -L cos b_i, 0) c_f + (0, 0, k_i c_tau).
        let g = thesis();
        let a = wrench_matrix(&g, &[0.0; 6], &[1.0; 6]);
        let (cf, ct, l) = (1e-3, 1e-6, 0.5);
        let s3 = 3f64.sqrt() / 2.0;
        #[rustfmt::skip]
        let hand = DMatrix::from_row_slice(6, 6, &[
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            cf, cf, cf, cf, cf, cf,
            0.0, l * s3 * cf, l * s3 * cf, 0.0, -l * s3 * cf, -l * s3 * cf,
            -l * cf, -l * 0.5 * cf, l * 0.5 * cf, l * cf, l * 0.5 * cf, -l * 0.5 * cf,
            ct, -ct, ct, -ct, ct, -ct,
        ]);
        assert!((a - hand).abs().max() < 1e-15);
    }

    #[test]
    fn wrench_matrix_of_a_tilted_rotor_matches_hand_column() {
        // Rotor 2 (arm 60 deg) tilted 30 deg: axis = (sin60 sin30, -cos60 sin30, cos30)
        // = (0.4330, -0.25, 0.8660). O_2 = (0.25, 0.4330, 0). Spin k_2 = -1.
        let g = thesis();
        let mut alpha = [0.0; 6];
        alpha[1] = 30f64.to_radians();
        let a = wrench_matrix(&g, &alpha, &[1.0; 6]);
        let s3 = 3f64.sqrt() / 2.0;
        let axis = Vec3::new(s3 * 0.5, -0.25, s3);
        let o = Vec3::new(0.25, 0.5 * s3, 0.0);
        // O x axis by hand: (o_y a_z - 0, 0 - o_x a_z, o_x a_y - o_y a_x)
        let oxa = Vec3::new(o.y * axis.z, -o.x * axis.z, o.x * axis.y - o.y * axis.x);
        let force = axis * 1e-3;
        let torque = oxa * 1e-3 - axis * 1e-6;
        for k in 0..3 {
            assert!((a[(k, 1)] - force[k]).abs() < 1e-15);
            assert!((a[(3 + k, 1)] - torque[k]).abs() < 1e-15);
        }
    }

    #[test]
    fn jerk_model_wrench_equals_the_body_wrench() {
        let g = thesis();
        let inv = g.inertia.try_inverse().unwrap();
        let r = *nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.3).matrix();
        let rotors = RotorInputs {
            alpha: [0.1, -0.2, 0.3, 0.0, 0.05, -0.4],
            omega_sq: [3000.0, 3100.0, 3200.0, 3300.0, 3400.0, 3500.0],
            lambda: [1.0, 1.1, 1.0, 1.05, 1.0, 1.0],
            dlambda_dalpha: [0.0; 6],
        };
        let (_, f, t) = jerk_model(&g, &r, &inv, &rotors);
        let (f2, t2) = g.body_wrench(&rotors.omega_sq, &rotors.alpha, &rotors.lambda);
        assert!((f - f2).norm() < 1e-12 && (t - t2).norm() < 1e-12);
    }

    #[test]
    fn jerk_matrix_tilt_block_is_the_derivative_of_the_wrench() {
        let g = thesis();
        let inv = g.inertia.try_inverse().unwrap();
        let r = *nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.3).matrix();
        let rotors = RotorInputs {
            alpha: [0.1, -0.2, 0.3, 0.0, 0.05, -0.4],
            omega_sq: [3000.0, 3100.0, 3200.0, 3300.0, 3400.0, 3500.0],
            lambda: [1.0; 6],
            dlambda_dalpha: [0.0; 6],
        };
        let a = jerk_matrix(&g, &r, &inv, &rotors);
        // Finite difference of (R f / m, J^-1 tau) with respect to alpha_i, times Omega_i.
        let h = 1e-7;
        for i in 0..6 {
            let mut up = rotors.alpha;
            let mut dn = rotors.alpha;
            up[i] += h;
            dn[i] -= h;
            let (fu, tu) = g.body_wrench(&rotors.omega_sq, &up, &rotors.lambda);
            let (fd, td) = g.body_wrench(&rotors.omega_sq, &dn, &rotors.lambda);
            let dlin = r * (fu - fd) / (2.0 * h) / g.mass_kg;
            let dang = inv * (tu - td) / (2.0 * h);
            for k in 0..3 {
                assert!((a[(k, 6 + i)] - dlin[k]).abs() < 1e-6, "lin {i} {k}");
                assert!((a[(3 + k, 6 + i)] - dang[k]).abs() < 1e-6, "ang {i} {k}");
            }
        }
    }

    #[test]
    fn solve_allocation_equals_the_explicit_pseudo_inverse_form() {
        let g = thesis();
        let inv = g.inertia.try_inverse().unwrap();
        let r = *nalgebra::Rotation3::from_euler_angles(0.2, 0.1, -0.3).matrix();
        let rotors = RotorInputs {
            alpha: [0.3, -0.1, 0.2, 0.0, 0.1, -0.3],
            omega_sq: [3000.0, 3500.0, 2800.0, 3300.0, 3100.0, 3600.0],
            lambda: [1.0; 6],
            dlambda_dalpha: [0.0; 6],
        };
        let a = jerk_matrix(&g, &r, &inv, &rotors);
        let rhs = Vec6::new(0.3, -0.2, 1.0, 0.5, -0.4, 0.1);
        let z = Vec12::from_fn(|i, _| (i as f64 - 5.0) * 7.0);
        let u = solve_allocation(&a, &rhs, &z, 3270.0, 0.0).unwrap();
        let (a_s, z_s) = normalise(&a, &z, 3270.0);
        let p = pseudo_inverse(&a_s, 0.0).unwrap();
        let mut explicit = p * rhs + null_space_project(&a_s, &p, &z_s);
        for i in 0..N {
            explicit[i] *= 3270.0;
        }
        assert!((u - explicit).norm() < 1e-9 * explicit.norm());
        assert!((a * u - rhs).norm() < 1e-9);
    }

    #[test]
    fn raw_units_make_vertical_jerk_by_tilting_normalised_units_by_spinning() {
        // Why solve_allocation normalises: near level tilts, the raw minimum-norm solution of a
        // 1 m/s^3 vertical jerk opens the tilts (cheap in rad/s) instead of raising Omega, with a
        // tilt rate that grows as the tilts shrink; in normalised units Omega_dot does the work.
        let g = thesis();
        let inv = g.inertia.try_inverse().unwrap();
        let rhs = Vec6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        let tilt_rate = |alpha: f64, scale: f64| {
            let rotors = RotorInputs {
                alpha: [alpha, -alpha, alpha, -alpha, alpha, -alpha],
                omega_sq: [3270.0; 6],
                lambda: [1.0; 6],
                dlambda_dalpha: [0.0; 6],
            };
            let a = jerk_matrix(&g, &Mat3::identity(), &inv, &rotors);
            let u = solve_allocation(&a, &rhs, &Vec12::zeros(), scale, 0.0).unwrap();
            u.rows(N, N).norm()
        };
        // raw: ~1/sin(alpha) growth (0.05 -> 0.005 rad gives ~10x)
        let (raw_big, raw_small) = (tilt_rate(0.05, 1.0), tilt_rate(0.005, 1.0));
        assert!(
            raw_small > 5.0 * raw_big && raw_small > 1.0,
            "raw tilt rates {raw_big} {raw_small}"
        );
        // normalised: tilts barely move
        assert!(
            tilt_rate(0.005, 3270.0) < 1e-3 * raw_small,
            "{}",
            tilt_rate(0.005, 3270.0)
        );
    }

    #[test]
    fn pseudo_inverse_fails_cleanly_on_a_zero_matrix() {
        let err = pseudo_inverse(&JerkMatrix::zeros(), 0.0).unwrap_err();
        assert!(matches!(err, AllocError::RankDeficient { .. }));
    }
}
