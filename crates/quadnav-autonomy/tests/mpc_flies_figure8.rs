//! The MPC cascade on the paper's figure-8 (SPEC §5): RMSE of ‖p_ref − p‖ at 48 Hz over the 30 s
//! after the 1 s hover. Measured: 0.0074 m with the default torque attitude law (target ≤ 0.02 m;
//! the paper reports 0.0417 m); 0.0112 m with DSLPIDControl's attitude law under the MPC.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::{AttitudeLaw, ControllerConfig, ControllerKind};
use quadnav_core::{Figure8, Reference, State};

fn rmse(cfg: &ControllerConfig) -> (f64, f64) {
    let f8 = Figure8::spec();
    let c = controller_with(ControllerKind::Mpc, cfg, empty_world());
    let flight = fly(
        c,
        Arc::new(f8),
        State::at_rest(f8.sample(0.0).pos),
        f8.duration(),
    );
    (
        flight.rmse(f8.hover_time, f8.duration()),
        flight.max_error(f8.hover_time, f8.duration()),
    )
}

#[test]
fn mpc_tracks_the_figure8() {
    let (rmse, max) = rmse(&ControllerConfig::default());
    println!("mpc figure-8 (torque attitude law): RMSE {rmse:.4} m, max {max:.4} m");
    assert!(rmse < 0.012, "RMSE {rmse}");
}

#[test]
fn mpc_over_the_dsl_attitude_law_tracks_the_figure8() {
    let mut cfg = ControllerConfig::default();
    cfg.attitude.law = AttitudeLaw::Dsl;
    let (rmse, max) = rmse(&cfg);
    println!("mpc figure-8 (DSL attitude law at 240 Hz): RMSE {rmse:.4} m, max {max:.4} m");
    assert!(rmse < 0.02, "RMSE {rmse}");
}
