//! `flight.mcap`: a flight log in Foxglove's standard schemas, so that Foxglove, Lichtblick and
//! PlotJuggler show it with nothing of ours installed. It is made from the flight log (the
//! CSV's rows), so the two always agree. Log times are sim time (nanoseconds from
//! t = 0, which a viewer shows as 1970-01-01). Frames are the thesis' W (x North, y West, z Up)
//! and B (x Forward, y Left, z Up), as everywhere below the MAVLink boundary.
//!
//! Topics:
//! * `/tf` (`foxglove.FrameTransforms`): `world` -> `body`, `body` -> `rotor_i` (the hub, turned
//!   by alpha_i about its arm, eq. 2.1);
//! * `/scene` (`foxglove.SceneUpdate`): the body, each rotor's disk in its tilted frame and a
//!   thrust arrow along the disk axis scaled by the thrust and coloured by lambda_i (grey at 1,
//!   red at the largest ratio of the log so far);
//! * `/rotors` (JSON): Omega_i (rad/s), alpha_i (rad), lambda_i, thrust_i (N), one array each;
//! * `/vehicle` (JSON): power (W), energy (J), position and attitude error against the reference.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, Pose,
    Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3,
};
use foxglove::{
    Channel, Context, McapWriter, McapWriterHandle, PartialMetadata, RawChannel, Schema,
};
use nalgebra::{Rotation3, UnitQuaternion};

use super::reader::FlightLog;
use crate::model::{Geometry, Vec3};

/// Topics of a recording, in the order of the module documentation.
pub const TOPICS: [&str; 4] = ["/tf", "/scene", "/rotors", "/vehicle"];

/// How often the scene (the heaviest message) is written, Hz; the others go at the log rate.
pub const SCENE_RATE_HZ: f64 = 20.0;

/// One row of a flight, as recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct McapSample {
    pub t_s: f64,
    pub p_w: Vec3,
    pub q_wb: UnitQuaternion<f64>,
    pub omega_rad_s: Vec<f64>,
    pub alpha_rad: Vec<f64>,
    pub lambda: Vec<f64>,
    pub power_w: f64,
    pub energy_j: f64,
    pub p_ref_w: Vec3,
    pub r_ref: Rotation3<f64>,
}

impl McapSample {
    /// Every row of a flight log of `n` rotors (the simulator's CSV columns).
    pub fn rows_of(log: &FlightLog, n: usize) -> Result<Vec<McapSample>, RecordingError> {
        let col = |name: &str| {
            log.column(name)
                .ok_or_else(|| RecordingError(format!("{}: no column {name}", log.file)))
        };
        let rotors = |prefix: &str| {
            log.rotor_columns(prefix, n).ok_or_else(|| {
                RecordingError(format!("{}: no column {prefix}_1..{prefix}_{n}", log.file))
            })
        };
        let [t, x, y, z, qw, qx, qy, qz] = ["t", "x", "y", "z", "qw", "qx", "qy", "qz"].map(col);
        let [e, pw, xd, yd, zd, roll, pitch, yaw] = [
            "energy", "power", "x_d", "y_d", "z_d", "roll_d", "pitch_d", "yaw_d",
        ]
        .map(col);
        let (t, x, y, z, qw, qx, qy, qz) = (t?, x?, y?, z?, qw?, qx?, qy?, qz?);
        let (e, pw, xd, yd, zd, roll, pitch, yaw) = (e?, pw?, xd?, yd?, zd?, roll?, pitch?, yaw?);
        let (omega, alpha, lambda) = (rotors("omega")?, rotors("alpha")?, rotors("lambda")?);
        let per = |c: &[&[f64]], k: usize| c.iter().map(|v| v[k]).collect::<Vec<f64>>();
        Ok((0..log.len())
            .map(|k| McapSample {
                t_s: t[k],
                p_w: Vec3::new(x[k], y[k], z[k]),
                q_wb: UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    qw[k], qx[k], qy[k], qz[k],
                )),
                omega_rad_s: per(&omega, k),
                alpha_rad: per(&alpha, k),
                lambda: per(&lambda, k),
                power_w: pw[k],
                energy_j: e[k],
                p_ref_w: Vec3::new(xd[k], yd[k], zd[k]),
                r_ref: Rotation3::from_euler_angles(roll[k], pitch[k], yaw[k]),
            })
            .collect())
    }
}

impl McapSample {
    /// The sample of a live vehicle's telemetry.
    pub fn of_telemetry(tel: &crate::msg::Telemetry, n: usize) -> McapSample {
        McapSample {
            t_s: tel.time.as_secs_f64(),
            p_w: tel.p_w,
            q_wb: tel.q_wb,
            omega_rad_s: tel.rotor_speed_rad_s[..n].to_vec(),
            alpha_rad: tel.alpha[..n].to_vec(),
            lambda: tel.lambda[..n].to_vec(),
            power_w: tel.power_w,
            energy_j: tel.energy_j,
            p_ref_w: tel.reference.p,
            r_ref: Rotation3::from_matrix_unchecked(tel.reference.r),
        }
    }
}

/// Writes `log` (a flight of the vehicle `geom`) to `path` as MCAP.
pub fn write_flight_log(
    log: &FlightLog,
    geom: &Geometry,
    path: &Path,
) -> Result<(), RecordingError> {
    let mut rec = McapRecorder::create(path, geom)?;
    for s in McapSample::rows_of(log, geom.rotor_count())? {
        rec.record(&s);
    }
    rec.close()
}

#[derive(Debug, thiserror::Error)]
#[error("flight.mcap: {0}")]
pub struct RecordingError(String);

impl From<foxglove::FoxgloveError> for RecordingError {
    fn from(e: foxglove::FoxgloveError) -> Self {
        RecordingError(e.to_string())
    }
}

/// The flight's Foxglove channels on one context: whatever sinks the context has (an MCAP file,
/// a live WebSocket server) receive what [`FlightChannels::publish`] logs. Each owner makes its
/// own context, so runs in parallel threads do not share channels.
pub struct FlightChannels {
    /// Kept alive: channels reach the sinks through it.
    context: Arc<Context>,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    rotors: Arc<RawChannel>,
    vehicle: Arc<RawChannel>,
    geom: Geometry,
    next_scene_s: f64,
    max_lambda: f64,
}

const ROTORS_SCHEMA: &str = r#"{"type":"object","properties":{
"omega_rad_s":{"type":"array","items":{"type":"number"}},
"alpha_rad":{"type":"array","items":{"type":"number"}},
"lambda":{"type":"array","items":{"type":"number"}},
"thrust_n":{"type":"array","items":{"type":"number"}}}}"#;

const VEHICLE_SCHEMA: &str = r#"{"type":"object","properties":{
"power_w":{"type":"number"},"energy_j":{"type":"number"},
"position_error_m":{"type":"number"},"attitude_error_rad":{"type":"number"}}}"#;

fn json_channel(
    ctx: &Arc<Context>,
    topic: &str,
    name: &str,
    schema: &'static str,
) -> Result<Arc<RawChannel>, RecordingError> {
    Ok(ctx
        .channel_builder(topic)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.as_bytes()))
        .build_raw()?)
}

/// An open recording.
pub struct McapRecorder {
    channels: FlightChannels,
    writer: McapWriterHandle<BufWriter<File>>,
}

impl McapRecorder {
    /// Creates `path` (overwriting it) for a vehicle of geometry `geom`.
    pub fn create(path: &Path, geom: &Geometry) -> Result<McapRecorder, RecordingError> {
        let file = File::create(path)
            .map_err(|e| RecordingError(format!("cannot create {}: {e}", path.display())))?;
        let channels = FlightChannels::new(geom)?;
        let writer = McapWriter::new()
            .context(channels.context())
            .create(BufWriter::new(file))?;
        Ok(McapRecorder { channels, writer })
    }

    /// Writes one sample (call at the log rate; the scene is thinned to [`SCENE_RATE_HZ`]).
    pub fn record(&mut self, s: &McapSample) {
        self.channels.publish(s);
    }

    /// Flushes and closes the file.
    pub fn close(self) -> Result<(), RecordingError> {
        self.writer.close()?;
        Ok(())
    }
}

impl FlightChannels {
    /// The channels on a new context of their own.
    pub fn new(geom: &Geometry) -> Result<FlightChannels, RecordingError> {
        let ctx = Context::new();
        Ok(FlightChannels {
            context: ctx.clone(),
            tf: ctx.channel_builder("/tf").build(),
            scene: ctx.channel_builder("/scene").build(),
            rotors: json_channel(&ctx, "/rotors", "tiltsim.Rotors", ROTORS_SCHEMA)?,
            vehicle: json_channel(&ctx, "/vehicle", "tiltsim.Vehicle", VEHICLE_SCHEMA)?,
            geom: geom.clone(),
            next_scene_s: 0.0,
            max_lambda: 1.0,
        })
    }

    /// The context to attach sinks to.
    pub fn context(&self) -> &Arc<Context> {
        &self.context
    }

    /// Logs one sample to every sink (the scene thinned to [`SCENE_RATE_HZ`]).
    pub fn publish(&mut self, s: &McapSample) {
        let nanos = (s.t_s.max(0.0) * 1e9).round() as u64;
        let at = PartialMetadata {
            log_time: Some(nanos),
        };
        let stamp = Some(Timestamp::new(
            (nanos / 1_000_000_000) as u32,
            (nanos % 1_000_000_000) as u32,
        ));
        // eq. 2.6 with lambda: T_i = c_f lambda_i w_i^2
        let thrust: Vec<f64> = (0..s.omega_rad_s.len())
            .map(|i| self.geom.c_f * s.lambda[i] * s.omega_rad_s[i].powi(2))
            .collect();
        self.tf.log_with_meta(&self.transforms(s, stamp), at);
        let rotors = serde_json::json!({
            "omega_rad_s": s.omega_rad_s,
            "alpha_rad": s.alpha_rad,
            "lambda": s.lambda,
            "thrust_n": thrust,
        });
        self.rotors.log_with_meta(rotors.to_string().as_bytes(), at);
        let vehicle = serde_json::json!({
            "power_w": s.power_w,
            "energy_j": s.energy_j,
            "position_error_m": (s.p_ref_w - s.p_w).norm(),
            "attitude_error_rad": s.r_ref.rotation_to(&s.q_wb.to_rotation_matrix()).angle(),
        });
        self.vehicle
            .log_with_meta(vehicle.to_string().as_bytes(), at);
        if s.t_s + 1e-9 >= self.next_scene_s {
            self.next_scene_s += 1.0 / SCENE_RATE_HZ;
            self.max_lambda = s.lambda.iter().copied().fold(self.max_lambda, f64::max);
            self.scene
                .log_with_meta(&self.scene_update(s, &thrust, stamp), at);
        }
    }

    /// Rotor i's frame in B: at its hub, z along its tilted axis a_i (Rz(arm) Rx(alpha_i) e_z).
    fn rotor_frame(&self, i: usize, alpha_rad: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vec3::z_axis(), self.geom.arm_angle_rad[i])
            * UnitQuaternion::from_axis_angle(&Vec3::x_axis(), alpha_rad)
    }

    fn transforms(&self, tel: &McapSample, stamp: Option<Timestamp>) -> FrameTransforms {
        let frame =
            |parent: &str, child: String, p: &Vec3, q: &UnitQuaternion<f64>| FrameTransform {
                timestamp: stamp,
                parent_frame_id: parent.to_string(),
                child_frame_id: child,
                translation: Some(vector(p)),
                rotation: Some(quaternion(q)),
            };
        let mut transforms = vec![frame("world", "body".into(), &tel.p_w, &tel.q_wb)];
        for i in 0..tel.alpha_rad.len() {
            transforms.push(frame(
                "body",
                format!("rotor_{}", i + 1),
                &self.geom.rotor_pos_b[i],
                &self.rotor_frame(i, tel.alpha_rad[i]),
            ));
        }
        FrameTransforms { transforms }
    }

    fn scene_update(
        &self,
        tel: &McapSample,
        thrust: &[f64],
        stamp: Option<Timestamp>,
    ) -> SceneUpdate {
        let grey = Color {
            r: 0.6,
            g: 0.6,
            b: 0.65,
            a: 1.0,
        };
        let arm = self
            .geom
            .rotor_pos_b
            .iter()
            .map(|p| p.norm())
            .fold(0.0, f64::max);
        let mut entities = vec![SceneEntity {
            timestamp: stamp,
            frame_id: "body".into(),
            id: "body".into(),
            frame_locked: true,
            cubes: vec![CubePrimitive {
                pose: Some(pose(&Vec3::zeros(), &UnitQuaternion::identity())),
                size: Some(Vector3 {
                    x: 0.6 * arm,
                    y: 0.6 * arm,
                    z: 0.08,
                }),
                color: Some(grey),
            }],
            ..Default::default()
        }];
        // Foxglove's arrow points along its pose's +x: turn x onto the disk axis z
        let x_to_z = UnitQuaternion::from_axis_angle(&Vec3::y_axis(), -std::f64::consts::FRAC_PI_2);
        let weight_per_rotor =
            self.geom.mass_kg * self.geom.gravity / self.geom.rotor_count() as f64;
        for (i, t) in thrust.iter().enumerate() {
            // grey at lambda = 1, red at the largest lambda seen
            let k = ((tel.lambda[i] - 1.0) / (self.max_lambda - 1.0).max(1e-6)).clamp(0.0, 1.0);
            let colour = Color {
                r: 0.6 + 0.4 * k,
                g: 0.6 * (1.0 - k),
                b: 0.65 * (1.0 - k),
                a: 0.9,
            };
            let r = self.geom.radius_m;
            entities.push(SceneEntity {
                timestamp: stamp,
                frame_id: format!("rotor_{}", i + 1),
                id: format!("rotor_{}", i + 1),
                frame_locked: true,
                cylinders: vec![CylinderPrimitive {
                    pose: Some(pose(&Vec3::zeros(), &UnitQuaternion::identity())),
                    size: Some(Vector3 {
                        x: 2.0 * r,
                        y: 2.0 * r,
                        z: 0.01,
                    }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(Color { a: 0.35, ..colour }),
                }],
                // 0.3 m of arrow per rotor share of the weight
                arrows: vec![ArrowPrimitive {
                    pose: Some(pose(&Vec3::zeros(), &x_to_z)),
                    shaft_length: 0.3 * t / weight_per_rotor.max(1e-9),
                    shaft_diameter: 0.01,
                    head_length: 0.04,
                    head_diameter: 0.03,
                    color: Some(colour),
                }],
                ..Default::default()
            });
        }
        SceneUpdate {
            deletions: vec![],
            entities,
        }
    }
}

fn vector(v: &Vec3) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn pose(p: &Vec3, q: &UnitQuaternion<f64>) -> Pose {
    Pose {
        position: Some(vector(p)),
        orientation: Some(quaternion(q)),
    }
}
