//! Zenoh on one thread, as `shoal run --transport zenoh` runs it
//! (`session::ONE_THREAD_ZENOH_RUNTIME`): a callback that puts many never-dropped messages
//! (`Qos::Control`, failsafe transitions) on its own session must not wait for a sending task
//! that only its own thread can run. With `express` every put took a batch of its own, the
//! 17th found the link's queue empty of batches and waited 5 s, then Zenoh closed the link
//! (two hundred in-process agents on one session whose shore went away at once).
//!
//! Zenoh reads `ZENOH_RUNTIME` once per process, so the check runs in a child process of this
//! test binary with the variable set.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use shoal_link::session::{
    CLOSE_TIMEOUT, ONE_THREAD_ZENOH_RUNTIME, OPEN_TIMEOUT, close, loopback_client, open,
    open_loopback_router,
};
use shoal_link::{Outbox, Qos};
use shoal_msgs::{
    FailsafeCause, FailsafeMode, FailsafeTransition, FleetId, Key, VehicleId, VehicleTopic,
};
use tokio::sync::Notify;

/// As many transitions as two hundred agents sharing a session put in one callback batch.
const N: usize = 200;

#[test]
fn many_control_puts_from_one_callback_all_arrive_on_one_zenoh_thread() {
    let out = std::process::Command::new(std::env::current_exe().expect("the test binary"))
        .args([
            "--exact",
            "one_thread::child_puts_from_one_callback",
            "--ignored",
            "--nocapture",
        ])
        .env("ZENOH_RUNTIME", ONE_THREAD_ZENOH_RUNTIME)
        .output()
        .expect("run the test binary");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    assert!(text.contains("1 passed"), "the child ran no test: {text}");
}

#[test]
#[ignore = "run by many_control_puts_from_one_callback_all_arrive_on_one_zenoh_thread, in a child process with ZENOH_RUNTIME set"]
fn child_puts_from_one_callback() {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("a runtime");
    rt.block_on(async {
        let fleet = FleetId::new("t").unwrap();
        let (router, port) = open_loopback_router().await.unwrap();
        let client = open(loopback_client(port).unwrap(), OPEN_TIMEOUT)
            .await
            .unwrap();
        let got = Arc::new((AtomicUsize::new(0), Notify::new()));
        let g = got.clone();
        let _count = router
            .declare_subscriber(format!("shoal/{fleet}/*/failsafe"))
            .callback(move |_| {
                if g.0.fetch_add(1, Ordering::AcqRel) + 1 == N {
                    g.1.notify_one();
                }
            })
            .await
            .unwrap();
        let mut outboxes = Vec::new();
        for i in 0..N {
            let v = VehicleId::new(format!("v{i}")).unwrap();
            let key = Key::vehicle(&fleet, &v, VehicleTopic::Failsafe);
            let out = Outbox::<FailsafeTransition>::declare(&client, &key, v.into(), Qos::Control)
                .await
                .unwrap();
            // The router's subscriber is known to every publisher before anything is put.
            let listener = out.matching_listener().await.unwrap();
            if !out.is_matched_now().unwrap() {
                tokio::time::timeout(Duration::from_secs(10), async {
                    while !listener.recv_async().await.unwrap().matching() {}
                })
                .await
                .expect("the router's subscriber matched in time");
            }
            outboxes.push(out);
        }
        let outboxes = std::sync::Mutex::new(outboxes);
        // One sample from the router: its callback, on the client's side, puts all N.
        let _trigger = client
            .declare_subscriber("t/trigger")
            .callback(move |_| {
                let transition = FailsafeTransition {
                    from: FailsafeMode::Nominal,
                    to: FailsafeMode::Hold,
                    cause: FailsafeCause::ShoreLinkLost,
                    alarm: false,
                    active: vec![FailsafeCause::ShoreLinkLost],
                    detail: "the shore went away".into(),
                };
                for out in outboxes.lock().unwrap().iter_mut() {
                    out.send(1.0, &transition, None).expect("put");
                }
            })
            .await
            .unwrap();
        let trigger = router.declare_publisher("t/trigger").await.unwrap();
        let listener = trigger.matching_listener().await.unwrap();
        if !trigger.matching_status().await.unwrap().matching() {
            while !listener.recv_async().await.unwrap().matching() {}
        }
        trigger.put("go").await.unwrap();
        // Blocked, the puts would have waited 5 s and the link then closed, losing them: the
        // bound is far beyond either.
        tokio::time::timeout(Duration::from_secs(30), async {
            while got.0.load(Ordering::Acquire) < N {
                got.1.notified().await;
            }
        })
        .await
        .unwrap_or_else(|_| {
            panic!(
                "{} of {N} transitions arrived",
                got.0.load(Ordering::Acquire)
            )
        });
        drop(trigger);
        close(client, CLOSE_TIMEOUT).await;
        close(router, CLOSE_TIMEOUT).await;
    });
}
