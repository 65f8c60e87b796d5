//! MAVLink 2 message signing (mavlink-compat.md sec. 12), sans-IO.
//!
//! Without a key every frame passes and nothing is signed (MAVSDK cannot sign). With a key,
//! outgoing frames are signed, and an incoming frame passes only if its signature is right and
//! its timestamp newer than the last one of its (link id, sysid, compid) stream (the `mavlink`
//! crate's verifier), or if it is unsigned and its message id is on the allow-unsigned list
//! (default HEARTBEAT and RADIO_STATUS). SETUP_SIGNING may set or clear the key when the config
//! allows it; an all-zero key disables signing (MAVProxy `signing remove`).

use std::path::Path;

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, Message, SigningConfig, SigningData};
use sha2::{Digest, Sha256};

use crate::config::link::SigningSettings;

const IFLAG_SIGNED: u8 = 0x01;
/// STX, len, incompat, compat, seq, sysid, compid, msgid[3].
const V2_HEADER: usize = 10;

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refused {
    /// Unsigned (or MAVLink 1) and not on the allow-unsigned list.
    Unsigned,
    /// Signed with another key, or a replayed / too old timestamp.
    BadSignature,
}

/// The key as the clients derive it: a file of exactly 32 bytes is the key itself, anything else
/// is a passphrase (trailing newline dropped) hashed with SHA-256, as MAVProxy `signing setup`
/// and pymavlink examples do.
pub fn key_from_file(path: &Path) -> Result<[u8; 32], String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if let Ok(key) = <[u8; 32]>::try_from(bytes.as_slice()) {
        return Ok(key);
    }
    let text = String::from_utf8_lossy(&bytes);
    let phrase = text.trim_end_matches(['\r', '\n']);
    if phrase.is_empty() {
        return Err(format!("{}: empty signing key file", path.display()));
    }
    Ok(key_from_passphrase(phrase))
}

/// SHA-256 of the passphrase (MAVProxy `signing setup <passphrase>`).
pub fn key_from_passphrase(phrase: &str) -> [u8; 32] {
    Sha256::digest(phrase.as_bytes()).into()
}

/// The signing state of one vehicle: one signer per link (its link id = link index) and one
/// verifier shared by all links (streams are told apart by the link id in the signature).
pub struct Signing {
    key: Option<[u8; 32]>,
    signers: Vec<SigningData>,
    verifier: Option<SigningData>,
    allow_unsigned: Vec<u32>,
    allow_setup: bool,
    links: usize,
}

impl Signing {
    /// No key: everything accepted, nothing signed, SETUP_SIGNING refused.
    pub fn disabled(links: usize) -> Signing {
        Signing {
            key: None,
            signers: Vec::new(),
            verifier: None,
            allow_unsigned: Vec::new(),
            allow_setup: false,
            links,
        }
    }

    /// The policy from the config (`[link.signing]`) and an optional key.
    pub fn new(
        settings: &SigningSettings,
        key: Option<[u8; 32]>,
        links: usize,
    ) -> Result<Signing, String> {
        let mut allow_unsigned = Vec::new();
        for name in &settings.allow_unsigned {
            let id = MavMessage::message_id_from_name(name).ok_or_else(|| {
                format!("link.signing.allow_unsigned: unknown message \"{name}\"")
            })?;
            allow_unsigned.push(id);
        }
        let mut s = Signing {
            allow_unsigned,
            allow_setup: settings.allow_setup_signing,
            ..Signing::disabled(links)
        };
        s.set_key(key);
        Ok(s)
    }

    pub fn is_enabled(&self) -> bool {
        self.key.is_some()
    }

    pub fn allows_setup(&self) -> bool {
        self.allow_setup
    }

    /// Sets the key (`None` or all zeros: signing off). Stream timestamps start over.
    pub fn set_key(&mut self, key: Option<[u8; 32]>) {
        self.key = key.filter(|k| k.iter().any(|&b| b != 0));
        match self.key {
            Some(k) => {
                self.signers = (0..self.links)
                    .map(|l| SigningData::from_config(SigningConfig::new(k, l as u8, true, false)))
                    .collect();
                self.verifier = Some(SigningData::from_config(SigningConfig::new(
                    k, 0, false, false,
                )));
            }
            None => {
                self.signers.clear();
                self.verifier = None;
            }
        }
    }

    /// Whether an incoming frame may be handled.
    pub fn check(&self, raw: &MAVLinkMessageRaw) -> Result<(), Refused> {
        let Some(verifier) = &self.verifier else {
            return Ok(());
        };
        let signed = match raw {
            MAVLinkMessageRaw::V1(_) => None,
            MAVLinkMessageRaw::V2(m) => {
                (m.incompatibility_flags() & IFLAG_SIGNED != 0).then_some(m)
            }
        };
        match signed {
            Some(m) if verifier.verify_signature(m) => Ok(()),
            Some(_) => Err(Refused::BadSignature),
            None if self.allow_unsigned.contains(&raw.message_id()) => Ok(()),
            None => Err(Refused::Unsigned),
        }
    }

    /// Signs an unsigned MAVLink 2 frame for `link` (other bytes are returned unchanged).
    pub fn sign(&self, link: usize, frame: Vec<u8>) -> Vec<u8> {
        let Some(signer) = self.signers.get(link) else {
            return frame;
        };
        sign_frame(signer, frame)
    }
}

/// Sets the signed flag (which changes the CRC), then lets the crate fill the signature.
fn sign_frame(signer: &SigningData, frame: Vec<u8>) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    let buf = raw.as_mut_slice();
    if frame.len() < V2_HEADER + 2
        || frame[0] != 0xFD
        || frame[2] & IFLAG_SIGNED != 0
        || frame.len() != V2_HEADER + frame[1] as usize + 2
        || frame.len() + 13 > buf.len()
    {
        return frame;
    }
    buf[..frame.len()].copy_from_slice(&frame);
    buf[2] |= IFLAG_SIGNED;
    let msgid = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
    let crc_at = frame.len() - 2;
    let crc = mavlink::calculate_crc(&buf[1..crc_at], MavMessage::extra_crc(msgid));
    buf[crc_at..crc_at + 2].copy_from_slice(&crc.to_le_bytes());
    signer.sign_message(&mut raw);
    raw.raw_bytes().to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::codec;
    use mavlink::MavHeader;
    use mavlink::dialects::common::*;

    fn settings() -> SigningSettings {
        SigningSettings {
            key_file: String::new(),
            allow_unsigned: vec!["HEARTBEAT".into(), "RADIO_STATUS".into()],
            allow_setup_signing: false,
        }
    }

    fn raw(bytes: &[u8]) -> MAVLinkMessageRaw {
        mavlink::MavlinkReader::new(bytes)
            .read_any_raw_message::<MavMessage>()
            .unwrap()
    }

    fn frame(msg: &MavMessage) -> Vec<u8> {
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 1,
        };
        codec::encode(&h, msg)
    }

    #[test]
    fn own_signed_frames_verify_once_and_unsigned_ones_follow_the_policy() {
        let key = key_from_passphrase("tiltsim");
        let tx = Signing::new(&settings(), Some(key), 1).unwrap();
        let rx = Signing::new(&settings(), Some(key), 1).unwrap();
        let arm = MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA::default());
        let signed = tx.sign(0, frame(&arm));
        assert_eq!(signed.len(), frame(&arm).len() + 13);
        assert_eq!(rx.check(&raw(&signed)), Ok(()));
        assert_eq!(
            rx.check(&raw(&signed)),
            Err(Refused::BadSignature),
            "replay"
        );
        assert_eq!(rx.check(&raw(&frame(&arm))), Err(Refused::Unsigned));
        let hb = frame(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
        assert_eq!(rx.check(&raw(&hb)), Ok(()));
        let other = Signing::new(&settings(), Some([7; 32]), 1).unwrap();
        assert_eq!(
            rx.check(&raw(&other.sign(0, frame(&arm)))),
            Err(Refused::BadSignature)
        );
        // a decoder without signing still reads signed frames
        assert_eq!(codec::decode_datagram(&signed).garbage_bytes, 0);
    }

    #[test]
    fn no_key_or_zero_key_accepts_everything_and_signs_nothing() {
        let mut s = Signing::new(&settings(), Some([0; 32]), 2).unwrap();
        assert!(!s.is_enabled());
        let f = frame(&MavMessage::PARAM_REQUEST_LIST(Default::default()));
        assert_eq!(s.sign(1, f.clone()), f);
        assert_eq!(s.check(&raw(&f)), Ok(()));
        s.set_key(Some([1; 32]));
        assert_eq!(s.check(&raw(&f)), Err(Refused::Unsigned));
    }

    #[test]
    fn key_files_are_raw_32_bytes_or_a_passphrase() {
        let dir = std::env::temp_dir().join(format!("tiltsim-signing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let raw_key = dir.join("raw.key");
        std::fs::write(&raw_key, [9u8; 32]).unwrap();
        assert_eq!(key_from_file(&raw_key).unwrap(), [9u8; 32]);
        let phrase = dir.join("phrase.key");
        std::fs::write(&phrase, "secret\n").unwrap();
        assert_eq!(
            key_from_file(&phrase).unwrap(),
            key_from_passphrase("secret")
        );
        let empty = dir.join("empty.key");
        std::fs::write(&empty, "").unwrap();
        assert!(key_from_file(&empty).is_err());
        assert!(key_from_file(&dir.join("missing")).is_err());
        let bad = SigningSettings {
            allow_unsigned: vec!["NOPE".into()],
            ..settings()
        };
        assert!(Signing::new(&bad, None, 1).is_err());
    }
}
