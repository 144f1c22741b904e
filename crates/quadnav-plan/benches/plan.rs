//! Planner benchmarks on the corridor (SPEC §5) and the partition corridor. Each iteration plans
//! with the next seed, so the reported times are over seeds. Also prints, once, the median ratio
//! of RRT's shortcut + smoothed length to grid A* + shortcut over seeds.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Aabb, Obstacle, Shape, World};
use quadnav_plan::{
    plan_reference, planner_for, Algorithm, BoxValidity, Budget, PlanProblem, PlannerConfig,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const DRONE_RADIUS: f64 = 0.06;
const SEEDS_FOR_LENGTH: u64 = 21;

fn corridor() -> World {
    quadnav_core::fixtures::corridor()
}

fn partition() -> World {
    let mut obs = quadnav_core::fixtures::corridor_walls();
    for (k, x) in [2.0, 4.0, 6.0, 8.0, 10.0].into_iter().enumerate() {
        let y = if k % 2 == 0 { -0.35 } else { 0.35 };
        obs.push(Obstacle::fixed(
            format!("partition_{}", k + 1),
            Shape::Box {
                size: [0.1, 2.3, 2.5],
            },
            [x, y, 1.25],
        ));
    }
    World::new(
        Aabb::new([0.0, -1.6, 0.0], [12.0, 1.6, 2.5]),
        true,
        9.8,
        obs,
    )
    .expect("valid world")
}

fn bounds() -> Aabb {
    Aabb::new([0.0, -1.5, 0.2], [12.0, 1.5, 2.3])
}

fn problem() -> PlanProblem {
    let cfg = PlannerConfig::default();
    PlanProblem {
        start: Vector3::new(0.5, 0.0, 0.5),
        goal: Vector3::new(11.5, 0.0, 0.5),
        bounds: bounds(),
        budget: Budget {
            max_iterations: cfg.max_iterations,
            time_limit: cfg.time_limit,
        },
    }
}

fn bench_planner(c: &mut Criterion, name: &str, alg: Algorithm, world: &World) {
    let cfg = PlannerConfig::default();
    let v = BoxValidity::from_world(world, bounds(), DRONE_RADIUS + cfg.margin);
    let planner = planner_for(alg, &cfg);
    let mut seed = 0;
    c.bench_function(name, |b| {
        b.iter_batched(
            || {
                seed += 1;
                ChaCha8Rng::seed_from_u64(seed)
            },
            |mut rng| {
                planner
                    .plan(&problem(), &v, &mut rng)
                    .expect("valid problem")
            },
            BatchSize::SmallInput,
        )
    });
}

fn bench_pipeline(c: &mut Criterion, name: &str, alg: Algorithm, world: &World) {
    let cfg = PlannerConfig {
        algorithm: alg,
        ..PlannerConfig::default()
    };
    let p = problem();
    let mut seed = 0;
    c.bench_function(name, |b| {
        b.iter_batched(
            || {
                seed += 1;
                ChaCha8Rng::seed_from_u64(seed)
            },
            |mut rng| {
                plan_reference(
                    world,
                    &cfg,
                    bounds(),
                    DRONE_RADIUS,
                    p.start,
                    p.goal,
                    &mut rng,
                )
                .expect("solvable")
            },
            BatchSize::SmallInput,
        )
    });
}

fn length_ratio(world: &World, label: &str) {
    let run = |alg, seed| {
        let cfg = PlannerConfig {
            algorithm: alg,
            ..PlannerConfig::default()
        };
        let p = problem();
        plan_reference(
            world,
            &cfg,
            bounds(),
            DRONE_RADIUS,
            p.start,
            p.goal,
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
        .expect("solvable")
    };
    let astar = run(Algorithm::Astar, 0).shortcut.length();
    let mut ratios: Vec<f64> = (0..SEEDS_FOR_LENGTH)
        .map(|s| run(Algorithm::Rrt, s).smoothed.path.length() / astar)
        .collect();
    ratios.sort_by(f64::total_cmp);
    eprintln!(
        "{label}: RRT shortcut+smoothed / A* shortcut length, median {:.4} (min {:.4}, max {:.4}) over {SEEDS_FOR_LENGTH} seeds; A* shortcut {astar:.3} m",
        ratios[ratios.len() / 2],
        ratios[0],
        ratios[ratios.len() - 1]
    );
}

fn benches(c: &mut Criterion) {
    let (cor, par) = (corridor(), partition());
    length_ratio(&cor, "corridor");
    length_ratio(&par, "partition");
    bench_planner(c, "plan_rrt_corridor", Algorithm::Rrt, &cor);
    bench_planner(c, "plan_rrt_connect_corridor", Algorithm::RrtConnect, &cor);
    bench_planner(c, "plan_rrt_star_corridor", Algorithm::RrtStar, &cor);
    bench_planner(c, "plan_prm_corridor", Algorithm::Prm, &cor);
    bench_planner(c, "plan_astar_corridor", Algorithm::Astar, &cor);
    bench_planner(c, "plan_rrt_partition", Algorithm::Rrt, &par);
    bench_planner(c, "plan_rrt_connect_partition", Algorithm::RrtConnect, &par);
    bench_planner(c, "plan_astar_partition", Algorithm::Astar, &par);
    bench_pipeline(c, "plan_reference_rrt_corridor", Algorithm::Rrt, &cor);
    bench_pipeline(c, "plan_reference_rrt_partition", Algorithm::Rrt, &par);
}

criterion_group!(plan, benches);
criterion_main!(plan);
