//! The checks a scenario passes before anything runs: rates, the mission against the world,
//! the work a run would do, the figure-8, the reference against the mission.

use nalgebra::Vector3;
use quadnav_core::error::{non_negative, positive};
use quadnav_core::limits::{coord3, in_range, MAX_COORD, MAX_SIZE, MAX_TIME_LIMIT};
use quadnav_core::{Aabb, CoreError, Figure8, State, Vehicle, World};

use super::schema::*;

/// The runner calls the controller once per plant step: the attitude loop must run at the plant
/// rate and the outer loops every whole number of plant steps.
pub(crate) fn validate_rates(file: &ScenarioFile) -> Result<(), CoreError> {
    let dt = file.sim.dt;
    let c = &file.controller;
    let att = 1.0 / c.attitude.rate_hz;
    if ((att - dt) / dt).abs() > 1e-9 {
        return Err(CoreError::invalid(
            "controller.attitude.rate_hz",
            format!(
                "must equal the plant rate 1/sim.dt = {:.3} Hz, got {}",
                1.0 / dt,
                c.attitude.rate_hz
            ),
        ));
    }
    for (key, rate) in [
        ("controller.mpc.rate_hz", c.mpc.rate_hz),
        ("controller.pid.rate_hz", c.pid.rate_hz),
    ] {
        let steps = 1.0 / rate / dt;
        if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
            return Err(CoreError::invalid(
                key,
                format!("its period must be a whole number of plant steps (sim.dt = {dt} s), got {rate} Hz"),
            ));
        }
    }
    Ok(())
}

pub(crate) fn validate_mission(
    file: &ScenarioFile,
    world: &World,
    planning: &Aabb,
    vehicle: &Vehicle,
) -> Result<(), CoreError> {
    let m = &file.mission;
    coord3("mission.start", m.start)?;
    coord3("mission.goal", m.goal)?;
    in_range(
        "mission.goal_tolerance",
        m.goal_tolerance,
        1e-4,
        MAX_SIZE,
        "m",
    )?;
    in_range("mission.goal_speed", m.goal_speed, 1e-4, 100.0, "m/s")?;
    positive("mission.time_limit", m.time_limit)?;
    if m.time_limit > MAX_TIME_LIMIT {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!("must be ≤ {MAX_TIME_LIMIT} s, got {}", m.time_limit),
        ));
    }
    in_range(
        "mission.takeoff_zone_radius",
        m.takeoff_zone_radius,
        0.0,
        MAX_SIZE,
        "m",
    )?;
    if let ReferenceSpec::Figure8 { .. } = file.reference {
        return validate_figure8(file, world, vehicle);
    }
    let (start, goal) = (Vector3::from(m.start), Vector3::from(m.goal));
    let gap = (goal - start).norm();
    if gap <= m.goal_tolerance {
        return Err(CoreError::invalid(
            "mission.goal",
            format!(
                "{:?} is {gap:.3} m from mission.start, within mission.goal_tolerance = {} m: nothing to fly",
                m.goal, m.goal_tolerance
            ),
        ));
    }
    let points = [("mission.start", m.start), ("mission.goal", m.goal)];
    let flight = world.bounds();
    let inflate = vehicle.collision_radius + file.planner.margin;
    let planners_view =
        quadnav_plan::make_validity(file.planner.obstacles, world, *planning, inflate);
    for (key, p) in points {
        let v = Vector3::from(p);
        if !flight.contains(&v) {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{p:?} is outside world.bounds min {:?} max {:?} (leaving them ends a run as diverged)",
                    flight.min, flight.max
                ),
            ));
        }
        if !planning.contains(&v) {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{p:?} is outside the planning bounds min {:?} max {:?}",
                    planning.min, planning.max
                ),
            ));
        }
        // Moving obstacles are checked where they are at t = 0.
        if let Some(id) = world.contact(0.0, &State::at_rest(v), vehicle)? {
            return Err(CoreError::invalid(
                key,
                format!("{p:?} is inside obstacle `{}`", world.name(id)),
            ));
        }
        // What the planners will say of it (their obstacle model: inflated boxes or shapes).
        if let Some(why) = planners_view.why_invalid(&v) {
            return Err(CoreError::invalid(key, format!("{p:?} {why}")));
        }
    }
    Ok(())
}

/// Points at which the figure-8 is checked against the bounds and the obstacles before a run.
pub(crate) const FIGURE8_CHECK_SAMPLES: usize = 2000;
/// Fastest figure-8 accepted (peak speed), m/s.
pub(crate) const MAX_FIGURE8_SPEED: f64 = 20.0;
/// Most planner extension steps across the planning bounds' diagonal.
pub(crate) const MAX_STEPS_ACROSS: f64 = 1.0e4;
/// Most plant steps in one run (`mission.time_limit` / `sim.dt`): ~1 s of CPU per 10⁶.
pub(crate) const MAX_PLANT_STEPS: f64 = 2.0e6;
/// Most control steps (recorded samples) in one run (`mission.time_limit` × the outer rate):
/// each sample is ~230 B in memory and a CSV row.
pub(crate) const MAX_CONTROL_STEPS: f64 = 5.0e5;

/// Work a run will do, and numerical stability, checked before it starts.
pub(crate) fn validate_work(
    file: &ScenarioFile,
    vehicle: &Vehicle,
    world: &World,
    planning: &Aabb,
) -> Result<(), CoreError> {
    let m = &file.mission;
    let dt = file.sim.dt;
    let plant_steps = m.time_limit / dt;
    if plant_steps > MAX_PLANT_STEPS {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!(
                "{} s at sim.dt = {dt} s is {plant_steps:.3e} plant steps, more than {MAX_PLANT_STEPS:e}",
                m.time_limit
            ),
        ));
    }
    let c = &file.controller;
    let rate = c.mpc.rate_hz.max(c.pid.rate_hz);
    let control_steps = m.time_limit * rate;
    if control_steps > MAX_CONTROL_STEPS {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!(
                "{} s at the outer loop's {rate} Hz is {control_steps:.3e} control steps, more than {MAX_CONTROL_STEPS:e}",
                m.time_limit
            ),
        ));
    }
    // The motor speed at this gravity, not only at cf2x's 9.8 m/s².
    let max_rpm = vehicle.max_rpm(world.gravity());
    if !(max_rpm.is_finite() && max_rpm <= 1e6) {
        return Err(CoreError::invalid(
            "world.gravity",
            format!(
                "{} m/s² asks {max_rpm:.3e} RPM of the vehicle's rotors (at most 1e6)",
                world.gravity()
            ),
        ));
    }
    // The plant as it will fly: the vehicle with `[mismatch]` at its lightest and fastest (the
    // stiffest the draws can make it), with the rotor drag `[wind]` switches on.
    let drag = file.sim.drag || file.wind.is_active();
    check_stiffness(vehicle, file.sim.motor_lag, drag, dt, world.gravity(), None)?;
    let mm = &file.mismatch;
    let worst = |v: f64| if mm.randomize { -v.abs() } else { v };
    let stiffest = quadnav_sim::mismatch::Mismatch {
        mass: worst(mm.mass),
        kf: worst(mm.kf),
        inertia: worst(mm.inertia),
        motor_time_constant: worst(mm.motor_time_constant),
    };
    if mm.is_active() {
        let (plant, _) = stiffest.apply(vehicle, world.gravity());
        check_stiffness(
            &plant,
            file.sim.motor_lag,
            drag,
            dt,
            world.gravity(),
            Some(mm),
        )?;
    }
    let p = &file.planner;
    // A tree extended in steps far smaller than the region grows long straight chains (RRT-
    // Connect adds one node per step), which make its kd-tree degenerate: bound the steps needed
    // to cross the planning bounds.
    let diagonal = Vector3::from(planning.max) - Vector3::from(planning.min);
    for (key, step) in [
        ("planner.rrt.step", p.rrt.step),
        ("planner.rrt_connect.step", p.rrt_connect.step),
        ("planner.rrt_star.step", p.rrt_star.step),
    ] {
        let steps = diagonal.norm() / step;
        if steps > MAX_STEPS_ACROSS {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{step} m needs {steps:.3e} steps to cross the {:.1} m planning bounds, more than {MAX_STEPS_ACROSS:e}",
                    diagonal.norm()
                ),
            ));
        }
    }
    // A grid coarser than the planning region has no usable cell.
    if matches!(
        p.algorithm,
        quadnav_plan::Algorithm::Prm | quadnav_plan::Algorithm::Astar
    ) {
        let smallest = (0..3)
            .map(|k| planning.max[k] - planning.min[k])
            .fold(f64::INFINITY, f64::min);
        if p.grid.resolution > smallest {
            return Err(CoreError::invalid(
                "planner.grid.resolution",
                format!(
                    "{} m is larger than the planning bounds' smallest extent {smallest} m",
                    p.grid.resolution
                ),
            ));
        }
    }
    Ok(())
}

/// The figure-8's parameters in range, and its whole curve (one period suffices: it repeats)
/// inside the flight bounds and clear of every obstacle, moving ones where they are then.
pub(crate) fn validate_figure8(
    file: &ScenarioFile,
    world: &World,
    vehicle: &Vehicle,
) -> Result<(), CoreError> {
    let Some(curve) = file.reference.figure8() else {
        return Ok(());
    };
    let Figure8 {
        amplitude,
        period,
        height,
        center,
        hover_time,
        flight_time,
    } = curve;
    let m = &file.mission;
    in_range("reference.amplitude", amplitude, 1e-3, MAX_COORD, "m")?;
    in_range("reference.period", period, 0.1, 1e4, "s")?;
    in_range("reference.height", height, -MAX_COORD, MAX_COORD, "m")?;
    positive("reference.height", height)?;
    in_range("reference.center[0]", center[0], -MAX_COORD, MAX_COORD, "m")?;
    in_range("reference.center[1]", center[1], -MAX_COORD, MAX_COORD, "m")?;
    in_range("reference.hover_time", hover_time, 0.0, MAX_TIME_LIMIT, "s")?;
    in_range(
        "reference.flight_time",
        flight_time,
        1e-3,
        MAX_TIME_LIMIT,
        "s",
    )?;
    non_negative("reference.hover_time", hover_time)?;
    if m.time_limit <= hover_time {
        return Err(CoreError::invalid(
            "mission.time_limit",
            format!(
                "{} s ends before the figure-8 starts (reference.hover_time = {hover_time} s)",
                m.time_limit
            ),
        ));
    }
    // Peak speed of the curve: |ṗ| ≤ Aω·√(1 + 1) (x = A sin ωt, y = A/2 sin 2ωt).
    let omega = 2.0 * std::f64::consts::PI / period;
    let peak = amplitude * omega * 2f64.sqrt();
    if peak > MAX_FIGURE8_SPEED {
        return Err(CoreError::invalid(
            "reference.period",
            format!(
                "with amplitude {amplitude} m the figure-8 peaks near {peak:.1} m/s, faster than {MAX_FIGURE8_SPEED} m/s"
            ),
        ));
    }
    // The hover point, then one period of the curve itself (it repeats).
    let span = flight_time.min(period);
    let bounds = world.bounds();
    for k in 0..=FIGURE8_CHECK_SAMPLES + 1 {
        let t = if k == 0 {
            0.0
        } else {
            hover_time + span * (k - 1) as f64 / FIGURE8_CHECK_SAMPLES as f64
        };
        let p = quadnav_core::Reference::sample(&curve, t).pos;
        let r = vehicle.collision_radius;
        let inside = (0..3).all(|i| p[i] - r >= bounds.min[i] && p[i] + r <= bounds.max[i]);
        if !inside {
            return Err(CoreError::invalid(
                "reference",
                format!(
                    "the figure-8 leaves world.bounds (min {:?} max {:?}) at t = {t:.2} s, at ({:.2}, {:.2}, {:.2}) m: check amplitude, center and height",
                    bounds.min, bounds.max, p.x, p.y, p.z
                ),
            ));
        }
        if let Some(id) = world.contact(t, &State::at_rest(p), vehicle)? {
            return Err(CoreError::invalid(
                "reference",
                format!(
                    "the figure-8 passes through obstacle `{}` at t = {t:.2} s, at ({:.2}, {:.2}, {:.2}) m",
                    world.name(id),
                    p.x,
                    p.y,
                    p.z
                ),
            ));
        }
    }
    Ok(())
}

/// Planner settings that only make sense against the mission: a goal tolerance that already
/// holds at the start would deliver a path of one point.
pub(crate) fn validate_against_mission(file: &ScenarioFile) -> Result<(), CoreError> {
    if !matches!(file.reference, ReferenceSpec::Planned) {
        return Ok(());
    }
    let m = &file.mission;
    let gap = (Vector3::from(m.goal) - Vector3::from(m.start)).norm();
    let p = &file.planner;
    let tolerance = match p.algorithm {
        quadnav_plan::Algorithm::Rrt => Some(("planner.rrt.goal_tolerance", p.rrt.goal_tolerance)),
        quadnav_plan::Algorithm::RrtStar => {
            Some(("planner.rrt_star.goal_tolerance", p.rrt_star.goal_tolerance))
        }
        _ => None,
    };
    if let Some((key, tol)) = tolerance {
        if tol >= gap {
            return Err(CoreError::invalid(
                key,
                format!(
                    "{tol} m is not below the start–goal distance {gap:.3} m: the start itself would count as reaching the goal"
                ),
            ));
        }
    }
    Ok(())
}

/// RK4 is stable for h·λ up to ~2.8: the stiff parts of `vehicle`'s plant (motor lag, rotor
/// drag) stay well inside it at step `dt`. With `mismatch` the vehicle is the plant's, and the
/// errors name the mismatch keys that made it so.
fn check_stiffness(
    vehicle: &Vehicle,
    motor_lag: bool,
    drag: bool,
    dt: f64,
    gravity: f64,
    mismatch: Option<&quadnav_sim::mismatch::MismatchConfig>,
) -> Result<(), CoreError> {
    let plant = if mismatch.is_some_and(|m| m.randomize) {
        "the lightest, fastest plant `[mismatch]` draws"
    } else {
        "the plant after `[mismatch]`"
    };
    if motor_lag && dt > vehicle.motor_time_constant {
        let (key, what) = match mismatch {
            Some(_) => ("mismatch.motor_time_constant", plant),
            None => ("vehicle.motor_time_constant", "the vehicle"),
        };
        return Err(CoreError::invalid(
            key,
            format!(
                "{what} has a motor time constant of {} s, shorter than sim.dt = {dt} s: the motor lag would make the integration unstable (use a smaller sim.dt or switch sim.motor_lag off)",
                quadnav_core::limits::number(vehicle.motor_time_constant)
            ),
        ));
    }
    if drag {
        let omega_sum = 4.0 * vehicle.max_rpm(gravity) * 2.0 * std::f64::consts::PI / 60.0;
        let rate = vehicle.drag_xy.max(vehicle.drag_z) * omega_sum / vehicle.mass;
        if rate * dt > 1.0 {
            let (key, what) = match mismatch {
                Some(_) => ("mismatch.mass", plant),
                None => ("vehicle.drag_xy", "the vehicle"),
            };
            return Err(CoreError::invalid(
                key,
                format!(
                    "the rotor drag (on with sim.drag or [wind]) of {what} damps its velocity at {rate:.3e} 1/s, too stiff for sim.dt = {dt} s"
                ),
            ));
        }
    }
    Ok(())
}
