//! Fly the MPC in your own loop: quadnav's planner, controller and plant as a library.
//!
//! `cargo run --release --example fly_your_own_loop` plans the paper's corridor, then steps the
//! controller and the plant by hand (what `quadnav run` does, minus the bookkeeping) and prints
//! the position every second and how close the drone came to the students.

use std::path::Path;
use std::sync::Arc;

use quadnav::Scenario;
use quadnav_control::{build_controller, ControllerKind};
use quadnav_core::Reference;
use quadnav_sim::Plant;

fn main() -> anyhow::Result<()> {
    let scn = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml"),
    )?;
    let world = Arc::new(scn.world.clone());
    let plan = scn.plan(&world, &scn.file.planner, scn.file.seed)?;
    let reference = &plan.reference;
    println!(
        "planned {:.2} m, {:.1} s",
        plan.smoothed.path.length(),
        reference.duration()
    );

    let mut controller = build_controller(
        ControllerKind::Mpc,
        &scn.file.controller,
        &scn.vehicle,
        world.clone(),
    )?;
    let mut plant = Plant::new(
        scn.vehicle.clone(),
        world.gravity(),
        scn.file.sim,
        scn.initial_state(),
    );
    let mut closest = f64::INFINITY;
    let steps = ((reference.duration() + 1.0) / plant.dt()) as usize;
    for step in 0..steps {
        let t = step as f64 * plant.dt();
        let state = plant.state();
        let cmd = controller.update(t, &state, reference)?;
        plant.step(&cmd.rpm);
        // The state after the step meets the obstacles where they are at t + dt.
        if let Some(c) = world.clearance(t + plant.dt(), &plant.state(), &scn.vehicle)? {
            if world.name(c.obstacle).starts_with("student") {
                closest = closest.min(c.distance);
            }
        }
        if step % 240 == 0 {
            let p = state.pos_world;
            let e = (reference.sample(t).pos - p).norm();
            println!(
                "t {t:5.1} s  p ({:5.2}, {:5.2}, {:4.2}) m  error {e:.3} m",
                p.x, p.y, p.z
            );
        }
    }
    println!("closest approach to a student: {closest:.3} m");
    Ok(())
}
