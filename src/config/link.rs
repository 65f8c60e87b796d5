//! `[link]`: the MAVLink SITL vehicle (config/link.toml).

use std::net::SocketAddr;

use toml::Table;

use super::ConfigIssue;
use super::reader::{Origins, Section};

/// Stream rate keys, in the order the link's stream table uses (`link::streams::Stream::ALL`).
pub const STREAM_KEYS: [&str; 21] = [
    "heartbeat",
    "sys_status",
    "system_time",
    "battery_status",
    "gps_raw_int",
    "global_position_int",
    "local_position_ned",
    "attitude",
    "attitude_quaternion",
    "extended_sys_state",
    "home_position",
    "vfr_hud",
    "altitude",
    "mission_current",
    "position_target_local_ned",
    "attitude_target",
    "distance_sensor",
    "actuator_output_status",
    "esc_status",
    "named_value_float",
    "debug_float_array",
];

/// One UDP link (one socket).
#[derive(Clone, Debug, PartialEq)]
pub struct EndpointConfig {
    pub name: String,
    /// Local UDP port to bind on 127.0.0.1... (0 = any free port).
    pub local_port: u16,
    /// Where to send until a packet arrives (then: the last sender).
    pub remote: SocketAddr,
    /// Default rate per stream, Hz (0 = off), in [`STREAM_KEYS`] order.
    pub rates_hz: Vec<f64>,
}

/// The battery model behind BATTERY_STATUS.
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryConfig {
    pub cells: u64,
    pub capacity_mah: f64,
    pub cell_v_charged: f64,
    pub cell_v_empty: f64,
    pub internal_resistance_ohm: f64,
    /// Rotor power / battery power.
    pub efficiency: f64,
}

/// `[link.signing]`: MAVLink 2 message signing (docs/mavlink.md, "Message signing").
#[derive(Clone, Debug, PartialEq)]
pub struct SigningSettings {
    /// File with the key: 32 raw bytes, or a passphrase hashed with SHA-256. Empty: no key,
    /// unsigned traffic accepted (`--signing-key FILE` overrides it).
    pub key_file: String,
    /// Message names accepted unsigned while a key is set.
    pub allow_unsigned: Vec<String>,
    /// Whether SETUP_SIGNING may set or clear the key over the link.
    pub allow_setup_signing: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LinkConfig {
    pub system_id: u8,
    pub home_lat_deg: f64,
    pub home_lon_deg: f64,
    pub home_alt_amsl_m: f64,
    pub start_xy_m: [f64; 2],
    pub start_yaw_deg: f64,
    pub tlog: bool,
    pub flight_log: bool,
    pub out_dir: String,
    pub battery: BatteryConfig,
    pub signing: SigningSettings,
    pub endpoints: Vec<EndpointConfig>,
}

impl LinkConfig {
    /// PX4 multi-vehicle SITL: instance i adds i to the sysid, the local ports and the API remote
    /// port (14540 + i; the GCS stays on 14550, where QGC sees every vehicle).
    pub fn for_instance(&self, instance: u16) -> LinkConfig {
        let mut c = self.clone();
        // 255 is the GCS's system id by convention; instances beyond 254 share 254.
        c.system_id = (self.system_id as u16 + instance).min(254) as u8;
        for e in &mut c.endpoints {
            if e.local_port != 0 {
                e.local_port = e.local_port.saturating_add(instance);
            }
            if e.name == "api" {
                e.remote.set_port(e.remote.port().saturating_add(instance));
            }
        }
        c
    }
}

fn read_endpoint(s: &mut Section, name: &str) -> EndpointConfig {
    let mut e = s.section(name);
    let local_port = e.u64("local_port");
    if local_port > u16::MAX as u64 {
        e.problem("local_port", "must be a UDP port (0..65535)");
    }
    let remote_text = e.string("remote");
    let remote = match remote_text.parse::<SocketAddr>() {
        Ok(a) => a,
        Err(_) => {
            if e.has("remote") {
                e.problem(
                    "remote",
                    format!("\"{remote_text}\" is not an address like 127.0.0.1:14550"),
                );
            }
            SocketAddr::from(([127, 0, 0, 1], 0))
        }
    };
    let rates_hz = {
        let mut r = e.section("rates_hz");
        let rates = STREAM_KEYS.iter().map(|k| r.non_negative(k)).collect();
        r.finish();
        rates
    };
    e.finish();
    EndpointConfig {
        name: name.to_string(),
        local_port: local_port as u16,
        remote,
        rates_hz,
    }
}

pub(crate) fn read_link(
    doc: &Table,
    origins: &Origins,
    issues: &mut Vec<ConfigIssue>,
) -> LinkConfig {
    let mut s = Section::root(doc, "link", origins, issues);
    let system_id = s.u64("system_id");
    if !(1..=250).contains(&system_id) && s.has("system_id") {
        s.problem("system_id", "must be 1..250 (0 is broadcast, 255 a GCS)");
    }
    let home_lat_deg = s.f64("home_lat_deg");
    if !(-89.0..=89.0).contains(&home_lat_deg) && s.has("home_lat_deg") {
        s.problem("home_lat_deg", "must be within -89..89 deg");
    }
    let home_lon_deg = s.f64("home_lon_deg");
    if !(-180.0..=180.0).contains(&home_lon_deg) && s.has("home_lon_deg") {
        s.problem("home_lon_deg", "must be within -180..180 deg");
    }
    let home_alt_amsl_m = s.f64("home_alt_amsl_m");
    let start = s.f64_array("start_xy_m");
    if start.len() != 2 && s.has("start_xy_m") {
        s.problem("start_xy_m", "needs [x, y]");
    }
    let start_xy_m = [
        start.first().copied().unwrap_or(0.0),
        start.get(1).copied().unwrap_or(0.0),
    ];
    let start_yaw_deg = s.f64("start_yaw_deg");
    let tlog = s.bool("tlog");
    let flight_log = s.bool("flight_log");
    let out_dir = s.string("out_dir");
    let battery = {
        let mut b = s.section("battery");
        let c = BatteryConfig {
            cells: b.u64("cells"),
            capacity_mah: b.positive("capacity_mah"),
            cell_v_charged: b.positive("cell_v_charged"),
            cell_v_empty: b.positive("cell_v_empty"),
            internal_resistance_ohm: b.non_negative("internal_resistance_ohm"),
            efficiency: b.positive("efficiency"),
        };
        if c.cells == 0 {
            b.problem("cells", "must be at least 1");
        }
        if c.cell_v_empty >= c.cell_v_charged {
            b.problem("cell_v_empty", "must be below cell_v_charged");
        }
        if c.efficiency > 1.0 {
            b.problem("efficiency", "must be in (0, 1]");
        }
        b.finish();
        c
    };
    let signing = {
        let mut g = s.section("signing");
        let c = SigningSettings {
            key_file: g.string("key_file"),
            allow_unsigned: g.string_array("allow_unsigned"),
            allow_setup_signing: g.bool("allow_setup_signing"),
        };
        g.finish();
        c
    };
    let endpoints = vec![read_endpoint(&mut s, "gcs"), read_endpoint(&mut s, "api")];
    s.finish();
    LinkConfig {
        system_id: system_id.clamp(1, 250) as u8,
        home_lat_deg,
        home_lon_deg,
        home_alt_amsl_m,
        start_xy_m,
        start_yaw_deg,
        tlog,
        flight_log,
        out_dir,
        battery,
        signing,
        endpoints,
    }
}

#[cfg(test)]
mod tests {
    use crate::config::{default_config, from_sources};

    #[test]
    fn defaults_follow_px4_sitl_ports_and_instances_offset_them() {
        let c = default_config().unwrap().link;
        assert_eq!(c.system_id, 1);
        assert_eq!(
            (c.endpoints[0].local_port, c.endpoints[0].remote.port()),
            (18570, 14550)
        );
        assert_eq!(
            (c.endpoints[1].local_port, c.endpoints[1].remote.port()),
            (14580, 14540)
        );
        let i2 = c.for_instance(2);
        assert_eq!(i2.system_id, 3);
        assert_eq!(
            (i2.endpoints[0].local_port, i2.endpoints[0].remote.port()),
            (18572, 14550)
        );
        assert_eq!(
            (i2.endpoints[1].local_port, i2.endpoints[1].remote.port()),
            (14582, 14542)
        );
    }

    #[test]
    fn bad_link_values_are_reported_with_their_keys() {
        let bad = "[link]\nsystem_id = 255\n[link.gcs]\nremote = \"nowhere\"\n[link.api.rates_hz]\nattitude = -1\nwarp = 3\n";
        let err = from_sources(&[("l.toml", bad)]).unwrap_err().to_string();
        for needle in [
            "link.system_id",
            "link.gcs.remote",
            "link.api.rates_hz.attitude",
            "link.api.rates_hz.warp",
        ] {
            assert!(err.contains(needle), "{needle} missing in {err}");
        }
    }
}
