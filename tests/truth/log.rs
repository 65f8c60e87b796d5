//! Sensors and the CSV writer of the flight-log format (`../shared/flight-log.md`, version 1).

use nalgebra::{UnitQuaternion, Vector3};

/// One logged sample (already with sensor noise).
#[derive(Clone, Debug)]
pub struct Row {
    pub t_s: f64,
    pub p: Vector3<f64>,
    pub v: Vector3<f64>,
    pub q: UnitQuaternion<f64>,
    pub w: Vector3<f64>,
    pub accel: Option<Vector3<f64>>,
    pub rotor_speed_rad_s: Option<Vec<f64>>,
    pub thrust_n: Option<Vec<f64>>,
    pub alpha_rad: Option<Vec<f64>>,
    pub lambda: Option<Vec<f64>>,
    pub d_surface_m: Option<Vec<f64>>,
}

fn push_list(h: &mut Vec<String>, name: &str, n: usize) {
    h.extend((1..=n).map(|i| format!("{name}_{i}")));
}

/// CSV text: metadata, header, rows. Column groups present in the first row are written.
pub fn to_csv(rows: &[Row], source: &str) -> String {
    let first = &rows[0];
    let mut h: Vec<String> = [
        "t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if first.accel.is_some() {
        h.extend(["ax", "ay", "az"].iter().map(|s| s.to_string()));
    }
    let lists = |r: &Row| -> Vec<(&'static str, Option<Vec<f64>>)> {
        vec![
            ("omega", r.rotor_speed_rad_s.clone()),
            ("thrust", r.thrust_n.clone()),
            ("alpha", r.alpha_rad.clone()),
            ("lambda", r.lambda.clone()),
            ("d_surface", r.d_surface_m.clone()),
        ]
    };
    for (name, l) in lists(first) {
        if let Some(l) = l {
            push_list(&mut h, name, l.len());
        }
    }
    let mut out = format!("# source: tests/truth (independent truth plant) {source}\n");
    out += &h.join(",");
    out.push('\n');
    for r in rows {
        let mut c: Vec<f64> = vec![r.t_s];
        c.extend(r.p.iter());
        c.extend(r.v.iter());
        c.extend([r.q.w, r.q.i, r.q.j, r.q.k]);
        c.extend(r.w.iter());
        if let Some(a) = r.accel {
            c.extend(a.iter());
        }
        for (_, l) in lists(r) {
            if let Some(l) = l {
                c.extend(l);
            }
        }
        let cells: Vec<String> = c.iter().map(|x| format!("{x}")).collect();
        out += &cells.join(",");
        out.push('\n');
    }
    out
}
