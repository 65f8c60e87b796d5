//! Properties of the jerk-level allocation (eq. 4.8-4.9) for random tilts, speeds and attitudes.

mod common;

use common::{attitude, rotor_inputs, thesis_geometry};
use nalgebra::SMatrix;
use proptest::prelude::*;
use tiltsim::config::Allocation;
use tiltsim::model::allocation::{
    Vec6, Vec12, jerk_matrix, normalise, null_space_project, pseudo_inverse, solve_allocation,
};

fn vec6() -> impl Strategy<Value = Vec6> {
    prop::array::uniform6(-50.0f64..50.0).prop_map(Vec6::from)
}

fn vec12() -> impl Strategy<Value = Vec12> {
    prop::collection::vec(-5000.0f64..5000.0, 12).prop_map(|v| Vec12::from_column_slice(&v))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// A A^+ = I whenever A has full rank 6 (all rotors spinning), for A in the normalised
    /// units the controller inverts (1e-10) and in raw units, whose condition number is ~1e4 (1e-6).
    #[test]
    fn a_times_pseudo_inverse_is_identity(rotors in rotor_inputs(), r in attitude()) {
        let g = thesis_geometry();
        let inv = g.inertia.try_inverse().unwrap();
        let raw = jerk_matrix(&g, &r, &inv, &rotors);
        for (scale, tol) in [(3270.0, 1e-10), (1.0, 1e-6)] {
            let (a, _) = normalise(&raw, &Vec12::zeros(), scale);
            let p = pseudo_inverse(&a, 0.0).unwrap();
            let err = (a * p - SMatrix::<f64, 6, 6>::identity()).abs().max();
            prop_assert!(err < tol, "scale {scale}: |A A+ - I| = {err:e}");
        }
    }

    /// The null-space term changes no tracked output: A (I - A^+ A) z = 0, in the normalised
    /// units the controller uses and in raw units.
    #[test]
    fn null_space_term_changes_no_output(rotors in rotor_inputs(), r in attitude(), z in vec12()) {
        let g = thesis_geometry();
        let inv = g.inertia.try_inverse().unwrap();
        let a = jerk_matrix(&g, &r, &inv, &rotors);
        for scale in [1.0, 3270.0] {
            let (a_s, z_s) = normalise(&a, &z, scale);
            let p = pseudo_inverse(&a_s, 0.0).unwrap();
            let out = a_s * null_space_project(&a_s, &p, &z_s);
            prop_assert!(out.norm() < 1e-7 * (1.0 + (a_s * z_s).norm()), "A N z = {out:?}");
        }
    }

    /// P = I - A^+ A is idempotent and symmetric.
    #[test]
    fn projector_is_idempotent_and_symmetric(rotors in rotor_inputs(), r in attitude()) {
        let g = thesis_geometry();
        let inv = g.inertia.try_inverse().unwrap();
        let (a, _) = normalise(&jerk_matrix(&g, &r, &inv, &rotors), &Vec12::zeros(), 3270.0);
        let p = pseudo_inverse(&a, 0.0).unwrap();
        let proj = SMatrix::<f64, 12, 12>::identity() - p * a;
        prop_assert!((proj * proj - proj).abs().max() < 1e-9);
        prop_assert!((proj - proj.transpose()).abs().max() < 1e-9);
    }

    /// The controller's solve reproduces the requested jerk exactly, whatever z is, and the null
    /// space step never adds output.
    #[test]
    fn solve_allocation_tracks_the_jerk_reference(rotors in rotor_inputs(), r in attitude(), v in vec6(), z in vec12()) {
        let g = thesis_geometry();
        let inv = g.inertia.try_inverse().unwrap();
        let a = jerk_matrix(&g, &r, &inv, &rotors);
        let with_z = solve_allocation(&a, &v, &z, 3270.0, 0.0).unwrap();
        let without = solve_allocation(&a, &v, &Vec12::zeros(), 3270.0, 0.0).unwrap();
        prop_assert!((a * with_z - v).norm() < 1e-7 * (1.0 + v.norm()));
        prop_assert!((a * (with_z - without)).norm() < 1e-7 * (1.0 + v.norm()));
    }

    /// `allocation = "plain"` is the literal eq. 4.9: u = A^+ (v) + (I - A^+ A) z with the
    /// Moore-Penrose inverse of the raw A, here from a QR factorisation (not the code's Cholesky
    /// solve). It tracks the jerk reference as exactly as the normalised reading (A A^+ = I), and
    /// without z it is the smallest raw-norm solution, which the normalised one is not.
    #[test]
    fn plain_allocation_is_the_moore_penrose_solution(rotors in rotor_inputs(), r in attitude(), v in vec6(), z in vec12()) {
        let g = thesis_geometry();
        let inv = g.inertia.try_inverse().unwrap();
        let a = jerk_matrix(&g, &r, &inv, &rotors);
        let scale = Allocation::Plain.omega_scale(3270.0);
        prop_assert_eq!(scale, 1.0);
        // A^+ of a full-rank wide A from the QR of A^T = Q R: A^+ = Q R^-T (no Gram matrix, unlike
        // the code's Cholesky solve; nalgebra's SVD missed A A^+ = I by O(1) on some cases here)
        let qr = a.transpose().qr();
        let r_inv_t = qr.r().transpose().try_inverse().unwrap();
        let qr_pinv = qr.q() * r_inv_t;
        prop_assert!((a * qr_pinv - SMatrix::<f64, 6, 6>::identity()).norm() < 1e-6);
        let literal = qr_pinv * v + (SMatrix::<f64, 12, 12>::identity() - qr_pinv * a) * z;
        let plain = solve_allocation(&a, &v, &z, scale, 0.0).unwrap();
        prop_assert!((a * plain - v).norm() < 1e-7 * (1.0 + v.norm()), "plain misses v: {}", (a * plain - v).norm());
        prop_assert!((a * literal - v).norm() < 1e-7 * (1.0 + v.norm()), "literal misses v: {}", (a * literal - v).norm());
        prop_assert!((plain - literal).norm() < 1e-6 * (1.0 + literal.norm()), "{plain} vs {literal}");
        let min_norm = solve_allocation(&a, &v, &Vec12::zeros(), scale, 0.0).unwrap();
        let normalised = solve_allocation(&a, &v, &Vec12::zeros(), 3270.0, 0.0).unwrap();
        prop_assert!((a * normalised - v).norm() < 1e-7 * (1.0 + v.norm()));
        prop_assert!(min_norm.norm() <= normalised.norm() * (1.0 + 1e-9));
    }
}

/// Rank loss: with every rotor stopped and level tilts, A has rank 4 (no lateral force);
/// the damped solve stays finite, the undamped inverse reports the loss.
#[test]
fn rank_loss_is_reported_and_damping_keeps_the_solution_finite() {
    let g = thesis_geometry();
    let inv = g.inertia.try_inverse().unwrap();
    let rotors = tiltsim::model::allocation::RotorInputs {
        alpha: [0.0; 6],
        omega_sq: [0.0; 6],
        lambda: [1.0; 6],
        dlambda_dalpha: [0.0; 6],
    };
    let a = jerk_matrix(&g, &nalgebra::Matrix3::identity(), &inv, &rotors);
    assert!(pseudo_inverse(&a, 0.0).is_err());
    let u = solve_allocation(
        &a,
        &Vec6::new(1.0, 0.0, 1.0, 0.0, 0.0, 0.0),
        &Vec12::zeros(),
        3270.0,
        1e-6,
    )
    .expect("damping makes the Gram matrix positive definite");
    assert!(u.iter().all(|x| x.is_finite()));
    let achieved = a * u;
    assert!(
        (achieved[2] - 1.0).abs() < 1e-6,
        "vertical jerk is reachable: {achieved:?}"
    );
    assert!(
        achieved[0].abs() < 1e-12,
        "lateral jerk is not reachable with stopped rotors: {achieved:?}"
    );
}
