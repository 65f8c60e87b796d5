//! Datagram <-> MAVLink frames, with the vehicle's own frame writer.
//!
//! Decoding uses the `mavlink` crate's frame reader (CRC checked, v1 and v2). The generated
//! dialect refuses frames whose enum fields hold values it does not know (a COMMAND_LONG with a
//! command id outside `common.xml`), but every command must get a COMMAND_ACK, so
//! COMMAND_LONG/COMMAND_INT are also decoded by hand into [`RawCommand`], keeping the raw id.
//! Encoding is done here too so that an ACK can echo a command id the dialect has no name for.

use mavlink::dialects::common::{COMMAND_ACK_DATA, MavCmd, MavMessage};
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkVersion, Message};
use num_traits::ToPrimitive;

/// COMMAND_LONG (76) or COMMAND_INT (75) with the command id as a plain number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawCommand {
    pub command: u16,
    /// param1..param4 of both messages.
    pub p: [f32; 4],
    /// COMMAND_LONG param5..7 as floats; for COMMAND_INT x, y (degE7 or local) and z.
    pub p5: f32,
    pub p6: f32,
    pub p7: f32,
    /// For COMMAND_INT: x and y as sent (degE7 for global frames).
    pub x_int: Option<(i32, i32)>,
    /// COMMAND_INT frame (raw MAV_FRAME).
    pub frame: u8,
    pub target_system: u8,
    pub target_component: u8,
    pub confirmation: u8,
}

/// One decoded frame.
#[derive(Clone, Debug)]
pub enum Inbound {
    Message(MavHeader, Box<MavMessage>),
    Command(MavHeader, RawCommand),
}

/// What one datagram held.
#[derive(Debug, Default)]
pub struct Decoded {
    pub frames: Vec<Inbound>,
    /// Bytes that were not part of a valid, known frame (noise, bad CRC, truncated, unknown id).
    pub garbage_bytes: usize,
    /// Frames with a valid CRC whose payload the dialect could not decode.
    pub undecodable: usize,
}

const COMMAND_INT_ID: u32 = 75;
const COMMAND_LONG_ID: u32 = 76;

fn f32_at(p: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]])
}
fn i32_at(p: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]])
}
fn u16_at(p: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([p[at], p[at + 1]])
}

/// Decodes a COMMAND_LONG/INT payload by hand (field order of common.xml, zero-extended as
/// MAVLink 2 truncates trailing zeros).
fn raw_command(msgid: u32, payload: &[u8]) -> Option<RawCommand> {
    let mut p = [0u8; 40];
    let n = payload.len().min(p.len());
    p[..n].copy_from_slice(&payload[..n]);
    let params = [f32_at(&p, 0), f32_at(&p, 4), f32_at(&p, 8), f32_at(&p, 12)];
    match msgid {
        COMMAND_LONG_ID => Some(RawCommand {
            command: u16_at(&p, 28),
            p: params,
            p5: f32_at(&p, 16),
            p6: f32_at(&p, 20),
            p7: f32_at(&p, 24),
            x_int: None,
            frame: 0,
            target_system: p[30],
            target_component: p[31],
            confirmation: p[32],
        }),
        COMMAND_INT_ID => {
            let (x, y) = (i32_at(&p, 16), i32_at(&p, 20));
            Some(RawCommand {
                command: u16_at(&p, 28),
                p: params,
                p5: x as f32,
                p6: y as f32,
                p7: f32_at(&p, 24),
                x_int: Some((x, y)),
                frame: p[32],
                target_system: p[30],
                target_component: p[31],
                confirmation: 0,
            })
        }
        _ => None,
    }
}

fn raw_parts(raw: &MAVLinkMessageRaw) -> (MavHeader, usize) {
    let header = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    let len = match raw {
        MAVLinkMessageRaw::V1(m) => m.raw_bytes().len(),
        MAVLinkMessageRaw::V2(m) => m.raw_bytes().len(),
    };
    (header, len)
}

/// Splits a datagram into frames. Never panics, whatever the bytes.
pub fn decode_datagram(bytes: &[u8]) -> Decoded {
    decode_datagram_checked(bytes, |_| true)
}

/// As [`decode_datagram`], but only frames `accept` lets through are decoded (signing); the
/// others are skipped without counting as garbage (`accept` counts them).
pub fn decode_datagram_checked(
    bytes: &[u8],
    mut accept: impl FnMut(&MAVLinkMessageRaw) -> bool,
) -> Decoded {
    let mut out = Decoded::default();
    let mut reader = mavlink::MavlinkReader::new(bytes);
    let mut used = 0usize;
    while let Ok(raw) = reader.read_any_raw_message::<MavMessage>() {
        let (header, len) = raw_parts(&raw);
        used += len;
        if !accept(&raw) {
            continue;
        }
        let id = raw.message_id();
        if id == COMMAND_LONG_ID || id == COMMAND_INT_ID {
            if let Some(c) = raw_command(id, raw.payload()) {
                out.frames.push(Inbound::Command(header, c));
            }
            continue;
        }
        match MavMessage::parse(raw.version(), id, raw.payload()) {
            Ok(m) => out.frames.push(Inbound::Message(header, Box::new(m))),
            Err(e) => {
                tracing::debug!(msgid = id, error = %e, "undecodable MAVLink payload dropped");
                out.undecodable += 1;
            }
        }
    }
    out.garbage_bytes = bytes.len().saturating_sub(used);
    out
}

/// Writes one MAVLink 2 frame (unsigned) around a payload.
pub(crate) fn frame_v2(header: &MavHeader, msgid: u32, extra_crc: u8, payload: &[u8]) -> Vec<u8> {
    // MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays).
    let mut len = payload.len();
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let mut f = Vec::with_capacity(12 + len);
    f.extend_from_slice(&[
        0xFD,
        len as u8,
        0,
        0,
        header.sequence,
        header.system_id as u8,
        header.component_id,
    ]);
    f.extend_from_slice(&msgid.to_le_bytes()[..3]);
    f.extend_from_slice(&payload[..len]);
    let crc = mavlink::calculate_crc(&f[1..], extra_crc);
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// A CRC-valid MAVLink 2 frame of message `msgid` whose payload comes from arbitrary bytes,
/// addressed to `target_system` (component 1 for commands), so that hostile payloads (NaN, huge
/// values, enum values the dialect does not know) pass the CRC and addressing checks and reach
/// the handlers. For property tests and fuzzing: random bytes almost never pass the CRC.
pub fn frame_addressed_to(
    header: &MavHeader,
    msgid: u32,
    payload: &[u8],
    target_system: u8,
) -> Vec<u8> {
    // MAVLink 2 payloads are at most 255 bytes; the length byte cannot say more.
    let payload = &payload[..payload.len().min(255)];
    let extra_crc = MavMessage::extra_crc(msgid);
    if msgid == COMMAND_LONG_ID || msgid == COMMAND_INT_ID {
        // Decoded by hand (raw_command), whatever the command id: patch the target bytes.
        let mut p = payload.to_vec();
        p.resize(p.len().max(33), 0);
        p[30] = target_system;
        p[31] = super::identity::AUTOPILOT_COMPID;
        return frame_v2(header, msgid, extra_crc, &p);
    }
    match MavMessage::parse(MavlinkVersion::V2, msgid, payload) {
        Ok(mut msg) => {
            if let Some(t) = msg.target_system_id_mut() {
                *t = target_system;
            }
            encode(header, &msg)
        }
        // Undecodable payloads still make CRC-valid frames (the vehicle counts them).
        Err(_) => frame_v2(header, msgid, extra_crc, payload),
    }
}

/// Serialises a message as MAVLink 2.
pub fn encode(header: &MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = msg.ser(MavlinkVersion::V2, &mut payload);
    let id = msg.message_id();
    frame_v2(header, id, MavMessage::extra_crc(id), &payload[..n])
}

/// A COMMAND_ACK for any command id, even one the dialect has no variant for.
pub fn encode_command_ack(header: &MavHeader, command: u16, ack: &COMMAND_ACK_DATA) -> Vec<u8> {
    let msg = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        ..ack.clone()
    });
    let mut payload = [0u8; 255];
    let n = msg.ser(MavlinkVersion::V2, &mut payload).max(3);
    // COMMAND_ACK starts with `command: u16`.
    payload[..2].copy_from_slice(&command.to_le_bytes());
    let id = msg.message_id();
    frame_v2(header, id, MavMessage::extra_crc(id), &payload[..n])
}

/// The numeric id of a dialect command.
pub fn command_id(cmd: MavCmd) -> u16 {
    cmd.to_u16().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::*;

    fn gcs() -> MavHeader {
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 7,
        }
    }

    #[test]
    fn own_encoder_round_trips_through_the_crate_reader() {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0x0304_0000,
            ..Default::default()
        });
        let bytes = encode(&gcs(), &hb);
        let d = decode_datagram(&bytes);
        assert_eq!(d.garbage_bytes, 0);
        let Inbound::Message(h, m) = &d.frames[0] else {
            panic!("{:?}", d.frames)
        };
        assert_eq!(h.system_id, 255);
        assert!(matches!(**m, MavMessage::HEARTBEAT(ref x) if x.custom_mode == 0x0304_0000));
    }

    #[test]
    fn unknown_command_ids_survive_decoding_and_are_echoed_in_the_ack() {
        let mut payload = [0u8; 33];
        payload[28..30].copy_from_slice(&31_337u16.to_le_bytes());
        payload[30] = 1;
        payload[31] = 1;
        let f = frame_v2(&gcs(), 76, MavMessage::extra_crc(76), &payload);
        let d = decode_datagram(&f);
        let Inbound::Command(_, c) = d.frames[0] else {
            panic!("{:?}", d.frames)
        };
        assert_eq!((c.command, c.target_system), (31_337, 1));
        let ack = encode_command_ack(
            &gcs(),
            31_337,
            &COMMAND_ACK_DATA {
                result: MavResult::MAV_RESULT_UNSUPPORTED,
                ..Default::default()
            },
        );
        let raw = mavlink::MavlinkReader::new(&ack[..])
            .read_any_raw_message::<MavMessage>()
            .unwrap();
        assert_eq!(
            u16::from_le_bytes([raw.payload()[0], raw.payload()[1]]),
            31_337
        );
    }

    #[test]
    fn addressed_frames_pass_the_crc_and_carry_the_target() {
        use mavlink::Message;
        // COMMAND_LONG with a NaN param1 and a command id the dialect does not know.
        let mut cmd = vec![0xFF; 4];
        cmd.resize(30, 0);
        cmd[28..30].copy_from_slice(&31_337u16.to_le_bytes());
        let d = decode_datagram(&frame_addressed_to(&gcs(), 76, &cmd, 1));
        let Inbound::Command(_, c) = d.frames[0] else {
            panic!("{:?}", d.frames)
        };
        assert!(c.p[0].is_nan());
        assert_eq!(
            (c.command, c.target_system, c.target_component),
            (31_337, 1, 1)
        );
        // MISSION_COUNT from 4 bytes: count 0x0707, target patched from 7 to 1.
        let d = decode_datagram(&frame_addressed_to(&gcs(), 44, &[7; 4], 1));
        assert_eq!((d.garbage_bytes, d.undecodable), (0, 0));
        let Inbound::Message(_, m) = &d.frames[0] else {
            panic!("{:?}", d.frames)
        };
        assert!(matches!(**m, MavMessage::MISSION_COUNT(ref x) if x.count == 0x0707));
        assert_eq!(m.target_system_id(), Some(1));
        // A payload the dialect refuses (HEARTBEAT autopilot 200) still passes the CRC.
        let d = decode_datagram(&frame_addressed_to(&gcs(), 0, &[0, 0, 0, 0, 0, 200], 1));
        assert_eq!((d.frames.len(), d.garbage_bytes, d.undecodable), (0, 0, 1));
    }

    #[test]
    fn noise_bad_crc_and_truncation_are_counted_not_fatal() {
        let hb = encode(&gcs(), &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
        let mut bad = hb.clone();
        let last = bad.len() - 1;
        bad[last] ^= 0xFF;
        for bytes in [
            bad,
            hb[..hb.len() - 3].to_vec(),
            vec![0xFD; 300],
            vec![],
            vec![0xFE, 0x09],
        ] {
            let d = decode_datagram(&bytes);
            assert!(d.frames.is_empty());
            assert_eq!(d.garbage_bytes, bytes.len());
        }
        let mut two = hb.clone();
        two.extend_from_slice(&[1, 2, 3]);
        two.extend_from_slice(&hb);
        let d = decode_datagram(&two);
        assert_eq!((d.frames.len(), d.garbage_bytes), (2, 3));
    }
}
