//! `step` allocates nothing: a counting global allocator watches every law in both modes.
//! Its own test binary, and the allocator counts only the thread that asked it to: libtest's
//! main thread does its bookkeeping for a test (allocating) while that test already runs, and
//! on a loaded machine that lands inside the measured window (seen in CI: "Gsta Implicit
//! allocated 4").

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector6;
use shoal_control::reference::{ReferenceSet, paper_depth_sine, paper_yaw_sine};
use shoal_control::{
    Autopilot, AutopilotConfig, ControllerKind, Discretization, Measurement, Reference,
};
use shoal_dynamics::{State, Vehicle};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Const-initialised and without a destructor: reading it never allocates.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(Cell::get).unwrap_or(false) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn autopilot_steps_do_not_allocate() {
    COUNTING.with(|c| c.set(true));
    // The counter works: an allocation on this thread is seen.
    let before = ALLOCS.load(Ordering::SeqCst);
    drop(std::hint::black_box(Box::new(1_u64)));
    assert_eq!(
        ALLOCS.load(Ordering::SeqCst) - before,
        1,
        "the counting allocator is not counting"
    );
    let lirmia = Vehicle::builtin("lirmia3").unwrap();
    let rov = Vehicle::builtin("bluerov2-heavy").unwrap();
    let depth_yaw = ReferenceSet {
        z: Some(paper_depth_sine()),
        yaw: Some(paper_yaw_sine()),
        x: Some(Reference::spline(&[[0.0, 0.0], [5.0, 1.0], [9.0, 0.5]]).unwrap()),
        ..ReferenceSet::default()
    };
    let spiral = ReferenceSet::paper_spiral();
    let s = State {
        eta: Vector6::new(0.1, -0.2, 1.8, 0.02, -0.03, 1.6),
        nu: Vector6::new(0.1, 0.0, 0.05, 0.01, 0.0, 0.1),
    };
    for kind in [
        ControllerKind::Gsta,
        ControllerKind::Bbsc,
        ControllerKind::Pid,
    ] {
        for disc in [
            Discretization::ExplicitEuler,
            Discretization::Implicit,
            Discretization::SemiImplicit,
        ] {
            let mut cfg = AutopilotConfig::paper_depth_yaw(kind);
            cfg.discretization = disc;
            let mut a = Autopilot::new(cfg, &lirmia).unwrap();
            let mut cfg = AutopilotConfig::paper_six_dof(kind);
            cfg.discretization = disc;
            let mut b = Autopilot::new(cfg, &rov).unwrap();
            let (m1, m2) = (Measurement::lirmia_sensors(&s), Measurement::from_state(&s));
            let mut m3 = m2;
            m3.nu = None;
            let before = ALLOCS.load(Ordering::SeqCst);
            for k in 0..50 {
                let t = k as f64 * 0.18;
                let c = a.step_path(t, &m1, &depth_yaw);
                a.report_applied(&(c.wrench_body * 0.9));
                let c = b.step_path(t, if k % 2 == 0 { &m2 } else { &m3 }, &spiral);
                b.report_applied(&(c.wrench_body * 0.9));
            }
            let after = ALLOCS.load(Ordering::SeqCst);
            assert_eq!(after - before, 0, "{kind:?} {disc:?} allocated");
        }
    }
}
