//! The MAVLink receive path (frame parse -> dispatch -> param, mission and command state
//! machines) on arbitrary bytes, read as a sequence of operations so that most input gets past
//! the CRC (the op is the first byte modulo 3; `tools/fuzz-seeds.sh` writes examples):
//!
//! * `0, link, len, bytes..`: a raw datagram (noise, truncated or signed frames, MAVLink 1);
//! * `1, id, len, payload..`: a CRC-valid frame addressed to the vehicle, the message id picked
//!   from the ids it handles, index `id` ([`codec::frame_addressed_to`]);
//! * `2, k`: step 1 + 8 k ticks, so that retries and timeouts fire (mission upload, offboard,
//!   auto-disarm).
//!
//! Never a panic, and every datagram the vehicle sends is one frame with a valid CRC.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use mavlink::MavHeader;
use tiltsim::config::Config;
use tiltsim::link::{MavVehicle, Piloted, codec};
use tiltsim::sim::SimVehicle;

/// Caps the sim time one input may cost (ticks), so slow inputs do not stall the run.
const MAX_TICKS: usize = 20_000;
const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

fn config() -> &'static Config {
    static C: OnceLock<Config> = OnceLock::new();
    C.get_or_init(|| tiltsim::config::default_config().expect("the embedded config parses"))
}

fn step(m: &mut MavVehicle, v: &mut Piloted<std::io::Sink>) {
    // No flight log: the step cannot fail.
    let _ = m.tick(v);
    for o in m.take_outgoing() {
        // Undecodable is allowed: an ACK echoes command ids the dialect has no name for.
        let d = codec::decode_datagram(&o.bytes);
        assert!(
            d.garbage_bytes == 0 && d.frames.len() + d.undecodable == 1,
            "the vehicle sent a bad frame: {:02x?}",
            o.bytes
        );
    }
}

fuzz_target!(|data: &[u8]| {
    let c = config();
    let Ok(v) = SimVehicle::on_ground(c, 0.0, 0.0, 0.0) else {
        return;
    };
    let mut m = MavVehicle::new(c, 0);
    let mut v = m.runner(c, v);
    let links = c.link.endpoints.len().max(1);
    let ids = MavVehicle::HANDLED_MESSAGE_IDS;
    let (mut rest, mut ticks) = (data, 0usize);
    while let [op, a, tail @ ..] = rest {
        rest = tail;
        match op % 3 {
            0 | 1 => {
                let len = rest
                    .first()
                    .map_or(0, |&n| n as usize)
                    .min(rest.len().saturating_sub(1));
                let bytes = rest.get(1..1 + len).unwrap_or(&[]);
                rest = &rest[(1 + len).min(rest.len())..];
                if op % 3 == 0 {
                    m.receive(*a as usize % links, bytes, &mut v);
                } else {
                    let id = ids[*a as usize % ids.len()];
                    m.receive(0, &codec::frame_addressed_to(&GCS, id, bytes, 1), &mut v);
                }
            }
            _ => {
                for _ in 0..1 + 8 * *a as usize {
                    if ticks >= MAX_TICKS {
                        return;
                    }
                    ticks += 1;
                    step(&mut m, &mut v);
                }
            }
        }
    }
    step(&mut m, &mut v);
});
