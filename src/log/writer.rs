//! Writes telemetry snapshots as flight-log rows. Floats use Rust's shortest round-trip
//! formatting, so the same run gives the same bytes.

use std::io::{self, Write};

use crate::model::N;
use crate::msg::Telemetry;

/// A flight-log writer over any `Write`.
pub struct FlightLogWriter<W: Write> {
    out: W,
    line: String,
}

/// Column names, in the order [`FlightLogWriter::write_row`] writes them.
pub fn columns() -> Vec<String> {
    let mut c: Vec<String> = [
        "t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz", "ax", "ay",
        "az",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let per_rotor = [
        "omega",
        "alpha",
        "lambda",
        "d_surface",
        "omega_cmd",
        "alpha_cmd",
    ];
    for name in per_rotor {
        for i in 1..=N {
            c.push(format!("{name}_{i}"));
        }
    }
    for s in [
        "energy", "power", "x_d", "y_d", "z_d", "roll_d", "pitch_d", "yaw_d",
    ] {
        c.push(s.to_string());
    }
    c
}

/// Shortest round-trip decimal of `x` (deterministic); `nan` for a missing value, as the format
/// says. Integral values are written without a trailing ".0".
fn push_float(out: &mut String, buf: &mut ryu::Buffer, x: f64) {
    if !x.is_finite() {
        out.push_str("nan");
        return;
    }
    let s = buf.format_finite(x);
    out.push_str(s.strip_suffix(".0").unwrap_or(s));
}

impl<W: Write> FlightLogWriter<W> {
    /// Writes the metadata lines and the header. `metadata` never names the plant's effects.
    pub fn new(mut out: W, metadata: &[(&str, String)]) -> io::Result<FlightLogWriter<W>> {
        writeln!(out, "# tiltsim flight log v1")?;
        for (k, v) in metadata {
            writeln!(out, "# {k}: {v}")?;
        }
        writeln!(out, "{}", columns().join(","))?;
        Ok(FlightLogWriter {
            out,
            line: String::with_capacity(1024),
        })
    }

    pub fn write_row(
        &mut self,
        t: &Telemetry,
        omega_cmd: &[f64; N],
        alpha_cmd: &[f64; N],
    ) -> io::Result<()> {
        let l = &mut self.line;
        l.clear();
        let q = t.q_wb.quaternion();
        let (roll_d, pitch_d, yaw_d) =
            nalgebra::Rotation3::from_matrix_unchecked(t.reference.r).euler_angles();
        let head = [
            t.time.as_secs_f64(),
            t.p_w.x,
            t.p_w.y,
            t.p_w.z,
            t.v_w.x,
            t.v_w.y,
            t.v_w.z,
            q.w,
            q.i,
            q.j,
            q.k,
            t.gyro_b.x,
            t.gyro_b.y,
            t.gyro_b.z,
            t.specific_force_b.x,
            t.specific_force_b.y,
            t.specific_force_b.z,
        ];
        let mut first = true;
        let mut fmt = ryu::Buffer::new();
        let mut push = |l: &mut String, x: f64| {
            if !first {
                l.push(',');
            }
            first = false;
            push_float(l, &mut fmt, x);
        };
        for x in head {
            push(l, x);
        }
        for group in [
            &t.rotor_speed_rad_s,
            &t.alpha,
            &t.lambda,
            &t.rotor_height_m,
            omega_cmd,
            alpha_cmd,
        ] {
            for x in group.iter() {
                push(l, *x);
            }
        }
        for x in [
            t.energy_j,
            t.power_w,
            t.reference.p.x,
            t.reference.p.y,
            t.reference.p.z,
            roll_d,
            pitch_d,
            yaw_d,
        ] {
            push(l, x);
        }
        l.push('\n');
        self.out.write_all(l.as_bytes())
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}
