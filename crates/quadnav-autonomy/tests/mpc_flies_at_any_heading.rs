//! Active yaw (`controller.yaw`): the MPC cascade turns its nose along the figure-8 (`path`,
//! `look_ahead`) or holds any fixed heading, and tracks the position as well as with the nose
//! fixed: the MPC's world-frame tilt is expressed in the desired heading's frame, so the thrust
//! points where the MPC asked whatever the yaw.
mod common;

use std::sync::Arc;

use common::*;
use quadnav_control::{ControllerConfig, ControllerKind, YawMode};
use quadnav_core::{Figure8, RefPoint, Reference, State};

/// A reference with its yaw replaced by a constant.
struct Heading<R>(R, f64);

impl<R: Reference> Reference for Heading<R> {
    fn sample(&self, t: f64) -> RefPoint {
        RefPoint {
            yaw: self.1,
            ..self.0.sample(t)
        }
    }
    fn duration(&self) -> f64 {
        self.0.duration()
    }
}

/// Figure-8 flight with `yaw`: position RMSE, the spread of the measured yaw and its final value.
fn fly_figure8(yaw: YawMode, reference: Arc<dyn Reference>) -> (f64, f64, f64) {
    let f8 = Figure8::spec();
    let cfg = ControllerConfig {
        yaw,
        ..ControllerConfig::default()
    };
    let c = controller_with(ControllerKind::Mpc, &cfg, empty_world());
    let flight = fly(
        c,
        reference,
        State::at_rest(f8.sample(0.0).pos),
        f8.duration(),
    );
    let yaws: Vec<f64> = flight.states.iter().map(|(_, s)| s.rpy().z).collect();
    let lo = yaws.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = yaws.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let last = yaws.last().copied().unwrap_or(0.0);
    (flight.rmse(f8.hover_time, f8.duration()), hi - lo, last)
}

#[test]
fn the_nose_follows_the_path_and_the_position_is_still_tracked() {
    let f8 = Figure8::spec();
    let (fixed, spread_fixed, _) = fly_figure8(YawMode::Fixed, Arc::new(f8));
    // With ki = 0 the yaw loop has a small steady error under the rotors' reaction torques:
    // ±0.06 rad over the figure-8, as before active yaw.
    assert!(
        spread_fixed < 0.15,
        "fixed yaw wandered by {spread_fixed} rad"
    );
    for mode in [YawMode::Path, YawMode::LookAhead] {
        let (rmse, spread, _) = fly_figure8(mode, Arc::new(f8));
        println!(
            "{}: RMSE {rmse:.4} m (fixed {fixed:.4} m), yaw spread {spread:.2} rad",
            mode.as_str()
        );
        // The figure-8 turns the velocity through every direction: the nose must too.
        assert!(spread > 3.0, "{}: yaw spread {spread}", mode.as_str());
        assert!(rmse < 0.012, "{}: RMSE {rmse}", mode.as_str());
    }
}

#[test]
fn any_fixed_heading_tracks_alike() {
    let f8 = Figure8::spec();
    let (zero, _, _) = fly_figure8(YawMode::Fixed, Arc::new(f8));
    for heading in [1.2, -2.5, 3.0] {
        let (rmse, spread, last) =
            fly_figure8(YawMode::Fixed, Arc::new(Heading(Figure8::spec(), heading)));
        println!("heading {heading}: RMSE {rmse:.4} m (0 rad: {zero:.4} m), final yaw {last:.3}");
        assert!(
            (last - heading).abs() < 0.06,
            "held {last}, wanted {heading}"
        );
        assert!(spread < heading.abs() + 0.15, "yaw spread {spread}");
        assert!(rmse < 0.012, "heading {heading}: RMSE {rmse}");
    }
}
