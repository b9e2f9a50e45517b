//! `cargo run -p shoal-scenario --example quick -- SCENARIO [OUT_DIR]`: runs a scenario and prints
//! the RMSE of every tracked axis (a development aid; the product is `shoal run`).
fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: quick SCENARIO [OUT_DIR]");
    let out = args.next();
    let s = shoal_scenario::Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut run = shoal_scenario::runner::Run::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    let t0 = std::time::Instant::now();
    run.run_to_end(|_, _| {}).unwrap_or_else(|e| panic!("{e}"));
    let sum = run.summary(
        shoal_scenario::summary::Transport::Direct,
        t0.elapsed().as_secs_f64(),
    );
    for v in &sum.vehicles {
        for (a, m) in &v.axes {
            println!(
                "{:<22} {:<6} rmse {:>9.4} {:<3} max {:>9.4} sat {:>6.2} s chat {:>9.1}",
                v.id,
                a.name(),
                m.rmse,
                m.unit.as_str(),
                m.max_abs,
                m.saturated_s,
                m.chattering
            );
        }
        if let Some(f) = &v.failsafe {
            println!("{:<22} failsafe: {}", v.id, f.reason);
        }
    }
    println!(
        "collisions: {}, wall {:.2} s",
        sum.collisions.len(),
        sum.wall_time_s
    );
    if let Some(dir) = out {
        shoal_scenario::output::write_all(std::path::Path::new(&dir), &s, &run, &sum, "quick")
            .unwrap_or_else(|e| panic!("{e}"));
    }
}
