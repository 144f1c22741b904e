//! URDF obstacles: box, cylinder and sphere primitives placed through the fixed-joint chain, the
//! collision origins and the scenario's placement; anything else is an error naming the link.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use quadnav_core::urdf::load_urdf;
use quadnav_core::{CoreError, Motion, Shape};

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("quadnav-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

fn centre(m: &Motion) -> Vector3<f64> {
    match m {
        Motion::Fixed { position } => Vector3::from(*position),
        other => panic!("URDF obstacles are fixed, got {other:?}"),
    }
}

#[test]
fn joints_collision_origins_and_placement_compose() {
    let p = write(
        "desk.urdf",
        r#"<?xml version="1.0"?>
<robot name="desk">
  <link name="base">
    <collision><origin xyz="0 0 0.7" rpy="0 0 0"/><geometry><box size="1.0 0.5 0.04"/></geometry></collision>
  </link>
  <link name="lamp">
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>
    <collision><origin xyz="0 0 0.45"/><geometry><sphere radius="0.08"/></geometry></collision>
  </link>
  <joint name="lamp_mount" type="fixed">
    <parent link="base"/><child link="lamp"/>
    <origin xyz="0.4 0 0.72" rpy="0 0 0"/>
  </joint>
</robot>"#,
    );
    // Placed at (2, 1, 0), turned 90° about z: the lamp's +x offset becomes +y.
    let placement = Isometry3::from_parts(
        Translation3::new(2.0, 1.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
    );
    let obs = load_urdf(&p, "desk_1", placement).expect("loads");
    let names: Vec<&str> = obs.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["desk_1/base", "desk_1/lamp/0", "desk_1/lamp/1"]);
    assert!((centre(&obs[0].motion) - Vector3::new(2.0, 1.0, 0.7)).norm() < 1e-12);
    assert!((obs[0].rpy[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!(
        (centre(&obs[1].motion) - Vector3::new(2.0, 1.4, 0.92)).norm() < 1e-12,
        "{:?}",
        obs[1].motion
    );
    assert_eq!(
        obs[1].shape,
        Shape::Cylinder {
            radius: 0.05,
            height: 0.4
        }
    );
    assert!((centre(&obs[2].motion) - Vector3::new(2.0, 1.4, 1.17)).norm() < 1e-12);
    assert_eq!(obs[2].shape, Shape::Sphere { radius: 0.08 });
}

#[test]
fn the_shipped_table_is_the_papers_box() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/urdf/table.urdf");
    let obs = load_urdf(&p, "table_1", Isometry3::translation(3.0, -0.5, 0.0)).expect("loads");
    assert_eq!(obs.len(), 1);
    assert_eq!(obs[0].name, "table_1");
    assert_eq!(
        obs[0].shape,
        Shape::Box {
            size: [1.2, 0.8, 0.75]
        }
    );
    assert!((centre(&obs[0].motion) - Vector3::new(3.0, -0.5, 0.375)).norm() < 1e-12);
}

#[test]
fn unsupported_geometry_and_joints_name_the_link() {
    let p = write(
        "capsule.urdf",
        r#"<robot name="c"><link name="pole"><collision><geometry><capsule radius="0.1" length="1"/></geometry></collision></link></robot>"#,
    );
    match load_urdf(&p, "c", Isometry3::identity()) {
        Err(CoreError::Urdf {
            link: Some(l),
            problem,
            ..
        }) => {
            assert_eq!(l, "pole");
            assert!(problem.contains("capsule"), "{problem}");
        }
        other => panic!("{other:?}"),
    }
    let p = write(
        "revolute.urdf",
        r#"<robot name="r"><link name="a"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
<link name="b"/><joint name="hinge" type="revolute"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    );
    let e = load_urdf(&p, "r", Isometry3::identity()).expect_err("revolute joints are rejected");
    assert!(
        e.to_string().contains("hinge") && e.to_string().contains("fixed"),
        "{e}"
    );
    let p = write("empty.urdf", r#"<robot name="e"><link name="a"/></robot>"#);
    let e = load_urdf(&p, "e", Isometry3::identity()).expect_err("no geometry");
    assert!(e.to_string().contains("no collision geometry"), "{e}");
}
