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

    let max = crate::limits::MAX_OBSTACLES;
    if robot.links.len() > max || robot.joints.len() > max {
        return Err(err(
            None,
            format!(
                "{} links and {} joints; at most {max} of each",
                robot.links.len(),
                robot.joints.len()
            ),
        ));
    }
    let links: std::collections::HashSet<&str> =
        robot.links.iter().map(|l| l.name.as_str()).collect();
    // The joint tree: every joint between two links of the file, every link with one parent.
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
        for (role, link) in [("child", &j.child.link), ("parent", &j.parent.link)] {
            if !links.contains(link.as_str()) {
                return Err(err(
                    Some(link),
                    format!(
                        "joint `{}` names {role} link `{link}`, which the file does not have",
                        j.name
                    ),
                ));
            }
        }
        let previous = parent_of.insert(
            j.child.link.as_str(),
            (j.parent.link.as_str(), iso_of(&j.origin)),
        );
        if let Some((other, _)) = previous {
            return Err(err(
                Some(&j.child.link),
                format!(
                    "has two parents (`{other}` and `{}`, joint `{}`): a link hangs from one joint",
                    j.parent.link, j.name
                ),
            ));
        }
    }
    // Pose of every link relative to the root (joints at their zero position), each computed
    // once: a chain is walked up only to the first link already placed, so a deep chain costs
    // its length, not its length squared.
    let mut placed: HashMap<&str, Isometry3<f64>> = HashMap::with_capacity(robot.links.len());
    let mut chain: Vec<&str> = Vec::new();
    for link in &robot.links {
        chain.clear();
        let mut cur = link.name.as_str();
        let mut base = Isometry3::identity();
        loop {
            if let Some(p) = placed.get(cur) {
                base = *p;
                break;
            }
            chain.push(cur);
            if chain.len() > robot.links.len() {
                return Err(err(Some(&link.name), "joint chain has a cycle".into()));
            }
            match parent_of.get(cur) {
                Some((parent, _)) => cur = parent,
                None => break,
            }
        }
        // Down the chain from the placed (or root) end.
        while let Some(l) = chain.pop() {
            if let Some((_, origin)) = parent_of.get(l) {
                base *= origin;
            }
            placed.insert(l, base);
        }
    }
    let link_pose = |link: &str| {
        placed
            .get(link)
            .copied()
            .unwrap_or_else(Isometry3::identity)
    };

    let mut prims: Vec<(String, Shape, Isometry3<f64>)> = Vec::new();
    for link in &robot.links {
        let base = placement * link_pose(&link.name);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of `n` links, each 1 mm above its parent; only the last has a collision box.
    fn chain(n: usize) -> String {
        let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"c\">\n");
        for i in 0..n {
            if i + 1 == n {
                s += &format!("<link name=\"l{i}\"><collision><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision></link>\n");
            } else {
                s += &format!("<link name=\"l{i}\"/>\n");
            }
        }
        for i in 1..n {
            s += &format!(
                "<joint name=\"j{i}\" type=\"fixed\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.001\"/></joint>\n",
                i - 1
            );
        }
        s + "</robot>\n"
    }

    fn load(text: &str) -> Result<Vec<Obstacle>, CoreError> {
        let path = std::env::temp_dir().join(format!(
            "quadnav-urdf-{}-{}.urdf",
            std::process::id(),
            text.len()
        ));
        std::fs::write(&path, text).expect("written");
        let out = load_urdf(&path, "c", Isometry3::identity());
        let _ = std::fs::remove_file(&path);
        out
    }

    #[test]
    fn a_deep_chain_is_placed_in_one_pass() {
        // 20 000 links deep (the cap): every link walked once, the box at the chain's end.
        let obstacles = load(&chain(20_000)).expect("a chain loads");
        assert_eq!(obstacles.len(), 1);
        let Motion::Fixed { position } = obstacles[0].motion else {
            panic!("fixed");
        };
        assert!((position[2] - 19.999).abs() < 1e-6, "{position:?}");
        let e = load(&chain(20_001)).expect_err("over the cap");
        assert!(e.to_string().contains("at most 20000"), "{e}");
    }
}
