//! shoal-msgs messages on Zenoh: a typed publisher that numbers and encodes what it sends,
//! bounded waits for matching subscribers and liveliness tokens, and receive helpers.

use std::collections::BTreeSet;
use std::marker::PhantomData;
use std::time::Duration;

use shoal_msgs::{
    FleetId, Header, Key, Message, NodeId, Sequencer, TankTopic, VehicleId, VehicleTopic,
    encode_into,
};
use zenoh::bytes::{Encoding, ZBytes};
use zenoh::handlers::FifoChannelHandler;
use zenoh::key_expr::KeyExpr;
use zenoh::matching::{MatchingListener, MatchingStatus};
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

use crate::error::LinkError;

/// How a stream is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qos {
    /// Failsafe transitions: never dropped (`CongestionControl::Block`), high priority,
    /// batched like the lockstep link. Not `express`: an express message takes a batch of its
    /// own, and agents sharing one session on one Zenoh thread (the in-process fleet,
    /// `shoal_sim::AgentSessions::Shared`) that all change state in one go — e.g. when the
    /// shore's token goes away — put more of them from their callbacks than the link's queue
    /// has batches; the put then waited for the sending task of that same thread (5 s, until
    /// Zenoh closed the link). Batched, a 64 KiB batch holds a few hundred; on an idle link a
    /// message is sent at once either way.
    Control,
    /// State and telemetry: dropped under congestion rather than delaying control traffic.
    Status,
    /// The lockstep link (sensor samples, thrust commands, the clock): as [`Qos::Control`],
    /// but batched. A tick's samples leave the tank together and its commands come back
    /// together: on a link that carries several of them, Zenoh sends them in one batch (when
    /// the link is idle a message is sent at once, batched or not).
    Lockstep,
}

/// A publisher of one message kind on one key, with its own sequence numbers.
#[derive(Debug)]
pub struct Outbox<M> {
    publisher: Publisher<'static>,
    seq: Sequencer,
    key: String,
    buf: Vec<u8>,
    _kind: PhantomData<fn(M)>,
}

impl<M: Message> Outbox<M> {
    /// Declares the publisher of `key`, sending as `sender`.
    pub async fn declare(
        session: &Session,
        key: &Key,
        sender: NodeId,
        qos: Qos,
    ) -> Result<Self, LinkError> {
        let key = key.to_string();
        // Every payload is JSON (docs/protocol.md §3): say so to generic Zenoh clients.
        let builder = session
            .declare_publisher(key.clone())
            .encoding(Encoding::APPLICATION_JSON);
        let builder = match qos {
            Qos::Control => builder
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(false),
            Qos::Status => builder
                .congestion_control(CongestionControl::Drop)
                .priority(Priority::Data),
            Qos::Lockstep => builder
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(false),
        };
        let publisher = builder
            .await
            .map_err(|e| LinkError::zenoh(format!("declaring the publisher of `{key}`"), e))?;
        Ok(Self {
            publisher,
            seq: Sequencer::new(sender),
            key,
            buf: Vec::with_capacity(512),
            _kind: PhantomData,
        })
    }

    pub fn key(&self) -> &str {
        &self.key
    }

    /// Encodes `body` stamped `t_s` with the next sequence number and puts it.
    pub async fn put(&mut self, t_s: f64, body: &M) -> Result<Header, LinkError> {
        self.send(t_s, body, None)
    }

    /// As [`Outbox::put`], with a Zenoh attachment (e.g. a [`shoal_msgs::ControlReport`]).
    pub async fn put_with(
        &mut self,
        t_s: f64,
        body: &M,
        attachment: Option<Vec<u8>>,
    ) -> Result<Header, LinkError> {
        self.send(t_s, body, attachment)
    }

    /// As [`Outbox::put_with`], from synchronous code (a Zenoh callback): a Zenoh put does
    /// not wait for anything but room in the link's queue (`CongestionControl::Block`), and
    /// its future is that same call.
    pub fn send(
        &mut self,
        t_s: f64,
        body: &M,
        attachment: Option<Vec<u8>>,
    ) -> Result<Header, LinkError> {
        let header = self.seq.next(t_s);
        self.buf.clear();
        encode_into(&mut self.buf, &header, body)?;
        let payload = ZBytes::from(self.buf.as_slice());
        // The publisher's encoding, `application/json`. The attachment has no encoding in
        // Zenoh; a control report has its own fixed layout (docs/protocol.md §10.4).
        let put = self.publisher.put(payload);
        let result = match attachment {
            Some(a) => put.attachment(a).wait(),
            None => put.wait(),
        };
        result.map_err(|e| LinkError::zenoh(format!("putting on `{}`", self.key), e))?;
        Ok(header)
    }

    /// Whether a subscriber matches now.
    pub async fn is_matched(&self) -> Result<bool, LinkError> {
        self.is_matched_now()
    }

    /// As [`Outbox::is_matched`], from synchronous code.
    pub fn is_matched_now(&self) -> Result<bool, LinkError> {
        self.publisher
            .matching_status()
            .wait()
            .map(|s| s.matching())
            .map_err(|e| LinkError::zenoh(format!("matching status of `{}`", self.key), e))
    }

    /// A listener of this publisher's matching status.
    pub async fn matching_listener(
        &self,
    ) -> Result<MatchingListener<FifoChannelHandler<MatchingStatus>>, LinkError> {
        self.publisher
            .matching_listener()
            .await
            .map_err(|e| LinkError::zenoh(format!("matching listener of `{}`", self.key), e))
    }

    /// Waits until a subscriber matches (a `put` right after declaring can otherwise be lost).
    pub async fn wait_matched(&self, timeout: Duration) -> Result<(), LinkError> {
        let listener = self.matching_listener().await?;
        if self.is_matched_now()? {
            return Ok(());
        }
        let wait = async {
            while let Ok(status) = listener.recv_async().await {
                if status.matching() {
                    return true;
                }
            }
            false
        };
        match tokio::time::timeout(timeout, wait).await {
            Ok(true) => Ok(()),
            Ok(false) => Err(LinkError::Closed(format!(
                "matching listener of `{}`",
                self.key
            ))),
            Err(_) => Err(LinkError::timeout(
                format!("waiting for a subscriber of `{}`", self.key),
                timeout,
            )),
        }
    }
}

/// Declares `keys` on `session` (`Session::declare_keyexpr`) and returns them (keep them for
/// as long as the session receives on them). A session that receives through a wildcard
/// subscriber (a shore on `shoal/<fleet>/**`, the tank on `shoal/<fleet>/tank/*/thrust`) has no
/// resource for the concrete key of a sample unless it declared one: Zenoh then matches the key
/// against every subscription and routes it afresh, for every sample; a declared key has its
/// subscribers and routes cached (zenoh 1.10.2; docs/performance.md, "Lockstep over Zenoh").
pub async fn declare_keys(
    session: &Session,
    keys: impl IntoIterator<Item = Key>,
) -> Result<Vec<KeyExpr<'static>>, LinkError> {
    let mut declared = Vec::new();
    for key in keys {
        let key = key.to_string();
        let k = session
            .declare_keyexpr(key.clone())
            .await
            .map_err(|e| LinkError::zenoh(format!("declaring the key expression `{key}`"), e))?;
        declared.push(k);
    }
    Ok(declared)
}

/// The keys a whole-fleet subscriber (the shore) receives on at the lockstep rate: each
/// vehicle's tank link (sensors, thrust), state, telemetry and failsafe transitions, and the
/// fleet clock. For [`declare_keys`].
pub fn fleet_stream_keys(fleet: &FleetId, vehicles: &[VehicleId]) -> Vec<Key> {
    let mut keys = vec![Key::clock(fleet)];
    for v in vehicles {
        keys.extend([TankTopic::Sensors, TankTopic::Thrust].map(|t| Key::tank(fleet, v, t)));
        keys.extend(
            [
                VehicleTopic::State,
                VehicleTopic::Telemetry,
                VehicleTopic::Failsafe,
            ]
            .map(|t| Key::vehicle(fleet, v, t)),
        );
    }
    keys
}

/// The key and payload bytes of a received sample.
pub fn key_and_payload(sample: &Sample) -> (String, Vec<u8>) {
    (
        sample.key_expr().as_str().to_owned(),
        sample.payload().to_bytes().into_owned(),
    )
}

/// Waits until a liveliness token exists for every key in `keys` (concrete keys such as
/// `shoal/f1/auv1/alive`), at most `timeout`. The error lists the ones still missing.
pub async fn wait_alive(
    session: &Session,
    pattern: &str,
    keys: &[String],
    timeout: Duration,
) -> Result<(), LinkError> {
    let sub = session
        .liveliness()
        .declare_subscriber(pattern)
        .history(true)
        .await
        .map_err(|e| LinkError::zenoh(format!("liveliness subscriber on `{pattern}`"), e))?;
    let mut missing: BTreeSet<&str> = keys.iter().map(String::as_str).collect();
    let wait = async {
        while !missing.is_empty() {
            match sub.recv_async().await {
                Ok(s) if s.kind() == SampleKind::Put => {
                    missing.remove(s.key_expr().as_str());
                }
                Ok(_) => {}
                Err(_) => return false,
            }
        }
        true
    };
    let done = tokio::time::timeout(timeout, wait).await;
    match done {
        Ok(true) => Ok(()),
        Ok(false) => Err(LinkError::Closed(format!(
            "liveliness subscriber on `{pattern}`"
        ))),
        Err(_) => Err(LinkError::timeout(
            format!(
                "waiting for liveliness tokens; still missing: {}",
                missing.iter().copied().collect::<Vec<_>>().join(", ")
            ),
            timeout,
        )),
    }
}
