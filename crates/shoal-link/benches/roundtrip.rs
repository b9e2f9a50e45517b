//! Raw Zenoh round trips on loopback, no shoal messages: the floor under a lockstep tick.
//!
//! The sessions are those of `shoal run --transport zenoh`: a router on 127.0.0.1 (the tank's
//! role) and `n` clients of it (the agents'), each with its own session. The router puts a
//! payload the size of a sensor sample on `bench/<i>/ping` for every client; each client's
//! subscriber callback puts it back on `bench/<i>/pong`; an iteration ends when the router's
//! callback has counted all `n` answers. Publishers use the lockstep link's QoS
//! (`shoal_link::Qos::Lockstep`: block on congestion, real-time priority, batched) and
//! callbacks, as `TankServer` and `AgentNode::declare_on_tank` do. n = 1 is one round trip;
//! n = 16 and 32 are what a lockstep tick of that many vehicles costs without JSON, control
//! or physics. `each` gives every client its own session (one `shoal agent` per vehicle),
//! `shared` puts all n on one client session, as `shoal run --transport zenoh` hosts its agents
//! by default (`shoal_sim::AgentSessions`). Zenoh runs on one thread, as in `shoal run`
//! (`session::ONE_THREAD_ZENOH_RUNTIME`, unless `ZENOH_RUNTIME` is set), and on the CPU of the
//! bench's own thread (`shoal_link::affinity`; `SHOAL_BENCH_CHAIN_CPU=none` for none).
//! docs/performance.md ("Lockstep over Zenoh") reports them beside the ticks/s.
//!
//! cargo bench -p shoal-link --bench roundtrip

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use criterion::{Criterion, criterion_group};
use shoal_link::{affinity, session};
use tokio::sync::Notify;
use zenoh::key_expr::KeyExpr;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

/// A payload of the size of a sensor sample (docs/protocol.md §10.3: 286 bytes).
const PAYLOAD: [u8; 286] = [b'x'; 286];

/// How long one exchange may take before the bench gives up (a lost message).
const EXCHANGE_TIMEOUT: Duration = Duration::from_secs(10);

struct Fleet {
    router: Session,
    clients: Vec<Session>,
    pings: Vec<Publisher<'static>>,
    answers: Arc<(AtomicUsize, Notify)>,
    _pong_keys: Vec<KeyExpr<'static>>,
    _pongs: Subscriber<()>,
    _echoes: Vec<Subscriber<()>>,
}

async fn publisher(s: &Session, key: String) -> Publisher<'static> {
    s.declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(false)
        .await
        .expect("declare a publisher")
}

/// The clients' sessions: one each, or one for all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sessions {
    Each,
    Shared,
}

async fn fleet(n: usize, sessions: Sessions) -> Fleet {
    let (router, port) = session::open_loopback_router()
        .await
        .expect("open a router");
    // The answers' keys declared on the router, as `TankServer` declares the thrust keys its
    // wildcard subscriber receives (`shoal_link::declare_keys`).
    let mut pong_keys = Vec::new();
    for i in 0..n {
        pong_keys.push(
            router
                .declare_keyexpr(format!("bench/{i}/pong"))
                .await
                .expect("declare a key expression"),
        );
    }
    let answers = Arc::new((AtomicUsize::new(0), Notify::new()));
    let a = answers.clone();
    let pongs = router
        .declare_subscriber("bench/*/pong")
        .callback(move |_| {
            if a.0.fetch_add(1, Ordering::AcqRel) + 1 == n {
                a.1.notify_one();
            }
        })
        .await
        .expect("subscribe to the answers");
    let (mut clients, mut pings, mut echoes) = (Vec::new(), Vec::new(), Vec::new());
    let open_client = async || {
        let config = session::loopback_client(port).expect("a client config");
        session::open(config, session::OPEN_TIMEOUT)
            .await
            .expect("open a client")
    };
    let shared = match sessions {
        Sessions::Shared => Some(open_client().await),
        Sessions::Each => None,
    };
    for i in 0..n {
        let c = match &shared {
            Some(s) => s.clone(),
            None => open_client().await,
        };
        let back = publisher(&c, format!("bench/{i}/pong")).await;
        let echo = c
            .declare_subscriber(format!("bench/{i}/ping"))
            .callback(move |s| {
                back.put(s.payload().clone()).wait().expect("answer");
            })
            .await
            .expect("subscribe to the pings");
        pings.push(publisher(&router, format!("bench/{i}/ping")).await);
        if shared.is_none() {
            clients.push(c);
        }
        echoes.push(echo);
    }
    clients.extend(shared);
    for p in &pings {
        let listener = p.matching_listener().await.expect("a matching listener");
        if !p
            .matching_status()
            .await
            .expect("matching status")
            .matching()
        {
            while !listener.recv_async().await.expect("matching").matching() {}
        }
    }
    let f = Fleet {
        router,
        clients,
        pings,
        answers,
        _pong_keys: pong_keys,
        _pongs: pongs,
        _echoes: echoes,
    };
    // The answers' routes: a few warm-up exchanges (each bounded).
    for _ in 0..10 {
        tokio::time::timeout(EXCHANGE_TIMEOUT, f.exchange())
            .await
            .expect("a warm-up exchange in time");
    }
    f
}

impl Fleet {
    async fn exchange(&self) {
        let (count, all_in) = &*self.answers;
        count.store(0, Ordering::Release);
        for p in &self.pings {
            p.put(&PAYLOAD[..]).await.expect("ping");
        }
        while count.load(Ordering::Acquire) < self.pings.len() {
            all_in.notified().await;
        }
    }
}

fn roundtrip(c: &mut Criterion) {
    // The runtime of `shoal run`: two workers, the tank's loop on the thread that blocks on it,
    // which with Zenoh's thread is on one CPU unless SHOAL_BENCH_CHAIN_CPU says otherwise
    // (`none`, or a CPU number; `shoal run --chain-cpu`).
    let choice = match std::env::var("SHOAL_BENCH_CHAIN_CPU") {
        Ok(v) => v
            .parse()
            .expect("SHOAL_BENCH_CHAIN_CPU: auto, none or a CPU number"),
        Err(_) => affinity::ChainCpu::Auto,
    };
    let placement = affinity::place_chain(choice).expect("placing the chain");
    eprintln!(
        "chain: {}",
        placement.map_or("no CPU placement".to_string(), |p| format!(
            "on CPU {}",
            p.chain_cpu
        ))
    );
    let rt = affinity::fleet_runtime(placement).expect("a runtime");
    let mut g = c.benchmark_group("zenoh_round_trip");
    for (n, sessions) in [
        (1, Sessions::Each),
        (16, Sessions::Each),
        (16, Sessions::Shared),
        (32, Sessions::Each),
        (32, Sessions::Shared),
    ] {
        let mut f = rt.block_on(fleet(n, sessions));
        let name = match sessions {
            Sessions::Each => format!("{n}_clients"),
            Sessions::Shared => format!("{n}_clients_one_session"),
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                rt.block_on(async {
                    tokio::time::timeout(EXCHANGE_TIMEOUT, f.exchange())
                        .await
                        .expect("an exchange in time")
                })
            })
        });
        rt.block_on(async {
            for s in f.clients.drain(..).chain([f.router.clone()]) {
                session::close(s, session::CLOSE_TIMEOUT).await;
            }
        });
    }
    g.finish();
}

criterion_group!(benches, roundtrip);

fn main() {
    // SAFETY: no thread has been started yet.
    unsafe { session::use_one_zenoh_thread() };
    benches();
    Criterion::default().configure_from_args().final_summary();
}
