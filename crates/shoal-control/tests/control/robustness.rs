//! Property tests: for any finite inputs the autopilot gives a finite wrench within its limits
//! (or a zero wrench and a fault), in both modes, for every law and discretization.

use nalgebra::Vector6;
use proptest::prelude::*;
use shoal_control::reference::RefSample;
use shoal_control::{
    Autopilot, AutopilotConfig, ControllerKind, Discretization, Measurement, Targets,
    WrenchLimitSource,
};
use shoal_dynamics::Vehicle;

const KINDS: [ControllerKind; 3] = [
    ControllerKind::Gsta,
    ControllerKind::Bbsc,
    ControllerKind::Pid,
];
const DISCS: [Discretization; 3] = [
    Discretization::ExplicitEuler,
    Discretization::Implicit,
    Discretization::SemiImplicit,
];

fn within(ap: &Autopilot, w: &Vector6<f64>) -> bool {
    w.iter()
        .zip(ap.limits())
        .all(|(x, l)| x.is_finite() && *x >= l.lower - 1e-9 && *x <= l.upper + 1e-9)
}

fn sample() -> impl Strategy<Value = RefSample> {
    (-1e3f64..1e3, -1e2f64..1e2, -1e2f64..1e2).prop_map(|(value, rate, accel)| RefSample {
        value,
        rate,
        accel,
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn depth_yaw_outputs_are_finite_and_limited(
        kind in 0usize..3,
        disc in 0usize..3,
        steps in proptest::collection::vec(
            (-1e3f64..1e3, -4.0f64..4.0, -1.4f64..1.4, -1.4f64..1.4,
             proptest::option::of(-1e2f64..1e2), proptest::option::of(-1e2f64..1e2),
             sample(), sample()),
            1..20),
    ) {
        let v = Vehicle::builtin("lirmia3").unwrap();
        let mut cfg = AutopilotConfig::paper_depth_yaw(KINDS[kind]);
        cfg.discretization = DISCS[disc];
        let mut ap = Autopilot::new(cfg, &v).unwrap();
        for (k, (depth, yaw, roll, pitch, zr, yr, rz, ry)) in steps.into_iter().enumerate() {
            let m = Measurement {
                depth_m: depth,
                yaw_rad: yaw,
                roll_rad: roll,
                pitch_rad: pitch,
                depth_rate_m_s: zr,
                yaw_rate_rad_s: yr,
                ..Measurement::default()
            };
            let c = ap.step(k as f64 * 0.18, &m, &Targets::depth_yaw(rz, ry));
            prop_assert!(c.fault.is_none(), "{:?}", c.fault);
            prop_assert!(within(&ap, &c.wrench_body), "{}", c.wrench_body);
            // Only heave and yaw are commanded.
            for i in [0, 1, 3, 4] {
                prop_assert_eq!(c.wrench_body[i], 0.0);
            }
        }
    }

    #[test]
    fn six_dof_outputs_are_finite_and_limited(
        kind in 0usize..3,
        disc in 0usize..3,
        with_nu in any::<bool>(),
        steps in proptest::collection::vec(
            (proptest::array::uniform6(-10.0f64..10.0), proptest::array::uniform6(-5.0f64..5.0),
             proptest::array::uniform6(sample())),
            1..12),
    ) {
        let v = Vehicle::builtin("bluerov2-heavy").unwrap();
        let mut cfg = AutopilotConfig::paper_six_dof(KINDS[kind]);
        cfg.discretization = DISCS[disc];
        cfg.wrench_limits = WrenchLimitSource::Explicit {
            lower: [-80.0, -80.0, -100.0, -10.0, -10.0, -10.0],
            upper: [80.0, 80.0, 100.0, 10.0, 10.0, 10.0],
        };
        let mut ap = Autopilot::new(cfg, &v).unwrap();
        for (k, (mut eta, nu, axes)) in steps.into_iter().enumerate() {
            eta[4] = eta[4].clamp(-1.5, 1.5); // pitch away from the Euler singularity
            let m = Measurement {
                eta: Some(Vector6::from(eta)),
                nu: with_nu.then(|| Vector6::from(nu)),
                ..Measurement::default()
            };
            let c = ap.step(k as f64 * 0.01, &m, &Targets { axes });
            prop_assert!(c.fault.is_none(), "{:?}", c.fault);
            prop_assert!(within(&ap, &c.wrench_body), "{}", c.wrench_body);
            ap.report_applied(&(c.wrench_body * 0.5));
        }
    }

    #[test]
    fn non_finite_measurements_never_leak_into_the_wrench(
        kind in 0usize..3,
        which in 0usize..4,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let v = Vehicle::builtin("lirmia3").unwrap();
        let mut ap = Autopilot::new(AutopilotConfig::paper_depth_yaw(KINDS[kind]), &v).unwrap();
        let mut m = Measurement { depth_m: 1.0, yaw_rate_rad_s: Some(0.0), ..Measurement::default() };
        match which {
            0 => m.depth_m = bad,
            1 => m.yaw_rad = bad,
            2 => m.pitch_rad = bad,
            _ => m.yaw_rate_rad_s = Some(bad),
        }
        let t = Targets::depth_yaw(RefSample::hold(2.0), RefSample::hold(0.0));
        let c = ap.step(0.0, &m, &t);
        prop_assert!(c.fault.is_some());
        prop_assert_eq!(c.wrench_body, Vector6::zeros());
        // The next good sample works normally.
        m = Measurement { depth_m: 1.0, yaw_rate_rad_s: Some(0.0), ..Measurement::default() };
        let c = ap.step(0.18, &m, &t);
        prop_assert!(c.fault.is_none() && c.wrench_body[2] > 0.0);
    }
}
