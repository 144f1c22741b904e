//! Building the world a scenario describes: primitives, compounds and their parts, URDF
//! obstacles, random boxes; the world's bounds and the planning region.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use quadnav_core::error::positive;
use quadnav_core::limits::{coord3, in_range, MAX_OBSTACLES, MAX_SIZE, MAX_TIME_LIMIT};
use quadnav_core::urdf::load_urdf;
use quadnav_core::{Aabb, CoreError, Motion, Obstacle, Shape, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::people::{crowd_walls, people_specs, person_key};
use super::schema::*;

pub(crate) fn build_world(file: &ScenarioFile, base: &Path) -> Result<(World, Aabb), CoreError> {
    let w = &file.world;
    let mut obstacles = Vec::new();
    let generated = w.random_boxes.as_ref().map_or(0, |rb| rb.count);
    if generated > MAX_RANDOM_BOXES {
        return Err(CoreError::invalid(
            "world.random_boxes.count",
            format!("must be ≤ {MAX_RANDOM_BOXES}, got {generated}"),
        ));
    }
    if w.obstacles.len().saturating_add(generated) > MAX_OBSTACLES {
        return Err(CoreError::invalid(
            "world.obstacles",
            format!(
                "at most {MAX_OBSTACLES} obstacles in all, got {} listed + {generated} random",
                w.obstacles.len()
            ),
        ));
    }
    for (i, o) in w.obstacles.iter().enumerate() {
        let key = format!("world.obstacles[{i}]");
        obstacles.extend(obstacle_from_spec(o, &key, base)?);
        if obstacles.len() > MAX_OBSTACLES {
            return Err(CoreError::invalid(
                key,
                format!("brings the world past {MAX_OBSTACLES} obstacles (URDF parts included)"),
            ));
        }
    }
    if let Some(rb) = &w.random_boxes {
        obstacles.extend(random_boxes(rb, &file.mission)?);
    }
    let walls = crowd_walls(&obstacles);
    for (i, p) in people_specs(file, file.seed, &walls)?
        .into_iter()
        .enumerate()
    {
        let key = person_key(file, i);
        if p.name.contains('/') {
            return Err(CoreError::invalid(
                format!("{key}.name"),
                "`/` is reserved for the parts of compound and URDF obstacles",
            ));
        }
        in_range(&format!("{key}.radius"), p.radius, 0.05, 2.0, "m")?;
        in_range(&format!("{key}.height"), p.height, 0.1, 3.0, "m")?;
        coord3(&format!("{key}.start"), [p.start[0], p.start[1], 0.0])?;
        obstacles.push(Obstacle {
            name: p.name.clone(),
            shape: Shape::Cylinder {
                radius: p.radius,
                height: p.height,
            },
            rpy: [0.0; 3],
            motion: Motion::Driven {
                position: [p.start[0], p.start[1], 0.5 * p.height],
            },
            spawn_at: None,
        });
    }
    if obstacles.len() > MAX_OBSTACLES {
        return Err(CoreError::invalid(
            "world.people",
            format!("brings the world past {MAX_OBSTACLES} obstacles"),
        ));
    }
    let bounds: Aabb = w.bounds.into();
    let world = World::new(bounds, w.ground, w.gravity, obstacles)?;
    let planning: Aabb = w.planning_bounds.map(Aabb::from).unwrap_or(bounds);
    coord3("world.planning_bounds.min", planning.min)?;
    coord3("world.planning_bounds.max", planning.max)?;
    for k in 0..3 {
        if planning.min[k] >= planning.max[k] {
            return Err(CoreError::invalid(
                "world.planning_bounds",
                "min must be below max on every axis",
            ));
        }
        if planning.min[k] < bounds.min[k] || planning.max[k] > bounds.max[k] {
            return Err(CoreError::invalid(
                "world.planning_bounds",
                format!(
                    "must lie inside world.bounds (min {:?} max {:?}): leaving those ends a run as diverged, got min {:?} max {:?}",
                    bounds.min, bounds.max, planning.min, planning.max
                ),
            ));
        }
    }
    Ok((world, planning))
}

pub(crate) fn obstacle_from_spec(
    o: &ObstacleSpec,
    key: &str,
    base: &Path,
) -> Result<Vec<Obstacle>, CoreError> {
    let mut parts = obstacle_parts(o, key, base)?;
    if let Some(ts) = o.spawn_at {
        in_range(&format!("{key}.spawn_at"), ts, 0.0, MAX_TIME_LIMIT, "s")?;
        for p in &mut parts {
            p.spawn_at = Some(ts);
        }
    }
    Ok(parts)
}

pub(crate) fn obstacle_parts(
    o: &ObstacleSpec,
    key: &str,
    base: &Path,
) -> Result<Vec<Obstacle>, CoreError> {
    if o.name.contains('/') {
        return Err(CoreError::invalid(
            format!("{key}.name"),
            "`/` is reserved for the parts of compound and URDF obstacles (`desk/top`)",
        ));
    }
    for k in 0..3 {
        in_range(&format!("{key}.rpy[{k}]"), o.rpy[k], -1e3, 1e3, "rad")?;
    }
    match (&o.shape, &o.urdf) {
        (Some(_), Some(_)) => {
            return Err(CoreError::invalid(
                key,
                "give either `shape` or `urdf`, not both",
            ))
        }
        (None, None) => {
            return Err(CoreError::invalid(
                key,
                "needs `shape` (box, cylinder, sphere) or `urdf`",
            ))
        }
        _ => {}
    }
    let motion = match (&o.position, &o.motion) {
        (Some(_), Some(_)) => {
            return Err(CoreError::invalid(
                key,
                "give either `position` or `motion`, not both",
            ))
        }
        (None, None) => {
            return Err(CoreError::invalid(
                key,
                "needs `position` (fixed) or `motion` (moving)",
            ))
        }
        (Some(p), None) => Motion::Fixed {
            position: coord3(&format!("{key}.position"), *p)?,
        },
        (None, Some(m)) => m.clone(),
    };
    if let Some(urdf) = &o.urdf {
        let Motion::Fixed { position } = motion else {
            return Err(CoreError::invalid(
                format!("{key}.motion"),
                "URDF obstacles must be fixed (use `position`)",
            ));
        };
        let placement = Isometry3::from_parts(
            Translation3::from(Vector3::from(position)),
            UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
        );
        return load_urdf(&base.join(urdf), &o.name, placement);
    }
    if o.shape == Some(ShapeKind::Compound) {
        return compound(o, key, motion);
    }
    if o.parts.is_some() {
        return Err(CoreError::invalid(
            format!("{key}.parts"),
            "only `shape = \"compound\"` obstacles have parts",
        ));
    }
    let Some(kind) = o.shape else {
        return Err(CoreError::invalid(key, "needs `shape`"));
    };
    let shape = primitive(kind, o.size, o.radius, o.height, key)?;
    Ok(vec![Obstacle {
        spawn_at: None,
        name: o.name.clone(),
        shape,
        rpy: o.rpy,
        motion,
    }])
}

/// The primitive `kind` with its sizes; errors name `key.size` etc., and sizes that do not
/// apply to the shape.
pub(crate) fn primitive(
    kind: ShapeKind,
    size: Option<[f64; 3]>,
    radius: Option<f64>,
    height: Option<f64>,
    key: &str,
) -> Result<Shape, CoreError> {
    let need = |v: Option<f64>, what: &str| {
        v.ok_or_else(|| CoreError::invalid(format!("{key}.{what}"), "missing"))
    };
    let shape = match kind {
        ShapeKind::Box => Shape::Box {
            size: size.ok_or_else(|| CoreError::invalid(format!("{key}.size"), "missing"))?,
        },
        ShapeKind::Cylinder => Shape::Cylinder {
            radius: need(radius, "radius")?,
            height: need(height, "height")?,
        },
        ShapeKind::Sphere => Shape::Sphere {
            radius: need(radius, "radius")?,
        },
        ShapeKind::Compound => {
            return Err(CoreError::invalid(
                format!("{key}.shape"),
                "a part cannot itself be a compound",
            ))
        }
    };
    let given = [
        ("size", size.is_some()),
        ("radius", radius.is_some()),
        ("height", height.is_some()),
    ];
    let applies = |k: &str| match shape {
        Shape::Box { .. } => k == "size",
        Shape::Cylinder { .. } => k != "size",
        Shape::Sphere { .. } => k == "radius",
    };
    if let Some((k, _)) = given.iter().find(|(k, set)| *set && !applies(k)) {
        return Err(CoreError::invalid(
            format!("{key}.{k}"),
            "does not apply to this shape",
        ));
    }
    shape.validate(key)?;
    Ok(shape)
}

/// The parts of compound obstacle `o` as obstacles named `name/part`, each placed by the
/// compound's pose (its `position` or `motion`, and `rpy`) and moving with it.
pub(crate) fn compound(
    o: &ObstacleSpec,
    key: &str,
    motion: Motion,
) -> Result<Vec<Obstacle>, CoreError> {
    if o.name.is_empty() {
        return Err(CoreError::invalid(
            format!("{key}.name"),
            "must not be empty",
        ));
    }
    for (what, set) in [
        ("size", o.size.is_some()),
        ("radius", o.radius.is_some()),
        ("height", o.height.is_some()),
    ] {
        if set {
            return Err(CoreError::invalid(
                format!("{key}.{what}"),
                "a compound's sizes are given per part",
            ));
        }
    }
    let parts = match &o.parts {
        Some(p) if !p.is_empty() => p,
        _ => {
            return Err(CoreError::invalid(
                format!("{key}.parts"),
                "a compound needs at least one part",
            ))
        }
    };
    if parts.len() > MAX_PARTS {
        return Err(CoreError::invalid(
            format!("{key}.parts"),
            format!("at most {MAX_PARTS} parts, got {}", parts.len()),
        ));
    }
    let frame = UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]);
    let mut out = Vec::with_capacity(parts.len());
    for (j, p) in parts.iter().enumerate() {
        let pkey = format!("{key}.parts[{j}]");
        let label = p.name.clone().unwrap_or_else(|| j.to_string());
        if label.is_empty() || label.contains('/') {
            return Err(CoreError::invalid(
                format!("{pkey}.name"),
                "must be non-empty and without `/`",
            ));
        }
        coord3(&format!("{pkey}.offset"), p.offset)?;
        for k in 0..3 {
            in_range(&format!("{pkey}.rpy[{k}]"), p.rpy[k], -1e3, 1e3, "rad")?;
        }
        let shape = primitive(p.shape, p.size, p.radius, p.height, &pkey)?;
        let offset = frame * Vector3::from(p.offset);
        let rot = frame * UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]);
        let (r, pi, y) = rot.euler_angles();
        let moved = motion.translated(&offset);
        // The part's own place, named by the keys the file has: its offset from the compound.
        if moved.validate(&pkey).is_err() {
            return Err(CoreError::invalid(
                format!("{pkey}.offset"),
                format!(
                    "{:?} from the compound's place puts the part outside |x| ≤ {} m",
                    p.offset,
                    quadnav_core::limits::number(quadnav_core::limits::MAX_COORD)
                ),
            ));
        }
        out.push(Obstacle {
            spawn_at: None,
            name: format!("{}/{label}", o.name),
            shape,
            rpy: [r, pi, y],
            motion: moved,
        });
    }
    Ok(out)
}

/// Largest `world.random_boxes.count` accepted.
pub(crate) const MAX_RANDOM_BOXES: usize = 10_000;

pub(crate) fn random_boxes(
    rb: &RandomBoxes,
    mission: &MissionSpec,
) -> Result<Vec<Obstacle>, CoreError> {
    let key = "world.random_boxes";
    if rb.count > MAX_RANDOM_BOXES {
        return Err(CoreError::invalid(
            format!("{key}.count"),
            format!("must be ≤ {MAX_RANDOM_BOXES}, got {}", rb.count),
        ));
    }
    for k in 0..3 {
        positive(&format!("{key}.size_min[{k}]"), rb.size_min[k])?;
        in_range(
            &format!("{key}.size_max[{k}]"),
            rb.size_max[k],
            0.0,
            MAX_SIZE,
            "m",
        )?;
        positive(&format!("{key}.size_max[{k}]"), rb.size_max[k])?;
        if rb.size_min[k] > rb.size_max[k] {
            return Err(CoreError::invalid(
                format!("{key}.size_max[{k}]"),
                "must be >= size_min",
            ));
        }
    }
    in_range(
        &format!("{key}.keep_clear"),
        rb.keep_clear,
        0.0,
        MAX_SIZE,
        "m",
    )?;
    in_range(
        &format!("{key}.cylinder_fraction"),
        rb.cylinder_fraction,
        0.0,
        1.0,
        "",
    )?;
    coord3(&format!("{key}.region.min"), rb.region.min)?;
    coord3(&format!("{key}.region.max"), rb.region.max)?;
    for k in 0..2 {
        if rb.region.min[k] >= rb.region.max[k] {
            return Err(CoreError::invalid(
                format!("{key}.region"),
                "min must be below max in x and y",
            ));
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(rb.seed);
    let clear = [Vector3::from(mission.start), Vector3::from(mission.goal)];
    let mut out = Vec::with_capacity(rb.count);
    let mut attempts = 0usize;
    while out.len() < rb.count {
        attempts += 1;
        if attempts > 1000 * rb.count.max(1) {
            return Err(CoreError::invalid(
                format!("{key}.count"),
                format!(
                    "could only place {} of {} boxes away from start and goal",
                    out.len(),
                    rb.count
                ),
            ));
        }
        let size = [0, 1, 2].map(|k| rng.gen_range(rb.size_min[k]..=rb.size_max[k]));
        let x = rng.gen_range(rb.region.min[0]..rb.region.max[0]);
        let y = rng.gen_range(rb.region.min[1]..rb.region.max[1]);
        // Drawn only when pillars are asked for, so box-only rooms keep their old layout.
        let pillar = rb.cylinder_fraction > 0.0 && rng.gen::<f64>() < rb.cylinder_fraction;
        let half = if pillar {
            let r = 0.5 * size[0].min(size[1]);
            [r, r]
        } else {
            [size[0] / 2.0, size[1] / 2.0]
        };
        let aabb = Aabb::new(
            [x - half[0], y - half[1], 0.0],
            [x + half[0], y + half[1], size[2]],
        );
        if clear
            .iter()
            .any(|p| aabb.distance_to_point(p) < rb.keep_clear)
        {
            continue;
        }
        let k = out.len() + 1;
        let (name, shape) = if pillar {
            (
                format!("pillar_{k}"),
                Shape::Cylinder {
                    radius: half[0],
                    height: size[2],
                },
            )
        } else {
            (format!("box_{k}"), Shape::Box { size })
        };
        out.push(Obstacle::fixed(name, shape, [x, y, size[2] / 2.0]));
    }
    Ok(out)
}
