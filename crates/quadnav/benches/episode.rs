//! `episode_corridor`: a whole corridor episode (plan + closed-loop flight with the MPC) and the
//! figure-8 flight, through the same `run_episode` that `quadnav run` calls.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use quadnav::{run_episode, RunOptions, Scenario};
use quadnav_control::ControllerKind;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut group = c.benchmark_group("episode");
    group.sample_size(10);
    for name in ["corridor", "figure8"] {
        let scn =
            Scenario::load(&root.join(format!("{name}.toml"))).expect("shipped scenario loads");
        let opts = RunOptions {
            controller: ControllerKind::Mpc,
            seed: scn.file.seed,
            randomize_phases: false,
            keep_samples: false,
        };
        group.bench_function(name, |b| {
            b.iter(|| run_episode(&scn, &opts).expect("episode runs"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
