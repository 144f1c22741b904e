//! A client of `quadnav serve` flying the shipped crowd with its own 240 Hz plant, calling the
//! server at 48, 120 or 240 Hz (with `--attitude-substeps` making up the attitude loop's rate)
//! while the server walks its own people: how many episodes touch a person, per request rate.
//!
//! ```text
//! cargo run --release -p quadnav --example serve_client_rates -- [SEEDS]
//! ```
//!
//! The server is the in-process session (`quadnav::serve::Server`, what the binary and the
//! Python `Controller` run); the people are where the replies say they are.

use nalgebra::Vector3;
use quadnav::serve::{Request, Server};
use quadnav::Scenario;
use quadnav_control::ControllerKind;
use quadnav_core::{Shape, State};
use quadnav_sim::Plant;

/// Plant steps per second of the client's simulator.
const PLANT_HZ: usize = 240;

/// One episode at `hz` requests per second: (touched a person, reached the goal).
fn episode(scn: &Scenario, seed: u64, hz: usize) -> anyhow::Result<(bool, bool)> {
    let every = PLANT_HZ / hz;
    let mut server = Server::new(scn, ControllerKind::Mpc, every, seed, &mut std::io::sink())?;
    let v = &scn.vehicle;
    let mut plant = Plant::new(
        v.clone(),
        scn.world.gravity(),
        scn.file.sim,
        State::at_rest(Vector3::from(scn.file.mission.start)),
    );
    let goal = Vector3::from(scn.file.mission.goal);
    let steps = (scn.file.mission.time_limit * PLANT_HZ as f64) as usize;
    let mut rpm = [0.0; 4];
    for k in 0..steps {
        let t = k as f64 / PLANT_HZ as f64;
        let s = plant.state();
        if k % every == 0 {
            let q = s.world_from_body.coords;
            let w = s.omega_world();
            let reply = server
                .request(&Request {
                    t,
                    pos: s.pos_world.into(),
                    quat: [q[0], q[1], q[2], q[3]],
                    vel: s.vel_world.into(),
                    ang_vel: w.into(),
                    ..Request::default()
                })
                .map_err(anyhow::Error::msg)?;
            rpm = reply.rpm;
            for o in reply.obstacles.iter().flatten() {
                let Some(ob) = scn.world.obstacles().iter().find(|x| x.name == o.name) else {
                    continue;
                };
                let Shape::Cylinder { radius, height } = ob.shape else {
                    continue;
                };
                let d = Vector3::from(o.pos) - s.pos_world;
                let touching = d.xy().norm() < radius + v.collision_radius
                    && d.z.abs() < 0.5 * (height + v.collision_height);
                if touching {
                    return Ok((true, false));
                }
            }
        }
        let near = (s.pos_world - goal).norm() < scn.file.mission.goal_tolerance;
        if near && s.vel_world.norm() < scn.file.mission.goal_speed {
            return Ok((false, true));
        }
        plant.step(&rpm);
    }
    Ok((false, false))
}

fn main() -> anyhow::Result<()> {
    let seeds: u64 = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(20);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/crowd.toml");
    let scn = Scenario::load(&path)?;
    println!("| requests | episodes touching a person | reached the goal |");
    println!("|---|---|---|");
    for hz in [48, 120, 240] {
        let (mut touched, mut reached) = (0, 0);
        for seed in 0..seeds {
            let (t, r) = episode(&scn, seed, hz)?;
            touched += usize::from(t);
            reached += usize::from(r);
        }
        println!("| {hz} Hz | {touched} of {seeds} | {reached} of {seeds} |");
    }
    Ok(())
}
