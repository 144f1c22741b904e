//! The world: ground, static obstacles (walls, boxes, cylinders, spheres, URDF primitives) and
//! moving obstacles with deterministic motion laws, and the queries everything else asks of it:
//! exact contact and signed clearance of the drone's collision cylinder (parry3d), point
//! projections for the MPC's separating planes, and AABBs for the planners.
//!
//! One piece (about 750 lines of code with its tests): every query (contact, clearance,
//! projection, the broad phase, driven and appearing obstacles) reads the same prepared shapes and
//! box index, which the world builds once; the obstacles' own types are in `obstacle`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::query;
use parry3d_f64::shape::{Cuboid, Cylinder};

use crate::aabb::Aabb;
use crate::bvh::BoxIndex;
use crate::error::CoreError;
use crate::limits::{coord3, in_range, GRAVITY_RANGE, MAX_OBSTACLES};
use crate::state::State;
use crate::vehicle::Vehicle;

mod obstacle;

use obstacle::y_up_to_z_up;
pub(crate) use obstacle::ParryObstacle;
pub use obstacle::{group_of, Motion, Obstacle, Projection, Shape};

/// Which thing a query found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObstacleId {
    /// The ground plane z = 0.
    Ground,
    /// `World::obstacles()[i]`.
    Index(usize),
}

/// Result of a clearance query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Signed distance between the drone's collision shape and the nearest obstacle, m
    /// (negative: penetration depth).
    pub distance: f64,
    /// The nearest obstacle.
    pub obstacle: ObstacleId,
}

/// Most loop-motion vertices in one world (each costs memory and a search step).
const MAX_LOOP_VERTICES_PER_WORLD: usize = 100_000;

/// Half-size of the first cube searched for the nearest obstacle, m.
const CLEARANCE_START: f64 = 1.0;

#[derive(Debug, Clone)]
struct Prepared {
    parry: ParryObstacle,
    /// Rotation applied to the parry shape (includes the y→z fix for cylinders).
    rotation: UnitQuaternion<f64>,
    /// Half extents of the world-axis-aligned box around the rotated shape, m.
    half_extents: Vector3<f64>,
    /// Fixed obstacles: their world AABB.
    fixed_aabb: Option<Aabb>,
    /// Loop motions: cumulative arc length at each vertex (first 0, last the closing length), so
    /// a position is a binary search, not a walk round the loop.
    loop_arc: Option<Vec<f64>>,
}

/// The world of a scenario. Build it with [`World::new`]; it is immutable afterwards.
#[derive(Debug, Clone)]
pub struct World {
    bounds: Aabb,
    ground: bool,
    gravity: f64,
    obstacles: Vec<Obstacle>,
    prepared: Vec<Prepared>,
    /// BVH over the fixed obstacles' AABBs; entry k is obstacle `fixed[k]`.
    fixed_index: BoxIndex,
    fixed: Vec<usize>,
    /// Indices of the moving obstacles (checked one by one: they are few and move).
    moving: Vec<usize>,
}

impl World {
    /// Builds and validates a world. `bounds` is the region the drone may fly (and the planners
    /// sample), `ground` adds the plane z = 0, `gravity` is g in m/s².
    pub fn new(
        bounds: Aabb,
        ground: bool,
        gravity: f64,
        obstacles: Vec<Obstacle>,
    ) -> Result<Self, CoreError> {
        coord3("world.bounds.min", bounds.min)?;
        coord3("world.bounds.max", bounds.max)?;
        for i in 0..3 {
            if bounds.min[i] >= bounds.max[i] {
                return Err(CoreError::invalid(
                    "world.bounds",
                    format!(
                        "min must be below max on every axis, got min {:?} max {:?}",
                        bounds.min, bounds.max
                    ),
                ));
            }
        }
        in_range(
            "world.gravity",
            gravity,
            GRAVITY_RANGE.0,
            GRAVITY_RANGE.1,
            "m/s²",
        )?;
        if obstacles.len() > MAX_OBSTACLES {
            return Err(CoreError::invalid(
                "world.obstacles",
                format!(
                    "at most {MAX_OBSTACLES} obstacles (after expanding URDF files and random_boxes), got {}",
                    obstacles.len()
                ),
            ));
        }
        let mut prepared = Vec::with_capacity(obstacles.len());
        let mut loop_vertices = 0usize;
        let mut names: std::collections::HashMap<&str, usize> =
            std::collections::HashMap::with_capacity(obstacles.len());
        for (i, o) in obstacles.iter().enumerate() {
            let key = format!("world.obstacles[{i}] (`{}`)", o.name);
            if o.name.is_empty() {
                return Err(CoreError::invalid(
                    format!("world.obstacles[{i}].name"),
                    "must not be empty",
                ));
            }
            if o.name == "ground" {
                return Err(CoreError::invalid(
                    format!("{key}.name"),
                    "`ground` is reserved for the ground plane",
                ));
            }
            if let Some(j) = names.insert(o.name.as_str(), i) {
                return Err(CoreError::invalid(
                    format!("{key}.name"),
                    format!("duplicate name, already used by world.obstacles[{j}]"),
                ));
            }
            o.shape.validate(&format!("{key}.shape"))?;
            in_range(&format!("{key}.rpy[0]"), o.rpy[0], -1e3, 1e3, "rad")?;
            in_range(&format!("{key}.rpy[1]"), o.rpy[1], -1e3, 1e3, "rad")?;
            in_range(&format!("{key}.rpy[2]"), o.rpy[2], -1e3, 1e3, "rad")?;
            o.motion.validate(&format!("{key}.motion"))?;
            let mut rotation = o.rotation();
            if matches!(o.shape, Shape::Cylinder { .. }) {
                rotation *= y_up_to_z_up();
            }
            let r = o.rotation().to_rotation_matrix();
            let he = o.shape.local_half_extents();
            let half_extents = r.matrix().abs() * he;
            if let Some(ts) = o.spawn_at {
                in_range(&format!("{key}.spawn_at"), ts, 0.0, 1e7, "s")?;
            }
            let fixed_aabb = match &o.motion {
                Motion::Fixed { position } if o.spawn_at.is_none() => {
                    let c = Vector3::from(*position);
                    Some(Aabb::new(
                        (c - half_extents).into(),
                        (c + half_extents).into(),
                    ))
                }
                _ => None,
            };
            let parry = o.shape.to_parry();
            // parry answers `Unsupported` by shape type alone, never by pose: a pair that works
            // here works in every later query, so the safety checks below cannot meet it silently.
            let probe = Cylinder::new(0.5, 0.5);
            let iso = Isometry3::identity();
            if query::intersection_test(&iso, &probe, &iso, parry.shape()).is_err()
                || query::distance(&iso, &probe, &iso, parry.shape()).is_err()
            {
                return Err(CoreError::invalid(
                    format!("{key}.shape"),
                    "the collision library cannot test this shape against the drone",
                ));
            }
            let loop_arc = match &o.motion {
                Motion::Loop { points, .. } => {
                    loop_vertices += points.len();
                    if loop_vertices > MAX_LOOP_VERTICES_PER_WORLD {
                        return Err(CoreError::invalid(
                            format!("{key}.motion.points"),
                            format!(
                                "the world's loop motions have more than {MAX_LOOP_VERTICES_PER_WORLD} vertices in all"
                            ),
                        ));
                    }
                    let n = points.len();
                    let mut arc = Vec::with_capacity(n + 1);
                    arc.push(0.0);
                    for i in 0..n {
                        let a = Vector3::from(points[i]);
                        let b = Vector3::from(points[(i + 1) % n]);
                        let last = arc.last().copied().unwrap_or(0.0);
                        arc.push(last + (b - a).norm());
                    }
                    Some(arc)
                }
                _ => None,
            };
            prepared.push(Prepared {
                parry,
                rotation,
                half_extents,
                fixed_aabb,
                loop_arc,
            });
        }
        let fixed: Vec<usize> = (0..prepared.len())
            .filter(|&i| prepared[i].fixed_aabb.is_some())
            .collect();
        let fixed_index = BoxIndex::new(
            fixed
                .iter()
                .filter_map(|&i| prepared[i].fixed_aabb)
                .collect(),
        );
        let moving = (0..obstacles.len())
            .filter(|&i| !obstacles[i].is_static())
            .collect();
        Ok(Self {
            bounds,
            ground,
            gravity,
            obstacles,
            prepared,
            fixed_index,
            fixed,
            moving,
        })
    }

    /// The union of the fixed obstacles' boxes (`None` without fixed obstacles).
    pub fn fixed_extent(&self) -> Option<Aabb> {
        self.fixed_index.extent()
    }

    /// Calls `f(i)` for every fixed obstacle whose box meets the closed `region` (through the
    /// BVH) until it returns true; returns whether it did.
    pub fn any_fixed_near(&self, region: &Aabb, mut f: impl FnMut(usize) -> bool) -> bool {
        self.fixed_index.any_in(region, |k| f(self.fixed[k]))
    }

    /// Exact distance between the segment a→b (m) and obstacle `i` at time `t`, m (0 when they
    /// touch or overlap): the planners' test against real shapes, inflated by a sphere.
    pub fn segment_distance(
        &self,
        i: usize,
        t: f64,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
    ) -> Result<f64, CoreError> {
        if a == b {
            return Ok(self.point_distance(i, t, a).max(0.0));
        }
        let seg = parry3d_f64::shape::Segment::new(Point3::from(*a), Point3::from(*b));
        query::distance(
            &Isometry3::identity(),
            &seg,
            &self.iso(i, t),
            self.prepared[i].parry.shape(),
        )
        .map_err(|_| self.unsupported(i))
    }

    /// Exact distance between the closed box `region` and obstacle `i` at time `t`, m (0 when
    /// they touch or overlap).
    pub fn region_distance(&self, i: usize, t: f64, region: &Aabb) -> Result<f64, CoreError> {
        let cuboid = Cuboid::new(region.size() * 0.5);
        let iso = Isometry3::from_parts(
            Translation3::from(region.center()),
            UnitQuaternion::identity(),
        );
        // GJK on the support maps, not parry 0.17's cuboid–cuboid special case: that one answered
        // 0.27 m for two axis-aligned boxes 0.1 m apart whose faces share a plane.
        let shape = self.prepared[i].parry.shape();
        let obstacle = shape.as_support_map().ok_or_else(|| self.unsupported(i))?;
        let pos12 = iso.inv_mul(&self.iso(i, t));
        Ok(query::details::distance_support_map_support_map(
            &pos12, &cuboid, obstacle,
        ))
    }

    /// Calls `f(i)` for every obstacle whose box at time `t` meets the closed `region`: the fixed
    /// ones through the BVH, the moving ones one by one. Stops when `f` returns true; returns
    /// whether it did.
    pub fn any_obstacle_near(
        &self,
        t: f64,
        region: &Aabb,
        mut f: impl FnMut(usize) -> bool,
    ) -> bool {
        self.fixed_index.any_in(region, |k| f(self.fixed[k]))
            || self.moving.iter().any(|&i| {
                self.obstacles[i].present(t) && self.obstacle_aabb(i, t).intersects(region) && f(i)
            })
    }

    /// True when obstacle `i` is in the world at time `t` (see [`Obstacle::spawn_at`]).
    pub fn present(&self, i: usize, t: f64) -> bool {
        self.obstacles[i].present(t)
    }

    /// Moves a [`Motion::Driven`] obstacle's centre to `position` (m). Errors for any other
    /// motion (a law of time is not overridden) or a non-finite position.
    pub fn set_driven_position(&mut self, i: usize, position: [f64; 3]) -> Result<(), CoreError> {
        let name = self.obstacles.get(i).map_or("?", |o| o.name.as_str());
        let key = format!("world.obstacles (`{name}`)");
        coord3(&format!("{key}.position"), position)?;
        match self.obstacles.get_mut(i).map(|o| &mut o.motion) {
            Some(Motion::Driven { position: p }) => {
                *p = position;
                Ok(())
            }
            _ => Err(CoreError::invalid(
                key,
                "only a driven obstacle (a person of `[[world.people]]`) can be moved",
            )),
        }
    }

    /// The same world with only its static obstacles (fixed and present from the start): what a
    /// controller or planner may know beforehand. Every moving or appearing obstacle reaches
    /// them only through observations.
    pub fn static_view(&self) -> Result<World, CoreError> {
        World::new(
            self.bounds,
            self.ground,
            self.gravity,
            self.obstacles
                .iter()
                .filter(|o| o.is_static())
                .cloned()
                .collect(),
        )
    }

    /// Flight bounds, m.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Gravity g, m/s².
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// True when the ground plane z = 0 is present.
    pub fn has_ground(&self) -> bool {
        self.ground
    }

    /// Every obstacle, static and moving.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Name of an obstacle (`ground` for the ground).
    pub fn name(&self, id: ObstacleId) -> &str {
        match id {
            ObstacleId::Ground => "ground",
            ObstacleId::Index(i) => &self.obstacles[i].name,
        }
    }

    /// Centre of obstacle `i` at time `t`, m (the motion law, with loops looked up in their
    /// precomputed arc lengths).
    pub fn obstacle_position(&self, i: usize, t: f64) -> Vector3<f64> {
        match (&self.obstacles[i].motion, &self.prepared[i].loop_arc) {
            (Motion::Loop { points, speed, s0 }, Some(arc)) => {
                let total = arc.last().copied().unwrap_or(0.0);
                let n = points.len();
                if n == 0 || total <= 0.0 {
                    return points
                        .first()
                        .map_or(Vector3::zeros(), |p| Vector3::from(*p));
                }
                let s = (s0 + speed * t).rem_euclid(total);
                // The segment k with arc[k] ≤ s < arc[k + 1].
                let k = arc
                    .partition_point(|&a| a <= s)
                    .saturating_sub(1)
                    .min(n - 1);
                let a = Vector3::from(points[k]);
                let b = Vector3::from(points[(k + 1) % n]);
                let l = arc[k + 1] - arc[k];
                if l > 0.0 {
                    a + (b - a) * ((s - arc[k]) / l)
                } else {
                    a
                }
            }
            (m, _) => m.position(t),
        }
    }

    /// World AABB of obstacle `i` at time `t`.
    pub fn obstacle_aabb(&self, i: usize, t: f64) -> Aabb {
        if let Some(b) = self.prepared[i].fixed_aabb {
            return b;
        }
        let c = self.obstacle_position(i, t);
        let he = self.prepared[i].half_extents;
        Aabb::new((c - he).into(), (c + he).into())
    }

    /// AABB of every point obstacle `i` can occupy at any time.
    pub fn obstacle_swept_aabb(&self, i: usize) -> Aabb {
        let he = self.prepared[i].half_extents;
        let b = self.obstacles[i].motion.swept_box();
        Aabb::new(
            [0, 1, 2].map(|k| b.min[k] - he[k]),
            [0, 1, 2].map(|k| b.max[k] + he[k]),
        )
    }

    /// AABBs of the fixed obstacles, inflated by `inflate` (m), with their obstacle indices: the
    /// planners' obstacle model.
    pub fn static_aabbs(&self, inflate: f64) -> Vec<(usize, Aabb)> {
        self.prepared
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.fixed_aabb.map(|b| (i, b.inflated(inflate))))
            .collect()
    }

    /// Indices of the obstacles a controller has to observe, in index order: every one that
    /// moves (scripted or walking) or appears (`spawn_at`); entry j of [`World::tracked`] is
    /// obstacle `tracked_indices()[j]`.
    pub fn tracked_indices(&self) -> &[usize] {
        &self.moving
    }

    fn iso(&self, i: usize, t: f64) -> Isometry3<f64> {
        let c = self.obstacle_position(i, t);
        Isometry3::from_parts(Translation3::from(c), self.prepared[i].rotation)
    }

    /// Projects `p` (m) on the surface of obstacle `i` at time `t`.
    pub fn project_point(&self, i: usize, t: f64, p: &Vector3<f64>) -> Projection {
        let iso = self.iso(i, t);
        let proj = self.prepared[i]
            .parry
            .shape()
            .project_point(&iso, &Point3::from(*p), false);
        Projection {
            point: proj.point.coords,
            inside: proj.is_inside,
        }
    }

    /// Signed distance from point `p` to obstacle `i` at time `t`, m (negative inside).
    pub fn point_distance(&self, i: usize, t: f64, p: &Vector3<f64>) -> f64 {
        let pr = self.project_point(i, t, p);
        let d = (pr.point - p).norm();
        if pr.inside {
            -d
        } else {
            d
        }
    }

    /// First obstacle the drone's collision cylinder touches at time `t`, if any (exact shapes,
    /// with an AABB broad phase so that far obstacles cost one box test). The ground is checked
    /// first. Errors only when the collision library cannot answer (never for the shapes
    /// [`World::new`] accepts): a safety check must not read "unknown" as "free".
    pub fn contact(
        &self,
        t: f64,
        state: &State,
        vehicle: &Vehicle,
    ) -> Result<Option<ObstacleId>, CoreError> {
        let drone = DroneShape::new(state, vehicle);
        if self.ground && drone.ground_clearance() <= 0.0 {
            return Ok(Some(ObstacleId::Ground));
        }
        self.contact_shape(t, &drone, &state.pos_world)
    }

    /// Like [`World::contact`] but ignoring the ground (e.g. inside a take-off zone).
    pub fn contact_obstacles(
        &self,
        t: f64,
        state: &State,
        vehicle: &Vehicle,
    ) -> Result<Option<ObstacleId>, CoreError> {
        self.contact_shape(t, &DroneShape::new(state, vehicle), &state.pos_world)
    }

    fn unsupported(&self, i: usize) -> CoreError {
        CoreError::invalid(
            format!("world.obstacles (`{}`)", self.obstacles[i].name),
            "the collision library cannot test this shape against the drone",
        )
    }

    fn contact_shape(
        &self,
        t: f64,
        drone: &DroneShape,
        pos: &Vector3<f64>,
    ) -> Result<Option<ObstacleId>, CoreError> {
        let r = drone.bounding_radius;
        let region = Aabb::new(
            [pos.x - r, pos.y - r, pos.z - r],
            [pos.x + r, pos.y + r, pos.z + r],
        );
        // The first obstacle (lowest index) in contact, so that reports do not depend on the
        // traversal order.
        let mut hit: Option<usize> = None;
        let mut error = None;
        self.any_obstacle_near(t, &region, |i| {
            if hit.is_some_and(|h| h < i) || self.obstacle_aabb(i, t).distance_to_point(pos) > r {
                return false;
            }
            let iso = self.iso(i, t);
            let shape = self.prepared[i].parry.shape();
            match query::intersection_test(&drone.iso, &drone.cylinder, &iso, shape) {
                Ok(true) => hit = Some(i),
                Ok(false) => {}
                Err(_) => {
                    error = Some(self.unsupported(i));
                    return true;
                }
            }
            false
        });
        match error {
            Some(e) => Err(e),
            None => Ok(hit.map(ObstacleId::Index)),
        }
    }

    /// Distance between the drone's collision cylinder and obstacle `i` at time `t`, m (0 in
    /// contact; `INFINITY` before it appears). Errors as [`World::contact`].
    pub fn obstacle_clearance(
        &self,
        i: usize,
        t: f64,
        state: &State,
        vehicle: &Vehicle,
    ) -> Result<f64, CoreError> {
        if !self.present(i, t) {
            return Ok(f64::INFINITY);
        }
        let drone = DroneShape::new(state, vehicle);
        query::distance(
            &drone.iso,
            &drone.cylinder,
            &self.iso(i, t),
            self.prepared[i].parry.shape(),
        )
        .map_err(|_| self.unsupported(i))
    }

    /// Signed clearance between the drone's collision cylinder and the nearest obstacle (ground
    /// included) at time `t`. `None` when the world is empty. Errors as [`World::contact`].
    pub fn clearance(
        &self,
        t: f64,
        state: &State,
        vehicle: &Vehicle,
    ) -> Result<Option<Clearance>, CoreError> {
        let drone = DroneShape::new(state, vehicle);
        let mut best: Option<Clearance> = None;
        if self.ground {
            best = Some(Clearance {
                distance: drone.ground_clearance(),
                obstacle: ObstacleId::Ground,
            });
        }
        // Candidates from a cube around the drone that grows until the best exact distance is
        // inside it: an obstacle whose box misses a cube of half-size h is farther than
        // h − bounding_radius from the drone, so nothing outside can beat a best below that.
        let p = state.pos_world;
        // Everything there is to find: the bounds, the fixed obstacles and the moving ones now.
        let reach = self
            .moving
            .iter()
            .filter(|&&i| self.present(i, t))
            .map(|&i| self.obstacle_aabb(i, t))
            .fold(
                self.bounds
                    .union(&self.fixed_index.extent().unwrap_or(self.bounds)),
                |r, b| r.union(&b),
            );
        let far = reach.distance_to_point(&p) + reach.size().norm() + drone.bounding_radius;
        let mut h = CLEARANCE_START.max(drone.bounding_radius * 2.0);
        let mut candidates: Vec<(f64, usize)> = Vec::new();
        loop {
            candidates.clear();
            let cube = Aabb::new([p.x - h, p.y - h, p.z - h], [p.x + h, p.y + h, p.z + h]);
            self.any_obstacle_near(t, &cube, |i| {
                let bound = self.obstacle_aabb(i, t).distance_to_point(&p) - drone.bounding_radius;
                candidates.push((bound, i));
                false
            });
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for &(bound, i) in &candidates {
                // `bound` is a lower bound of the distance only outside contact: an obstacle
                // the drone may touch (bound ≤ 0) can be penetrated deeper than the best so far.
                if let Some(b) = best {
                    if bound > b.distance.max(0.0) {
                        break;
                    }
                }
                let iso = self.iso(i, t);
                let shape = self.prepared[i].parry.shape();
                let d = query::distance(&drone.iso, &drone.cylinder, &iso, shape)
                    .map_err(|_| self.unsupported(i))?;
                let d = if d > 0.0 {
                    d
                } else {
                    // In contact: the penetration depth (parry's contact distance is ≤ 0 then).
                    query::contact(&drone.iso, &drone.cylinder, &iso, shape, 0.0)
                        .map_err(|_| self.unsupported(i))?
                        .map_or(0.0, |c| c.dist.min(0.0))
                };
                if best.is_none_or(|b| d < b.distance) {
                    best = Some(Clearance {
                        distance: d,
                        obstacle: ObstacleId::Index(i),
                    });
                }
            }
            let settled = best.is_some_and(|b| b.distance <= h - drone.bounding_radius);
            if settled || h >= far {
                break;
            }
            h *= 2.0;
        }
        Ok(best)
    }
}

/// The drone's collision cylinder (SPEC §3) placed at a state.
struct DroneShape {
    cylinder: Cylinder,
    iso: Isometry3<f64>,
    axis: Vector3<f64>,
    z: f64,
    radius: f64,
    half_height: f64,
    bounding_radius: f64,
}

impl DroneShape {
    fn new(state: &State, vehicle: &Vehicle) -> Self {
        let half_height = 0.5 * vehicle.collision_height;
        let radius = vehicle.collision_radius;
        Self {
            cylinder: Cylinder::new(half_height, radius),
            iso: Isometry3::from_parts(
                Translation3::from(state.pos_world),
                state.world_from_body * y_up_to_z_up(),
            ),
            axis: state.world_from_body * Vector3::z(),
            z: state.pos_world.z,
            radius,
            half_height,
            bounding_radius: (radius * radius + half_height * half_height).sqrt(),
        }
    }

    /// Height of the cylinder's lowest point above z = 0, m.
    fn ground_clearance(&self) -> f64 {
        let nz = self.axis.z.abs().min(1.0);
        self.z - (self.radius * (1.0 - nz * nz).sqrt() + self.half_height * nz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> World {
        World::new(
            Aabb::new([0.0, -2.0, 0.0], [10.0, 2.0, 3.0]),
            true,
            9.8,
            vec![
                Obstacle::fixed(
                    "box",
                    Shape::Box {
                        size: [1.0, 1.0, 1.0],
                    },
                    [3.0, 0.0, 0.5],
                ),
                Obstacle {
                    spawn_at: None,
                    name: "walker".into(),
                    shape: Shape::Cylinder {
                        radius: 0.25,
                        height: 1.8,
                    },
                    rpy: [0.0; 3],
                    motion: Motion::PingPong {
                        from: [6.0, -1.0, 0.9],
                        to: [6.0, 1.0, 0.9],
                        speed: 0.5,
                        s0: 0.0,
                    },
                },
            ],
        )
        .unwrap()
    }

    #[test]
    fn ping_pong_follows_spec_law() {
        let m = Motion::PingPong {
            from: [0.0, 0.0, 0.0],
            to: [2.0, 0.0, 0.0],
            speed: 1.0,
            s0: 0.5,
        };
        assert!((m.position(0.0).x - 0.5).abs() < 1e-12);
        assert!((m.position(1.5).x - 2.0).abs() < 1e-12);
        assert!((m.position(2.5).x - 1.0).abs() < 1e-12);
        assert!((m.position(3.5).x - 0.0).abs() < 1e-12);
        assert!((m.position(4.5).x - 1.0).abs() < 1e-12);
    }

    #[test]
    fn loop_wraps_around() {
        let m = Motion::Loop {
            points: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            speed: 1.0,
            s0: 0.0,
        };
        assert!((m.position(2.5) - Vector3::new(0.5, 1.0, 0.0)).norm() < 1e-12);
        assert!((m.position(4.25) - Vector3::new(0.25, 0.0, 0.0)).norm() < 1e-12);
        // The world's precomputed lookup agrees with the motion law everywhere.
        let w = World::new(
            Aabb::new([-5.0; 3], [5.0; 3]),
            false,
            9.8,
            vec![Obstacle {
                spawn_at: None,
                name: "walker".into(),
                shape: Shape::Sphere { radius: 0.1 },
                rpy: [0.0; 3],
                motion: m.clone(),
            }],
        )
        .expect("valid");
        for k in 0..400 {
            let t = k as f64 * 0.037 - 3.0;
            assert!(
                (w.obstacle_position(0, t) - m.position(t)).norm() < 1e-12,
                "t = {t}"
            );
        }
    }

    #[test]
    fn contact_and_clearance_use_exact_shapes() {
        let w = world();
        let v = Vehicle::cf2x();
        // 5 cm beside the box face: the cylinder (r = 6 cm) touches.
        let s = State::at_rest(Vector3::new(2.45, 0.0, 0.5));
        assert_eq!(
            w.contact(0.0, &s, &v).expect("supported"),
            Some(ObstacleId::Index(0))
        );
        // 10 cm beside: 4 cm clearance.
        let s = State::at_rest(Vector3::new(2.4, 0.0, 0.5));
        assert_eq!(w.contact(0.0, &s, &v).expect("supported"), None);
        let c = w
            .clearance(0.0, &s, &v)
            .expect("supported")
            .expect("obstacles");
        assert_eq!(c.obstacle, ObstacleId::Index(0));
        assert!((c.distance - 0.04).abs() < 1e-6, "{}", c.distance);
        // Above the box top: the cylinder's half height matters.
        let s = State::at_rest(Vector3::new(3.0, 0.0, 1.02));
        let c = w
            .clearance(0.0, &s, &v)
            .expect("supported")
            .expect("obstacles");
        assert!((c.distance - 0.0075).abs() < 1e-6, "{}", c.distance);
        // Near the ground.
        let s = State::at_rest(Vector3::new(8.0, 0.0, 0.01));
        assert_eq!(
            w.contact(0.0, &s, &v).expect("supported"),
            Some(ObstacleId::Ground)
        );
        assert_eq!(w.name(ObstacleId::Ground), "ground");
    }

    #[test]
    fn tilted_drone_reaches_lower() {
        let w = world();
        let v = Vehicle::cf2x();
        let mut s = State::at_rest(Vector3::new(8.0, 0.0, 0.03));
        assert_eq!(w.contact(0.0, &s, &v).expect("supported"), None);
        s.world_from_body = UnitQuaternion::from_euler_angles(0.6, 0.0, 0.0);
        assert_eq!(
            w.contact(0.0, &s, &v).expect("supported"),
            Some(ObstacleId::Ground)
        );
    }

    #[test]
    fn moving_obstacle_is_found_where_its_law_puts_it() {
        let w = world();
        let v = Vehicle::cf2x();
        let s = State::at_rest(Vector3::new(6.0, 0.0, 1.0));
        // At t = 2 s the walker is at y = 0.
        assert_eq!(
            w.contact(2.0, &s, &v).expect("supported"),
            Some(ObstacleId::Index(1))
        );
        assert_eq!(w.contact(0.0, &s, &v).expect("supported"), None);
        let d = w.point_distance(1, 0.0, &Vector3::new(6.0, 0.0, 1.0));
        assert!((d - 0.75).abs() < 1e-9, "{d}");
        let sw = w.obstacle_swept_aabb(1);
        assert!((sw.min[1] + 1.25).abs() < 1e-12 && (sw.max[1] - 1.25).abs() < 1e-12);
    }

    #[test]
    fn region_and_segment_distances_are_exact() {
        let w = World::new(
            Aabb::new([0.0; 3], [5.0; 3]),
            false,
            9.8,
            vec![Obstacle::fixed(
                "table",
                Shape::Box {
                    size: [1.2, 0.8, 0.75],
                },
                [3.0, -0.5, 0.375],
            )],
        )
        .expect("valid");
        // A cell 0.1 m short of the table in x whose face shares the plane y = −0.1 with it
        // (parry's cuboid–cuboid distance said 0.27 m here).
        let cell = Aabb::new([2.2, -0.1, 0.4], [2.3, 0.0, 0.5]);
        let d = w.region_distance(0, 0.0, &cell).expect("supported");
        assert!((d - 0.1).abs() < 1e-9, "{d}");
        let a = Vector3::new(0.45, -0.05, 0.45);
        let b = Vector3::new(2.25, -0.05, 0.45);
        let d = w.segment_distance(0, 0.0, &a, &b).expect("supported");
        assert!(
            (d - (0.15f64.powi(2) + 0.05f64.powi(2)).sqrt()).abs() < 1e-9,
            "{d}"
        );
    }

    #[test]
    fn bad_worlds_are_rejected() {
        let b = Aabb::new([0.0; 3], [1.0; 3]);
        let e = World::new(
            b,
            true,
            9.8,
            vec![Obstacle::fixed(
                "a",
                Shape::Sphere { radius: -1.0 },
                [0.0; 3],
            )],
        )
        .unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
        let e = World::new(
            b,
            true,
            9.8,
            vec![Obstacle::fixed(
                "a",
                Shape::Sphere { radius: 1.0 },
                [f64::NAN, 0.0, 0.0],
            )],
        )
        .unwrap_err();
        assert!(e.to_string().contains("position"), "{e}");
        let o = Obstacle::fixed("a", Shape::Sphere { radius: 1.0 }, [0.0; 3]);
        let e = World::new(b, true, 9.8, vec![o.clone(), o]).unwrap_err();
        assert!(e.to_string().contains("duplicate"), "{e}");
    }
}
