//! MAVLink FTP, only as far as saying no: this vehicle has no file system, and a NAK with
//! FileNotFound makes MAVProxy and QGC fall back to PARAM_REQUEST_LIST and MISSION_*.
//! Payload layout of FILE_TRANSFER_PROTOCOL (mavlink.io/en/services/ftp.html).

use mavlink::dialects::common::FILE_TRANSFER_PROTOCOL_DATA;

/// Byte offsets in the 251-byte payload.
mod at {
    /// u16, little endian: the request's + 1 in the reply.
    pub const SEQ: usize = 0;
    pub const SESSION: usize = 2;
    pub const OPCODE: usize = 3;
    /// Bytes of `DATA` in use.
    pub const SIZE: usize = 4;
    /// In a reply: the opcode of the request answered.
    pub const REQ_OPCODE: usize = 5;
    pub const DATA: usize = 12;
}

const OPCODE_NAK: u8 = 129;
const ERROR_FILE_NOT_FOUND: u8 = 10;

/// The NAK (FileNotFound) answering `request`, addressed to its sender.
pub fn file_not_found(
    request: &FILE_TRANSFER_PROTOCOL_DATA,
    target_system: u8,
    target_component: u8,
) -> FILE_TRANSFER_PROTOCOL_DATA {
    let p = &request.payload;
    let seq = u16::from_le_bytes([p[at::SEQ], p[at::SEQ + 1]]).wrapping_add(1);
    let mut payload = [0u8; 251];
    payload[at::SEQ..at::SEQ + 2].copy_from_slice(&seq.to_le_bytes());
    payload[at::SESSION] = p[at::SESSION];
    payload[at::OPCODE] = OPCODE_NAK;
    payload[at::SIZE] = 1;
    payload[at::REQ_OPCODE] = p[at::OPCODE];
    payload[at::DATA] = ERROR_FILE_NOT_FOUND;
    FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system,
        target_component,
        payload,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_gets_a_nak_file_not_found_with_the_next_seq() {
        let mut payload = [0u8; 251];
        payload[..2].copy_from_slice(&0xFFFFu16.to_le_bytes());
        payload[2] = 7; // session
        payload[3] = 4; // OpenFileRO
        let request = FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        };
        let r = file_not_found(&request, 255, 190);
        assert_eq!(
            (r.target_system, r.target_component),
            (255, 190),
            "to the sender"
        );
        assert_eq!(r.payload[..6], [0, 0, 7, 129, 1, 4], "seq wraps to 0");
        assert_eq!(r.payload[12], 10);
        assert!(
            r.payload[6..12]
                .iter()
                .chain(&r.payload[13..])
                .all(|&b| b == 0)
        );
    }
}
