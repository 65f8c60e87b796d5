//! `Sitl::start_swarm`: several vehicles in one process, each with its own system id, ports and
//! physics. A command to one flies that one only.
#![allow(deprecated)]

use std::collections::HashMap;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkVersion};
use tiltsim::config::default_config;
use tiltsim::link::{Sitl, SitlOptions};

/// The latest GLOBAL_POSITION_INT and HEARTBEAT of each system id heard on one socket.
#[derive(Default)]
struct Heard {
    position: HashMap<u8, GLOBAL_POSITION_INT_DATA>,
    heartbeat: HashMap<u8, HEARTBEAT_DATA>,
    acks: Vec<(u8, COMMAND_ACK_DATA)>,
}

impl Heard {
    fn listen(&mut self, sock: &UdpSocket, seconds: f64) {
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        let mut buf = [0u8; 2048];
        while Instant::now() < end {
            let Ok(n) = sock.recv(&mut buf) else { continue };
            let mut r = mavlink::MavlinkReader::new(&buf[..n]);
            while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
                let id = h.system_id as u8;
                match m {
                    MavMessage::GLOBAL_POSITION_INT(p) => {
                        self.position.insert(id, p);
                    }
                    MavMessage::HEARTBEAT(b) => {
                        self.heartbeat.insert(id, b);
                    }
                    MavMessage::COMMAND_ACK(a) => self.acks.push((id, a)),
                    _ => {}
                }
            }
        }
    }
    fn armed(&self, id: u8) -> bool {
        self.heartbeat.get(&id).is_some_and(|h| {
            h.base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
        })
    }
    fn altitude_m(&self, id: u8) -> f64 {
        self.position
            .get(&id)
            .map_or(f64::NAN, |p| p.relative_alt as f64 / 1000.0)
    }
}

fn command(sock: &UdpSocket, to: SocketAddr, target: u8, command: MavCmd, p: [f32; 7]) {
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param7: p[6],
        command,
        target_system: target,
        target_component: 1,
        ..Default::default()
    });
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let mut buf = Vec::new();
    mavlink::write_versioned_msg(&mut buf, MavlinkVersion::V2, header, &msg).unwrap();
    sock.send_to(&buf, to).unwrap();
}

#[test]
fn three_vehicles_have_their_own_identity_and_only_the_addressed_one_flies() {
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    gcs.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let api_sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = default_config().unwrap();
    for e in &mut config.link.endpoints {
        e.local_port = 0;
        e.remote = if e.name == "api" {
            api_sink.local_addr().unwrap()
        } else {
            gcs.local_addr().unwrap()
        };
    }
    let sitl = Sitl::start_swarm(
        SitlOptions {
            config,
            speed: 2.0,
            mission: None,
            out_dir: None,
            duration_s: None,
            faults: Vec::new(),
            foxglove: None,
        },
        3,
    )
    .expect("swarm starts");
    assert_eq!(sitl.local_addrs.len(), 3);

    let mut heard = Heard::default();
    heard.listen(&gcs, 1.5);
    let mut ids: Vec<u8> = heard.heartbeat.keys().copied().collect();
    ids.sort();
    assert_eq!(ids, vec![1, 2, 3], "one heartbeat per system id");
    // Standing 2 m apart on a grid (x North): vehicle 1 (sysid 2) is 2 m north of vehicle 0.
    let north_m = |id: u8| heard.position[&id].lat as f64 * 1e-7 * 111_320.0;
    assert!(
        ((north_m(2) - north_m(1)) - 2.0).abs() < 0.05,
        "{} m",
        north_m(2) - north_m(1)
    );

    // Addressed to sysid 2 but sent to vehicle 0's port: not for vehicle 0.
    let gcs_port = |v: usize| sitl.local_addrs[v][0];
    let arm = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    command(
        &gcs,
        gcs_port(0),
        2,
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        arm,
    );
    heard.listen(&gcs, 0.5);
    assert!(heard.acks.is_empty(), "{:?}", heard.acks);
    assert!(!heard.armed(1) && !heard.armed(2));

    command(
        &gcs,
        gcs_port(1),
        2,
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        arm,
    );
    command(
        &gcs,
        gcs_port(1),
        2,
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 2.0],
    );
    let end = Instant::now() + Duration::from_secs(20);
    while Instant::now() < end && (heard.altitude_m(2) - 2.0).abs() > 0.05 {
        heard.listen(&gcs, 0.2);
    }
    let acks: Vec<(u8, MavResult)> = heard.acks.iter().map(|(id, a)| (*id, a.result)).collect();
    assert_eq!(
        acks,
        vec![
            (2, MavResult::MAV_RESULT_ACCEPTED),
            (2, MavResult::MAV_RESULT_ACCEPTED)
        ]
    );
    assert!(
        (heard.altitude_m(2) - 2.0).abs() < 0.05,
        "vehicle 1 at {} m",
        heard.altitude_m(2)
    );
    assert!(heard.armed(2));
    for other in [1, 3] {
        assert!(!heard.armed(other), "sysid {other} stays disarmed");
        assert!(
            heard.altitude_m(other).abs() < 0.05,
            "sysid {other} on the ground"
        );
    }
    let stats = sitl.stop();
    assert_eq!(stats.len(), 3);
    assert!(
        stats[0].bad_input.other_system >= 1,
        "{:?}",
        stats[0].bad_input
    );
}

#[test]
fn a_swarm_that_does_not_fit_is_refused_with_the_reason() {
    let opts = |count_config: tiltsim::config::Config| SitlOptions {
        config: count_config,
        speed: 1.0,
        mission: None,
        out_dir: None,
        duration_s: Some(0.1),
        faults: Vec::new(),
        foxglove: None,
    };
    let c = default_config().unwrap();
    let err = Sitl::start_swarm(opts(c.clone()), 41)
        .err()
        .expect("API ports clash at 41 vehicles");
    assert!(
        err.to_string()
            .contains("vehicle 40's api link would send to 127.0.0.1:14580"),
        "{err}"
    );
    let err = Sitl::start_swarm(opts(c.clone()), 0)
        .err()
        .expect("0 refused");
    assert!(err.to_string().contains("--count must be 1..=254"), "{err}");
    let mut high = c;
    high.link.system_id = 250;
    for e in &mut high.link.endpoints {
        e.local_port = 0;
    }
    let err = Sitl::start_swarm(opts(high), 6)
        .err()
        .expect("sysids clash");
    assert!(
        err.to_string()
            .contains("vehicle 5 would have system id 254 like vehicle 4"),
        "{err}"
    );
}
