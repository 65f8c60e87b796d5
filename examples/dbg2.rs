use tiltsim::config::*;
use tiltsim::control::*;
use tiltsim::model::Vec3;
use tiltsim::sim::*;
use tiltsim::time::SimTime;
fn main() {
    let mut c = default_config().unwrap();
    c.controller.setup = Setup::Reference;
    let start = Pose::level(Vec3::new(0.0, 0.0, 5.0), 0.0);
    let mut v = SimVehicle::hovering(&c, start).unwrap();
    let goal = Pose::level(Vec3::new(4.0, 0.0, 5.0), 0.0);
    v.set_trajectory(Trajectory::through(1.0, start, &[(goal, 8.0)]));
    for k in 0..40 {
        v.run_until(SimTime::from_millis(2000 + k * 10));
        let t = v.telemetry();
        let (w, a) = v.commanded_actuators();
        let st = v.plant().state;
        println!(
            "t={:.2} ok={} v={:?} cmd_a={:?} a={:?}",
            t.time.as_secs_f64(),
            t.controller.allocation_ok,
            t.controller
                .jerk_reference
                .as_slice()
                .iter()
                .map(|x| (x * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>(),
            a.map(|x| (x.to_degrees() * 1000.0).round() / 1000.0),
            t.alpha.map(|x| (x.to_degrees() * 1000.0).round() / 1000.0)
        );
        println!("   W={:?} wcmd={:?}", st.omega_sq, w.map(|x| x * x));
    }
}
