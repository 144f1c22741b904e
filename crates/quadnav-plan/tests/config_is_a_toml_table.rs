//! `PlannerConfig` reads as the scenario's `[planner]` table: defaults fill gaps, unknown keys
//! are errors, and `validate` names the bad key.
use quadnav_plan::{Algorithm, PlannerConfig, YawMode};

#[test]
fn config_reads_from_toml() {
    let cfg: PlannerConfig = toml::from_str(
        r#"
        algorithm = "rrt_connect"
        margin = 0.15
        [rrt_connect]
        step = 0.4
        [timing]
        max_speed = 0.8
        yaw = "heading"
        "#,
    )
    .expect("parses");
    assert_eq!(cfg.algorithm, Algorithm::RrtConnect);
    assert_eq!(cfg.margin, 0.15);
    assert_eq!(cfg.rrt_connect.step, 0.4);
    assert_eq!(cfg.timing.max_speed, 0.8);
    assert_eq!(cfg.timing.yaw, YawMode::Heading);
    assert_eq!(cfg.rrt, PlannerConfig::default().rrt);
    cfg.validate().expect("valid");
    let round: PlannerConfig =
        toml::from_str(&toml::to_string(&cfg).expect("serializes")).expect("parses back");
    assert_eq!(round, cfg);
}

#[test]
fn unknown_keys_and_bad_values_are_errors() {
    let e = toml::from_str::<PlannerConfig>("[rrt]\nstpe = 0.3\n").expect_err("unknown key");
    assert!(e.to_string().contains("stpe"), "{e}");
    let e = toml::from_str::<PlannerConfig>("algorithm = \"dijkstra\"\n")
        .expect_err("unknown algorithm");
    assert!(e.to_string().contains("dijkstra"), "{e}");
    let cfg: PlannerConfig = toml::from_str("[rrt]\ngoal_bias = 1.5\n").expect("parses");
    let e = cfg.validate().expect_err("out of range");
    assert_eq!(
        e.to_string(),
        "`planner.rrt.goal_bias`: must be in [0, 1], got 1.5"
    );
    let quadnav_plan::PlanError::Config(c) = e else {
        panic!("not a configuration error");
    };
    assert_eq!(
        (c.key.as_str(), c.value.as_deref(), c.allowed.as_deref()),
        ("planner.rrt.goal_bias", Some("1.5"), Some("in [0, 1]"))
    );
    let cfg: PlannerConfig = toml::from_str("[timing]\nmax_accel = -1.0\n").expect("parses");
    assert!(cfg
        .validate()
        .expect_err("negative")
        .to_string()
        .starts_with("`planner.timing.max_accel`"));
    PlannerConfig::default()
        .validate()
        .expect("defaults are valid");
}
