use tiltsim::config::*;
use tiltsim::control::*;
use tiltsim::model::Vec3;
use tiltsim::sim::*;
use tiltsim::time::SimTime;
fn run(c: &Config, label: &str) {
    let start = Pose::level(Vec3::new(0.0, 0.0, 5.0), 0.0);
    let mut v = SimVehicle::hovering(c, start).unwrap();
    let goal = Pose::level(Vec3::new(4.0, 0.0, 5.0), 0.0);
    v.set_trajectory(Trajectory::through(1.0, start, &[(goal, 8.0)]));
    let mut maxe: f64 = 0.0;
    let mut chat: f64 = 0.0;
    let mut prev = v.plant().state.alpha;
    let mut prev_d = [0.0; 6];
    for k in 0..15000 {
        v.step();
        let t = v.telemetry();
        maxe = maxe.max((t.reference.p - t.p_w).norm());
        let a = v.plant().state.alpha;
        for i in 0..6 {
            let d = a[i] - prev[i];
            if d * prev_d[i] < 0.0 && k > 100 {
                chat += 1.0;
            }
            prev_d[i] = d;
        }
        prev = a;
        if !maxe.is_finite() {
            break;
        }
    }
    println!(
        "{label}: max err {maxe:.4} sign flips {chat} final {:?}",
        v.telemetry().p_w
    );
}
fn main() {
    let mut c = default_config().unwrap();
    c.controller.setup = Setup::Reference;
    run(&c, "baseline");
    let mut c2 = c.clone();
    c2.controller.k_h_step = 0.0;
    run(&c2, "kH=0");
    let mut c3 = c.clone();
    c3.vehicle.limits.tilt_rate_max_rad_s = 100.0;
    run(&c3, "tilt rate 100");
    let mut c4 = c.clone();
    c4.vehicle.limits.rotor_accel_max_rad2_s3 = 1e7;
    run(&c4, "rotor acc 1e7");
    let mut c5 = c4.clone();
    c5.vehicle.limits.tilt_rate_max_rad_s = 100.0;
    run(&c5, "both");
}
