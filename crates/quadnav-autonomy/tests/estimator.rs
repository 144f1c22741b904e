//! The state estimator on a known trajectory: IMU and motion capture simulated from an analytic
//! motion (position, attitude, rates and specific force in closed form), fused by the EKF.
//! Checks consistency (NEES), bias estimation, and recovery after an outage of the absolute
//! sensor.

use nalgebra::{UnitQuaternion, Vector3};
use quadnav_autonomy::estimation::Sensing;
use quadnav_core::State;
use quadnav_sim::sensors::{SensorsConfig, Source};

const G: f64 = 9.8;

/// A drone circling (radius 1 m, 0.8 rad/s) while bobbing, yawing and rolling: the truth at `t`
/// and its body-frame specific force.
fn truth(t: f64) -> (State, Vector3<f64>) {
    let w = 0.8;
    let p = Vector3::new(
        (w * t).cos(),
        (w * t).sin(),
        1.0 + 0.2 * (2.0 * w * t).sin(),
    );
    let v = Vector3::new(
        -w * (w * t).sin(),
        w * (w * t).cos(),
        0.4 * w * (2.0 * w * t).cos(),
    );
    let a = Vector3::new(
        -w * w * (w * t).cos(),
        -w * w * (w * t).sin(),
        -0.8 * w * w * (2.0 * w * t).sin(),
    );
    // Attitude: yaw ψ = 0.5 t, then roll φ = 0.2 sin(1.3 t).
    let (psi, psi_dot) = (0.5 * t, 0.5);
    let (phi, phi_dot) = (0.2 * (1.3 * t).sin(), 0.26 * (1.3 * t).cos());
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), phi);
    let q = rz * rx;
    let omega = rx.inverse() * Vector3::new(0.0, 0.0, psi_dot) + Vector3::new(phi_dot, 0.0, 0.0);
    let f = q.inverse() * (a + Vector3::new(0.0, 0.0, G));
    (
        State {
            pos_world: p,
            vel_world: v,
            world_from_body: q,
            omega_body: omega,
        },
        f,
    )
}

/// Flies the analytic motion for `seconds` at a 240 Hz "plant" with 4 IMU samples per step;
/// calls `each(t, sensing, truth)` once per plant step.
fn fly(
    cfg: &SensorsConfig,
    seed: u64,
    seconds: f64,
    mut each: impl FnMut(f64, &Sensing, &State),
) -> Sensing {
    let dt = 1.0 / 240.0;
    let mut s = Sensing::new(cfg, dt, G, &truth(0.0).0, seed)
        .expect("valid")
        .expect("estimated");
    let n = s.substeps();
    let h = dt / n as f64;
    let steps = (seconds / dt) as usize;
    for k in 0..steps {
        for j in 1..=n {
            let t = k as f64 * dt + j as f64 * h;
            let (x, f) = truth(t);
            s.sample(t, h, &x, &f);
        }
        s.evaluate();
        let t = (k + 1) as f64 * dt;
        each(t, &s, &truth(t).0);
    }
    s
}

fn mocap() -> SensorsConfig {
    SensorsConfig {
        source: Source::Mocap,
        ..SensorsConfig::default()
    }
}

#[test]
fn the_filter_is_consistent_on_a_known_trajectory() {
    let mut sq = 0.0;
    let mut n = 0usize;
    let s = fly(&mocap(), 1, 60.0, |_, s, x| {
        sq += (s.estimate().pos_world - x.pos_world).norm_squared();
        n += 1;
    });
    let st = s.stats();
    let rms = (sq / n as f64).sqrt();
    // 1 mm mocap noise at 100 Hz and a good IMU: the fused position is better than one fix.
    assert!(rms < 1e-3, "position error RMS {rms} m");
    // A consistent filter averages NEES = 9 (the degrees of freedom) and stays inside the
    // 95 % χ² band 95 % of the time.
    assert!(
        (7.0..11.5).contains(&st.nees_mean),
        "mean NEES {} (9 if consistent)",
        st.nees_mean
    );
    assert!(st.nees_in_band > 0.88, "in band {}", st.nees_in_band);
    assert_eq!(st.rejected, 0);
    // Every measurement is fused but the ones still in flight (10 ms latency) at the end.
    assert!(st.measurements - st.fused <= 2, "{st:?}");
}

#[test]
fn an_unmodelled_force_fails_the_consistency_check() {
    // The check has teeth: the same flight, but the accelerometer also feels a 0.3 m/s² push
    // along x that the truth does not have (the filter's model cannot explain it as a bias: it
    // varies at 0.7 rad/s). The NEES must leave the χ² band.
    let dt = 1.0 / 240.0;
    let mut s = Sensing::new(&mocap(), dt, G, &truth(0.0).0, 2)
        .expect("valid")
        .expect("estimated");
    let n = s.substeps();
    let h = dt / n as f64;
    for k in 0..(30.0 / dt) as usize {
        for j in 1..=n {
            let t = k as f64 * dt + j as f64 * h;
            let (x, f) = truth(t);
            let push = Vector3::new(0.3 * (0.7 * t).sin(), 0.0, 0.0);
            s.sample(t, h, &x, &(f + push));
        }
        s.evaluate();
    }
    let st = s.stats();
    assert!(st.nees_mean > 19.0, "mean NEES {}", st.nees_mean);
}

#[test]
fn biases_are_estimated() {
    let mut cfg = mocap();
    cfg.imu.gyro_bias_init = 0.05;
    cfg.imu.accel_bias_init = 0.3;
    let s = fly(&cfg, 3, 60.0, |_, _, _| {});
    let (bg, ba) = s.true_biases();
    let st = s.stats();
    assert!(
        bg.norm() > 0.02 && ba.norm() > 0.1,
        "biases drawn {bg} {ba}"
    );
    assert!(
        st.final_gyro_bias_error < 0.1 * bg.norm(),
        "gyro bias error {} of {}",
        st.final_gyro_bias_error,
        bg.norm()
    );
    assert!(
        st.final_accel_bias_error < 0.1 * ba.norm(),
        "accel bias error {} of {}",
        st.final_accel_bias_error,
        ba.norm()
    );
}

#[test]
fn the_estimate_recovers_after_an_outage() {
    let mut cfg = mocap();
    cfg.outages = vec![[20.0, 2.0]];
    let mut before = 0.0f64;
    let mut during = 0.0f64;
    let mut after = 0.0f64;
    let mut std_during = 0.0f64;
    let s = fly(&cfg, 4, 30.0, |t, s, x| {
        let e = (s.estimate().pos_world - x.pos_world).norm();
        let c = &s.estimator().ekf().cov;
        let std = ((c[(0, 0)] + c[(1, 1)] + c[(2, 2)]) / 3.0).sqrt();
        if (10.0..20.0).contains(&t) {
            before = before.max(e);
        } else if (20.0..22.0).contains(&t) {
            during = during.max(e);
            std_during = std_during.max(std);
        } else if t > 23.0 {
            after = after.max(e);
        }
    });
    // Dead reckoning on the IMU for 2 s drifts (and the filter knows it: its σ grows); one
    // second after the fixes return the error is back to the millimetre.
    assert!(during > 5.0 * before, "during {during} vs before {before}");
    assert!(std_during > 5.0 * 1e-3, "σ during the outage {std_during}");
    assert!(after < 3e-3, "after {after}");
    assert!(s.stats().dropped > 150);
}

#[test]
fn lighthouse_dropouts_and_flow_deck_drift() {
    let mut lh = SensorsConfig {
        source: Source::Lighthouse,
        ..SensorsConfig::default()
    };
    lh.lighthouse.dropout_rate = 0.5;
    let s = fly(&lh, 5, 30.0, |_, _, _| {});
    let st = s.stats();
    assert!(st.dropped > 0 && st.measurements > 0);
    let flow = SensorsConfig {
        source: Source::Flow,
        ..SensorsConfig::default()
    };
    let mut z_err = 0.0f64;
    let mut xy_err = 0.0f64;
    fly(&flow, 6, 30.0, |_, s, x| {
        let d = s.estimate().pos_world - x.pos_world;
        z_err = z_err.max(d.z.abs());
        xy_err = xy_err.max(d.xy().norm());
    });
    // Height is measured; x and y are only integrated from velocity.
    assert!(z_err < 0.02, "height error {z_err}");
    assert!(xy_err < 0.5, "xy drift {xy_err}");
}

#[test]
fn the_same_seed_gives_the_same_estimate() {
    let a = fly(&mocap(), 9, 2.0, |_, _, _| {}).estimate();
    let b = fly(&mocap(), 9, 2.0, |_, _, _| {}).estimate();
    let c = fly(&mocap(), 10, 2.0, |_, _, _| {}).estimate();
    assert_eq!(a.pos_world, b.pos_world);
    assert_ne!(a.pos_world, c.pos_world);
}

#[test]
fn an_imu_rate_off_the_plant_rate_is_refused() {
    let mut cfg = mocap();
    cfg.imu.rate_hz = 500.0;
    let e = cfg.substeps(1.0 / 240.0).unwrap_err().to_string();
    assert!(e.contains("sensors.imu.rate_hz"), "{e}");
}
