use tiltsim::config::*;
use tiltsim::model::allocation::*;
use tiltsim::model::*;
fn main() {
    let c = default_config().unwrap();
    let g = Geometry::from_config(&c.vehicle);
    let inv = g.inertia.try_inverse().unwrap();
    let r = Mat3::identity();
    let rot = RotorInputs {
        alpha: [0.0, 0.04, 0.05, 0.0, -0.04, -0.05],
        omega_sq: [3270.0; 6],
        lambda: [1.0; 6],
        dlambda_dalpha: [0.0; 6],
    };
    let a = jerk_matrix(&g, &r, &inv, &rot);
    let svd = a.svd(false, false);
    println!("singular values {:?}", svd.singular_values.as_slice());
    let p = pseudo_inverse(&a, 1e-6).unwrap();
    println!(
        "A A+ - I max = {:e}",
        (a * p - nalgebra::SMatrix::<f64, 6, 6>::identity())
            .abs()
            .max()
    );
    println!(
        "pinv col norms {:?}",
        (0..6).map(|k| p.column(k).norm()).collect::<Vec<_>>()
    );
}
