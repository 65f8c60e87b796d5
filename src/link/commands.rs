//! COMMAND_LONG / COMMAND_INT -> a typed [`Request`] in thesis frames (spec sec. 5). Pure: the
//! vehicle executes the request and answers with the COMMAND_ACK.

use super::codec::RawCommand;
use super::convert::{GeoFrame, yaw_world_from_ned};
use super::identity::{RequestedMode, mode_from_px4};
use crate::model::{N, Vec3};
use crate::sim::fault::Fault;

/// MAV_CMD ids this vehicle knows (common.xml numbers).
pub mod id {
    pub const NAV_LOITER_UNLIM: u16 = 17;
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    pub const NAV_LAND: u16 = 21;
    pub const NAV_TAKEOFF: u16 = 22;
    pub const DO_SET_MODE: u16 = 176;
    pub const DO_CHANGE_SPEED: u16 = 178;
    pub const DO_SET_HOME: u16 = 179;
    pub const DO_FLIGHTTERMINATION: u16 = 185;
    pub const DO_REPOSITION: u16 = 192;
    pub const DO_SET_MISSION_CURRENT: u16 = 224;
    pub const PREFLIGHT_REBOOT_SHUTDOWN: u16 = 246;
    pub const MISSION_START: u16 = 300;
    pub const COMPONENT_ARM_DISARM: u16 = 400;
    pub const INJECT_FAILURE: u16 = 420;
    pub const GET_MESSAGE_INTERVAL: u16 = 510;
    pub const SET_MESSAGE_INTERVAL: u16 = 511;
    pub const REQUEST_MESSAGE: u16 = 512;
    pub const REQUEST_AUTOPILOT_CAPABILITIES: u16 = 520;
}

/// ARM_DISARM param2 that forces arming/disarming (MAVSDK `arm_force`, `kill`).
const FORCE_MAGIC: f32 = 21196.0;
/// AUTOPILOT_VERSION message id, for REQUEST_AUTOPILOT_CAPABILITIES.
const AUTOPILOT_VERSION_ID: u32 = 148;
const MAV_FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
const MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: u8 = 6;
/// FAILURE_UNIT and FAILURE_TYPE values of common.xml that map onto the sim's faults.
const FAILURE_UNIT_SYSTEM_MOTOR: f32 = 101.0;
const FAILURE_UNIT_SYSTEM_SERVO: f32 = 102.0;
const FAILURE_TYPE_OFF: f32 = 1.0;
const FAILURE_TYPE_STUCK: f32 = 2.0;

/// MAV_CMD_INJECT_FAILURE decoded: what fails, on which rotors (bit i = rotor i, 0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Injection {
    /// SYSTEM_MOTOR + OFF: the motors stop.
    MotorsOff(u8),
    /// SYSTEM_SERVO + STUCK: the tilt servos freeze where they are.
    ServosStuck(u8),
    /// A unit or type the sim has no fault for (sensors, battery, FAILURE_TYPE_OK, ...).
    Unsupported,
    /// An instance that does not exist (param3 > rotor count, or a bad param4 bitmask).
    NoSuchInstance,
}

impl Injection {
    /// The sim faults to strike (none for the refusals).
    pub fn faults(self) -> Vec<Fault> {
        let (mask, stuck) = match self {
            Injection::MotorsOff(m) => (m, false),
            Injection::ServosStuck(m) => (m, true),
            Injection::Unsupported | Injection::NoSuchInstance => return Vec::new(),
        };
        (0..N)
            .filter(|i| mask & (1 << i) != 0)
            .map(|rotor| {
                if stuck {
                    Fault::TiltStuck {
                        rotor,
                        angle_rad: None,
                    }
                } else {
                    Fault::RotorFailure { rotor }
                }
            })
            .collect()
    }
}

/// param3 instance (1-based, 0 = all) or, when NaN, param4 bitmask (bit 0 = first instance).
fn failure_instances(p3: f32, p4: f32) -> Option<u8> {
    let all = (1u16 << N) - 1;
    let mask = if p3.is_nan() {
        (p4.fract() == 0.0 && p4 >= 1.0 && p4 <= all as f32).then_some(p4 as u16)?
    } else if p3 == 0.0 {
        all
    } else if p3.fract() == 0.0 && p3 >= 1.0 && p3 <= N as f32 {
        1 << (p3 as u16 - 1)
    } else {
        return None;
    };
    u8::try_from(mask).ok()
}

fn injection(c: &RawCommand) -> Injection {
    let make = match (c.p[0], c.p[1]) {
        (FAILURE_UNIT_SYSTEM_MOTOR, FAILURE_TYPE_OFF) => Injection::MotorsOff,
        (FAILURE_UNIT_SYSTEM_SERVO, FAILURE_TYPE_STUCK) => Injection::ServosStuck,
        _ => return Injection::Unsupported,
    };
    failure_instances(c.p[2], c.p[3]).map_or(Injection::NoSuchInstance, make)
}

/// What a command asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    Arm {
        force: bool,
    },
    Disarm {
        force: bool,
    },
    /// Height above home, m; `None` = MIS_TAKEOFF_ALT.
    Takeoff {
        height: Option<f64>,
    },
    Land {
        xy: Option<(f64, f64)>,
        yaw: Option<f64>,
    },
    ReturnToLaunch,
    SetMode(RequestedMode),
    MissionStart {
        first: Option<usize>,
    },
    /// NAV_LOITER_UNLIM: HOLD.
    Hold,
    /// Fly to a point in W (missing coordinates keep the current ones) and hold.
    Reposition {
        lat_lon: Option<(f64, f64)>,
        height: Option<f64>,
        yaw: Option<f64>,
        speed: Option<f64>,
    },
    ChangeSpeed(f64),
    SetMissionCurrent(u16),
    /// `None` = the current position; else a point in W.
    SetHome(Option<Vec3>),
    RequestMessage(u32),
    SetMessageInterval {
        message_id: u32,
        interval_us: f64,
    },
    GetMessageInterval(u32),
    /// MAV_CMD_INJECT_FAILURE (PX4: only with SYS_FAILURE_EN = 1).
    InjectFailure(Injection),
    Reboot,
    Terminate,
    Unsupported,
    /// Parameters that make no sense: DENIED with the reason.
    Invalid(&'static str),
}

/// The vehicle state the decoding needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandContext {
    pub geo: GeoFrame,
    /// Home height in W, m.
    pub home_z: f64,
}

impl CommandContext {
    fn home_amsl(&self) -> f64 {
        self.geo.alt_amsl_m + self.home_z
    }
}

fn finite(x: f32) -> Option<f64> {
    x.is_finite().then_some(x as f64)
}

/// Latitude/longitude of a command in degrees: COMMAND_INT carries degE7 in x/y, COMMAND_LONG
/// degrees in param5/6. Zero or NaN means "here".
fn lat_lon(c: &RawCommand) -> Option<(f64, f64)> {
    let (lat, lon) = match c.x_int {
        Some((x, y)) => (GeoFrame::deg_from_e7(x), GeoFrame::deg_from_e7(y)),
        None => (c.p5 as f64, c.p6 as f64),
    };
    (lat.is_finite() && lon.is_finite() && !(lat == 0.0 && lon == 0.0)).then_some((lat, lon))
}

/// A height above W z = 0 from p7: relative frames add home, others are AMSL.
fn height_w(c: &RawCommand, ctx: &CommandContext) -> Option<f64> {
    let z = finite(c.p7)?;
    let relative = c.x_int.is_some()
        && (c.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            || c.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT);
    Some(if relative {
        ctx.home_z + z
    } else {
        z - ctx.geo.alt_amsl_m
    })
}

/// NAV_TAKEOFF param7 (spec 5.2): NaN -> MIS_TAKEOFF_ALT; above home AMSL -> AMSL (QGC);
/// 0 < p7 <= home AMSL -> relative (MAVProxy `takeoff 5`).
pub fn takeoff_height(p7: f32, ctx: &CommandContext) -> Result<Option<f64>, &'static str> {
    let Some(z) = finite(p7) else { return Ok(None) };
    if z > ctx.home_amsl() {
        Ok(Some(z - ctx.home_amsl()))
    } else if z > 0.0 {
        Ok(Some(z))
    } else if z == 0.0 {
        Ok(None)
    } else {
        Err("takeoff altitude below home")
    }
}

pub fn decode(c: &RawCommand, ctx: &CommandContext) -> Request {
    match c.command {
        id::COMPONENT_ARM_DISARM => {
            let force = c.p[1] == FORCE_MAGIC;
            if c.p[0] == 1.0 {
                Request::Arm { force }
            } else if c.p[0] == 0.0 {
                Request::Disarm { force }
            } else {
                Request::Invalid("param1 must be 0 or 1")
            }
        }
        id::NAV_TAKEOFF => match takeoff_height(c.p7, ctx) {
            Ok(height) => Request::Takeoff { height },
            Err(e) => Request::Invalid(e),
        },
        id::NAV_LAND => {
            let xy = lat_lon(c)
                .and_then(|(lat, lon)| ctx.geo.to_world(lat, lon, 0.0))
                .map(|p| (p.x, p.y));
            Request::Land {
                xy,
                yaw: finite(c.p[3]).map(yaw_world_from_ned),
            }
        }
        id::NAV_RETURN_TO_LAUNCH => Request::ReturnToLaunch,
        id::NAV_LOITER_UNLIM => Request::Hold,
        id::DO_SET_MODE => {
            // Only CUSTOM_MODE_ENABLED matters in param1 (pymavlink sets more flags).
            if (c.p[0] as u32) & 1 == 0 {
                return Request::SetMode(RequestedMode::Unsupported);
            }
            if !(c.p[1].is_finite() && c.p[2].is_finite()) {
                return Request::Invalid("mode must be finite");
            }
            Request::SetMode(mode_from_px4(c.p[1] as u8, c.p[2] as u8))
        }
        id::MISSION_START => {
            let first = finite(c.p[0]).filter(|x| *x >= 0.0).map(|x| x as usize);
            Request::MissionStart { first }
        }
        id::DO_REPOSITION => {
            let speed = finite(c.p[0]).filter(|s| *s > 0.0);
            Request::Reposition {
                lat_lon: lat_lon(c),
                height: height_w(c, ctx),
                yaw: finite(c.p[3]).map(yaw_world_from_ned),
                speed,
            }
        }
        id::DO_CHANGE_SPEED => match finite(c.p[1]) {
            Some(s) if s > 0.0 => Request::ChangeSpeed(s),
            Some(s) if s < 0.0 => Request::ChangeSpeed(f64::NAN),
            _ => Request::Invalid("speed must be > 0 (or -1 for no change)"),
        },
        id::DO_SET_MISSION_CURRENT => match finite(c.p[0]) {
            Some(s) if (0.0..65535.0).contains(&s) => Request::SetMissionCurrent(s as u16),
            _ => Request::Invalid("bad mission seq"),
        },
        id::DO_SET_HOME => {
            if c.p[0] == 1.0 {
                Request::SetHome(None)
            } else {
                match (lat_lon(c), height_w(c, ctx)) {
                    (Some((lat, lon)), Some(h)) => match ctx.geo.to_world(lat, lon, h) {
                        Some(p) => Request::SetHome(Some(p)),
                        None => Request::Invalid("bad home position"),
                    },
                    _ => Request::Invalid("bad home position"),
                }
            }
        }
        id::REQUEST_MESSAGE => match finite(c.p[0]) {
            Some(m) if m >= 0.0 => Request::RequestMessage(m as u32),
            _ => Request::Invalid("bad message id"),
        },
        id::REQUEST_AUTOPILOT_CAPABILITIES => Request::RequestMessage(AUTOPILOT_VERSION_ID),
        id::SET_MESSAGE_INTERVAL => match (finite(c.p[0]), finite(c.p[1])) {
            (Some(m), Some(i)) if m >= 0.0 => Request::SetMessageInterval {
                message_id: m as u32,
                interval_us: i,
            },
            _ => Request::Invalid("bad message id or interval"),
        },
        id::GET_MESSAGE_INTERVAL => match finite(c.p[0]) {
            Some(m) if m >= 0.0 => Request::GetMessageInterval(m as u32),
            _ => Request::Invalid("bad message id"),
        },
        id::INJECT_FAILURE => Request::InjectFailure(injection(c)),
        id::PREFLIGHT_REBOOT_SHUTDOWN => Request::Reboot,
        id::DO_FLIGHTTERMINATION => Request::Terminate,
        _ => Request::Unsupported,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx() -> CommandContext {
        CommandContext {
            geo: GeoFrame {
                lat_deg: 47.0,
                lon_deg: 8.0,
                alt_amsl_m: 488.0,
            },
            home_z: 0.1,
        }
    }

    fn cmd(command: u16, p: [f32; 7]) -> RawCommand {
        RawCommand {
            command,
            p: [p[0], p[1], p[2], p[3]],
            p5: p[4],
            p6: p[5],
            p7: p[6],
            x_int: None,
            frame: 0,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }
    }

    #[test]
    fn takeoff_param7_rules() {
        let nan = f32::NAN;
        assert_eq!(
            decode(&cmd(22, [nan; 7]), &ctx()),
            Request::Takeoff { height: None }
        );
        // MAVProxy: relative
        assert_eq!(
            decode(&cmd(22, [0., 0., 0., 0., 0., 0., 5.]), &ctx()),
            Request::Takeoff { height: Some(5.0) }
        );
        // QGC: AMSL (home at 488.1 m)
        let Request::Takeoff { height: Some(h) } =
            decode(&cmd(22, [-1., 0., 0., nan, nan, nan, 490.6]), &ctx())
        else {
            panic!()
        };
        assert!((h - 2.5).abs() < 1e-3, "{h}");
        assert!(matches!(
            decode(&cmd(22, [0., 0., 0., 0., 0., 0., -3.]), &ctx()),
            Request::Invalid(_)
        ));
    }

    #[test]
    fn modes_arming_and_unknown_commands() {
        let set_mode =
            |main: f32, sub: f32| decode(&cmd(176, [129., main, sub, 0., 0., 0., 0.]), &ctx());
        use crate::autopilot::FlightMode;
        assert_eq!(
            set_mode(4., 4.),
            Request::SetMode(RequestedMode::Mode(FlightMode::Mission))
        );
        assert_eq!(
            set_mode(6., 0.),
            Request::SetMode(RequestedMode::Mode(FlightMode::Offboard))
        );
        assert_eq!(
            set_mode(5., 0.),
            Request::SetMode(RequestedMode::Unsupported)
        );
        assert_eq!(
            decode(&cmd(400, [1., 21196., 0., 0., 0., 0., 0.]), &ctx()),
            Request::Arm { force: true }
        );
        assert_eq!(
            decode(&cmd(400, [0., 0., 0., 0., 0., 0., 0.]), &ctx()),
            Request::Disarm { force: false }
        );
        assert!(matches!(
            decode(&cmd(400, [f32::NAN; 7]), &ctx()),
            Request::Invalid(_)
        ));
        assert_eq!(decode(&cmd(31_337, [0.; 7]), &ctx()), Request::Unsupported);
        assert_eq!(
            decode(&cmd(520, [1., 0., 0., 0., 0., 0., 0.]), &ctx()),
            Request::RequestMessage(148)
        );
    }

    #[test]
    fn inject_failure_units_types_and_instances() {
        let inj =
            |p: [f32; 4]| match decode(&cmd(420, [p[0], p[1], p[2], p[3], 0., 0., 0.]), &ctx()) {
                Request::InjectFailure(i) => i,
                other => panic!("{other:?}"),
            };
        let nan = f32::NAN;
        assert_eq!(inj([101., 1., 3., 0.]), Injection::MotorsOff(0b100));
        assert_eq!(inj([101., 1., 0., 0.]), Injection::MotorsOff(0b11_1111));
        assert_eq!(inj([102., 2., 6., 0.]), Injection::ServosStuck(0b10_0000));
        // param3 NaN: the param4 bitmask
        assert_eq!(inj([102., 2., nan, 5.]), Injection::ServosStuck(0b101));
        for bad in [
            [101., 1., 7., 0.],
            [101., 1., nan, 64.],
            [101., 1., nan, 0.],
            [101., 1., 1.5, 0.],
        ] {
            assert_eq!(inj(bad), Injection::NoSuchInstance, "{bad:?}");
        }
        for unsupported in [
            [101., 2., 1., 0.],
            [102., 1., 1., 0.],
            [101., 0., 1., 0.],
            [4., 1., 1., 0.],
            [nan, 1., 1., 0.],
        ] {
            assert_eq!(inj(unsupported), Injection::Unsupported, "{unsupported:?}");
        }
        let f = Injection::MotorsOff(0b100_001).faults();
        assert_eq!(
            f,
            [
                Fault::RotorFailure { rotor: 0 },
                Fault::RotorFailure { rotor: 5 }
            ]
        );
        assert!(Injection::NoSuchInstance.faults().is_empty());
    }

    #[test]
    fn reposition_from_command_int_uses_amsl_and_deg_e7() {
        let mut c = cmd(192, [-1., 1., 0., f32::NAN, 0., 0., 498.0]);
        c.x_int = Some((470_000_900, 80_000_000));
        c.frame = 5;
        let Request::Reposition {
            lat_lon: Some((lat, _)),
            height: Some(h),
            yaw: None,
            speed: None,
        } = decode(&c, &ctx())
        else {
            panic!()
        };
        assert!((lat - 47.00009).abs() < 1e-9 && (h - 10.0).abs() < 1e-4);
    }
}
