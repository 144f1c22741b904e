//! The contract every shipped controller meets, run through the same checks: it hovers, it
//! recovers from an offset, it runs its outer loop at its control period, it errors (never NaN
//! RPMs) on a NaN state, and it is deterministic.
mod common;

use common::*;
use quadnav_control::{Controller, ControllerKind};
use quadnav_core::nalgebra::Vector3;
use quadnav_core::{Hover, State};
use std::sync::Arc;

fn kinds() -> Vec<(ControllerKind, Box<dyn Controller>)> {
    ControllerKind::ALL
        .into_iter()
        .map(|k| (k, controller(k, empty_world())))
        .collect()
}

fn target() -> Hover {
    Hover {
        pos: Vector3::new(0.3, -0.2, 1.0),
        duration: 10.0,
    }
}

#[test]
fn every_controller_holds_a_hover() {
    for (kind, c) in kinds() {
        let h = target();
        let f = fly(c, Arc::new(h), State::at_rest(h.pos), 5.0);
        let worst = f
            .states
            .iter()
            .map(|(_, s)| (s.pos_world - h.pos).norm())
            .fold(0.0, f64::max);
        println!("{kind}: hover worst deviation {worst:.4} m");
        assert!(worst < 0.03, "{kind}: drifted {worst} m");
    }
}

#[test]
fn every_controller_recovers_from_an_offset() {
    for (kind, c) in kinds() {
        let h = target();
        let start = State::at_rest(h.pos + Vector3::new(0.5, 0.0, 0.0));
        let f = fly(c, Arc::new(h), start, 8.0);
        let (_, last) = f.states[f.states.len() - 1];
        let err = (last.pos_world - h.pos).norm();
        println!("{kind}: error after 8 s from a 0.5 m offset {err:.4} m");
        assert!(err < 0.05, "{kind}: still {err} m off");
        let start = State::at_rest(h.pos + Vector3::new(0.0, 0.3, -0.4));
        let f = fly(f.controller, Arc::new(h), start, 8.0);
        let (_, last) = f.states[f.states.len() - 1];
        assert!((last.pos_world - h.pos).norm() < 0.05, "{kind}: y/z offset");
    }
}

#[test]
fn outer_loop_runs_at_the_control_period() {
    for (kind, mut c) in kinds() {
        let h = target();
        assert!((c.control_period() - 1.0 / 48.0).abs() < 1e-12, "{kind}");
        let s = State::at_rest(h.pos);
        let runs: Vec<usize> = (0..20)
            .filter(|&i| {
                let cmd = c.update(i as f64 * DT, &s, &h).expect("update");
                cmd.solve.is_some()
            })
            .collect();
        assert_eq!(runs, vec![0, 5, 10, 15], "{kind}");
    }
}

#[test]
fn nan_state_is_an_error_not_nan_rpms() {
    for (kind, mut c) in kinds() {
        let h = target();
        let mut s = State::at_rest(h.pos);
        c.update(0.0, &s, &h).expect("first update");
        s.vel_world.x = f64::NAN;
        for i in 1..7 {
            assert!(
                c.update(i as f64 * DT, &s, &h).is_err(),
                "{kind}: accepted a NaN state"
            );
        }
        assert!(
            c.update(f64::NAN, &State::at_rest(h.pos), &h).is_err(),
            "{kind}: NaN time"
        );
    }
}

#[test]
fn same_inputs_same_outputs() {
    for kind in ControllerKind::ALL {
        let h = target();
        let start = State::at_rest(h.pos + Vector3::new(0.2, 0.1, 0.0));
        let a = controller(kind, empty_world());
        let fa = fly(a, Arc::new(h), start, 1.0);
        let b = controller(kind, empty_world());
        let fb = fly(b, Arc::new(h), start, 1.0);
        // reset() makes a used controller fly like a new one.
        let mut a = fa.controller;
        a.reset();
        let fc = fly(a, Arc::new(h), start, 1.0);
        for ((x, y), z) in fa.states.iter().zip(&fb.states).zip(&fc.states) {
            assert_eq!(x.1, y.1, "{kind}");
            assert_eq!(x.1, z.1, "{kind} after reset");
        }
    }
}
