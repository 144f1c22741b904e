//! The time-parametrized reference starts and ends at rest at the path's ends, respects its speed,
//! tangential and lateral acceleration limits, and its velocity is the derivative of its position.
mod common;

use quadnav_core::Reference;
use quadnav_plan::config::TimingConfig;
use quadnav_plan::{plan_reference, PlannerConfig, YawMode};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Time step of the numerical checks, s.
const DT: f64 = 1e-3;

#[test]
fn reference_starts_and_ends_at_rest() {
    let world = common::corridor();
    for yaw in [YawMode::Constant, YawMode::Heading] {
        let cfg = PlannerConfig {
            timing: TimingConfig {
                yaw,
                ..TimingConfig::default()
            },
            ..PlannerConfig::default()
        };
        let r = plan_reference(
            &world,
            &cfg,
            common::bounds(),
            common::DRONE_RADIUS,
            common::start(),
            common::goal(),
            &mut ChaCha8Rng::seed_from_u64(5),
        )
        .expect("solvable");
        let rf = &r.reference;
        let t_end = rf.duration();
        let lim = &cfg.timing;
        // Straight-line time at full speed is a lower bound.
        assert!(t_end > (common::goal() - common::start()).norm() / lim.max_speed);
        for t in [-1.0, 0.0] {
            let p = rf.sample(t);
            assert_eq!(p.pos, common::start());
            assert_eq!(p.vel.norm(), 0.0);
        }
        for t in [t_end, t_end + 5.0] {
            let p = rf.sample(t);
            assert_eq!(p.pos, common::goal());
            assert_eq!(p.vel.norm(), 0.0);
            assert_eq!(p.acc.norm(), 0.0);
        }
        assert!(rf.sample(1e-3).vel.norm() < 1e-3);
        assert!(rf.sample(t_end - 1e-3).vel.norm() < 1e-3);
        let n = (t_end / DT) as usize;
        let mut peak = 0.0f64;
        for k in 1..n {
            let t = k as f64 * DT;
            let p = rf.sample(t);
            let speed = p.vel.norm();
            peak = peak.max(speed);
            assert!(speed <= lim.max_speed + 1e-9, "t {t}: speed {speed}");
            assert!(rf.tangential_accel(t).abs() <= lim.max_accel + 1e-9);
            let fd = (rf.sample(t + DT).pos - rf.sample(t - DT).pos) / (2.0 * DT);
            assert!(
                (fd - p.vel).norm() < 0.05,
                "t {t}: fd {fd:?} vs vel {:?}",
                p.vel
            );
            if yaw == YawMode::Constant {
                assert_eq!(p.yaw, 0.0);
            }
        }
        assert!(
            peak > 0.9 * lim.max_speed,
            "cruises near the limit, peak {peak}"
        );
    }
}

#[test]
fn reference_is_send_sync() {
    fn assert_send_sync<T: Send + Sync + Clone>() {}
    assert_send_sync::<quadnav_plan::PathReference>();
}
