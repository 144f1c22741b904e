//! `estimation`: one plant step flown on estimates — four RK4 sub-steps, four IMU samples, four
//! EKF predictions (15 × 15 covariance) and the motion-capture fusion every 2.4 steps on average
//! — against the truth-fed plant step; and the EKF's prediction and pose update alone.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{UnitQuaternion, Vector3};
use quadnav_autonomy::ekf::{Ekf, ImuSample, Mat15, NoiseModel, Nominal};
use quadnav_autonomy::estimation::Sensing;
use quadnav_core::{State, Vehicle};
use quadnav_sim::sensors::{SensorsConfig, Source};
use quadnav_sim::{Plant, PlantConfig};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let v = Vehicle::cf2x();
    let cmd = [v.hover_rpm(9.8); 4];
    let start = State::at_rest(Vector3::new(0.0, 0.0, 1.0));
    let cfg = SensorsConfig {
        source: Source::Mocap,
        ..SensorsConfig::default()
    };
    let dt = 1.0 / 240.0;
    let fresh = || {
        (
            Plant::new(v.clone(), 9.8, PlantConfig::default(), start),
            Sensing::new(&cfg, dt, 9.8, &start, 1)
                .ok()
                .flatten()
                .expect("mocap sensing"),
        )
    };
    let (mut plant, mut sensing) = fresh();
    let mut t = 0.0;
    c.bench_function("plant_step_truth", |b| {
        let mut p = Plant::new(v.clone(), 9.8, PlantConfig::default(), start);
        b.iter(|| {
            p.step(black_box(&cmd));
            black_box(p.state())
        })
    });
    c.bench_function("plant_step_on_estimates", |b| {
        b.iter(|| {
            if t > 60.0 {
                (plant, sensing) = fresh();
                t = 0.0;
            }
            let n = sensing.substeps();
            let mut k = 0;
            plant.step_observed(black_box(&cmd), n, |p, h| {
                k += 1;
                sensing.sample(t + k as f64 * h, h, &p.state(), &p.specific_force());
            });
            t += dt;
            black_box(sensing.estimate())
        })
    });
    let noise = NoiseModel {
        gyro: 2.44e-4,
        accel: 1.72e-3,
        gyro_bias_walk: 1.94e-5,
        accel_bias_walk: 3e-3,
    };
    let x = Nominal {
        p: Vector3::new(0.0, 0.0, 1.0),
        v: Vector3::zeros(),
        q: UnitQuaternion::identity(),
        bg: Vector3::zeros(),
        ba: Vector3::zeros(),
    };
    let mut ekf = Ekf::new(x, Mat15::identity() * 1e-4, noise, 9.8);
    let s = ImuSample {
        gyro: Vector3::new(0.01, -0.02, 0.03),
        accel: Vector3::new(0.0, 0.0, 9.8),
        dt: 1.0 / 960.0,
    };
    c.bench_function("ekf_predict", |b| {
        b.iter(|| {
            ekf.predict(black_box(&s));
        })
    });
    c.bench_function("ekf_pose_update", |b| {
        b.iter(|| {
            let mut e = ekf.clone();
            let p = e.x.p + Vector3::new(1e-3, 0.0, 0.0);
            let q = e.x.q;
            black_box(e.fuse_position(&p, 1e-3) && e.fuse_attitude(&q, 2e-3))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
