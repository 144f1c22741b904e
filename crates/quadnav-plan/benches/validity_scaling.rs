//! Cost of one validity check against 10, 100 and 1000 inflated boxes (0.2–1.2 m, seeded): point
//! checks and 0.3 m segment checks (RRT's step) at random places, cycled per iteration. Two
//! worlds: a fixed 30 × 30 × 3 m hall (so 1000 boxes also means 100× the local density), and a
//! hall whose floor grows with the box count (constant density: the cost a bigger building adds).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use quadnav_plan::Validity;

mod validity_worlds;
use validity_worlds::{hall, queries, validity, QUERIES};

fn benches(c: &mut Criterion) {
    for (density, constant) in [("fixed_hall", false), ("constant_density", true)] {
        for n in [10, 100, 1000] {
            let h = hall(n, constant);
            let v = validity(n, h);
            let qs = queries(h);
            let mut k = 0;
            c.bench_function(&format!("segment_valid_{density}_{n}_boxes"), |b| {
                b.iter(|| {
                    k = (k + 1) % QUERIES;
                    black_box(v.segment_valid(&qs[k].0, &qs[k].1))
                })
            });
            c.bench_function(&format!("point_valid_{density}_{n}_boxes"), |b| {
                b.iter(|| {
                    k = (k + 1) % QUERIES;
                    black_box(v.point_valid(&qs[k].0))
                })
            });
        }
    }
}

criterion_group!(validity_scaling, benches);
criterion_main!(validity_scaling);
