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
    for k in 0..200 {
        v.run_until(SimTime::from_millis(k * 100));
        let t = v.telemetry();
        if k % 5 == 0 {
            println!(
                "t={:.1} p=({:.3},{:.3},{:.3}) ref=({:.3},{:.3}) euler={:?} W={:?} a={:?} phase={:?}",
                t.time.as_secs_f64(),
                t.p_w.x,
                t.p_w.y,
                t.p_w.z,
                t.reference.p.x,
                t.reference.p.z,
                t.q_wb.euler_angles(),
                t.rotor_speed_rad_s.map(|w| (w * w) as i64),
                t.alpha.map(|a| (a.to_degrees() * 100.0).round() / 100.0),
                t.phase
            );
        }
    }
}
