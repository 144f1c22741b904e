//! `quadnav serve` end to end: a small Rust client flies the plant through the JSON Lines
//! protocol, malformed lines get error replies without ending the server, EOF exits 0.

mod common;

use common::Client;

use nalgebra::Vector3;
use quadnav::serve::Reply;
use quadnav_core::{Figure8, Reference, State, Vehicle};
use quadnav_sim::{Plant, PlantConfig};

fn request(t: f64, s: &State) -> String {
    let q = s.world_from_body.coords; // [x, y, z, w]
    let w = s.omega_world();
    format!(
        "{{\"t\":{t},\"pos\":[{},{},{}],\"quat\":[{},{},{},{}],\"vel\":[{},{},{}],\"ang_vel\":[{},{},{}]}}",
        s.pos_world.x, s.pos_world.y, s.pos_world.z, q[0], q[1], q[2], q[3], s.vel_world.x, s.vel_world.y, s.vel_world.z, w.x, w.y, w.z
    )
}

#[test]
fn a_client_flies_the_figure8_through_the_protocol() {
    let mut c = Client::start("scenarios/figure8.toml", "mpc");
    let f = Figure8::spec();
    let v = Vehicle::cf2x();
    let mut plant = Plant::new(
        v,
        9.8,
        PlantConfig::default(),
        State::at_rest(f.sample(0.0).pos),
    );
    let mut worst: f64 = 0.0;
    let mut solved = 0;
    for k in 0..(240 * 8) {
        let t = k as f64 / 240.0;
        let reply: Reply = serde_json::from_value(c.ask(&request(t, &plant.state())))
            .expect("a command, not an error");
        solved += usize::from(reply.status == "solved");
        plant.step(&reply.rpm);
        if t > 2.0 {
            worst = worst.max((plant.state().pos_world - f.sample(t + 1.0 / 240.0).pos).norm());
        }
    }
    assert!(worst < 0.05, "worst tracking error {worst} m");
    // The MPC runs at 48 Hz in the client's time: 8 s → 384 solves.
    assert!((380..=386).contains(&solved), "{solved} solves");
    assert_eq!(c.finish(), 0);
}

#[test]
fn malformed_lines_get_errors_and_the_server_keeps_serving() {
    let mut c = Client::start("scenarios/figure8.toml", "pid");
    let s = State::at_rest(Vector3::new(0.0, 0.0, 1.0));
    for bad in [
        "not json",
        "{\"t\": 0}",
        "{\"t\":0,\"pos\":[0,0],\"quat\":[0,0,0,1],\"vel\":[0,0,0],\"ang_vel\":[0,0,0]}",
        "{\"t\":0,\"pos\":[0,0,1],\"quat\":[0,0,0,0],\"vel\":[0,0,0],\"ang_vel\":[0,0,0]}",
    ] {
        let r = c.ask(bad);
        assert!(r["error"].is_string(), "{bad} -> {r}");
    }
    // Bytes that are not UTF-8.
    let reply = c.ask_raw(&[0xff, 0xfe, b'{']);
    assert!(reply.contains("not UTF-8"), "{reply}");
    let r = c.ask(&request(0.0, &s));
    assert!(r["rpm"].as_array().is_some_and(|a| a.len() == 4), "{r}");
    // Extra fields are ignored.
    let line = request(0.1, &s).replace("}", ",\"note\":\"hello\"}");
    assert!(c.ask(&line)["rpm"].is_array());
    assert_eq!(c.finish(), 0);
}

#[test]
fn a_client_target_replaces_the_reference() {
    let mut c = Client::start("scenarios/figure8.toml", "pid-vel");
    let v = Vehicle::cf2x();
    let mut plant = Plant::new(
        v,
        9.8,
        PlantConfig::default(),
        State::at_rest(Vector3::new(0.0, 0.0, 1.0)),
    );
    for k in 0..(240 * 6) {
        let t = k as f64 / 240.0;
        let line = request(t, &plant.state()).replace(
            "}",
            ",\"target_pos\":[0.5,-0.5,1.5],\"target_vel\":[0,0,0]}",
        );
        let reply: Reply = serde_json::from_value(c.ask(&line)).expect("a command");
        plant.step(&reply.rpm);
    }
    let err = (plant.state().pos_world - Vector3::new(0.5, -0.5, 1.5)).norm();
    assert!(err < 0.05, "{err}");
    assert_eq!(c.finish(), 0);
}

/// `request` with extra JSON fields.
fn request_with(t: f64, s: &State, extra: &str) -> String {
    let mut r = request(t, s);
    r.pop();
    format!("{r},{extra}}}")
}

/// A shipped scenario by its stem.
fn shipped(stem: &str) -> quadnav::Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../scenarios/{stem}.toml"));
    quadnav::Scenario::load(&path).expect("valid")
}

/// The in-process session of `quadnav serve` on `scn` (MPC, one update per request) with `seed`.
fn server(scn: &quadnav::Scenario, seed: u64) -> quadnav::serve::Server {
    quadnav::serve::Server::new(
        scn,
        quadnav_control::ControllerKind::Mpc,
        1,
        seed,
        &mut std::io::sink(),
    )
    .expect("server")
}

#[test]
fn the_server_reports_its_people_and_takes_the_clients_instead() {
    let scn = shipped("corridor");
    let mut session = server(&scn, scn.file.seed);
    let s = State::at_rest(Vector3::new(0.5, 0.0, 0.5));
    // Its own simulation: every reply says where the students are, by their motion law.
    let r = session.handle(&request(0.5, &s)).expect("reply");
    let obs = r.obstacles.expect("simulated obstacles");
    assert_eq!(obs.len(), 2);
    for o in &obs {
        let i = scn
            .world
            .obstacles()
            .iter()
            .position(|w| w.name == o.name)
            .expect("a scenario obstacle");
        let truth = scn.world.obstacle_position(i, 0.5);
        assert!((Vector3::from(o.pos) - truth).norm() < 1e-9, "{o:?}");
        assert!((Vector3::from(o.vel.expect("velocity")).norm() - 0.6).abs() < 1e-6);
    }
    // An obstacle the scenario does not have is rejected and changes nothing.
    let e = session
        .handle(&request_with(
            0.52,
            &s,
            r#""obstacles":[{"name":"nobody","pos":[1,0,0.5]}]"#,
        ))
        .expect_err("unknown obstacle");
    assert!(e.contains("nobody") && e.contains("student_1"), "{e}");
    assert!(session
        .handle(&request(0.54, &s))
        .expect("reply")
        .obstacles
        .is_some());
    let e = session
        .handle(&request_with(
            0.55,
            &s,
            r#""obstacles":[{"name":"student_1","pos":[1,0,0.9]},{"name":"student_1","pos":[2,0,0.9]}]"#,
        ))
        .expect_err("a name twice");
    assert!(e.contains("twice"), "{e}");
    // The client's observations replace the simulation from then on...
    let r = session
        .handle(&request_with(
            0.56,
            &s,
            r#""obstacles":[{"name":"student_1","pos":[0.9,0.0,0.9],"vel":[0,0,0]}]"#,
        ))
        .expect("reply");
    assert!(r.obstacles.is_none());
    assert!(r
        .warning
        .expect("switch warned")
        .contains("client's observations"));
    assert!(session
        .handle(&request(0.58, &s))
        .expect("reply")
        .obstacles
        .is_none());
    // ...and the MPC acts on them: a student observed 0.4 m ahead pushes the plan back, one
    // observed far away does not.
    let plan_x = |pos: &str| {
        let mut sv = server(&scn, scn.file.seed);
        let extra = format!(r#""obstacles":[{{"name":"student_1","pos":{pos},"vel":[0,0,0]}}]"#);
        let r = sv.handle(&request_with(0.0, &s, &extra)).expect("reply");
        r.cmd.pitch
    };
    let near = plan_x("[0.9, 0.0, 0.5]");
    let far = plan_x("[0.9, 5.0, 0.5]");
    assert!(near < far - 0.01, "pitch near {near}, far {far}");
}

#[test]
fn the_seed_draws_the_plan_and_the_people_and_the_first_switch_says_no_restart() {
    // What the server's own simulation and reference say at t = 8 s.
    let reply = |scn: &quadnav::Scenario, seed: u64| {
        let mut sv = server(scn, seed);
        let s = State::at_rest(Vector3::from(scn.file.mission.start));
        sv.handle(&request(0.0, &s)).expect("reply");
        let r = sv.handle(&request(8.0, &s)).expect("reply");
        (r.obstacles.expect("moving obstacles"), r.ref_pos)
    };
    // The crowd's people (its hall is empty: every plan smooths to the same line).
    let crowd = shipped("crowd");
    let own = reply(&crowd, crowd.file.seed).0;
    assert_eq!(own, reply(&crowd, crowd.file.seed).0, "one seed, one crowd");
    assert_ne!(
        own,
        reply(&crowd, crowd.file.seed + 1).0,
        "another seed, another crowd"
    );
    // The corridor's plan.
    let corridor = shipped("corridor");
    let plan = reply(&corridor, corridor.file.seed).1;
    assert_eq!(
        plan,
        reply(&corridor, corridor.file.seed).1,
        "one seed, one plan"
    );
    assert_ne!(
        plan,
        reply(&corridor, corridor.file.seed + 1).1,
        "another seed, another plan"
    );
    let scn = crowd;
    let s = State::at_rest(Vector3::from(scn.file.mission.start));
    // Observations in the very first request: nothing was simulated yet, nothing restarts.
    let mut sv = server(&scn, scn.file.seed);
    let name = &own[0].name;
    let first = sv
        .handle(&request_with(
            0.0,
            &s,
            &format!(r#""obstacles":[{{"name":"{name}","pos":[3,3,0.9]}}]"#),
        ))
        .expect("reply");
    let w = first.warning.expect("the switch is said");
    assert!(
        w.contains("client's observations") && !w.contains("restarts"),
        "{w}"
    );
}
