use tiltsim::config::*;
use tiltsim::control::*;
use tiltsim::model::Vec3;
use tiltsim::sim::*;
fn main() {
    let mut c = default_config().unwrap();
    c.controller.setup = Setup::Reference;
    let start = Pose::level(Vec3::new(0.0, 0.0, 5.0), 0.0);
    let mut v = SimVehicle::hovering(&c, start).unwrap();
    let goal = Pose::level(Vec3::new(4.0, 0.0, 5.0), 0.0);
    v.set_trajectory(Trajectory::through(1.0, start, &[(goal, 8.0)]));
    for k in 0..2200 {
        v.step();
        if k >= 1000 && k % 20 == 0 || (k > 2100 && k < 2130) {
            let st = v.plant().state;
            let d = v.telemetry().controller;
            println!(
                "{k} W={:?} a={:?} cost={:.3}",
                st.omega_sq.map(|w| (w * 100.0).round() / 100.0),
                st.alpha.map(|a| (a.to_degrees() * 1000.0).round() / 1000.0),
                d.cost
            );
        }
    }
}
