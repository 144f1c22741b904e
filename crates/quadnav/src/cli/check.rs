//! `quadnav check`: the summary of a resolved scenario.

use std::fmt::Write as _;

use quadnav_core::Shape;

use crate::scenario::Scenario;

pub(crate) fn shape_text(s: &Shape) -> String {
    match s {
        Shape::Box { size } => format!("box {:.2} x {:.2} x {:.2} m", size[0], size[1], size[2]),
        Shape::Cylinder { radius, height } => format!("cylinder r {radius:.2} m, h {height:.2} m"),
        Shape::Sphere { radius } => format!("sphere r {radius:.2} m"),
    }
}

/// The `check` summary: the resolved world in a few lines.
pub fn check_summary(scn: &Scenario) -> String {
    let w = &scn.world;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: ok — scenario `{}`, seed {}",
        scn.path.display(),
        scn.file.name,
        scn.file.seed
    );
    let _ = writeln!(
        s,
        "vehicle   {} (m {} kg, hover {:.1} RPM, max {:.1} RPM, max thrust {:.3} N)",
        scn.vehicle.name,
        scn.vehicle.mass,
        scn.vehicle.hover_rpm(w.gravity()),
        scn.vehicle.max_rpm(w.gravity()),
        scn.vehicle.max_thrust(w.gravity())
    );
    let b = w.bounds();
    let p = scn.planning_bounds;
    let _ = writeln!(
        s,
        "bounds    {:?} .. {:?} m; planning {:?} .. {:?} m; ground {}; g {} m/s²",
        b.min,
        b.max,
        p.min,
        p.max,
        w.has_ground(),
        w.gravity()
    );
    let tracked = w.tracked_indices().len();
    let _ = writeln!(
        s,
        "obstacles {} ({} static, {} moving or appearing)",
        w.obstacles().len(),
        w.obstacles().len() - tracked,
        tracked
    );
    for (i, o) in w.obstacles().iter().enumerate() {
        let motion = match &o.motion {
            quadnav_core::Motion::Fixed { position } => format!(
                "at ({:.2}, {:.2}, {:.2})",
                position[0], position[1], position[2]
            ),
            quadnav_core::Motion::PingPong {
                from,
                to,
                speed,
                s0,
            } => format!(
                "ping-pong ({:.2}, {:.2}) <-> ({:.2}, {:.2}) at {speed} m/s, s0 {s0} m",
                from[0], from[1], to[0], to[1]
            ),
            quadnav_core::Motion::Loop { points, speed, .. } => {
                format!("loop of {} points at {speed} m/s", points.len())
            }
            quadnav_core::Motion::Driven { position } => format!(
                "walking, starts at ({:.2}, {:.2})",
                position[0], position[1]
            ),
        };
        let motion = match o.spawn_at {
            Some(ts) => format!("{motion}, appears at t = {ts} s"),
            None => motion,
        };
        let _ = writeln!(
            s,
            "  {:<2} {:<14} {:<30} {motion}",
            i + 1,
            o.name,
            shape_text(&o.shape)
        );
    }
    match scn.figure8() {
        Some(f) => {
            let _ = writeln!(
                s,
                "reference figure-8: A {} m, period {} s, z {} m, {} s hover + {} s flight",
                f.amplitude, f.period, f.height, f.hover_time, f.flight_time
            );
        }
        None => {
            let m = &scn.file.mission;
            let _ = writeln!(
                s,
                "mission   start {:?} -> goal {:?} (tolerance {} m), time limit {} s; planner {}",
                m.start,
                m.goal,
                m.goal_tolerance,
                m.time_limit,
                scn.file.planner.algorithm.name()
            );
        }
    }
    s
}
