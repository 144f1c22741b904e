//! The MPC cascade on the paper's figure-8 (SPEC §5): RMSE of ‖p_ref − p‖ at 48 Hz over the 30 s
//! after the 1 s hover.
mod common;

use common::*;
use quadnav_control::ControllerKind;
use quadnav_core::{Figure8, Reference, State};

#[test]
fn mpc_tracks_the_figure8() {
    let f8 = Figure8::spec();
    let mut c = controller(ControllerKind::Mpc, empty_world());
    let flight = fly(
        c.as_mut(),
        &f8,
        State::at_rest(f8.sample(0.0).pos),
        f8.duration(),
    );
    let rmse = flight.rmse(f8.hover_time, f8.duration());
    let max = flight.max_error(f8.hover_time, f8.duration());
    println!("mpc figure-8: RMSE {rmse:.4} m, max {max:.4} m");
    assert!(rmse < 0.05, "RMSE {rmse}");
}
