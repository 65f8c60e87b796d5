//! The mission transfer protocol (spec sec. 6), sans-IO: upload with MISSION_REQUEST_INT only,
//! download, clear, set current; retries and timeouts driven by sim time. Fence and rally are
//! answered as unsupported. Items are checked one by one as they arrive; the first bad one ends
//! the upload with its MAV_MISSION_RESULT and the old mission stays.

use mavlink::dialects::common::*;

use crate::time::SimTime;

/// Who a transfer talks to: the link it came in on and the sender's ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Peer {
    pub link: usize,
    pub system_id: u8,
    pub component_id: u8,
}

/// The vehicle re-requests a missing item after this long, s of sim time.
pub const RETRY_AFTER_S: f64 = 1.5;
/// And gives up after this many tries.
pub const MAX_RETRIES: u32 = 10;
/// A download with no request for this long is forgotten, s.
const DOWNLOAD_IDLE_S: f64 = 10.0;

#[derive(Clone, Debug, PartialEq)]
enum Transfer {
    Idle,
    Receiving {
        peer: Peer,
        count: u16,
        items: Vec<MISSION_ITEM_INT_DATA>,
        last_request: SimTime,
        retries: u32,
    },
    Sending {
        peer: Peer,
        last_activity: SimTime,
    },
}

/// What the protocol wants done. Short-lived, so the large variant is not boxed.
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum MissionOut {
    /// Send this to the peer's link.
    Send(usize, MavMessage),
    /// A complete, checked mission replaces the old one.
    Replace(Vec<MISSION_ITEM_INT_DATA>),
    /// MISSION_SET_CURRENT(seq).
    SetCurrent(u16),
}

/// Checks one item before it is accepted.
pub type Validator<'a> = &'a dyn Fn(&MISSION_ITEM_INT_DATA) -> Result<(), MavMissionResult>;

#[derive(Clone, Debug, PartialEq)]
pub struct MissionProto {
    items: Vec<MISSION_ITEM_INT_DATA>,
    transfer: Transfer,
    /// Uploads that ended in an error or timeout, for the bad-input counter.
    pub failed_uploads: u32,
}

impl Default for MissionProto {
    fn default() -> Self {
        Self::new()
    }
}

fn ack(peer: &Peer, result: MavMissionResult, mission_type: MavMissionType) -> MissionOut {
    MissionOut::Send(
        peer.link,
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: peer.system_id,
            target_component: peer.component_id,
            mavtype: result,
            mission_type,
            opaque_id: 0,
        }),
    )
}

fn request(peer: &Peer, seq: u16) -> MissionOut {
    MissionOut::Send(
        peer.link,
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: peer.system_id,
            target_component: peer.component_id,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
    )
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

impl MissionProto {
    pub fn new() -> MissionProto {
        MissionProto {
            items: Vec::new(),
            transfer: Transfer::Idle,
            failed_uploads: 0,
        }
    }

    /// The accepted mission.
    pub fn items(&self) -> &[MISSION_ITEM_INT_DATA] {
        &self.items
    }

    /// Installs a mission without a transfer (a file loaded at start).
    pub fn load(&mut self, items: Vec<MISSION_ITEM_INT_DATA>) {
        self.items = items;
    }

    pub fn is_receiving(&self) -> bool {
        matches!(self.transfer, Transfer::Receiving { .. })
    }

    /// Handles one message from `peer`; `current` is the autopilot's current item (for download).
    pub fn handle(
        &mut self,
        peer: Peer,
        msg: &MavMessage,
        now: SimTime,
        current: u16,
        validate: Validator,
    ) -> Vec<MissionOut> {
        match msg {
            MavMessage::MISSION_COUNT(c) => self.on_count(peer, c, now),
            MavMessage::MISSION_ITEM_INT(item) => self.on_item(peer, item, now, validate),
            MavMessage::MISSION_ITEM(m) => vec![ack(
                &peer,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                m.mission_type,
            )],
            MavMessage::MISSION_REQUEST_LIST(r) => self.on_request_list(peer, r.mission_type, now),
            MavMessage::MISSION_REQUEST_INT(r) => {
                self.on_request_item(peer, r.seq, r.mission_type, now, current)
            }
            MavMessage::MISSION_REQUEST(r) => vec![ack(
                &peer,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                r.mission_type,
            )],
            MavMessage::MISSION_CLEAR_ALL(c) => {
                if c.mission_type == MISSION {
                    self.transfer = Transfer::Idle;
                    self.items.clear();
                    vec![
                        MissionOut::Replace(Vec::new()),
                        ack(
                            &peer,
                            MavMissionResult::MAV_MISSION_ACCEPTED,
                            c.mission_type,
                        ),
                    ]
                } else {
                    vec![ack(
                        &peer,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                        c.mission_type,
                    )]
                }
            }
            MavMessage::MISSION_ACK(_) => {
                // The GCS ends a download, or cancels an upload.
                if let Transfer::Receiving { peer: p, .. } = self.transfer
                    && p == peer
                {
                    tracing::info!("mission upload cancelled by the ground station");
                }
                self.transfer = Transfer::Idle;
                Vec::new()
            }
            MavMessage::MISSION_SET_CURRENT(s) => vec![MissionOut::SetCurrent(s.seq)],
            _ => Vec::new(),
        }
    }

    fn on_count(&mut self, peer: Peer, c: &MISSION_COUNT_DATA, now: SimTime) -> Vec<MissionOut> {
        if c.mission_type != MISSION {
            return vec![ack(
                &peer,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                c.mission_type,
            )];
        }
        if c.count == 0 {
            self.transfer = Transfer::Idle;
            self.items.clear();
            return vec![
                MissionOut::Replace(Vec::new()),
                ack(&peer, MavMissionResult::MAV_MISSION_ACCEPTED, MISSION),
            ];
        }
        if c.count > 1000 {
            return vec![ack(&peer, MavMissionResult::MAV_MISSION_NO_SPACE, MISSION)];
        }
        self.transfer = Transfer::Receiving {
            peer,
            count: c.count,
            items: Vec::new(),
            last_request: now,
            retries: 0,
        };
        vec![request(&peer, 0)]
    }

    fn on_item(
        &mut self,
        peer: Peer,
        item: &MISSION_ITEM_INT_DATA,
        now: SimTime,
        validate: Validator,
    ) -> Vec<MissionOut> {
        if item.mission_type != MISSION {
            return vec![ack(
                &peer,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                item.mission_type,
            )];
        }
        let Transfer::Receiving {
            peer: p,
            count,
            items,
            last_request,
            retries,
        } = &mut self.transfer
        else {
            tracing::debug!(seq = item.seq, "MISSION_ITEM_INT outside an upload dropped");
            return Vec::new();
        };
        if *p != peer {
            return vec![ack(&peer, MavMissionResult::MAV_MISSION_DENIED, MISSION)];
        }
        let next = items.len() as u16;
        if item.seq != next {
            // A duplicate or an item from the future: ask again for the one we need.
            *last_request = now;
            return vec![request(&peer, next)];
        }
        if let Err(result) = validate(item) {
            tracing::warn!(seq = item.seq, command = ?item.command, ?result, "mission item refused");
            self.transfer = Transfer::Idle;
            self.failed_uploads += 1;
            return vec![ack(&peer, result, MISSION)];
        }
        items.push(item.clone());
        *retries = 0;
        *last_request = now;
        if items.len() as u16 == *count {
            let mission = std::mem::take(items);
            self.items = mission.clone();
            self.transfer = Transfer::Idle;
            vec![
                MissionOut::Replace(mission),
                ack(&peer, MavMissionResult::MAV_MISSION_ACCEPTED, MISSION),
            ]
        } else {
            vec![request(&peer, next + 1)]
        }
    }

    fn on_request_list(
        &mut self,
        peer: Peer,
        mission_type: MavMissionType,
        now: SimTime,
    ) -> Vec<MissionOut> {
        let count = if mission_type == MISSION {
            self.items.len() as u16
        } else {
            0
        };
        if mission_type == MISSION && count > 0 {
            self.transfer = Transfer::Sending {
                peer,
                last_activity: now,
            };
        }
        vec![MissionOut::Send(
            peer.link,
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: peer.system_id,
                target_component: peer.component_id,
                mission_type,
                opaque_id: 0,
            }),
        )]
    }

    fn on_request_item(
        &mut self,
        peer: Peer,
        seq: u16,
        mission_type: MavMissionType,
        now: SimTime,
        current: u16,
    ) -> Vec<MissionOut> {
        if mission_type != MISSION {
            return vec![ack(
                &peer,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                mission_type,
            )];
        }
        let Some(item) = self.items.get(seq as usize) else {
            return vec![ack(
                &peer,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                MISSION,
            )];
        };
        if let Transfer::Sending { last_activity, .. } = &mut self.transfer {
            *last_activity = now;
        }
        let mut out = item.clone();
        out.target_system = peer.system_id;
        out.target_component = peer.component_id;
        out.seq = seq;
        out.current = u8::from(seq == current);
        vec![MissionOut::Send(
            peer.link,
            MavMessage::MISSION_ITEM_INT(out),
        )]
    }

    /// Retries and timeouts. Call once per tick (cheap when idle).
    pub fn tick(&mut self, now: SimTime) -> Vec<MissionOut> {
        match &mut self.transfer {
            Transfer::Idle => Vec::new(),
            Transfer::Sending { last_activity, .. } => {
                if now.saturating_sub(*last_activity).as_secs_f64() > DOWNLOAD_IDLE_S {
                    self.transfer = Transfer::Idle;
                }
                Vec::new()
            }
            Transfer::Receiving {
                peer,
                items,
                last_request,
                retries,
                ..
            } => {
                if now.saturating_sub(*last_request).as_secs_f64() < RETRY_AFTER_S {
                    return Vec::new();
                }
                let peer = *peer;
                if *retries >= MAX_RETRIES {
                    tracing::warn!("mission upload timed out");
                    self.transfer = Transfer::Idle;
                    self.failed_uploads += 1;
                    return vec![ack(
                        &peer,
                        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                        MISSION,
                    )];
                }
                *retries += 1;
                *last_request = now;
                vec![request(&peer, items.len() as u16)]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GCS: Peer = Peer {
        link: 0,
        system_id: 255,
        component_id: 190,
    };

    fn ok(_: &MISSION_ITEM_INT_DATA) -> Result<(), MavMissionResult> {
        Ok(())
    }

    fn item(seq: u16) -> MavMessage {
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            z: 5.0,
            ..Default::default()
        })
    }

    fn count(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            ..Default::default()
        })
    }

    fn requested(out: &[MissionOut]) -> Option<u16> {
        out.iter().find_map(|o| match o {
            MissionOut::Send(_, MavMessage::MISSION_REQUEST_INT(r)) => Some(r.seq),
            _ => None,
        })
    }

    fn acked(out: &[MissionOut]) -> Option<MavMissionResult> {
        out.iter().find_map(|o| match o {
            MissionOut::Send(_, MavMessage::MISSION_ACK(a)) => Some(a.mavtype),
            _ => None,
        })
    }

    #[test]
    fn upload_of_three_with_a_lost_item_is_retried_and_accepted() {
        let mut m = MissionProto::new();
        let t = SimTime::from_secs_f64;
        assert_eq!(
            requested(&m.handle(GCS, &count(3), t(0.0), 0, &ok)),
            Some(0)
        );
        assert_eq!(requested(&m.handle(GCS, &item(0), t(0.1), 0, &ok)), Some(1));
        // item 1 is lost: nothing before the retry time, then the same request again
        assert!(m.tick(t(1.0)).is_empty());
        assert_eq!(requested(&m.tick(t(1.7))), Some(1));
        // a duplicate of item 0 is answered with the request for 1 again
        assert_eq!(requested(&m.handle(GCS, &item(0), t(1.8), 0, &ok)), Some(1));
        assert_eq!(requested(&m.handle(GCS, &item(1), t(1.9), 0, &ok)), Some(2));
        let out = m.handle(GCS, &item(2), t(2.0), 0, &ok);
        assert_eq!(acked(&out), Some(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(
            out.iter()
                .any(|o| matches!(o, MissionOut::Replace(v) if v.len() == 3))
        );
        assert_eq!(m.items().len(), 3);
    }

    #[test]
    fn silence_ends_the_upload_with_cancelled_and_keeps_the_old_mission() {
        let mut m = MissionProto::new();
        m.load(vec![MISSION_ITEM_INT_DATA::default()]);
        m.handle(GCS, &count(2), SimTime::ZERO, 0, &ok);
        let mut last = Vec::new();
        for k in 1..=(MAX_RETRIES + 1) {
            last = m.tick(SimTime::from_secs_f64(k as f64 * (RETRY_AFTER_S + 0.01)));
        }
        assert_eq!(
            acked(&last),
            Some(MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
        );
        assert_eq!(m.items().len(), 1);
        assert!(!m.is_receiving());
    }

    #[test]
    fn cancel_and_bad_sequence_and_bad_items() {
        let mut m = MissionProto::new();
        m.handle(GCS, &count(2), SimTime::ZERO, 0, &ok);
        // an item from the future: re-request 0
        assert_eq!(
            requested(&m.handle(GCS, &item(1), SimTime::ZERO, 0, &ok)),
            Some(0)
        );
        // the GCS cancels with a MISSION_ACK
        m.handle(
            GCS,
            &MavMessage::MISSION_ACK(Default::default()),
            SimTime::ZERO,
            0,
            &ok,
        );
        assert!(!m.is_receiving());
        assert!(m.handle(GCS, &item(0), SimTime::ZERO, 0, &ok).is_empty());
        // a validator refusing the item ends the upload with its code
        let bad = |_: &MISSION_ITEM_INT_DATA| Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
        m.handle(GCS, &count(1), SimTime::ZERO, 0, &ok);
        let out = m.handle(GCS, &item(0), SimTime::ZERO, 0, &bad);
        assert_eq!(
            acked(&out),
            Some(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME)
        );
        assert!(m.items().is_empty());
        // fence upload and plain MISSION_ITEM are unsupported
        let fence = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
            ..Default::default()
        });
        assert_eq!(
            acked(&m.handle(GCS, &fence, SimTime::ZERO, 0, &ok)),
            Some(MavMissionResult::MAV_MISSION_UNSUPPORTED)
        );
        let float_item = MavMessage::MISSION_ITEM(Default::default());
        assert_eq!(
            acked(&m.handle(GCS, &float_item, SimTime::ZERO, 0, &ok)),
            Some(MavMissionResult::MAV_MISSION_UNSUPPORTED)
        );
    }

    #[test]
    fn download_marks_the_current_item_and_rally_has_none() {
        let mut m = MissionProto::new();
        m.load(vec![
            MISSION_ITEM_INT_DATA::default(),
            MISSION_ITEM_INT_DATA::default(),
        ]);
        let list = MavMessage::MISSION_REQUEST_LIST(Default::default());
        let out = m.handle(GCS, &list, SimTime::ZERO, 1, &ok);
        assert!(
            matches!(&out[0], MissionOut::Send(0, MavMessage::MISSION_COUNT(c)) if c.count == 2 && c.target_system == 255)
        );
        let req = |seq| {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                ..Default::default()
            })
        };
        let out = m.handle(GCS, &req(1), SimTime::ZERO, 1, &ok);
        assert!(
            matches!(&out[0], MissionOut::Send(_, MavMessage::MISSION_ITEM_INT(i)) if i.seq == 1 && i.current == 1)
        );
        assert_eq!(
            acked(&m.handle(GCS, &req(5), SimTime::ZERO, 1, &ok)),
            Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
        );
        let rally = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            mission_type: MavMissionType::MAV_MISSION_TYPE_RALLY,
            ..Default::default()
        });
        assert!(
            matches!(&m.handle(GCS, &rally, SimTime::ZERO, 1, &ok)[0], MissionOut::Send(_, MavMessage::MISSION_COUNT(c)) if c.count == 0)
        );
    }
}
