//! Real scanned stones (`../shared/fixtures/scanned/`, IBOIS/EPFL, MIT):
//! read as their scanners wrote them, in their own units and frames, and
//! checked against trimesh's figures (`tests/data/scanned-trimesh.json`,
//! made by `scripts/scanned-reference.py`; stable poses in
//! `tests/data/stable-poses-trimesh.json`, `scripts/stable-poses-reference.py`).

use crate::common::fixtures_dir;
use drystack::bullet::Pose;
use drystack::rock::{inspect, Rock, ScanError, ScanOptions, TriMesh, Units};
use std::path::{Path, PathBuf};

fn scanned() -> Option<PathBuf> {
    Some(fixtures_dir()?.join("scanned"))
}

fn reference() -> serde_json::Value {
    let text = include_str!("../data/scanned-trimesh.json");
    serde_json::from_str(text).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn opts(units: Units) -> ScanOptions {
    ScanOptions {
        units,
        ..ScanOptions::default()
    }
}

#[test]
fn every_closed_scan_has_trimesh_s_mass_properties_in_any_units() {
    let Some(dir) = scanned() else { return };
    let r = reference();
    assert_eq!(r["density"], 2700.0);
    for (name, want) in r["stones"].as_object().unwrap() {
        let path = dir.join(name);
        let given = if want["metres_per_unit"] == 1.0 {
            Units::M
        } else {
            Units::Mm
        };
        for units in [given, Units::Auto] {
            let rep = inspect(&path, &opts(units)).unwrap();
            assert_eq!(rep.units, given, "{name}: {units}");
            assert_eq!(rep.defects.total(), 0, "{name}");
            let s = rep.solid.expect("closed");
            let f = |k: &str| want[k].as_f64().unwrap();
            let v = |k: &str, i: usize| want[k][i].as_f64().unwrap();
            assert!(rel(s.mass, f("mass")) < 5e-3, "{name}: {} kg", s.mass);
            assert!(rel(s.volume, f("volume")) < 5e-3, "{name}");
            assert!(
                (s.hull_ratio - f("hull_ratio")).abs() < 5e-3,
                "{name}: {}",
                s.hull_ratio
            );
            let size = (0..3).map(|i| v("extents", i)).fold(0.0, f64::max);
            for i in 0..3 {
                assert!(rel(rep.extents[i], v("extents", i)) < 5e-3, "{name}");
                // The centre of mass in the file's own frame, to 0.5 % of the stone's size.
                assert!(
                    (s.com[i] - v("com", i)).abs() < 5e-3 * size,
                    "{name}: {:?}",
                    s.com
                );
                assert!(
                    rel(s.principal_inertia[i], v("principal_inertia", i)) < 5e-3,
                    "{name}: {:?}",
                    s.principal_inertia
                );
            }
            let rock = Rock::from_scan(&path, &opts(units)).unwrap();
            assert!(rel(rock.mass, f("mass")) < 5e-3);
            for i in 0..3 {
                assert!((rock.com[i] + rock.source_offset[i] - s.com[i]).abs() < 1e-12);
            }
        }
    }
}

/// An ASCII PLY of `mesh` in double precision.
fn write_ply(path: &Path, mesh: &TriMesh) {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
property double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    );
    for v in &mesh.vertices {
        s += &format!("{:?} {:?} {:?}\n", v[0], v[1], v[2]);
    }
    for t in &mesh.triangles {
        s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn a_scan_a_kilometre_away_is_the_same_stone() {
    let Some(dir) = scanned() else { return };
    let home = Rock::from_scan(dir.join("stone_0.ply"), &opts(Units::M)).unwrap();
    let far_mesh = drystack::rock::read_ply(dir.join("stone_0.ply"))
        .unwrap()
        .translated([1000.0, -700.0, 300.0]);
    let tmp = std::env::temp_dir().join(format!("drystack-far-{}.ply", std::process::id()));
    write_ply(&tmp, &far_mesh);
    let far = Rock::from_scan(&tmp, &opts(Units::Auto));
    std::fs::remove_file(&tmp).ok();
    let far = far.unwrap();
    assert!(
        rel(far.mass, home.mass) < 1e-9,
        "{} {}",
        far.mass,
        home.mass
    );
    for k in 0..3 {
        let off = [1000.0, -700.0, 300.0][k];
        let moved = far.com[k] + far.source_offset[k] - off;
        assert!((moved - (home.com[k] + home.source_offset[k])).abs() < 1e-9);
        for l in 0..3 {
            let scale = home.inertia[k][k].abs();
            assert!(
                (far.inertia[k][l] - home.inertia[k][l]).abs() < 1e-6 * scale,
                "{:?} {:?}",
                far.inertia,
                home.inertia
            );
        }
    }
    // The C API's path (a caller's mesh in its own frame) is exact too.
    let caller = Rock::from_mesh("far", far_mesh, 2700.0, 0.6).unwrap();
    assert!(rel(caller.mass, home.mass) < 1e-9);
    for k in 0..3 {
        assert!(
            (caller.inertia[k][k] - home.inertia[k][k]).abs() < 1e-6 * home.inertia[k][k],
            "{:?}",
            caller.inertia
        );
    }
}

#[test]
fn wrong_units_open_meshes_and_bad_materials_are_refused_with_the_fix() {
    let Some(dir) = scanned() else { return };
    let mm = dir.join("stone_E34_mm.ply");
    let e = Rock::from_scan(&mm, &opts(Units::M)).unwrap_err();
    assert!(
        matches!(
            e,
            ScanError::Size {
                units: Units::M,
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("stone_E34_mm.ply") && msg.contains("units mm"),
        "{msg}"
    );
    let e = Rock::from_scan(dir.join("stone_0.ply"), &opts(Units::Mm)).unwrap_err();
    assert!(e.to_string().contains("units m)"), "{e}");

    let open = dir.join("stone_A13_mm_open.ply");
    let e = Rock::from_scan(&open, &opts(Units::Auto)).unwrap_err();
    let ScanError::Open { defects, .. } = &e else {
        panic!("{e:?}")
    };
    assert!(defects.total() > 0);
    assert!(e.to_string().contains("not closed"), "{e}");
    // Inspected, the open scan is described, not refused.
    let rep = inspect(&open, &opts(Units::Auto)).unwrap();
    assert_eq!(rep.defects, *defects);
    assert_eq!((rep.units, rep.solid), (Units::Mm, None));

    let mut o = opts(Units::Auto);
    o.density = f64::NAN;
    let e = Rock::from_scan(dir.join("stone_0.ply"), &o).unwrap_err();
    assert!(matches!(e, ScanError::Material { .. }), "{e:?}");
    let e = Rock::from_scan(dir.join("README.md"), &opts(Units::Auto)).unwrap_err();
    assert!(matches!(e, ScanError::Format(_)), "{e:?}");
    let e = Rock::from_scan(dir.join("missing.ply"), &opts(Units::Auto)).unwrap_err();
    assert!(e.to_string().contains("missing.ply"), "{e}");
}

#[test]
fn the_scan_s_frame_comes_back_from_any_pose() {
    let Some(dir) = scanned() else { return };
    let rock = Rock::from_scan(dir.join("stone_AAA.ply"), &opts(Units::Auto)).unwrap();
    let file = drystack::rock::read_ply(dir.join("stone_AAA.ply")).unwrap();
    // A pose of the centre of mass: turned about a tilted axis and moved.
    let q = nalgebra::UnitQuaternion::from_axis_angle(
        &nalgebra::Unit::new_normalize(nalgebra::Vector3::new(0.3, -0.5, 0.8)),
        1.1,
    );
    let com_pose = Pose {
        position: [0.2, -0.1, 0.05],
        orientation_xyzw: [q.i, q.j, q.k, q.w],
    };
    let scan = rock.source_pose(&com_pose);
    let sq = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        scan.orientation_xyzw[3],
        scan.orientation_xyzw[0],
        scan.orientation_xyzw[1],
        scan.orientation_xyzw[2],
    ));
    // Each vertex: where the body pose puts the rock's mesh vertex, and where
    // the scan's pose puts the file's vertex, agree.
    // Welding renumbers the vertices; the triangles keep their order.
    let corners = |m: &TriMesh| -> Vec<[f64; 3]> {
        m.triangles
            .iter()
            .flatten()
            .map(|&i| m.vertices[i as usize])
            .collect()
    };
    for (local, raw) in corners(&rock.mesh).iter().zip(&corners(&file)) {
        let body = nalgebra::Vector3::from(com_pose.position)
            + q * (nalgebra::Vector3::from(*local) - nalgebra::Vector3::from(rock.com));
        let via_scan = nalgebra::Vector3::from(scan.position) + sq * nalgebra::Vector3::from(*raw);
        assert!((body - via_scan).norm() < 1e-9, "{body} {via_scan}");
    }
}

#[test]
fn stable_poses_are_trimesh_s_in_any_frame() {
    let Some(dir) = scanned() else { return };
    let text = include_str!("../data/stable-poses-trimesh.json");
    let r: serde_json::Value = serde_json::from_str(text).unwrap();
    for (name, want) in r["stones"].as_object().unwrap() {
        let rock = Rock::from_scan(dir.join(name), &ScanOptions::default()).unwrap();
        let mine = rock.stable_poses();
        let sum: f64 = mine.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-9, "{name}: {sum}");
        let angle = |a: [f64; 3], b: &serde_json::Value| {
            let b: Vec<f64> = (0..3).map(|k| b[k].as_f64().unwrap()).collect();
            let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
            dot.clamp(-1.0, 1.0).acos()
        };
        let want = want.as_array().unwrap();
        assert_eq!(mine.len(), want.len(), "{name}: {mine:?}");
        assert!(mine
            .windows(2)
            .all(|w| w[0].probability >= w[1].probability));
        for (k, w) in want.iter().enumerate() {
            let p = w["probability"].as_f64().unwrap();
            let best = mine
                .iter()
                .min_by(|a, b| {
                    angle(a.normal, &w["normal"]).total_cmp(&angle(b.normal, &w["normal"]))
                })
                .unwrap();
            let off = angle(best.normal, &w["normal"]);
            assert!(off < 1e-6, "{name} pose {k}: normal {off} rad off");
            assert!(
                (best.probability - p).abs() < 1e-4,
                "{name} pose {k}: {} against trimesh's {p}",
                best.probability
            );
        }
    }
}

#[test]
fn a_stone_turned_onto_a_resting_face_rests_there_and_still_gives_its_scan_s_pose() {
    let Some(dir) = scanned() else { return };
    let rock = Rock::from_scan(dir.join("stone_0.ply"), &ScanOptions::default()).unwrap();
    let poses = rock.stable_poses();
    let at = Pose {
        position: [0.21, 0.27, 0.08],
        orientation_xyzw: {
            let (s, c) = (0.35f64).sin_cos();
            [0.0, 0.0, s, c]
        },
    };
    let world = |r: &Rock, k: usize| -> nalgebra::Vector3<f64> {
        let [x, y, z, w] = at.orientation_xyzw;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let v = nalgebra::Vector3::from(r.mesh.vertices[k]) - nalgebra::Vector3::from(r.com);
        nalgebra::Vector3::from(at.position) + q * v
    };
    for pose in &poses[..3] {
        let turned = rock.resting_on(pose);
        // Its face now looks straight down, as likely as before.
        let again = turned.stable_poses();
        let down = again
            .iter()
            .find(|p| p.normal[2] < -1.0 + 1e-9)
            .expect("a pose on the face turned down");
        assert!((down.probability - pose.probability).abs() < 1e-9);
        assert_eq!(turned.mass, rock.mass);
        let (a, b) = (
            drystack::rock::principal_inertia(&turned.inertia).0,
            drystack::rock::principal_inertia(&rock.inertia).0,
        );
        assert!(
            (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12 * b[2]),
            "{a:?} {b:?}"
        );
        // Every vertex of the scan lands where the turned rock's does: the
        // scan's pose for this centre-of-mass pose is exact.
        let scan = turned.source_pose(&at);
        let [x, y, z, w] = scan.orientation_xyzw;
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        for k in [0, 17, 100] {
            // The file's coordinates of vertex k (the untouched rock's frame plus its offset).
            let f = nalgebra::Vector3::from(rock.mesh.vertices[k])
                + nalgebra::Vector3::from(rock.source_offset);
            let via_scan = nalgebra::Vector3::from(scan.position) + q * f;
            assert!((via_scan - world(&turned, k)).norm() < 1e-9, "vertex {k}");
        }
    }
}

#[test]
fn a_box_turned_onto_its_side_stands_on_it_when_dropped() {
    use drystack::bullet::{PhysicsSettings, PlaceSettings};
    let rock = Rock::from_mesh("box", TriMesh::cuboid([0.04, 0.025, 0.01]), 2500.0, 0.6).unwrap();
    let poses = rock.stable_poses();
    assert_eq!(poses.len(), 6);
    // The third and fourth poses stand on the 0.08 × 0.02 m sides (±y).
    assert!(poses[2].normal[1].abs() > 1.0 - 1e-12, "{poses:?}");
    let standing = rock.resting_on(&poses[2]);
    let out = drystack::single_drop::drop_on_ground(
        &standing,
        0.25,
        0.25,
        None,
        &PhysicsSettings::default(),
        &PlaceSettings::default(),
    )
    .unwrap();
    let z = out.final_pose.position[2];
    // Its centre of mass 25 mm up (half its 50 mm width), not 10 mm as flat.
    assert!((z - 0.025).abs() < 0.003, "rests at {z}");
    // Still upright: its face still looks down.
    let [x, y, qz, w] = out.final_pose.orientation_xyzw;
    assert!(x.abs() < 0.01 && y.abs() < 0.01, "{:?}", (x, y, qz, w));
}
