//! The obstacles of a world: their shapes, their deterministic motion laws (fixed, back and
//! forth, round a loop, driven from outside), and their names and groups.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::{Ball, Cuboid, Cylinder, Shape as ParryShape};
use serde::{Deserialize, Serialize};

use crate::aabb::Aabb;
use crate::error::{positive, CoreError};
use crate::limits::{coord3, in_range, MAX_ARC_OFFSET, MAX_LOOP_POINTS, MAX_SIZE, MAX_SPEED};

/// Geometry of an obstacle in its own frame (cylinders stand along their local z axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// Box with full edge lengths `size`, m, centred on the origin.
    Box {
        /// Edge lengths (x, y, z), m.
        size: [f64; 3],
    },
    /// Cylinder along local z, centred on the origin.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Full height, m.
        height: f64,
    },
    /// Sphere centred on the origin.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
}

impl Shape {
    /// Checks sizes are finite and positive; errors name `key`.
    pub fn validate(&self, key: &str) -> Result<(), CoreError> {
        match *self {
            Shape::Box { size } => {
                for (i, s) in size.iter().enumerate() {
                    size_ok(&format!("{key}.size[{i}]"), *s)?;
                }
            }
            Shape::Cylinder { radius, height } => {
                size_ok(&format!("{key}.radius"), radius)?;
                size_ok(&format!("{key}.height"), height)?;
            }
            Shape::Sphere { radius } => {
                size_ok(&format!("{key}.radius"), radius)?;
            }
        }
        Ok(())
    }

    pub(crate) fn to_parry(self) -> ParryObstacle {
        match self {
            Shape::Box { size } => ParryObstacle::Cuboid(Cuboid::new(Vector3::from(size) * 0.5)),
            Shape::Cylinder { radius, height } => {
                ParryObstacle::Cylinder(Cylinder::new(0.5 * height, radius))
            }
            Shape::Sphere { radius } => ParryObstacle::Ball(Ball::new(radius)),
        }
    }

    /// Half extents of the shape's own bounding box, m.
    pub(crate) fn local_half_extents(&self) -> Vector3<f64> {
        match *self {
            Shape::Box { size } => Vector3::from(size) * 0.5,
            Shape::Cylinder { radius, height } => Vector3::new(radius, radius, 0.5 * height),
            Shape::Sphere { radius } => Vector3::new(radius, radius, radius),
        }
    }
}

/// A motion's `speed` (m/s) and arc-length offset `s0` (m) within their ranges.
pub(crate) fn speed_and_offset(key: &str, speed: f64, s0: f64) -> Result<(), CoreError> {
    in_range(&format!("{key}.speed"), speed, 0.0, MAX_SPEED, "m/s")?;
    in_range(
        &format!("{key}.s0"),
        s0,
        -MAX_ARC_OFFSET,
        MAX_ARC_OFFSET,
        "m",
    )?;
    Ok(())
}

/// A size: finite, > 0 and at most [`MAX_SIZE`] m.
pub(crate) fn size_ok(key: &str, v: f64) -> Result<f64, CoreError> {
    positive(key, v)?;
    Ok(in_range(key, v, 0.0, MAX_SIZE, "m")?)
}

#[derive(Debug, Clone)]
pub(crate) enum ParryObstacle {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Ball(Ball),
}

impl ParryObstacle {
    pub(crate) fn shape(&self) -> &dyn ParryShape {
        match self {
            ParryObstacle::Cuboid(s) => s,
            ParryObstacle::Cylinder(s) => s,
            ParryObstacle::Ball(s) => s,
        }
    }
}

/// How an obstacle's centre moves. Positions are of the shape's centre, world frame, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// Does not move.
    Fixed {
        /// Centre, m.
        position: [f64; 3],
    },
    /// Back and forth between `from` and `to` at constant `speed` (SPEC §5 "ping-pong"):
    /// s(t) = s0 + speed·t, u = s mod 2L, position = a + (b − a)·(u/L if u ≤ L else 2 − u/L).
    PingPong {
        /// End point a, m.
        from: [f64; 3],
        /// End point b, m.
        to: [f64; 3],
        /// Speed along the segment, m/s.
        speed: f64,
        /// Arc-length offset at t = 0, m.
        s0: f64,
    },
    /// Round a closed polyline at constant `speed`, starting `s0` along it.
    Loop {
        /// Vertices, m (the last connects back to the first).
        points: Vec<[f64; 3]>,
        /// Speed, m/s.
        speed: f64,
        /// Arc-length offset at t = 0, m.
        s0: f64,
    },
    /// Moved by the episode step by step (a pedestrian model, or a client's observation), not
    /// by a law of time: `position` is where it is now. Not written in scenario files (people
    /// are declared in `[[world.people]]`).
    #[serde(skip_deserializing)]
    Driven {
        /// Centre now, m.
        position: [f64; 3],
    },
}

impl Motion {
    /// Centre at time `t`, m.
    pub fn position(&self, t: f64) -> Vector3<f64> {
        match self {
            Motion::Fixed { position } | Motion::Driven { position } => Vector3::from(*position),
            Motion::PingPong {
                from,
                to,
                speed,
                s0,
            } => {
                let a = Vector3::from(*from);
                let b = Vector3::from(*to);
                let len = (b - a).norm();
                if len <= 0.0 {
                    return a;
                }
                let u = (s0 + speed * t).rem_euclid(2.0 * len);
                let f = if u <= len { u / len } else { 2.0 - u / len };
                a + (b - a) * f
            }
            Motion::Loop { points, speed, s0 } => {
                let n = points.len();
                let seg = |i: usize| (Vector3::from(points[i]), Vector3::from(points[(i + 1) % n]));
                let total: f64 = (0..n)
                    .map(|i| {
                        let (a, b) = seg(i);
                        (b - a).norm()
                    })
                    .sum();
                if n == 0 {
                    return Vector3::zeros();
                }
                if total <= 0.0 {
                    return Vector3::from(points[0]);
                }
                let mut s = (s0 + speed * t).rem_euclid(total);
                for i in 0..n {
                    let (a, b) = seg(i);
                    let l = (b - a).norm();
                    if s <= l && l > 0.0 {
                        return a + (b - a) * (s / l);
                    }
                    s -= l;
                }
                Vector3::from(points[0])
            }
        }
    }

    /// The same motion with every position moved by `d` (m): how each part of a compound
    /// obstacle moves.
    pub fn translated(&self, d: &Vector3<f64>) -> Motion {
        let shift = |p: &[f64; 3]| -> [f64; 3] { (Vector3::from(*p) + d).into() };
        match self {
            Motion::Fixed { position } => Motion::Fixed {
                position: shift(position),
            },
            Motion::Driven { position } => Motion::Driven {
                position: shift(position),
            },
            Motion::PingPong {
                from,
                to,
                speed,
                s0,
            } => Motion::PingPong {
                from: shift(from),
                to: shift(to),
                speed: *speed,
                s0: *s0,
            },
            Motion::Loop { points, speed, s0 } => Motion::Loop {
                points: points.iter().map(shift).collect(),
                speed: *speed,
                s0: *s0,
            },
        }
    }

    /// True for [`Motion::Fixed`].
    pub fn is_fixed(&self) -> bool {
        matches!(self, Motion::Fixed { .. })
    }

    /// Checks numbers; errors name `key`.
    pub fn validate(&self, key: &str) -> Result<(), CoreError> {
        match self {
            Motion::Fixed { position } | Motion::Driven { position } => {
                coord3(&format!("{key}.position"), *position)?;
            }
            Motion::PingPong {
                from,
                to,
                speed,
                s0,
            } => {
                coord3(&format!("{key}.from"), *from)?;
                coord3(&format!("{key}.to"), *to)?;
                speed_and_offset(key, *speed, *s0)?;
            }
            Motion::Loop { points, speed, s0 } => {
                if points.len() < 2 {
                    return Err(CoreError::invalid(
                        format!("{key}.points"),
                        "needs at least 2 points",
                    ));
                }
                if points.len() > MAX_LOOP_POINTS {
                    return Err(CoreError::invalid(
                        format!("{key}.points"),
                        format!(
                            "must have at most {MAX_LOOP_POINTS} points, got {}",
                            points.len()
                        ),
                    ));
                }
                for (i, p) in points.iter().enumerate() {
                    coord3(&format!("{key}.points[{i}]"), *p)?;
                }
                speed_and_offset(key, *speed, *s0)?;
            }
        }
        Ok(())
    }

    /// Every point the centre can reach lies in this box.
    pub(crate) fn swept_box(&self) -> Aabb {
        let pts: Vec<[f64; 3]> = match self {
            Motion::Fixed { position } | Motion::Driven { position } => vec![*position],
            Motion::PingPong { from, to, .. } => vec![*from, *to],
            Motion::Loop { points, .. } => points.clone(),
        };
        let mut b = Aabb::new(pts[0], pts[0]);
        for p in &pts[1..] {
            b = b.union(&Aabb::new(*p, *p));
        }
        b
    }
}

/// One obstacle: a named shape with a fixed orientation and a motion law for its centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Unique name used in every output (e.g. `table_1`, `student_2`).
    pub name: String,
    /// Geometry.
    pub shape: Shape,
    /// Orientation as roll, pitch, yaw (rad), R = Rz·Ry·Rx.
    pub rpy: [f64; 3],
    /// Motion of the centre.
    pub motion: Motion,
    /// Time the obstacle appears, s (`None`: there from the start). Before it, every query
    /// ignores it; the planners' fixed-obstacle model never contains it (the drone has to see it
    /// and replan).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spawn_at: Option<f64>,
}

impl Obstacle {
    /// A fixed obstacle, axis-aligned, centred at `position`.
    pub fn fixed(name: impl Into<String>, shape: Shape, position: [f64; 3]) -> Self {
        Self {
            name: name.into(),
            shape,
            rpy: [0.0; 3],
            motion: Motion::Fixed { position },
            spawn_at: None,
        }
    }

    /// True when the obstacle is in the world at time `t` (s).
    pub fn present(&self, t: f64) -> bool {
        self.spawn_at.is_none_or(|s| t >= s)
    }

    /// True for an obstacle that stands still and is there from the start: what a planner may
    /// know beforehand.
    pub fn is_static(&self) -> bool {
        self.motion.is_fixed() && self.spawn_at.is_none()
    }

    /// Projects `p` (m) on the surface of this obstacle's shape placed with its centre at
    /// `center` (m), whatever its motion: how a controller places an obstacle it predicts.
    pub fn project_point_at(&self, center: &Vector3<f64>, p: &Vector3<f64>) -> Projection {
        let mut rotation = self.rotation();
        if matches!(self.shape, Shape::Cylinder { .. }) {
            rotation *= y_up_to_z_up();
        }
        let iso = Isometry3::from_parts(Translation3::from(*center), rotation);
        let proj = self
            .shape
            .to_parry()
            .shape()
            .project_point(&iso, &Point3::from(*p), false);
        Projection {
            point: proj.point.coords,
            inside: proj.is_inside,
        }
    }

    /// Half extents of the world-axis-aligned box around the (rotated) shape, m.
    pub fn half_extents(&self) -> Vector3<f64> {
        self.rotation().to_rotation_matrix().matrix().abs() * self.shape.local_half_extents()
    }

    /// Orientation of the obstacle.
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2])
    }
}

/// The compound an obstacle named `name` belongs to: parts of compound obstacles and of
/// multi-part URDF models are named `compound/part`, so the group is the name up to the first
/// `/` (an obstacle of one part is its own group).
pub fn group_of(name: &str) -> &str {
    name.split('/').next().unwrap_or(name)
}

/// Parry's cylinders stand along local y; ours along z.
pub(crate) fn y_up_to_z_up() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
}

/// Projection of a point on an obstacle's surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Nearest point on the obstacle's surface, m.
    pub point: Vector3<f64>,
    /// True when the query point is inside the obstacle.
    pub inside: bool,
}
