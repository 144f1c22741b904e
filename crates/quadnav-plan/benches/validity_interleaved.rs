//! The validity benches' worlds measured interleaved: each round times every world once (8 ×
//! 4096 segment checks, then as many point checks) and the table reports each world's median
//! round. On a shared machine whose speed drifts by 2–3× over minutes, criterion's one world
//! after another cannot give ratios between worlds; interleaving can. With 0 boxes the row is
//! the fixed cost of a check (bounds, counter, call).
//!
//! `cargo bench -p quadnav-plan --bench validity_interleaved [-- ROUNDS]`

use quadnav_plan::{BoxValidity, Validity};

mod validity_worlds;
use validity_worlds::{hall, median, queries, time, validity, Query};

fn main() {
    // `cargo bench` passes `--bench`; a bare number is the round count.
    let rounds = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(41)
        .max(1);
    let mut worlds: Vec<(String, BoxValidity, Vec<Query>)> = Vec::new();
    for (density, constant) in [("fixed hall", false), ("constant density", true)] {
        for n in [0, 10, 100, 1000] {
            let h = hall(n.max(10), constant);
            worlds.push((format!("{density}, {n} boxes"), validity(n, h), queries(h)));
        }
    }
    let mut segment = vec![Vec::new(); worlds.len()];
    let mut point = vec![Vec::new(); worlds.len()];
    for _ in 0..rounds {
        for (j, (_, v, qs)) in worlds.iter().enumerate() {
            segment[j].push(time(8, qs, |q| v.segment_valid(&q.0, &q.1)));
            point[j].push(time(8, qs, |q| v.point_valid(&q.0)));
        }
    }
    println!("| world | segment check [ns] | point check [ns] |");
    println!("|---|---|---|");
    for (j, (name, _, _)) in worlds.iter().enumerate() {
        println!(
            "| {name} | {:.1} | {:.1} |",
            median(&mut segment[j]),
            median(&mut point[j])
        );
    }
}
