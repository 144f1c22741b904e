//! Static obstacles from URDF files (the paper's tables are URDF): box, cylinder and sphere
//! collision primitives, placed by the fixed-joint chain, each link's collision origin and the
//! placement pose given in the scenario. Anything else is an error naming the file and link.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::CoreError;
use crate::world::{Motion, Obstacle, Shape};

fn iso_of(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(pose.xyz[0], pose.xyz[1], pose.xyz[2]),
        UnitQuaternion::from_euler_angles(pose.rpy[0], pose.rpy[1], pose.rpy[2]),
    )
}

/// Loads the collision primitives of a URDF file as fixed obstacles. `placement` is the pose of
/// the URDF's root link in the world. Obstacles are named `name` when the file has one primitive,
/// and `name/link` (or `name/link/k` for several on one link) otherwise.
pub fn load_urdf(
    path: &Path,
    name: &str,
    placement: Isometry3<f64>,
) -> Result<Vec<Obstacle>, CoreError> {
    let file = path.display().to_string();
    let err = |link: Option<&str>, problem: String| CoreError::Urdf {
        file: file.clone(),
        link: link.map(str::to_string),
        problem,
    };
    let text = crate::limits::read_text_capped(path)
        .map_err(|e| err(None, format!("cannot read: {e}")))?;
    let robot =
        urdf_rs::read_from_string(&text).map_err(|e| err(None, format!("does not parse: {e}")))?;

    // Pose of every link relative to the root, through the joints (all treated at their zero position).
    let mut parent_of: HashMap<&str, (&str, Isometry3<f64>)> = HashMap::new();
    for j in &robot.joints {
        if !matches!(j.joint_type, urdf_rs::JointType::Fixed) {
            return Err(err(
                Some(&j.child.link),
                format!(
                    "joint `{}` is {:?}; only fixed joints are supported for obstacles",
                    j.name, j.joint_type
                ),
            ));
        }
        parent_of.insert(
            j.child.link.as_str(),
            (j.parent.link.as_str(), iso_of(&j.origin)),
        );
    }
    let link_pose = |link: &str| -> Result<Isometry3<f64>, CoreError> {
        let mut pose = Isometry3::identity();
        let mut cur = link;
        for _ in 0..=robot.links.len() {
            match parent_of.get(cur) {
                Some((parent, origin)) => {
                    pose = origin * pose;
                    cur = parent;
                }
                None => return Ok(pose),
            }
        }
        Err(err(Some(link), "joint chain has a cycle".into()))
    };

    let mut prims: Vec<(String, Shape, Isometry3<f64>)> = Vec::new();
    for link in &robot.links {
        let base = placement * link_pose(&link.name)?;
        let several = link.collision.len() > 1;
        for (k, c) in link.collision.iter().enumerate() {
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => Shape::Box {
                    size: [size[0], size[1], size[2]],
                },
                urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                    radius: *radius,
                    height: *length,
                },
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                other => {
                    return Err(err(
                        Some(&link.name),
                        format!(
                            "collision geometry {} is not supported (box, cylinder and sphere are)",
                            geometry_name(other)
                        ),
                    ))
                }
            };
            shape
                .validate("geometry")
                .map_err(|e| err(Some(&link.name), e.to_string()))?;
            let label = if several {
                format!("{}/{k}", link.name)
            } else {
                link.name.clone()
            };
            prims.push((label, shape, base * iso_of(&c.origin)));
        }
    }
    if prims.is_empty() {
        return Err(err(None, "has no collision geometry".into()));
    }
    let single = prims.len() == 1;
    Ok(prims
        .into_iter()
        .map(|(label, shape, iso)| {
            let (r, p, y) = iso.rotation.euler_angles();
            let t: Vector3<f64> = iso.translation.vector;
            Obstacle {
                spawn_at: None,
                name: if single {
                    name.to_string()
                } else {
                    format!("{name}/{label}")
                },
                shape,
                rpy: [r, p, y],
                motion: Motion::Fixed { position: t.into() },
            }
        })
        .collect())
}

fn geometry_name(g: &urdf_rs::Geometry) -> &'static str {
    match g {
        urdf_rs::Geometry::Box { .. } => "box",
        urdf_rs::Geometry::Cylinder { .. } => "cylinder",
        urdf_rs::Geometry::Sphere { .. } => "sphere",
        urdf_rs::Geometry::Capsule { .. } => "capsule",
        urdf_rs::Geometry::Mesh { .. } => "mesh",
    }
}
