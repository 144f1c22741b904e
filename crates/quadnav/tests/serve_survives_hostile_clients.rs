//! `quadnav serve` against clients that send what they should not: a bad request is answered with
//! an error and leaves the session as it was (no poisoned reference, never a `null` number), an
//! over-long line is skipped without being held in memory, and a switch to the client's target or
//! a clock going backwards is said in the reply.

mod common;

use common::Client;

fn hover(t: f64, extra: &str) -> String {
    format!(
        "{{\"t\":{t},\"pos\":[0,0,1],\"quat\":[0,0,0,1],\"vel\":[0,0,0],\"ang_vel\":[0,0,0]{extra}}}"
    )
}

#[test]
fn an_absurd_target_is_rejected_and_the_session_stays_healthy() {
    let mut c = Client::start("scenarios/figure8.toml", "mpc");
    let r = c.ask(&hover(0.0, ""));
    assert_eq!(r["reference"], "scenario", "{r}");
    let r = c.ask(&hover(1.0 / 240.0, ",\"target_vel\":[1e308,0,0]"));
    assert!(
        r["error"]
            .as_str()
            .is_some_and(|e| e.contains("target_vel")),
        "{r}"
    );
    // Before the fix, one reply in five was an error and the others carried null positions.
    for k in 2..2000 {
        let r = c.ask(&hover(k as f64 / 240.0, ""));
        assert!(r["error"].is_null(), "request {k}: {r}");
        assert_eq!(r["reference"], "scenario", "the bad target was kept: {r}");
        let ref_pos = r["ref_pos"].as_array().expect("ref_pos");
        assert!(ref_pos
            .iter()
            .all(|x| x.as_f64().is_some_and(f64::is_finite)));
    }
    for bad in [
        hover(1e300, ""),
        hover(9.0, "").replace("[0,0,1]", "[1e300,0,1]"),
        hover(9.0, "").replace("\"vel\":[0,0,0]", "\"vel\":[0,1e9,0]"),
        hover(9.0, ",\"target_pos\":[0,0,1e12]"),
    ] {
        let r = c.ask(&bad);
        assert!(r["error"].is_string(), "{bad} -> {r}");
    }
    assert!(c.ask(&hover(9.0, ""))["rpm"].is_array());
    assert_eq!(c.finish(), 0);
}

#[test]
fn an_over_long_line_is_skipped_and_serving_goes_on() {
    let mut c = Client::start("scenarios/figure8.toml", "mpc");
    let mut line = b"{\"t\":0,\"pad\":\"".to_vec();
    line.extend(std::iter::repeat_n(b'x', 2 << 20));
    line.extend(b"\"}");
    let reply = c.ask_raw(&line);
    assert!(reply.contains("longer than"), "{reply}");
    let r = c.ask(&hover(0.0, ""));
    assert!(r["rpm"].is_array(), "{r}");
    assert_eq!(c.finish(), 0);
}

#[test]
fn the_reference_switch_and_time_going_backwards_are_said() {
    let mut c = Client::start("scenarios/figure8.toml", "mpc");
    assert!(c.ask(&hover(0.5, ""))["warning"].is_null());
    let r = c.ask(&hover(0.25, ""));
    assert!(
        r["warning"]
            .as_str()
            .is_some_and(|w| w.contains("backwards")),
        "{r}"
    );
    let r = c.ask(&hover(-1.0, ""));
    assert!(
        r["warning"]
            .as_str()
            .is_some_and(|w| w.contains("negative")),
        "{r}"
    );
    let r = c.ask(&hover(1.0, ",\"target_pos\":[0.5,0,1]"));
    assert_eq!(r["reference"], "client", "{r}");
    assert!(
        r["warning"]
            .as_str()
            .is_some_and(|w| w.contains("client's target")),
        "{r}"
    );
    // Said once; the session keeps the client's reference.
    let r = c.ask(&hover(1.1, ""));
    assert_eq!(r["reference"], "client", "{r}");
    assert!(r["warning"].is_null(), "{r}");
    assert_eq!(c.finish(), 0);
}
