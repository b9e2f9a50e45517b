//! Receiver-side checks that need state: sequence numbers, timestamps, senders, rosters.
//!
//! [`Inbox::receive`] is what a Zenoh subscriber or queryable callback calls with the key and
//! the payload bytes; [`Inbox::accept`] runs the same checks on an already-built message (the
//! in-process `direct` transport), so both transports refuse exactly the same things.

use std::collections::{BTreeSet, HashMap};

use serde::{Deserialize, Serialize};

use crate::envelope::{Envelope, Kind, Message, check, decode};
use crate::error::Error;
use crate::id::{FleetId, VehicleId};
use crate::keys::Key;

/// Refuses non-increasing sequence numbers from one sender on one key.
///
/// The first message is accepted whatever its `seq`; after that `seq` must strictly increase.
/// Gaps are fine (lost or filtered messages). When a sender restarts it starts again at 1:
/// the receiver calls [`SequenceGuard::reset`] when the sender's liveliness token reappears.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SequenceGuard {
    last: Option<u64>,
}

impl SequenceGuard {
    pub fn new() -> Self {
        Self::default()
    }

    /// Would `seq` be accepted? On refusal, returns the last accepted sequence number.
    pub fn check(&self, seq: u64) -> Result<(), u64> {
        match self.last {
            Some(last) if seq <= last => Err(last),
            _ => Ok(()),
        }
    }

    /// Accepts `seq` if it is after the last one.
    pub fn accept(&mut self, seq: u64) -> Result<(), u64> {
        self.check(seq)?;
        self.last = Some(seq);
        Ok(())
    }

    pub fn last(&self) -> Option<u64> {
        self.last
    }

    pub fn reset(&mut self) {
        self.last = None;
    }
}

/// How far a message's `t_s` may be from the receiver's clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Freshness {
    /// Oldest accepted, s behind the receiver's clock.
    pub max_age_s: f64,
    /// Newest accepted, s ahead of the receiver's clock (clock skew).
    pub max_ahead_s: f64,
}

impl Default for Freshness {
    /// 5 s either way: a command older than the shore-link timeout is not acted on.
    fn default() -> Self {
        Self {
            max_age_s: 5.0,
            max_ahead_s: 5.0,
        }
    }
}

/// A receiver's view of one fleet: which vehicles it knows, how fresh messages must be, and the
/// last sequence number per key and kind.
#[derive(Debug, Clone)]
pub struct Inbox {
    fleet: FleetId,
    roster: Option<BTreeSet<VehicleId>>,
    freshness: Option<Freshness>,
    guards: HashMap<Kind, HashMap<String, SequenceGuard>>,
}

impl Inbox {
    /// Accepts any vehicle of `fleet` and any timestamp until told otherwise.
    pub fn new(fleet: FleetId) -> Self {
        Self {
            fleet,
            roster: None,
            freshness: None,
            guards: HashMap::new(),
        }
    }

    /// Only these vehicles are known; keys naming another are refused.
    pub fn with_roster(mut self, vehicles: impl IntoIterator<Item = VehicleId>) -> Self {
        self.roster = Some(vehicles.into_iter().collect());
        self
    }

    /// Refuse messages whose `t_s` is too far from the receiver's clock.
    pub fn with_freshness(mut self, freshness: Freshness) -> Self {
        self.freshness = Some(freshness);
        self
    }

    /// Adds a vehicle to the roster (e.g. when its liveliness token appears).
    pub fn admit(&mut self, vehicle: VehicleId) {
        if let Some(r) = &mut self.roster {
            r.insert(vehicle);
        }
    }

    /// Forgets the sequence numbers of every stream `sender` publishes: called when a node's
    /// liveliness token disappears, so that after a restart it may count from 1 again.
    pub fn forget(&mut self, sender: &str) {
        for (kind, by_key) in &mut self.guards {
            by_key
                .retain(|key, _| Key::parse(key).is_ok_and(|k| k.sender_of(*kind) != Some(sender)));
        }
    }

    pub fn fleet(&self) -> &FleetId {
        &self.fleet
    }

    /// Decodes and checks a payload that arrived on `key` at receiver time `now_s`.
    pub fn receive<M: Message>(
        &mut self,
        key: &str,
        payload: &[u8],
        now_s: f64,
    ) -> Result<Envelope<M>, Error> {
        let parsed = self.check_key(key, M::KIND)?;
        let env = decode::<M>(payload)?;
        self.check_and_record(&parsed, key, &env, now_s)?;
        Ok(env)
    }

    /// The same checks as [`Inbox::receive`] on a message that did not come as bytes.
    pub fn accept<M: Message>(
        &mut self,
        key: &Key,
        env: &Envelope<M>,
        now_s: f64,
    ) -> Result<(), Error> {
        let text = key.to_string();
        self.check_key(&text, M::KIND)?;
        check(env.header.t_s, &env.body)?;
        self.check_and_record(key, &text, env, now_s)
    }

    fn check_key(&self, key: &str, kind: Kind) -> Result<Key, Error> {
        let parsed = Key::parse(key)?;
        if parsed.fleet() != &self.fleet {
            return Err(Error::WrongFleet {
                key: key.to_owned(),
                got: parsed.fleet().to_string(),
                expected: self.fleet.to_string(),
            });
        }
        if parsed.sender_of(kind).is_none() {
            return Err(Error::WrongTopic {
                kind,
                key: key.to_owned(),
            });
        }
        if let (Some(roster), Some(v)) = (&self.roster, parsed.vehicle_id())
            && !roster.contains(v)
        {
            return Err(Error::UnknownVehicle {
                vehicle: v.to_string(),
                key: key.to_owned(),
            });
        }
        Ok(parsed)
    }

    fn check_and_record<M: Message>(
        &mut self,
        parsed: &Key,
        key: &str,
        env: &Envelope<M>,
        now_s: f64,
    ) -> Result<(), Error> {
        let kind = M::KIND;
        let sender = env.header.sender.as_str();
        let expected = parsed.sender_of(kind).unwrap_or_default();
        if sender != expected {
            return Err(Error::WrongSender {
                kind,
                key: key.to_owned(),
                sender: sender.to_owned(),
                expected: expected.to_owned(),
            });
        }
        if let Some(f) = self.freshness {
            let t_s = env.header.t_s;
            let age_s = now_s - t_s;
            // Written so that a NaN clock refuses rather than accepts.
            if age_s.is_nan() || age_s > f.max_age_s {
                return Err(Error::Stale {
                    kind,
                    sender: sender.to_owned(),
                    key: key.to_owned(),
                    t_s,
                    now_s,
                    age_s,
                    max_age_s: f.max_age_s,
                });
            }
            if -age_s > f.max_ahead_s {
                return Err(Error::FromFuture {
                    kind,
                    sender: sender.to_owned(),
                    key: key.to_owned(),
                    t_s,
                    now_s,
                    ahead_s: -age_s,
                    max_ahead_s: f.max_ahead_s,
                });
            }
        }
        let by_key = self.guards.entry(kind).or_default();
        let guard = match by_key.get_mut(key) {
            Some(g) => g,
            None => by_key.entry(key.to_owned()).or_default(),
        };
        guard
            .accept(env.header.seq)
            .map_err(|last| Error::Replayed {
                kind,
                sender: sender.to_owned(),
                key: key.to_owned(),
                seq: env.header.seq,
                last,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envelope::{Header, encode};
    use crate::id::NodeId;
    use crate::messages::{Command, CommandKind, SensorSample};

    fn fleet() -> FleetId {
        FleetId::new("f1").unwrap()
    }

    fn cmd(sender: &str, seq: u64, t_s: f64) -> Vec<u8> {
        encode(
            &Header {
                sender: NodeId::new(sender).unwrap(),
                seq,
                t_s,
            },
            &Command {
                command: CommandKind::Hold,
            },
        )
        .unwrap()
    }

    #[test]
    fn guard_refuses_replays_and_allows_gaps() {
        let mut g = SequenceGuard::new();
        assert_eq!(g.accept(5), Ok(()));
        assert_eq!(g.accept(5), Err(5));
        assert_eq!(g.accept(4), Err(5));
        assert_eq!(g.accept(9), Ok(()));
        assert_eq!(g.last(), Some(9));
        g.reset();
        assert_eq!(g.accept(1), Ok(()));
    }

    #[test]
    fn inbox_checks_sequence_per_key() {
        let mut inbox = Inbox::new(fleet());
        let k1 = "shoal/f1/auv1/cmd";
        let k2 = "shoal/f1/auv2/cmd";
        inbox
            .receive::<Command>(k1, &cmd("shore", 1, 0.0), 0.0)
            .unwrap();
        inbox
            .receive::<Command>(k2, &cmd("shore", 1, 0.0), 0.0)
            .unwrap();
        let err = inbox
            .receive::<Command>(k1, &cmd("shore", 1, 0.0), 0.0)
            .unwrap_err();
        assert!(
            matches!(&err, Error::Replayed { seq: 1, last: 1, key, .. } if key == k1),
            "{err}"
        );
        inbox
            .receive::<Command>(k1, &cmd("shore", 2, 0.0), 0.0)
            .unwrap();
        // The shore restarted: after forgetting it, seq 1 is fine again.
        inbox.forget("shore");
        inbox
            .receive::<Command>(k1, &cmd("shore", 1, 0.0), 0.0)
            .unwrap();
    }

    #[test]
    fn a_refused_message_does_not_advance_the_sequence() {
        let mut inbox = Inbox::new(fleet()).with_freshness(Freshness::default());
        let k = "shoal/f1/auv1/cmd";
        assert!(matches!(
            inbox.receive::<Command>(k, &cmd("shore", 10, 0.0), 100.0),
            Err(Error::Stale { .. })
        ));
        inbox
            .receive::<Command>(k, &cmd("shore", 2, 99.0), 100.0)
            .unwrap();
    }

    #[test]
    fn inbox_refuses_impostors_strangers_and_old_news() {
        let mut inbox = Inbox::new(fleet())
            .with_roster([VehicleId::new("auv1").unwrap()])
            .with_freshness(Freshness {
                max_age_s: 1.0,
                max_ahead_s: 0.5,
            });
        let k = "shoal/f1/auv1/cmd";
        let err = inbox
            .receive::<Command>(k, &cmd("auv1", 1, 10.0), 10.0)
            .unwrap_err();
        assert!(
            matches!(&err, Error::WrongSender { expected, sender, .. } if expected == "shore" && sender == "auv1"),
            "{err}"
        );
        let err = inbox
            .receive::<Command>("shoal/f1/auv9/cmd", &cmd("shore", 1, 10.0), 10.0)
            .unwrap_err();
        assert!(
            matches!(&err, Error::UnknownVehicle { vehicle, .. } if vehicle == "auv9"),
            "{err}"
        );
        let err = inbox
            .receive::<Command>("shoal/f2/auv1/cmd", &cmd("shore", 1, 10.0), 10.0)
            .unwrap_err();
        assert!(matches!(err, Error::WrongFleet { .. }), "{err}");
        let err = inbox
            .receive::<Command>("shoal/f1/auv1/state", &cmd("shore", 1, 10.0), 10.0)
            .unwrap_err();
        assert!(matches!(err, Error::WrongTopic { .. }), "{err}");
        let err = inbox
            .receive::<Command>(k, &cmd("shore", 1, 8.0), 10.0)
            .unwrap_err();
        assert!(err.to_string().contains("2 s old"), "{err}");
        let err = inbox
            .receive::<Command>(k, &cmd("shore", 1, 11.0), 10.0)
            .unwrap_err();
        assert!(matches!(err, Error::FromFuture { .. }), "{err}");
        let err = inbox
            .receive::<Command>(k, &cmd("shore", 1, 10.0), f64::NAN)
            .unwrap_err();
        assert!(matches!(err, Error::Stale { .. }), "{err}");
        inbox.admit(VehicleId::new("auv9").unwrap());
        inbox
            .receive::<Command>("shoal/f1/auv9/cmd", &cmd("shore", 1, 10.0), 10.0)
            .unwrap();
    }

    #[test]
    fn accept_runs_the_same_checks_in_process() {
        let mut inbox = Inbox::new(fleet());
        let key = Key::parse("shoal/f1/tank/auv1/sensors").unwrap();
        let mut env = Envelope {
            header: Header {
                sender: NodeId::tank(),
                seq: 1,
                t_s: 0.0,
            },
            body: SensorSample {
                depth_m: Some(1.0),
                ..SensorSample::empty(0, 0.0)
            },
        };
        inbox.accept(&key, &env, 0.0).unwrap();
        assert!(matches!(
            inbox.accept(&key, &env, 0.0),
            Err(Error::Replayed { .. })
        ));
        env.header.seq = 2;
        env.body.depth_m = Some(f64::NAN);
        assert!(matches!(
            inbox.accept(&key, &env, 0.0),
            Err(Error::NonFinite { .. })
        ));
    }
}
