//! Telemetry messages built from one snapshot of the vehicle (spec sec. 3). Every number goes
//! through `convert`; times are sim time (time_boot_ms / time_usec since the start).

use mavlink::dialects::common::*;

use super::convert::{self, GeoFrame};
use super::identity;
use crate::autopilot::{FlightMode, MissionState};
use crate::control::Pose;
use crate::model::N;
use crate::physics::battery::Battery;
use crate::sim::Telemetry;
use crate::time::SimTime;

use super::streams::Stream;

/// The sensors SYS_STATUS reports present, enabled and healthy: gyro, accel, mag, baro, GPS,
/// AHRS, battery (0x1220002F without the PREARM bit).
const SENSORS: u32 = 0x0220_002F;
/// MAV_SYS_STATUS_PREARM_CHECK: MAVSDK's `is_armable`.
const PREARM_CHECK: u32 = 0x1000_0000;
/// DISTANCE_SENSOR range, cm.
const RANGE_MIN_CM: u16 = 1;
const RANGE_MAX_CM: u16 = 1000;
/// The NAMED_VALUE_FLOAT names of [`Stream::NamedValues`], one frame each.
const NAMED_VALUES: [&str; 3] = ["energy_j", "power_w", "lambda_max"];
/// ESC_STATUS carries four rotors per frame.
const ESC_FRAMES: usize = N.div_ceil(4);

/// How many frames one period of `stream` sends (what a receiver should count per period).
pub fn frames_per_period(stream: Stream) -> usize {
    match stream {
        Stream::NamedValues => NAMED_VALUES.len(),
        Stream::EscStatus => ESC_FRAMES,
        _ => 1,
    }
}

/// Where a mission stands, for MISSION_CURRENT.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionView {
    pub seq: u16,
    pub total: u16,
    pub state: MissionState,
    pub in_mission_mode: bool,
}

/// Everything the messages are built from, taken once per tick.
pub struct View<'a> {
    pub tel: &'a Telemetry,
    pub mode: FlightMode,
    pub armed: bool,
    pub landed_state: MavLandedState,
    pub home: Pose,
    pub geo: GeoFrame,
    pub battery: &'a Battery,
    pub prearm_ok: bool,
    pub mission: MissionView,
    /// Wall-clock Unix time at sim time 0, µs (SYSTEM_TIME only).
    pub unix_epoch_at_start_us: u64,
    /// For the throttle %, rad/s.
    pub rotor_speed_max_rad_s: f64,
}

fn ms(t: SimTime) -> u32 {
    (t.as_millis() & 0xFFFF_FFFF) as u32
}

fn name10(s: &str) -> mavlink::types::CharArray<10> {
    s.into()
}

pub fn statustext(warning: bool, text: &str) -> MavMessage {
    let severity = if warning {
        MavSeverity::MAV_SEVERITY_WARNING
    } else {
        MavSeverity::MAV_SEVERITY_INFO
    };
    statustext_with(severity, text)
}

/// A STATUSTEXT of any severity (cut to the 50 characters the message holds).
pub fn statustext_with(severity: MavSeverity, text: &str) -> MavMessage {
    let mut t: String = text.chars().take(50).collect();
    while t.len() > 50 {
        t.pop();
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: t.as_str().into(),
        id: 0,
        chunk_seq: 0,
    })
}

pub fn mission_current(m: &MissionView) -> MavMessage {
    let state = match m.state {
        MissionState::NoMission => {
            mavlink::dialects::common::MissionState::MISSION_STATE_NO_MISSION
        }
        MissionState::NotStarted => {
            mavlink::dialects::common::MissionState::MISSION_STATE_NOT_STARTED
        }
        MissionState::Active => mavlink::dialects::common::MissionState::MISSION_STATE_ACTIVE,
        MissionState::Paused => mavlink::dialects::common::MissionState::MISSION_STATE_PAUSED,
        MissionState::Complete => mavlink::dialects::common::MissionState::MISSION_STATE_COMPLETE,
    };
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: m.seq,
        total: if m.state == MissionState::NoMission {
            u16::MAX
        } else {
            m.total
        },
        mission_state: state,
        mission_mode: if m.in_mission_mode { 1 } else { 2 },
        mission_id: 0,
        fence_id: 0,
        rally_points_id: 0,
    })
}

pub fn home_position(v: &View) -> MavMessage {
    let g = v.geo.to_global(&v.home.p);
    let n = convert::ned_from_world(&v.home.p);
    let q = convert::quat_ned_frd(&convert::unit_quaternion(&v.home.r));
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: g.lat_e7,
        longitude: g.lon_e7,
        altitude: g.alt_mm,
        x: n[0],
        y: n[1],
        z: n[2],
        q,
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        time_usec: v.tel.time.as_micros(),
    })
}

pub fn gps_global_origin(v: &View) -> MavMessage {
    let g = v.geo.to_global(&crate::model::Vec3::zeros());
    MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
        latitude: g.lat_e7,
        longitude: g.lon_e7,
        altitude: g.alt_mm,
        time_usec: v.tel.time.as_micros(),
    })
}

/// The message(s) of one stream.
pub fn messages(stream: Stream, v: &View) -> Vec<MavMessage> {
    let t = v.tel;
    let now = t.time;
    let ned_p = convert::ned_from_world(&t.p_w);
    let ned_v = convert::ned_from_world(&t.v_w);
    let rates = convert::frd_from_body(&t.omega_b);
    let global = v.geo.to_global(&t.p_w);
    let rel_alt_mm = convert::mm(t.p_w.z - v.home.p.z);
    let msg = match stream {
        Stream::Heartbeat => identity::heartbeat(v.mode, v.armed),
        Stream::SysStatus => {
            let health = if v.prearm_ok {
                SENSORS | PREARM_CHECK
            } else {
                SENSORS
            };
            MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                onboard_control_sensors_present: MavSysStatusSensor::from_bits_retain(
                    SENSORS | PREARM_CHECK,
                ),
                onboard_control_sensors_enabled: MavSysStatusSensor::from_bits_retain(
                    SENSORS | PREARM_CHECK,
                ),
                onboard_control_sensors_health: MavSysStatusSensor::from_bits_retain(health),
                load: 100,
                voltage_battery: convert::mv(v.battery.voltage_v),
                current_battery: convert::ca(v.battery.current_a),
                battery_remaining: (v.battery.remaining() * 100.0).round() as i8,
                ..Default::default()
            })
        }
        Stream::SystemTime => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
            time_unix_usec: v.unix_epoch_at_start_us + now.as_micros(),
            time_boot_ms: ms(now),
        }),
        Stream::BatteryStatus => {
            let mut voltages = [u16::MAX; 10];
            for cell in voltages.iter_mut().take(v.battery.cells().min(10)) {
                *cell = convert::mv(v.battery.cell_voltage_v());
            }
            MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
                current_consumed: convert::mah(v.battery.charge_as),
                energy_consumed: convert::hj(v.battery.drawn_j),
                temperature: i16::MAX,
                voltages,
                current_battery: convert::ca(v.battery.current_a),
                id: 0,
                battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
                mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
                battery_remaining: (v.battery.remaining() * 100.0).round() as i8,
                time_remaining: 0,
                charge_state: MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK,
                ..Default::default()
            })
        }
        Stream::GpsRawInt => MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec: now.as_micros(),
            lat: global.lat_e7,
            lon: global.lon_e7,
            alt: global.alt_mm,
            eph: 50,
            epv: 80,
            vel: convert::cm_s(t.v_w.xy().norm()).max(0) as u16,
            cog: u16::MAX,
            fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
            satellites_visible: 16,
            alt_ellipsoid: global.alt_mm,
            h_acc: 500,
            v_acc: 800,
            vel_acc: 100,
            hdg_acc: 0,
            yaw: 0,
        }),
        Stream::GlobalPositionInt => MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: ms(now),
            lat: global.lat_e7,
            lon: global.lon_e7,
            alt: global.alt_mm,
            relative_alt: rel_alt_mm,
            vx: convert::cm_s(ned_v[0] as f64),
            vy: convert::cm_s(ned_v[1] as f64),
            vz: convert::cm_s(ned_v[2] as f64),
            hdg: convert::heading_cdeg(&t.q_wb),
        }),
        Stream::LocalPositionNed => MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms(now),
            x: ned_p[0],
            y: ned_p[1],
            z: ned_p[2],
            vx: ned_v[0],
            vy: ned_v[1],
            vz: ned_v[2],
        }),
        Stream::Attitude => {
            let (roll, pitch, yaw) = convert::euler_ned(&t.q_wb);
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms(now),
                roll,
                pitch,
                yaw,
                rollspeed: rates[0],
                pitchspeed: rates[1],
                yawspeed: rates[2],
            })
        }
        Stream::AttitudeQuaternion => {
            let q = convert::quat_ned_frd(&t.q_wb);
            MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                time_boot_ms: ms(now),
                q1: q[0],
                q2: q[1],
                q3: q[2],
                q4: q[3],
                rollspeed: rates[0],
                pitchspeed: rates[1],
                yawspeed: rates[2],
                repr_offset_q: [0.0; 4],
            })
        }
        Stream::ExtendedSysState => MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: v.landed_state,
        }),
        Stream::HomePosition => home_position(v),
        Stream::VfrHud => MavMessage::VFR_HUD(VFR_HUD_DATA {
            airspeed: t.v_w.norm() as f32,
            groundspeed: t.v_w.xy().norm() as f32,
            alt: (v.geo.alt_amsl_m + t.p_w.z) as f32,
            climb: t.v_w.z as f32,
            heading: convert::heading_deg(&t.q_wb),
            throttle: throttle_percent(v),
        }),
        Stream::Altitude => MavMessage::ALTITUDE(ALTITUDE_DATA {
            time_usec: now.as_micros(),
            altitude_monotonic: (v.geo.alt_amsl_m + t.p_w.z) as f32,
            altitude_amsl: (v.geo.alt_amsl_m + t.p_w.z) as f32,
            altitude_local: t.p_w.z as f32,
            altitude_relative: (t.p_w.z - v.home.p.z) as f32,
            altitude_terrain: t.distance_below_m as f32,
            bottom_clearance: t.distance_below_m as f32,
        }),
        Stream::MissionCurrent => mission_current(&v.mission),
        Stream::PositionTargetLocalNed => {
            let r = &t.reference;
            let (p, vel, a) = (
                convert::ned_from_world(&r.p),
                convert::ned_from_world(&r.v),
                convert::ned_from_world(&r.a),
            );
            let yaw = convert::yaw_ned_from_world(
                nalgebra::Rotation3::from_matrix_unchecked(r.r)
                    .euler_angles()
                    .2,
            );
            MavMessage::POSITION_TARGET_LOCAL_NED(POSITION_TARGET_LOCAL_NED_DATA {
                time_boot_ms: ms(now),
                x: p[0],
                y: p[1],
                z: p[2],
                vx: vel[0],
                vy: vel[1],
                vz: vel[2],
                afx: a[0],
                afy: a[1],
                afz: a[2],
                yaw: yaw as f32,
                yaw_rate: 0.0,
                type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            })
        }
        Stream::AttitudeTarget => {
            let r = &t.reference;
            let q = convert::quat_ned_frd(&convert::unit_quaternion(&r.r));
            let w = convert::frd_from_body(&r.omega);
            MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                time_boot_ms: ms(now),
                q,
                body_roll_rate: w[0],
                body_pitch_rate: w[1],
                body_yaw_rate: w[2],
                thrust: throttle_percent(v) as f32 / 100.0,
                type_mask: AttitudeTargetTypemask::empty(),
            })
        }
        Stream::DistanceSensor => MavMessage::DISTANCE_SENSOR(DISTANCE_SENSOR_DATA {
            time_boot_ms: ms(now),
            min_distance: RANGE_MIN_CM,
            max_distance: RANGE_MAX_CM,
            current_distance: convert::cm_u16(t.distance_below_m).clamp(RANGE_MIN_CM, RANGE_MAX_CM),
            mavtype: MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER,
            id: 0,
            orientation: MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270,
            covariance: 0,
            horizontal_fov: 0.0,
            vertical_fov: 0.0,
            quaternion: [0.0; 4],
            signal_quality: 100,
        }),
        Stream::ActuatorOutputStatus => {
            let mut actuator = [0.0f32; 32];
            for i in 0..N {
                actuator[i] = t.rotor_speed_rad_s[i] as f32;
                actuator[N + i] = t.alpha[i] as f32;
            }
            MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA {
                time_usec: now.as_micros(),
                active: (2 * N) as u32,
                actuator,
            })
        }
        Stream::EscStatus => {
            return (0..ESC_FRAMES)
                .map(|block| {
                    let mut rpm = [0i32; 4];
                    for (k, r) in rpm.iter_mut().enumerate() {
                        if let Some(w) = t.rotor_speed_rad_s.get(block * 4 + k) {
                            *r = convert::rpm(*w);
                        }
                    }
                    MavMessage::ESC_STATUS(ESC_STATUS_DATA {
                        time_usec: now.as_micros(),
                        rpm,
                        voltage: [v.battery.voltage_v as f32; 4],
                        current: [(v.battery.current_a / N as f64) as f32; 4],
                        index: (block * 4) as u8,
                    })
                })
                .collect();
        }
        Stream::NamedValues => {
            let lambda_max = t.lambda.iter().copied().fold(1.0, f64::max);
            return NAMED_VALUES
                .into_iter()
                .zip([t.energy_j, t.power_w, lambda_max])
                .map(|(name, value)| {
                    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                        time_boot_ms: ms(now),
                        value: value as f32,
                        name: name10(name),
                    })
                })
                .collect();
        }
        Stream::Proximity => {
            let mut data = [0.0f32; 58];
            for i in 0..N {
                data[i] = t.lambda[i] as f32;
                data[N + i] = t.rotor_height_m[i] as f32;
                data[2 * N + i] = t.alpha[i] as f32;
            }
            MavMessage::DEBUG_FLOAT_ARRAY(DEBUG_FLOAT_ARRAY_DATA {
                time_usec: now.as_micros(),
                array_id: 1,
                name: name10("proximity"),
                data,
            })
        }
    };
    vec![msg]
}

/// Mean rotor speed relative to the maximum, %.
fn throttle_percent(v: &View) -> u16 {
    let mean = v.tel.rotor_speed_rad_s.iter().sum::<f64>() / N as f64;
    (mean / v.rotor_speed_max_rad_s.max(1.0) * 100.0)
        .round()
        .clamp(0.0, 100.0) as u16
}
