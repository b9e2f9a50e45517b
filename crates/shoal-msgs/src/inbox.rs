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

/// Refuses non-increasing sequence numbers from one sender on one key, per sender session.
///
/// Each message carries its sender's session id (`boot`, drawn when the process starts). In
/// a session the first message is accepted whatever its `seq`; after that `seq` must
/// strictly increase (gaps are fine: lost or filtered messages). A new session (a restarted
/// sender) counts on its own from its first message, so nothing resets guards from outside —
/// no liveliness token, real or forged — and a forged session's huge `seq` blocks only
/// itself. The last [`SequenceGuard::SESSIONS`] sessions are remembered: a replay of one of
/// them is refused; an older one's replay is stale by then (the receiver's freshness check).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SequenceGuard {
    /// (session, last accepted seq), oldest first.
    sessions: Vec<(u64, u64)>,
}

/// Why a [`SequenceGuard`] refused a sequence number; both carry the session's last one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqRefusal {
    /// Not after the last one: stale or replayed.
    NotAfter(u64),
    /// More than [`SequenceGuard::MAX_JUMP`] past it.
    Leap(u64),
}

impl SequenceGuard {
    /// Sessions remembered per key.
    pub const SESSIONS: usize = 8;
    /// The largest step between two accepted numbers of one session: 2²⁰ ≈ 10⁶ lost
    /// messages (an hour's partition of a 50 Hz stream is 180 000). Further is a forgery.
    pub const MAX_JUMP: u64 = 1 << 20;

    pub fn new() -> Self {
        Self::default()
    }

    /// Would `seq` of session `boot` be accepted?
    pub fn check(&self, boot: u64, seq: u64) -> Result<(), SeqRefusal> {
        match self.sessions.iter().find(|(b, _)| *b == boot) {
            Some(&(_, last)) if seq <= last => Err(SeqRefusal::NotAfter(last)),
            Some(&(_, last)) if seq - last > Self::MAX_JUMP => Err(SeqRefusal::Leap(last)),
            _ => Ok(()),
        }
    }

    /// Accepts `seq` of session `boot` if it is after that session's last one (and not by
    /// more than [`SequenceGuard::MAX_JUMP`]).
    pub fn accept(&mut self, boot: u64, seq: u64) -> Result<(), SeqRefusal> {
        self.check(boot, seq)?;
        if let Some(i) = self.sessions.iter().position(|(b, _)| *b == boot) {
            self.sessions.remove(i);
        } else if self.sessions.len() == Self::SESSIONS {
            self.sessions.remove(0);
        }
        self.sessions.push((boot, seq));
        Ok(())
    }

    /// The last accepted `seq` of the most recently heard session.
    pub fn last(&self) -> Option<u64> {
        self.sessions.last().map(|&(_, s)| s)
    }
}

/// Fleet time from the tank (`clock` messages, lockstep sensor samples): it only runs forward,
/// by plausible steps, within one tank session. A new session (a new tank run, its `boot`)
/// starts it again.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ClockGuard {
    /// (session, tick, t_s) of the last accepted time.
    last: Option<(u64, u64, f64)>,
}

impl ClockGuard {
    /// The largest forward step of fleet time between two accepted messages, s: far more
    /// than a tank's tick or a lost burst of them, far less than "every vehicle is lost".
    pub const MAX_STEP_S: f64 = 60.0;

    pub fn new() -> Self {
        Self::default()
    }

    /// Accepts time `t_s` at tick `tick` of tank session `boot`, or says why not.
    pub fn accept(&mut self, boot: u64, tick: u64, t_s: f64) -> Result<f64, String> {
        if !t_s.is_finite() {
            return Err(format!("fleet time {t_s} is not a number"));
        }
        if let Some((b, last_tick, last_t)) = self.last
            && b == boot
        {
            if t_s < last_t || tick < last_tick {
                return Err(format!(
                    "fleet time runs backwards: t = {t_s} s (tick {tick}) after t = {last_t} s (tick {last_tick})"
                ));
            }
            if t_s - last_t > Self::MAX_STEP_S {
                return Err(format!(
                    "fleet time leaps {:.1} s (from {last_t} s to {t_s} s; at most {} s)",
                    t_s - last_t,
                    Self::MAX_STEP_S
                ));
            }
        }
        self.last = Some((boot, tick, t_s));
        Ok(t_s)
    }

    /// The last accepted fleet time.
    pub fn now_s(&self) -> Option<f64> {
        self.last.map(|(_, _, t)| t)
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
        let seq = env.header.seq;
        guard
            .accept(env.header.boot, seq)
            .map_err(|refusal| match refusal {
                SeqRefusal::NotAfter(last) => Error::Replayed {
                    kind,
                    sender: sender.to_owned(),
                    key: key.to_owned(),
                    seq,
                    last,
                },
                SeqRefusal::Leap(last) => Error::SequenceJump {
                    kind,
                    sender: sender.to_owned(),
                    key: key.to_owned(),
                    seq,
                    last,
                    max_jump: SequenceGuard::MAX_JUMP,
                },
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
        cmd_of(sender, 7, seq, t_s)
    }

    fn cmd_of(sender: &str, boot: u64, seq: u64, t_s: f64) -> Vec<u8> {
        encode(
            &Header {
                sender: NodeId::new(sender).unwrap(),
                boot,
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
        use SeqRefusal::*;
        assert_eq!(g.accept(1, 5), Ok(()));
        assert_eq!(g.accept(1, 5), Err(NotAfter(5)));
        assert_eq!(g.accept(1, 4), Err(NotAfter(5)));
        assert_eq!(g.accept(1, 9), Ok(()));
        assert_eq!(g.last(), Some(9));
        // A restarted sender: a new session counts from 1.
        assert_eq!(g.accept(2, 1), Ok(()));
        assert_eq!(g.last(), Some(1));
        // The old session's replays stay refused.
        assert_eq!(g.accept(1, 9), Err(NotAfter(9)));
        // A leap no loss explains is refused and does not move the guard.
        assert_eq!(g.accept(1, 9 + SequenceGuard::MAX_JUMP + 1), Err(Leap(9)));
        assert_eq!(g.accept(1, 9 + SequenceGuard::MAX_JUMP), Ok(()));
    }

    #[test]
    fn fleet_time_only_runs_forward_by_plausible_steps() {
        let mut c = ClockGuard::new();
        assert_eq!(c.accept(1, 0, 0.0), Ok(0.0));
        assert_eq!(c.accept(1, 10, 1.8), Ok(1.8));
        let back = c.accept(1, 9, 1.62).unwrap_err();
        assert!(back.contains("backwards"), "{back}");
        let leap = c.accept(1, 11, 1e12).unwrap_err();
        assert!(leap.contains("leaps"), "{leap}");
        assert!(c.accept(1, 11, f64::NAN).is_err());
        assert_eq!(c.now_s(), Some(1.8), "refusals leave it where it was");
        // A new tank run starts again at 0.
        assert_eq!(c.accept(2, 0, 0.0), Ok(0.0));
    }

    #[test]
    fn a_forged_huge_seq_blocks_only_its_own_session() {
        let mut g = SequenceGuard::new();
        assert_eq!(g.accept(100, 3), Ok(()));
        // Into the real session: refused.
        assert_eq!(g.accept(100, u64::MAX), Err(SeqRefusal::Leap(3)));
        // As a session of its own: it blocks only itself.
        assert_eq!(g.accept(666, u64::MAX), Ok(()));
        assert_eq!(g.accept(666, 1), Err(SeqRefusal::NotAfter(u64::MAX)));
        assert_eq!(g.accept(100, 4), Ok(()), "the real sender goes on");
        // A flood of forged sessions pushes the real one out of memory at worst: its next
        // message then opens it again (a replay of it is stale by then: freshness).
        for b in 0..(SequenceGuard::SESSIONS as u64 + 1) {
            g.accept(1000 + b, u64::MAX).unwrap();
        }
        assert_eq!(g.accept(100, 5), Ok(()));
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
        // The shore restarted: a new session, seq 1 is fine again.
        inbox
            .receive::<Command>(k1, &cmd_of("shore", 8, 1, 0.0), 0.0)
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
                boot: 1,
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
