//! Rerun recordings of a run (`quadnav run … --rrd FILE`, cargo feature `rerun`): the world, the
//! plan, the flight and, at every MPC tick, what the controller saw — its predicted trajectory,
//! the half-spaces it imposed and where it predicted the people — on the simulation timeline.
//!
//! Written after the flight from the [`Episode`] (its samples, `mpc.jsonl` ticks and the moving
//! obstacles' track), so recording never slows or changes the loop. Entity paths, all in the
//! world frame (z up, m):
//!
//! | path | what | when |
//! |---|---|---|
//! | `world/bounds`, `world/start`, `world/goal` | flight box, start and goal | static |
//! | `world/static/<name>` | each fixed obstacle in its exact shape (box, cylinder, sphere) | static, or from its `spawn_at` |
//! | `world/moving/<name>` | each moving obstacle (people, students) | every step |
//! | `plan/raw`, `plan/shortcut`, `plan/smoothed`, `plan/tree` | the planner's paths and its tree or roadmap | static |
//! | `reference` | the reference position | every step |
//! | `flown` | the flown path (whole run) | static |
//! | `drone` | pose (translation + attitude); `drone/body` its collision sphere, `drone/arms` its arms | every step |
//! | `mpc/prediction` | the plan in force at stages 0 … N (points and line); `mpc/prediction/states` its states in f64 | every MPC tick |
//! | `mpc/half_spaces` | the half-spaces as patches on their planes (labelled with their obstacle) and normals; `mpc/half_spaces/data` [k, n, b, slack] as `mpc.jsonl` logs them | every MPC tick |
//! | `mpc/predicted_obstacles/<name>` | a tracked obstacle's (person's, student's, appearing box's) predicted centres over the horizon, radius grown by the predictor's inflation | every MPC tick |
//! | `events` | replans and collisions (text log) | when they happen |
//! | `plots/…` | tracking error, solve time, iterations, clearance (with the margin), rotor speeds | every step |

use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use quadnav_core::{Motion, Obstacle, Shape};
use rerun::external::arrow::array::{ArrayRef, Float64Array, StringArray, UInt32Array};
use rerun::{
    AnyValues, Arrows3D, Boxes3D, Clear, Color, Cylinders3D, Ellipsoids3D, EntityPath,
    EntityPathPart, FillMode, LineStrips3D, Mesh3D, Points3D, Quaternion, RecordingStream, Scalars,
    TextLog, TextLogLevel, Transform3D, ViewCoordinates,
};
use thiserror::Error;

use crate::runner::{Episode, HalfSpaceRow, MpcTick};
use crate::scenario::Scenario;

/// Name of the simulated-time timeline (s).
pub const TIMELINE: &str = "sim_time";
/// Name of the control-step timeline (sample index).
pub const STEP_TIMELINE: &str = "step";
/// Side of a half-space patch, m.
const PATCH_SIDE: f64 = 0.3;
/// Length of a half-space normal arrow, m.
const NORMAL_LENGTH: f64 = 0.15;

/// Why a recording could not be written.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The rerun SDK could not open or write the file.
    #[error("writing the rerun recording {file}: {problem}")]
    Rerun {
        /// The .rrd file.
        file: String,
        /// What went wrong.
        problem: String,
    },
}

const GREY: [u8; 3] = [120, 120, 120];
const ORANGE: [u8; 3] = [230, 140, 20];
const BLACK: [u8; 3] = [20, 20, 20];
const BLUE: [u8; 3] = [0, 114, 178];
const GREEN: [u8; 3] = [0, 158, 115];
const RED: [u8; 3] = [213, 50, 30];
const PURPLE: [u8; 3] = [204, 121, 167];

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

fn rgba(c: [u8; 3], a: u8) -> Color {
    Color::from_unmultiplied_rgba(c[0], c[1], c[2], a)
}

fn f32x3(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn v32(p: &Vector3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// `base/<name>`, the name's `/`-separated parts (compound parts) as sub-entities, each part
/// escaped by rerun (any text is a valid part).
fn entity(base: &[&str], name: &str) -> EntityPath {
    let parts = base
        .iter()
        .map(|p| EntityPathPart::new(*p))
        .chain(name.split('/').map(EntityPathPart::new))
        .collect::<Vec<_>>();
    EntityPath::new(parts)
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    let c = q.coords;
    Quaternion::from_xyzw([c.x as f32, c.y as f32, c.z as f32, c.w as f32])
}

/// Writes the recording of `ep` (flown from `scn`) to `path`.
pub fn write_rrd(scn: &Scenario, ep: &Episode, path: &Path) -> Result<(), RecordError> {
    let fail = |problem: String| RecordError::Rerun {
        file: path.display().to_string(),
        problem,
    };
    let rec = rerun::RecordingStreamBuilder::new("quadnav")
        .save(path)
        .map_err(|e| fail(e.to_string()))?;
    log_all(&rec, scn, ep).map_err(|e| fail(e.to_string()))?;
    rec.flush_blocking().map_err(|e| fail(e.to_string()))?;
    Ok(())
}

type Rec = rerun::RecordingStreamResult<()>;

/// Sets both timelines to time `t` (s): the step is the last sample at or before it.
fn set_time(rec: &RecordingStream, ep: &Episode, t: f64) {
    rec.set_duration_secs(TIMELINE, t);
    let step = ep
        .samples
        .partition_point(|s| s.t <= t + 1e-9)
        .saturating_sub(1);
    rec.set_time_sequence(STEP_TIMELINE, step as i64);
}

fn log_all(rec: &RecordingStream, scn: &Scenario, ep: &Episode) -> Rec {
    rec.log_static("/", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    log_world(rec, scn, ep)?;
    log_plan(rec, ep)?;
    log_drone_model(rec, scn)?;
    let flown: Vec<[f32; 3]> = ep.samples.iter().map(|s| f32x3(s.pos)).collect();
    rec.log_static(
        "flown",
        &LineStrips3D::new([flown])
            .with_colors([rgb(BLUE)])
            .with_radii([0.01])
            .with_labels(["flown"]),
    )?;
    let margin = scn.file.controller.mpc.obstacle_margin;
    rec.log_static(
        "plots/clearance/margin",
        &rerun::SeriesLines::new()
            .with_colors([rgb(RED)])
            .with_names(["MPC margin"]),
    )?;
    let moving = ep.world.tracked_indices();
    for (i, s) in ep.samples.iter().enumerate() {
        set_time(rec, ep, s.t);
        let rot = UnitQuaternion::from_euler_angles(s.rpy[0], s.rpy[1], s.rpy[2]);
        rec.log(
            "drone",
            &Transform3D::from_translation_rotation(f32x3(s.pos), quaternion(&rot)),
        )?;
        rec.log(
            "reference",
            &Points3D::new([f32x3(s.ref_pos)])
                .with_colors([rgb(BLACK)])
                .with_radii([0.03]),
        )?;
        let e = (Vector3::from(s.ref_pos) - Vector3::from(s.pos)).norm();
        rec.log("plots/tracking_error_m", &Scalars::single(e))?;
        if s.clearance.is_finite() {
            rec.log("plots/clearance/clearance_m", &Scalars::single(s.clearance))?;
            rec.log("plots/clearance/margin", &Scalars::single(margin))?;
        }
        if s.solve_time.is_finite() {
            rec.log("plots/solve_time_ms", &Scalars::single(s.solve_time * 1e3))?;
            rec.log(
                "plots/solver_iterations",
                &Scalars::single(f64::from(s.solve_iterations)),
            )?;
        }
        for (m, rpm) in s.rpm.iter().enumerate() {
            rec.log(format!("plots/rpm/motor_{m}"), &Scalars::single(*rpm))?;
        }
        if let Some(track) = ep.moving_track.get(i) {
            for (&o, pos) in moving.iter().zip(track) {
                let ob = &ep.world.obstacles()[o];
                if ob.motion.is_fixed() {
                    // A box that appears: logged once at its spawn time by `log_world`.
                    continue;
                }
                let path = entity(&["world", "moving"], &ob.name);
                if ob.present(s.t) {
                    rec.log(
                        path,
                        shape_at(ob, Vector3::from(*pos), rgb(ORANGE)).as_ref(),
                    )?;
                } else {
                    rec.log(path, &Clear::flat())?;
                }
            }
        }
    }
    for tick in &ep.mpc_ticks {
        set_time(rec, ep, tick.t);
        log_mpc_tick(rec, tick)?;
    }
    log_events(rec, ep)?;
    Ok(())
}

/// An obstacle's shape centred at `c` as the matching rerun archetype, labelled with its name.
fn shape_at(o: &Obstacle, c: Vector3<f64>, color: Color) -> Box<dyn rerun::AsComponents> {
    let q = quaternion(&o.rotation());
    let label = [o.name.as_str()];
    match o.shape {
        Shape::Box { size } => Box::new(
            Boxes3D::from_centers_and_sizes([v32(&c)], [f32x3(size)])
                .with_quaternions([q])
                .with_colors([color])
                .with_fill_mode(FillMode::Solid)
                .with_labels(label),
        ),
        Shape::Cylinder { radius, height } => Box::new(
            Cylinders3D::from_lengths_and_radii([height as f32], [radius as f32])
                .with_centers([v32(&c)])
                .with_quaternions([q])
                .with_colors([color])
                .with_fill_mode(FillMode::Solid)
                .with_labels(label),
        ),
        Shape::Sphere { radius } => Box::new(
            Ellipsoids3D::from_centers_and_radii([v32(&c)], [radius as f32])
                .with_colors([color])
                .with_fill_mode(FillMode::Solid)
                .with_labels(label),
        ),
    }
}

fn log_world(rec: &RecordingStream, scn: &Scenario, ep: &Episode) -> Rec {
    let b = ep.world.bounds();
    let (lo, hi) = (Vector3::from(b.min), Vector3::from(b.max));
    rec.log_static(
        "world/bounds",
        &Boxes3D::from_centers_and_sizes([v32(&(0.5 * (lo + hi)))], [v32(&(hi - lo))])
            .with_colors([Color::from_rgb(160, 160, 160)])
            .with_labels(["flight bounds"]),
    )?;
    let mission = &scn.file.mission;
    rec.log_static(
        "world/start",
        &Points3D::new([f32x3(mission.start)])
            .with_colors([rgb(GREEN)])
            .with_radii([0.06])
            .with_labels(["start"]),
    )?;
    rec.log_static(
        "world/goal",
        &Points3D::new([f32x3(mission.goal)])
            .with_colors([rgb(RED)])
            .with_radii([0.06])
            .with_labels(["goal"]),
    )?;
    for o in ep.world.obstacles() {
        let Motion::Fixed { position } = o.motion else {
            continue;
        };
        let shape = shape_at(o, Vector3::from(position), rgb(GREY));
        let path = entity(&["world", "static"], &o.name);
        match o.spawn_at {
            None => rec.log_static(path, shape.as_ref())?,
            Some(t) => {
                set_time(rec, ep, 0.0);
                rec.log(path.clone(), &Clear::flat())?;
                set_time(rec, ep, t);
                rec.log(path, shape.as_ref())?;
            }
        }
    }
    Ok(())
}

fn log_plan(rec: &RecordingStream, ep: &Episode) -> Rec {
    let Some(plan) = &ep.plan else {
        return Ok(());
    };
    let strip = |p: &quadnav_core::Path| p.points.iter().map(v32).collect::<Vec<_>>();
    let name = plan.algorithm.name();
    for (path, points, color, radius, label) in [
        (
            "plan/raw",
            &plan.plan.path,
            rgb([40, 90, 220]),
            0.008,
            format!("{name}: raw"),
        ),
        (
            "plan/shortcut",
            &plan.shortcut,
            rgb(PURPLE),
            0.008,
            "shortcut".to_string(),
        ),
        (
            "plan/smoothed",
            &plan.smoothed.path,
            rgb(RED),
            0.012,
            "smoothed (delivered)".to_string(),
        ),
    ] {
        rec.log_static(
            path,
            &LineStrips3D::new([strip(points)])
                .with_colors([color])
                .with_radii([radius])
                .with_labels([label]),
        )?;
    }
    if !plan.plan.tree.is_empty() {
        rec.log_static(
            "plan/tree",
            &LineStrips3D::new(plan.plan.tree.iter().map(|[a, b]| [f32x3(*a), f32x3(*b)]))
                .with_colors([rgba([120, 120, 200], 110)])
                .with_radii([0.003]),
        )?;
    }
    Ok(())
}

fn log_drone_model(rec: &RecordingStream, scn: &Scenario) -> Rec {
    let v = &scn.vehicle;
    rec.log_static(
        "drone/body",
        &Ellipsoids3D::from_radii([v.collision_radius as f32])
            .with_colors([rgba(BLUE, 90)])
            .with_labels(["collision radius"]),
    )?;
    let a = (v.arm / std::f64::consts::SQRT_2) as f32;
    rec.log_static(
        "drone/arms",
        &LineStrips3D::new([[[a, a, 0.0], [-a, -a, 0.0]], [[a, -a, 0.0], [-a, a, 0.0]]])
            .with_colors([rgb(BLACK)])
            .with_radii([0.004]),
    )?;
    Ok(())
}

/// Unit vectors spanning the plane orthogonal to the unit vector `n`.
fn plane_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let u = n.cross(&helper).normalize();
    (u, n.cross(&u))
}

fn log_mpc_tick(rec: &RecordingStream, tick: &MpcTick) -> Rec {
    let pts: Vec<[f32; 3]> = tick
        .states
        .iter()
        .map(|x| [x[0] as f32, x[1] as f32, x[2] as f32])
        .collect();
    rec.log(
        "mpc/prediction",
        &[
            &Points3D::new(pts.clone())
                .with_colors([rgb(GREEN)])
                .with_radii([0.012]) as &dyn rerun::AsComponents,
            &LineStrips3D::new([pts])
                .with_colors([rgb(GREEN)])
                .with_radii([0.005]),
        ],
    )?;
    let states: Float64Array = tick.states.iter().flatten().copied().collect();
    rec.log(
        "mpc/prediction/states",
        &AnyValues::default()
            .with_component_from_data("states_x_y_z_vx_vy_vz", std::sync::Arc::new(states)),
    )?;

    // Half-spaces: a patch on the plane around the foot of the predicted position.
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut outlines = Vec::new();
    let mut labels = Vec::new();
    let mut origins = Vec::new();
    let mut normals = Vec::new();
    for (k, obstacle, nx, ny, nz, b, _) in &tick.half_spaces {
        let Some(x) = tick.states.get(*k) else {
            continue;
        };
        let n = Vector3::new(*nx, *ny, *nz);
        let p = Vector3::new(x[0], x[1], x[2]);
        let foot = p - (n.dot(&p) - b) * n;
        let (u, w) = plane_basis(&n);
        let h = 0.5 * PATCH_SIDE;
        let corners = [
            foot + h * (u + w),
            foot + h * (-u + w),
            foot + h * (-u - w),
            foot + h * (u - w),
        ];
        let base = positions.len() as u32;
        positions.extend(corners.iter().map(v32));
        triangles.push([base, base + 1, base + 2]);
        triangles.push([base, base + 2, base + 3]);
        let mut ring: Vec<[f32; 3]> = corners.iter().map(v32).collect();
        ring.push(v32(&corners[0]));
        outlines.push(ring);
        labels.push(format!("{obstacle} (k={k})"));
        origins.push(v32(&foot));
        normals.push(v32(&(NORMAL_LENGTH * n)));
    }
    let n_hs = tick.half_spaces.len();
    let column = |f: &dyn Fn(&HalfSpaceRow) -> f64| -> ArrayRef {
        std::sync::Arc::new(tick.half_spaces.iter().map(f).collect::<Float64Array>())
    };
    let stage: UInt32Array = tick.half_spaces.iter().map(|h| h.0 as u32).collect();
    let names: StringArray = tick
        .half_spaces
        .iter()
        .map(|h| Some(h.1.as_str()))
        .collect();
    rec.log(
        "mpc/half_spaces/data",
        &AnyValues::default()
            .with_component_from_data("stage", std::sync::Arc::new(stage))
            .with_component_from_data("obstacle", std::sync::Arc::new(names))
            .with_component_from_data("nx", column(&|h| h.2))
            .with_component_from_data("ny", column(&|h| h.3))
            .with_component_from_data("nz", column(&|h| h.4))
            .with_component_from_data("b", column(&|h| h.5))
            .with_component_from_data("slack", column(&|h| h.6)),
    )?;
    if n_hs == 0 {
        rec.log("mpc/half_spaces/patches", &Clear::flat())?;
        rec.log("mpc/half_spaces/outlines", &Clear::flat())?;
        rec.log("mpc/half_spaces/normals", &Clear::flat())?;
    } else {
        rec.log(
            "mpc/half_spaces/patches",
            &Mesh3D::new(positions)
                .with_triangle_indices(triangles)
                .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(213, 50, 30, 70)),
        )?;
        rec.log(
            "mpc/half_spaces/outlines",
            &LineStrips3D::new(outlines)
                .with_colors([rgb(RED)])
                .with_radii([0.003])
                .with_labels(labels),
        )?;
        rec.log(
            "mpc/half_spaces/normals",
            &Arrows3D::from_vectors(normals)
                .with_origins(origins)
                .with_colors([rgb(RED)]),
        )?;
    }
    for (name, at) in &tick.obstacles {
        let centres: Vec<[f32; 3]> = at
            .iter()
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect();
        let radii: Vec<f32> = at.iter().map(|c| 0.02 + c[3] as f32).collect();
        rec.log(
            entity(&["mpc", "predicted_obstacles"], name),
            &[
                &Points3D::new(centres.clone())
                    .with_radii(radii)
                    .with_colors([rgb(PURPLE)]) as &dyn rerun::AsComponents,
                &LineStrips3D::new([centres])
                    .with_colors([rgb(PURPLE)])
                    .with_radii([0.004])
                    .with_labels([format!("{name}: predicted")]),
            ],
        )?;
    }
    Ok(())
}

fn log_events(rec: &RecordingStream, ep: &Episode) -> Rec {
    for r in &ep.replans {
        set_time(rec, ep, r.t);
        let text = match (&r.applied_at, &r.error) {
            (Some(at), _) => format!(
                "replan ({}): new reference from t = {at:.2} s, planned in {:.1} ms",
                r.reason,
                r.wall_s * 1e3
            ),
            (None, Some(e)) => format!("replan ({}) failed: {e}", r.reason),
            (None, None) => format!("replan ({}) not applied", r.reason),
        };
        rec.log("events", &TextLog::new(text).with_level(TextLogLevel::WARN))?;
    }
    for c in &ep.collisions {
        set_time(rec, ep, c.t);
        rec.log(
            "events",
            &TextLog::new(format!("collision with {}", c.obstacle)).with_level(TextLogLevel::ERROR),
        )?;
        rec.log(
            "events/collision",
            &Points3D::new([f32x3(c.pos)])
                .with_colors([rgb(RED)])
                .with_radii([0.08])
                .with_labels([format!("collision: {}", c.obstacle)]),
        )?;
    }
    Ok(())
}
