//! Fly the MPC from your own code: quadnav's planner, autonomy and plant as a library, through
//! the same loop `quadnav run` uses, with your own observer hooked into every plant step.
//!
//! `cargo run --release --example fly_your_own_loop` plans the paper's corridor, assembles the
//! episode (scene, perception, constant-velocity prediction, MPC, plant), flies it and prints
//! the position every second and how close the drone came to the students.

use std::path::Path;

use quadnav::{assemble, RunOptions, Scenario};
use quadnav_autonomy::episode::Tick;
use quadnav_control::ControllerKind;

fn main() -> anyhow::Result<()> {
    let scn = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/corridor.toml"),
    )?;
    let opts = RunOptions {
        controller: ControllerKind::Mpc,
        seed: scn.file.seed,
        randomize_phases: false,
        keep_samples: false,
    };
    let mut assembled = assemble(&scn, &opts)?;
    if let Some(plan) = &assembled.plan {
        println!(
            "planned {:.2} m, {:.1} s",
            plan.smoothed.path.length(),
            quadnav_core::Reference::duration(&plan.reference)
        );
    }
    let people = assembled.moving.clone();
    let mut closest = f64::INFINITY;
    // An observer sees every plant step after the controller acted, with the true world at t.
    let mut watch = |tick: &Tick<'_>| -> Result<(), quadnav_core::CoreError> {
        for &i in &people {
            closest =
                closest.min(
                    tick.world
                        .obstacle_clearance(i, tick.t, tick.state, tick.vehicle)?,
                );
        }
        if tick.step % 240 == 0 {
            let p = tick.state.pos_world;
            let e = (tick.autonomy.reference().sample(tick.t).pos - p).norm();
            println!(
                "t {:5.1} s  p ({:5.2}, {:5.2}, {:4.2}) m  error {e:.3} m",
                tick.t, p.x, p.y, p.z
            );
        }
        Ok(())
    };
    let (outcome, t) = assembled.episode.run(&mut [&mut watch])?;
    println!("{} at t = {t:.2} s", outcome.label());
    println!("closest approach to a student: {closest:.3} m");
    Ok(())
}
