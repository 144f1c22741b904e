//! `quadnav serve`'s loop ticks the drone's software exactly as `quadnav run` does: a client
//! that sends, at every plant step, the state `Episode::run` flew, gets from the
//! `ClientLoop` that `serve` assembles the very rotor speeds the run commanded — planning,
//! the scene (the corridor's students, the crowd's people), perception, the MPC and the attitude
//! loop included.

use quadnav::{RunOptions, Scenario};
use quadnav_autonomy::{Observer, Tick};
use quadnav_control::ControllerKind;
use quadnav_core::State;

/// The first `exact_steps` commands equal the run's bit for bit, the rest within
/// `tolerance_rpm`.
fn client_equals_run(stem: &str, steps: usize, exact_steps: usize, tolerance_rpm: f64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{stem}.toml"));
    let scn = Scenario::load(&path).expect("a shipped scenario loads");
    let seed = scn.file.seed;
    let opts = RunOptions {
        controller: ControllerKind::Mpc,
        seed,
        randomize_phases: false,
        keep_samples: false,
    };
    let mut flown: Vec<(f64, State, [f64; 4])> = Vec::new();
    let mut record = |tick: &Tick<'_>| {
        if flown.len() < steps {
            flown.push((tick.t, *tick.estimate, tick.cmd.rpm));
        }
        Ok(())
    };
    let mut assembled = quadnav::assemble(&scn, &opts).expect("assembles");
    assembled
        .episode
        .run(&mut [&mut record as &mut dyn Observer])
        .expect("flies");
    assert_eq!(
        flown.len(),
        steps,
        "{stem}: the run is shorter than the test"
    );

    let (mut client, _) = scn
        .with_resolved(|r| r.assemble_client(ControllerKind::Mpc, seed))
        .expect("the client loop assembles");
    for (k, (t, state, rpm)) in flown.iter().enumerate() {
        let step = client.step(*t, state, None, 1).expect("a command");
        let off = (0..4)
            .map(|i| (step.command.rpm[i] - rpm[i]).abs())
            .fold(0.0, f64::max);
        let allowed = if k < exact_steps { 0.0 } else { tolerance_rpm };
        assert!(
            off <= allowed,
            "{stem}: step {k} (t = {t} s) commands {:?}, the run {rpm:?}",
            step.command.rpm
        );
    }
}

#[test]
fn corridor_through_the_client_loop_equals_the_run() {
    // The whole flight: its students move by their motion laws, the MPC dodges them.
    client_equals_run("corridor", 240 * 22, 240 * 22, 0.0);
}

#[test]
fn figure8_through_the_client_loop_equals_the_run() {
    client_equals_run("figure8", 240 * 10, 240 * 10, 0.0);
}

#[test]
fn crowd_through_the_client_loop_equals_the_run() {
    // People walk by their model, here by the client's clock: the loop advances them by the
    // client's t − t_prev, the run by the plant step; the two differ in the last bit now and
    // then, and after a few seconds the people (and the commands) do too, by ~1e-7 of a command
    // (2.2e-3 RPM at most over 20 s, measured).
    client_equals_run("crowd", 240 * 20, 240 * 4, 0.01);
}
