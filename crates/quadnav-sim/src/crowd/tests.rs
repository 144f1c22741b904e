//! The crowd's models on hand-made halls: walking, avoiding, staying out of walls, determinism.

use super::*;

const DT: f64 = 1.0 / 240.0;

/// 12 × 8 m hall: outer walls (0.3 m slabs just outside) with a 1.2 m door in the middle of
/// each side, and two pillars.
fn hall() -> (Vec<Wall2>, [f64; 2], [f64; 2], Vec<[f64; 2]>) {
    let t = 0.3;
    let walls = vec![
        // bottom (y < 0), door at x ∈ [5.4, 6.6]
        Wall2::new([-t, -t], [5.4, 0.0]),
        Wall2::new([6.6, -t], [12.0 + t, 0.0]),
        // top
        Wall2::new([-t, 8.0], [5.4, 8.0 + t]),
        Wall2::new([6.6, 8.0], [12.0 + t, 8.0 + t]),
        // left (x < 0), door at y ∈ [3.4, 4.6]
        Wall2::new([-t, -t], [0.0, 3.4]),
        Wall2::new([-t, 4.6], [0.0, 8.0 + t]),
        // right
        Wall2::new([12.0, -t], [12.0 + t, 3.4]),
        Wall2::new([12.0, 4.6], [12.0 + t, 8.0 + t]),
        // pillars on door-to-door lines
        Wall2::new([2.9, 1.9], [3.7, 2.7]),
        Wall2::new([8.3, 5.3], [9.1, 6.1]),
    ];
    let goals = vec![[0.4, 4.0], [11.6, 4.0], [6.0, 0.4], [6.0, 7.6]];
    (walls, [0.0, 0.0], [12.0, 8.0], goals)
}

/// `n` ≤ 24 social-force people on a grid in the hall, their first goals spread over the
/// doors.
fn social_crowd(n: usize, seed: u64) -> Crowd {
    social_crowd_with(n, seed, false)
}

fn social_crowd_with(n: usize, seed: u64, reacts: bool) -> Crowd {
    let (walls, bmin, bmax, goals) = hall();
    let mut people = Vec::new();
    let mut k = 0usize;
    'outer: for row in 0..4 {
        for col in 0..6 {
            if people.len() == n {
                break 'outer;
            }
            let start = [1.5 + 1.8 * col as f64, 1.2 + 1.8 * row as f64];
            let mut g = goals.clone();
            g.rotate_left(k % 4);
            k += 1;
            people.push(PersonSpec {
                start,
                radius: 0.22 + 0.02 * (k % 4) as f64,
                model: WalkModel::SocialForce {
                    goals: g,
                    speed_mean: 1.34,
                    speed_std: 0.26,
                },
                reacts,
            });
        }
    }
    assert_eq!(people.len(), n);
    Crowd::new(people, walls, bmin, bmax, CrowdParams::default(), seed).expect("valid crowd")
}

fn trajectory(c: &mut Crowd, steps: usize, drone: Option<&DroneAgent>) -> Vec<u64> {
    let mut out = Vec::new();
    for _ in 0..steps {
        c.step(DT, drone);
        for i in 0..c.len() {
            let p = c.position(i);
            out.push(p.x.to_bits());
            out.push(p.y.to_bits());
        }
    }
    out
}

#[test]
fn same_seed_is_bit_identical_and_seeds_differ() {
    let a = trajectory(&mut social_crowd(12, 7), 2400, None);
    let b = trajectory(&mut social_crowd(12, 7), 2400, None);
    let c = trajectory(&mut social_crowd(12, 8), 2400, None);
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn social_force_hall_speeds_walls_and_spacing() {
    // 14 people (0.15 per m²) for 60 s, pooled over three seeds. (At 20–24 people the
    // door-to-door counterflow slows the pooled mean to ≈ 0.95–1.0 m/s.)
    let mut speed_sum = 0.0;
    let mut samples = 0usize;
    let mut min_ratio = f64::INFINITY;
    let mut goal_switches = 0usize;
    let mut people = 0usize;
    for seed in 0..3 {
        let mut c = social_crowd(14, seed);
        let n = c.len();
        people += n;
        let walls = c.walls().to_vec();
        let mut targets: Vec<_> = (0..n).map(|i| c.target(i)).collect();
        for _ in 0..(60.0 / DT) as usize {
            c.step(DT, None);
            for (i, last) in targets.iter_mut().enumerate() {
                let p = c.position(i);
                let r = c.radius(i);
                speed_sum += c.velocity(i).norm();
                samples += 1;
                assert!(
                    p.x >= r - 1e-9 && p.x <= 12.0 - r + 1e-9,
                    "x out of bounds: {p}"
                );
                assert!(
                    p.y >= r - 1e-9 && p.y <= 8.0 - r + 1e-9,
                    "y out of bounds: {p}"
                );
                for (j, w) in walls.iter().enumerate() {
                    let d = w.distance([p.x, p.y]);
                    assert!(d >= r - 1e-9, "person {i} overlaps wall {j}: {d} < {r}");
                }
                if c.target(i) != *last {
                    goal_switches += 1;
                    *last = c.target(i);
                }
                for j in (i + 1)..n {
                    let ratio = (p - c.position(j)).norm() / (r + c.radius(j));
                    min_ratio = min_ratio.min(ratio);
                }
            }
        }
    }
    let mean = speed_sum / samples as f64;
    eprintln!(
        "mean speed {mean:.3} m/s, min distance/(ri+rj) {min_ratio:.3}, \
         goal switches {goal_switches} for {people} people"
    );
    assert!((1.0..=1.6).contains(&mean), "mean speed {mean}");
    assert!(min_ratio > 0.5, "min pairwise distance ratio {min_ratio}");
    // People really cross the hall: 60 s at ≈ 1 m/s over ≈ 6–11 m legs is ≈ 7 goals each.
    assert!(
        goal_switches >= 4 * people,
        "only {goal_switches} goal switches"
    );
}

#[test]
fn social_force_walks_around_a_pillar() {
    let person = sf([1.0, 4.0], vec![[11.0, 4.0], [1.0, 4.0]]);
    let pillar = Wall2::new([5.5, 3.6], [6.5, 4.4]);
    let run = |params: CrowdParams| {
        let mut c = Crowd::new(
            vec![person.clone()],
            vec![pillar],
            [0.0, 0.0],
            [12.0, 8.0],
            params,
            4,
        )
        .expect("ok");
        for k in 0..(12.0 / DT) as usize {
            c.step(DT, None);
            let p = c.position(0);
            assert!(
                pillar.distance([p.x, p.y]) >= c.radius(0) - 1e-9,
                "in the pillar: {p}"
            );
            if c.target(0).x < 5.0 {
                return Some(k as f64 * DT);
            }
        }
        None
    };
    let with = run(CrowdParams::default());
    let straight = run(CrowdParams {
        detour_clearance_m: 0.0,
        ..CrowdParams::default()
    });
    eprintln!("goal reached after {with:?} s with detours, {straight:?} s without");
    // 10 m at v0 ≈ 1.3 m/s is ≈ 8 s; pinned to the pillar's face it takes far longer.
    assert!(with.is_some_and(|t| t < 11.0), "{with:?}");
    assert!(straight.is_none_or(|t| t > 11.0), "{straight:?}");
}

#[test]
fn random_waypoint_stays_in_region_and_moves() {
    let (walls, bmin, bmax, _) = hall();
    let (lo, hi) = ([1.0, 1.0], [6.0, 4.0]); // contains the pillar [2.9,3.7]×[1.9,2.7]
    let people: Vec<_> = (0..4)
        .map(|k| PersonSpec {
            start: [1.5 + k as f64, 1.5],
            radius: 0.25,
            model: WalkModel::RandomWaypoint {
                region_min: lo,
                region_max: hi,
                speed_mean: 1.2,
                speed_std: 0.3,
                pause_s: 1.0,
            },
            reacts: k % 2 == 1,
        })
        .collect();
    let mut c = Crowd::new(
        people,
        walls.clone(),
        bmin,
        bmax,
        CrowdParams::default(),
        11,
    )
    .expect("ok");
    let mut switches = 0;
    let mut targets: Vec<_> = (0..c.len()).map(|i| c.target(i)).collect();
    let mut max_speed: f64 = 0.0;
    for _ in 0..(120.0 / DT) as usize {
        c.step(DT, None);
        for (i, last) in targets.iter_mut().enumerate() {
            let p = c.position(i);
            let t = c.target(i);
            assert!(
                p.x >= lo[0] && p.x <= hi[0] && p.y >= lo[1] && p.y <= hi[1],
                "person {i} left its region: {p}"
            );
            assert!(
                t.x >= lo[0] && t.x <= hi[0] && t.y >= lo[1] && t.y <= hi[1],
                "waypoint outside the region: {t}"
            );
            for w in &walls {
                assert!(
                    w.distance([p.x, p.y]) >= c.radius(i) - 1e-9,
                    "in a wall: {p}"
                );
            }
            max_speed = max_speed.max(c.velocity(i).norm());
            if t != *last {
                switches += 1;
                *last = t;
            }
        }
    }
    eprintln!("waypoint switches {switches}, max speed {max_speed:.3}");
    // 120 s of ≈ 3 m legs at ≈ 1.2 m/s with 1 s pauses: ≈ 30 legs each.
    assert!(switches >= 40, "only {switches} waypoints reached");
    assert!(
        max_speed <= WAYPOINT_SPEED_MAX * 1.3 + 1e-6,
        "max speed {max_speed}"
    );
}

/// One social-force person walking from (1, 4) toward (11, 4) past a drone hovering at (6, 4).
/// Returns the minimum distance to the drone and the trajectory bits.
fn pass_drone(reacts: bool, drone: Option<&DroneAgent>) -> (f64, Vec<u64>) {
    let person = PersonSpec {
        start: [1.0, 4.0],
        radius: 0.25,
        model: WalkModel::SocialForce {
            goals: vec![[11.0, 4.0], [1.0, 4.0]],
            speed_mean: 1.34,
            speed_std: 0.26,
        },
        reacts,
    };
    let mut c = Crowd::new(
        vec![person],
        vec![],
        [0.0, 0.0],
        [12.0, 8.0],
        CrowdParams::default(),
        5,
    )
    .expect("ok");
    let mut min_d = f64::INFINITY;
    let mut bits = Vec::new();
    for _ in 0..(9.0 / DT) as usize {
        c.step(DT, drone);
        let p = c.position(0);
        min_d = min_d.min((p - V2::new(6.0, 4.0)).norm());
        bits.push(p.x.to_bits());
        bits.push(p.y.to_bits());
    }
    assert!(
        c.position(0).x > 9.0,
        "never got past the drone: {}",
        c.position(0)
    );
    (min_d, bits)
}

#[test]
fn reacting_person_avoids_drone_and_non_reacting_ignores_it() {
    let drone = DroneAgent {
        pos: [6.0, 4.0],
        vel: [0.0, 0.0],
        radius: 0.3,
    };
    let (d_react, _) = pass_drone(true, Some(&drone));
    let (d_plain, bits_with) = pass_drone(false, Some(&drone));
    let (_, bits_without) = pass_drone(false, None);
    eprintln!("min distance: reacting {d_react:.3}, non-reacting {d_plain:.3}");
    assert_eq!(bits_with, bits_without);
    assert!(
        d_plain < 0.3,
        "non-reacting person should walk through: {d_plain}"
    );
    assert!(d_react > d_plain + 0.2, "{d_react} vs {d_plain}");
    assert!(
        d_react > 0.9 * (0.25 + 0.3),
        "reacting person came too close: {d_react}"
    );
}

#[test]
fn non_reacting_crowd_identical_with_and_without_drone() {
    let drone = DroneAgent {
        pos: [6.0, 4.0],
        vel: [0.3, -0.2],
        radius: 0.3,
    };
    let a = trajectory(&mut social_crowd(12, 2), 1200, Some(&drone));
    let b = trajectory(&mut social_crowd(12, 2), 1200, None);
    assert_eq!(a, b);
}

#[test]
fn reacting_people_out_of_the_drones_reach_walk_by_their_model() {
    let far = DroneAgent {
        pos: [60.0, 40.0],
        vel: [1.0, 0.0],
        radius: 0.3,
    };
    let near = DroneAgent {
        pos: [6.0, 4.0],
        vel: [0.0, 0.0],
        radius: 0.3,
    };
    let plain = trajectory(&mut social_crowd_with(12, 9, false), 1200, None);
    let reacting = trajectory(&mut social_crowd_with(12, 9, true), 1200, None);
    let reacting_far = trajectory(&mut social_crowd_with(12, 9, true), 1200, Some(&far));
    let reacting_near = trajectory(&mut social_crowd_with(12, 9, true), 1200, Some(&near));
    assert_eq!(plain, reacting);
    assert_eq!(plain, reacting_far);
    assert_ne!(plain, reacting_near);
}

fn sf(start: [f64; 2], goals: Vec<[f64; 2]>) -> PersonSpec {
    PersonSpec {
        start,
        radius: 0.25,
        model: WalkModel::SocialForce {
            goals,
            speed_mean: 1.34,
            speed_std: 0.26,
        },
        reacts: false,
    }
}

fn key_of(people: Vec<PersonSpec>, walls: Vec<Wall2>, params: CrowdParams) -> String {
    match Crowd::new(people, walls, [0.0, 0.0], [12.0, 8.0], params, 1) {
        Ok(_) => "ok".into(),
        Err(e) => {
            assert!(e.to_string().starts_with(&format!("`{}`", e.key)), "{e}");
            e.key
        }
    }
}

#[test]
fn constructor_errors_name_the_key() {
    let g = vec![[1.0, 1.0], [5.0, 5.0]];
    let good = sf([2.0, 2.0], g.clone());
    let none = Vec::new;
    let p = CrowdParams::default;
    assert_eq!(key_of(vec![good.clone()], none(), p()), "ok");

    let mut bad = good.clone();
    bad.radius = 0.0;
    assert_eq!(
        key_of(vec![good.clone(), bad], none(), p()),
        "people[1].radius"
    );
    let mut bad = good.clone();
    bad.radius = f64::NAN;
    assert_eq!(key_of(vec![bad], none(), p()), "people[0].radius");
    let mut bad = good.clone();
    bad.start = [f64::INFINITY, 0.0];
    assert_eq!(key_of(vec![bad], none(), p()), "people[0].start");
    let bad = sf([2.0, 2.0], vec![[1.0, 1.0]]);
    assert_eq!(key_of(vec![bad], none(), p()), "people[0].model.goals");
    let bad = sf([2.0, 2.0], vec![[1.0, 1.0], [f64::NAN, 1.0]]);
    assert_eq!(key_of(vec![bad], none(), p()), "people[0].model.goals[1]");
    let bad = sf([2.0, 2.0], vec![[1.0, 1.0], [3.5, 3.5]]);
    let wall = Wall2::new([3.0, 3.0], [4.0, 4.0]);
    assert_eq!(
        key_of(vec![bad], vec![wall], p()),
        "people[0].model.goals[1]"
    );
    let bad = sf([3.2, 2.9], g.clone()); // disc reaches into the wall
    assert_eq!(key_of(vec![bad], vec![wall], p()), "people[0].start");
    let bad = sf([13.0, 2.0], g.clone());
    assert_eq!(key_of(vec![bad], none(), p()), "people[0].start");
    let mut bad = good.clone();
    bad.model = WalkModel::SocialForce {
        goals: g.clone(),
        speed_mean: -1.0,
        speed_std: 0.1,
    };
    assert_eq!(key_of(vec![bad], none(), p()), "people[0].model.speed_mean");
    let rw = |region_max: [f64; 2], speed_std: f64, pause_s: f64| PersonSpec {
        start: [2.0, 2.0],
        radius: 0.25,
        model: WalkModel::RandomWaypoint {
            region_min: [1.0, 1.0],
            region_max,
            speed_mean: 1.0,
            speed_std,
            pause_s,
        },
        reacts: true,
    };
    assert_eq!(key_of(vec![rw([4.0, 4.0], 0.1, 1.0)], none(), p()), "ok");
    assert_eq!(
        key_of(vec![rw([0.5, 4.0], 0.1, 1.0)], none(), p()),
        "people[0].model.region_max"
    );
    assert_eq!(
        key_of(vec![rw([4.0, 4.0], -0.1, 1.0)], none(), p()),
        "people[0].model.speed_std"
    );
    assert_eq!(
        key_of(vec![rw([4.0, 4.0], 0.1, f64::NAN)], none(), p()),
        "people[0].model.pause_s"
    );
    assert_eq!(
        key_of(vec![rw([1.5, 4.0], 0.1, 1.0)], none(), p()),
        "people[0].start"
    );
    let w = Wall2::new([5.0, 5.0], [4.0, 6.0]);
    assert_eq!(key_of(vec![good.clone()], vec![w], p()), "walls[0].max");
    let mut prm = p();
    prm.tau_s = 0.0;
    assert_eq!(key_of(vec![good.clone()], none(), prm), "params.tau_s");
    let mut prm = p();
    prm.orca_drone_share = 1.5;
    assert_eq!(
        key_of(vec![good.clone()], none(), prm),
        "params.orca_drone_share"
    );
    let e = Crowd::new(vec![], vec![], [0.0, 0.0], [0.0, 8.0], p(), 1);
    assert_eq!(e.err().map(|e| e.key), Some("bounds_max".to_string()));
}

#[test]
fn bad_step_input_does_not_panic_or_move() {
    let mut c = social_crowd(3, 1);
    let before = trajectory(&mut c.clone(), 1, None);
    let drone = DroneAgent {
        pos: [f64::NAN, 0.0],
        vel: [0.0, 0.0],
        radius: 0.3,
    };
    c.step(f64::NAN, None);
    c.step(-1.0, None);
    c.step(0.0, Some(&drone));
    assert_eq!(c.time(), 0.0);
    assert_eq!(trajectory(&mut c, 1, Some(&drone)), before);
    assert!(c.position(99).x.is_nan());
    assert!(!c.reacts(99));
    // A long step is substepped and stays within the walls.
    c.step(5.0, None);
    assert!((c.time() - 5.0 - DT).abs() < 1e-12);
    for i in 0..c.len() {
        let p = c.position(i);
        assert!(c
            .walls()
            .iter()
            .all(|w| w.distance([p.x, p.y]) >= c.radius(i) - 1e-9));
    }
}

#[test]
fn specs_round_trip_through_serde() {
    let spec = sf([2.0, 2.0], vec![[1.0, 1.0], [5.0, 5.0]]);
    let json = serde_json::to_string(&spec).expect("serialize");
    assert!(json.contains("\"kind\":\"social_force\""), "{json}");
    let back: PersonSpec = serde_json::from_str(&json).expect("deserialize");
    assert_eq!(back, spec);
    let typo = json.replace("speed_std", "speed_sdt");
    assert!(serde_json::from_str::<PersonSpec>(&typo).is_err());
    let p: CrowdParams = serde_json::from_str(r#"{"tau_s": 0.4}"#).expect("partial params");
    assert_eq!(p.tau_s, 0.4);
    assert_eq!(
        p.person_repulsion_b,
        CrowdParams::default().person_repulsion_b
    );
}
