mod common;
use common::ident::*;
use tiltsim::config::Setup;

#[test]
#[ignore]
fn debug_noise_only() {
    for m in [
        speed_ramps(),
        climbs(),
        tilt_changes(),
        heights_under(3.0),
        heights_over_ground(),
    ] {
        let config = truth("");
        let log = fly_log(&config, &m, Setup::Reference);
        let r = identify(&format!("dbg-{}", m.name), &[log], &config);
        eprintln!("== {}", m.name);
        show(&r);
        eprintln!("  noise {:?}", r.noise.residual);
    }
}

#[test]
#[ignore]
fn debug_dump_tilt_changes() {
    let config = truth("");
    let m = tilt_changes();
    let mut csv = Vec::new();
    let r = tiltsim::sim::scenario::fly(&config, &m, Setup::Reference, Some(&mut csv)).unwrap();
    eprintln!("{:?}", r.summary);
    std::fs::write("/tmp/idt/tilt.csv", csv).unwrap();
}

#[test]
#[ignore]
fn debug_rate_limit() {
    use tiltsim::ident::candidates::{Library, Term};
    use tiltsim::ident::residual::FitData;
    let config = truth("[plant.unmodelled.tilt_servo]\nrotor = 5\nrate_limit_rad_s = 3.0\n");
    let log = fly_log(&config, &tilt_changes(), Setup::Reference);
    let signals = tiltsim::ident::read_signals(&[log], &config.vehicle).unwrap();
    let geom = tiltsim::model::Geometry::from_config(&config.vehicle);
    let data = FitData::build(&signals, &geom, tiltsim::ident::layout(&Default::default()));
    let lib = Library::new(&data);
    for r in [1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 6.0] {
        let c = lib.columns(
            &Term::TiltRateLimit(4),
            &[r],
            &tiltsim::model::Vec3::zeros(),
        );
        let col = c.fixed.unwrap();
        let mut sse = 0.0;
        let mut sse0 = 0.0;
        for p in 0..data.len() {
            for a in 0..6 {
                let y = data.y[p][a] * data.weights[a];
                let x = col.at(p, a);
                sse += (y - x).powi(2);
                sse0 += y * y;
            }
        }
        eprintln!("rate {r}: sse {sse:.1} vs nominal {sse0:.1}");
    }
    // how often does the command exceed 3 rad/s?
    let s = &signals[0];
    let mut fast = 0;
    let mut maxr: f64 = 0.0;
    for k in 1..s.len() {
        let d = (s.alpha[k * 6 + 4] - s.alpha[(k - 1) * 6 + 4]).abs() / (s.t[k] - s.t[k - 1]);
        maxr = maxr.max(d);
        if d > 3.0 {
            fast += 1;
        }
    }
    eprintln!(
        "samples over 3 rad/s: {fast} of {}, max rate {maxr:.2}",
        s.len()
    );
}
