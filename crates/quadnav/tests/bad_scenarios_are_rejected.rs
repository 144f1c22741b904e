//! Every malformed or impossible scenario (SPEC §9) ends in a message naming the file, the key
//! and the problem, with exit code 2 — never a panic. One test per broken file in `data/bad/`.

use std::path::PathBuf;
use std::process::Command;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Runs `quadnav <cmd> <file>` and returns (exit code, stderr).
fn quadnav(cmd: &str, file: &PathBuf) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .arg(cmd)
        .arg(file)
        .arg("--out")
        .arg(std::env::temp_dir().join("quadnav-bad-input-test"))
        .arg("--force")
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn rejected(case: &str, must_mention: &[&str]) {
    let file = data(&format!("bad/{case}.toml"));
    let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .arg("check")
        .arg(&file)
        .output()
        .expect("binary runs");
    let code = out.status.code().unwrap_or(-1);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(code, 2, "{case}: exit code {code}, stderr: {err}");
    assert!(!err.contains("panicked"), "{case} panicked: {err}");
    assert!(
        err.contains(&format!("{case}.toml")),
        "{case}: message does not name the file: {err}"
    );
    for m in must_mention {
        assert!(
            err.contains(m),
            "{case}: message does not mention `{m}`: {err}"
        );
    }
}

macro_rules! case {
    ($name:ident, $($m:expr),*) => {
        #[test]
        fn $name() {
            rejected(stringify!($name), &[$($m),*]);
        }
    };
}

case!(unknown_key, "colour");
case!(unknown_obstacle_key, "material");
case!(wrong_type, "seed");
case!(nan_position, "world.obstacles[0]", "position", "finite");
case!(infinite_goal, "mission.goal", "finite");
case!(negative_size, "size[1]", "> 0");
case!(start_inside_obstacle, "mission.start", "block");
case!(goal_inside_obstacle, "mission.goal", "block");
case!(start_outside_bounds, "mission.start", "outside");
case!(
    goal_below_planning_bounds,
    "mission.goal",
    "outside the planning bounds"
);
case!(duplicate_names, "duplicate", "block");
case!(shape_and_urdf, "world.obstacles[0]", "not both");
case!(missing_radius, "world.obstacles[1].radius", "missing");
case!(urdf_missing_file, "no_such.urdf", "cannot read");
case!(urdf_does_not_parse, "broken.urdf", "does not parse");
case!(urdf_mesh_geometry, "mesh.urdf", "legs", "mesh");
case!(
    urdf_unknown_child,
    "unknown_child.urdf",
    "`leg`",
    "does not have"
);
case!(urdf_two_parents, "two_parents.urdf", "two parents");
case!(bad_motion_speed, "motion.speed", "must be in");
case!(inverted_bounds, "world.bounds");
case!(negative_gravity, "world.gravity");
case!(bad_vehicle_file, "vehicle.mass");
case!(unknown_planner, "dijkstra");
case!(bad_planner_step, "planner.rrt.step");
case!(bad_controller_horizon, "controller.mpc.horizon");
case!(
    bad_barrier_time,
    "controller.mpc.barrier_time",
    "must be in"
);
case!(bad_group_gap, "controller.mpc.group_gap", "must be in");
case!(bad_sim_dt, "sim.dt");
case!(unknown_sim_switch, "wind");
case!(
    attitude_rate_not_plant_rate,
    "controller.attitude.rate_hz",
    "plant rate"
);
case!(
    mpc_period_not_whole_steps,
    "controller.mpc.rate_hz",
    "whole number"
);
case!(thrust_range_empty, "controller.mpc.thrust_min");
case!(too_many_random_boxes, "world.random_boxes.count");
case!(huge_time_limit, "mission.time_limit");
case!(person_inside_wall, "world.people[0].start");
case!(person_one_goal, "world.people[0].model.goals");
case!(crowd_bad_param, "world.crowd.params.tau_s");
case!(
    crowd_too_many_doors,
    "world.crowd.generate.doors",
    "at most 64"
);
case!(people_too_many, "world.people", "at most 256");
case!(
    crowd_door_in_wall,
    "world.crowd.generate (person_0)",
    "inside"
);
case!(
    compound_part_outside,
    "world.obstacles[1].parts[0].offset",
    "outside"
);
case!(
    crowd_huge_noise,
    "world.crowd.params.force_noise_std",
    "[0, 100]"
);
case!(
    crowd_tiny_repulsion_range,
    "world.crowd.params.person_repulsion_b",
    "1e-300"
);
case!(
    crowd_stiff_contact,
    "world.crowd.params.body_force_k",
    "max_substep_s"
);
case!(
    mismatch_randomized_negative_mass,
    "mismatch.mass",
    "randomize"
);
case!(mismatch_light_plant_in_wind, "mismatch.mass", "too stiff");
case!(impossible_inertia, "vehicle.inertia[2]", "rigid body");
case!(perception_bad_dropout, "perception.dropout");
case!(spawn_at_negative, "world.obstacles[1].spawn_at");
case!(unknown_prediction, "clairvoyant");
case!(replan_zero_deadline, "replan.deadline");

#[test]
fn bad_arguments_exit_with_2() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    for args in [
        vec!["sweep", "scenarios/corridor.toml", "--seeds", "0"],
        vec!["plan", "scenarios/corridor.toml", "--runs", "0"],
        vec!["plan", "scenarios/corridor.toml", "--planner", "dijkstra"],
        vec!["plan", "scenarios/figure8.toml"],
        vec![
            "sweep",
            "scenarios/corridor.toml",
            "--seeds",
            "1",
            "--vary",
            "planner.rrt.step",
        ],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
            .current_dir(&root)
            .args(&args)
            .arg("--help")
            .output()
            .expect("runs");
        assert!(out.status.success(), "--help works on {args:?}");
        let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
            .current_dir(&root)
            .args(&args)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn unreachable_goal_fails_after_the_planner_budget() {
    let file = data("unreachable_goal.toml");
    let (code, err) = quadnav("run", &file);
    assert_eq!(code, 2, "stderr: {err}");
    assert!(
        err.contains("unreachable_goal.toml") && err.contains("planning failed"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn missing_file_is_an_error_naming_it() {
    let (code, err) = quadnav("run", &data("no_such_scenario.toml"));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no_such_scenario.toml") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn the_base_of_the_broken_files_is_valid() {
    let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
        .arg("check")
        .arg(data("base.toml"))
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
case!(
    compound_without_parts,
    "world.obstacles[0].parts",
    "at least one part"
);
case!(
    compound_part_name_slash,
    "world.obstacles[0].parts[0].name",
    "/"
);
case!(compound_nested, "world.obstacles[0].parts[0]", "compound");
case!(
    compound_part_bad_size,
    "world.obstacles[0].parts[0].size",
    "does not apply"
);
case!(obstacle_name_slash, "world.obstacles[0].name", "reserved");
case!(compound_duplicate_part, "desk/leg", "duplicate");

#[test]
fn a_set_value_that_opens_a_toml_value_must_be_one() {
    for (set, needle) in [
        ("name=[", "not a TOML value"),
        ("name={a=", "not a TOML value"),
        ("name=\"x", "not a TOML value"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_quadnav"))
            .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
            .args([
                "run",
                "scenarios/figure8.toml",
                "--controller",
                "pid",
                "--set",
                set,
                "--out",
            ])
            .arg(std::env::temp_dir().join("quadnav-bad-set"))
            .arg("--force")
            .output()
            .expect("binary runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--set {set}: {err}");
        assert!(
            err.contains(needle) && err.contains(set),
            "--set {set}: {err}"
        );
    }
}

#[test]
fn tiny_and_huge_numbers_are_printed_as_written() {
    // 1e-300 in a message, not a 300-digit decimal.
    let e = quadnav_core::error::positive("k", -1e-300).expect_err("negative");
    assert!(e.to_string().contains("-1e-300"), "{e}");
    let e = quadnav_core::error::finite("k", f64::NAN).expect_err("NaN");
    assert!(e.to_string().contains("NaN"), "{e}");
}
