//! Warm checks in the fixed 30 × 30 m hall, 10 boxes against 1000: each round times one world for
//! `PASSES` passes over its 4096 queries, then the other, so each world's index stays in the
//! caches for the whole timing, as it does while a planner checks one world thousands of times in a
//! row (`validity_interleaved` rotates through eight worlds, eight passes each, so its figures
//! include bringing each world's index back from memory). The table gives each world's median
//! round and the ratio of the medians.
//!
//! `cargo bench -p quadnav-plan --bench validity_warm [-- ROUNDS]`

use quadnav_plan::Validity;

mod validity_worlds;
use validity_worlds::{hall, median, queries, time, validity};

/// Passes over the 4096 queries per timing (0.15–0.3 s per world and round, segments and points).
const PASSES: usize = 1000;

fn main() {
    // `cargo bench` passes `--bench`; a bare number is the round count.
    let rounds = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(9)
        .max(1);
    let h = hall(1000, false);
    let qs = queries(h);
    let worlds = [10, 1000].map(|n| validity(n, h));
    let (mut segment, mut point) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    for _ in 0..rounds {
        for (j, v) in worlds.iter().enumerate() {
            segment[j].push(time(PASSES, &qs, |q| v.segment_valid(&q.0, &q.1)));
            point[j].push(time(PASSES, &qs, |q| v.point_valid(&q.0)));
        }
    }
    let s = segment.map(|mut v| median(&mut v));
    let p = point.map(|mut v| median(&mut v));
    println!("| fixed hall | segment check [ns] | point check [ns] |");
    println!("|---|---|---|");
    println!("| 10 boxes | {:.1} | {:.1} |", s[0], p[0]);
    println!("| 1000 boxes | {:.1} | {:.1} |", s[1], p[1]);
    println!("| 1000 ÷ 10 | {:.2}× | {:.2}× |", s[1] / s[0], p[1] / p[0]);
}
