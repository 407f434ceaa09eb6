//! A controller's scene refuses what cannot be: rocks below the ground,
//! outside the workspace, or inside one another, each named with its depth.

use drystack::bullet::Pose;
use drystack::env::EnvConfig;
use drystack::plan::{Scene, SceneError, SCENE_TOLERANCE};
use drystack::rock::{Decomposition, Rock, RockSet, ScanOptions, TriMesh};

/// A 40 mm cube of granite, its centre of mass at its centre.
fn cube() -> Rock {
    Rock::from_mesh("cube", TriMesh::cuboid([0.02; 3]), 2700.0, 0.6).unwrap()
}

fn scene() -> Scene {
    Scene::new(EnvConfig::default())
}

#[test]
fn rocks_below_the_ground_outside_the_workspace_or_inside_another_are_refused() {
    let mut s = scene();
    assert_eq!(s.tolerance(), SCENE_TOLERANCE);
    // Sunk 20 mm into the ground.
    let e = s.add_rock(&cube(), Pose::at([0.2, 0.2, 0.0])).unwrap_err();
    match e {
        SceneError::BelowGround { rock, depth, .. } => {
            assert_eq!(rock, 0);
            assert!((depth - 0.02).abs() < 1e-9, "{depth}");
        }
        other => panic!("{other:?}"),
    }
    assert!(
        e.to_string()
            .contains("rock 0 reaches 0.0200 m below the ground"),
        "{e}"
    );
    // Off the map, as a user tried: x = 0.9 m.
    let e = s.add_rock(&cube(), Pose::at([0.9, 0.2, 0.02])).unwrap_err();
    match e {
        SceneError::OutsideWorkspace { rock, distance, .. } => {
            assert_eq!(rock, 0);
            assert!((distance - 0.42).abs() < 1e-9, "{distance}");
        }
        other => panic!("{other:?}"),
    }
    // Nothing was added.
    assert_eq!(s.rocks().len(), 0);

    // On the ground; 3 mm into it is within the tolerance.
    s.add_rock(&cube(), Pose::at([0.2, 0.2, 0.02])).unwrap();
    s.add_rock(&cube(), Pose::at([0.3, 0.2, 0.017])).unwrap();
    // A cube 10 mm above the first is 30 mm inside it.
    let e = s.add_rock(&cube(), Pose::at([0.2, 0.2, 0.03])).unwrap_err();
    match e {
        SceneError::Overlap {
            rock, other, depth, ..
        } => {
            assert_eq!((rock, other), (2, 0));
            assert!((depth - 0.03).abs() < 1e-6, "{depth}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("inside rock 0"), "{e}");
    // The same rock again at the same pose is wholly inside it.
    let e = s.add_rock(&cube(), Pose::at([0.2, 0.2, 0.02])).unwrap_err();
    match e {
        SceneError::Overlap { other, depth, .. } => {
            assert_eq!(other, 0);
            assert!((depth - 0.04).abs() < 1e-3, "{depth}");
        }
        other => panic!("{other:?}"),
    }
    let standard = RockSet::standard().get(4950).unwrap().clone();
    let mut twice = Scene::new(EnvConfig::default());
    twice
        .add_rock(&standard, Pose::at([0.25, 0.25, 0.03]))
        .unwrap();
    assert!(matches!(
        twice.add_rock(&standard, Pose::at([0.25, 0.25, 0.03])),
        Err(SceneError::Overlap { other: 0, .. })
    ));
    // Stacked on it, touching, is fine; so is one beside it.
    s.add_rock(&cube(), Pose::at([0.2, 0.2, 0.06])).unwrap();
    s.add_rock(&cube(), Pose::at([0.2, 0.24, 0.02])).unwrap();
    assert_eq!(s.rocks().len(), 4);
    assert_eq!(s.rocks().nth(2).unwrap().1, Pose::at([0.2, 0.2, 0.06]));

    // The tolerance is the caller's.
    assert!(matches!(
        s.set_tolerance(f64::NAN),
        Err(SceneError::Tolerance(_))
    ));
    assert!(s.set_tolerance(-1.0).is_err());
    s.set_tolerance(0.0).unwrap();
    assert!(matches!(
        s.add_rock(&cube(), Pose::at([0.4, 0.4, 0.0199])),
        Err(SceneError::BelowGround { .. })
    ));
    s.set_tolerance(0.01).unwrap();
    s.add_rock(&cube(), Pose::at([0.4, 0.4, 0.012])).unwrap();
    // A bad pose names the rock it would have been.
    let mut bad = Pose::at([0.1, 0.1, 0.1]);
    bad.orientation_xyzw[3] = 0.9;
    assert!(matches!(
        s.add_rock(&cube(), bad),
        Err(SceneError::BadPose { rock: 5, .. })
    ));
}

#[test]
fn a_rock_in_a_concave_stone_s_pit_is_no_overlap_but_in_its_hull_it_is() {
    let pit = |decomposition| {
        let opts = ScanOptions {
            decomposition,
            ..ScanOptions::default()
        };
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pit_stone.ply");
        Rock::from_scan(path, &opts).unwrap()
    };
    // The block standing on the ground at the workspace's middle.
    for (stone, inside) in [
        (pit(Decomposition::default()), false),
        (pit(Decomposition::NEVER), true),
    ] {
        let mut s = scene();
        s.add_rock(&stone, Pose::at([0.25, 0.25, stone.com[2] + 0.04]))
            .unwrap();
        // The cube on the pit's floor (20 mm up), its centre 20 mm above that.
        let r = s.add_rock(&cube(), Pose::at([0.25, 0.25, 0.0405]));
        assert_eq!(
            matches!(
                r,
                Err(SceneError::Overlap {
                    rock: 1,
                    other: 0,
                    ..
                })
            ),
            inside,
            "{r:?}"
        );
    }
}

#[test]
fn a_goal_off_the_map_or_under_a_pixel_is_refused_and_the_old_one_kept() {
    let mut s = scene();
    assert!(s.goal().is_none());
    s.set_goal(0.1, 0.1, 0.3, 0.2).unwrap();
    let g = s.goal().unwrap();
    assert_eq!((g.u0, g.v0, g.u1, g.v1), (26, 26, 77, 51));
    for bad in [
        (0.1, 0.1, 0.6, 0.2),
        (f64::NAN, 0.1, 0.3, 0.2),
        (0.3, 0.1, 0.1, 0.2),
        (0.1, 0.1, 0.1, 0.2),
    ] {
        assert!(matches!(
            s.set_goal(bad.0, bad.1, bad.2, bad.3),
            Err(SceneError::Goal(_))
        ));
    }
    assert_eq!(s.goal(), Some(g));
}

#[test]
fn the_planner_chooses_the_face_a_rock_rests_on() {
    use drystack::plan::{Lookahead, LookaheadConfig};
    // A 80 × 50 × 20 mm box offered flat, on its long side and on its end.
    let rock = Rock::from_mesh("box", TriMesh::cuboid([0.04, 0.025, 0.01]), 2500.0, 0.6).unwrap();
    let poses = rock.stable_poses();
    let faces: Vec<Rock> = [0, 2, 4]
        .iter()
        .map(|&k| rock.resting_on(&poses[k]))
        .collect();
    let heights = [0.01, 0.025, 0.04];
    let mut s = scene();
    s.set_goal(0.2, 0.2, 0.3, 0.3).unwrap();
    let config = LookaheadConfig {
        candidates: 2,
        yaws: 2,
        depth: 0,
        visible_rocks: 3,
        choose_rock: true,
        ..LookaheadConfig::default()
    };
    let planner = Lookahead::new(config, 1).unwrap();
    let plan = s.plan(faces.clone(), &planner).unwrap();
    assert!(plan.rock < 3);
    assert_eq!(plan.proposals, 3 * 2 * 2);
    // The rock rests on the face chosen: its centre of mass at that face's height.
    let rest = plan.prediction.expect("a simulated rest").rest;
    assert!(
        (rest.position[2] - heights[plan.rock]).abs() < 0.003,
        "face {}: rests at {:?}",
        plan.rock,
        rest.position
    );
    // The scan's (here: the box's own frame's) 6-DoF pose: the face's turn,
    // then the yaw.
    let full = faces[plan.rock].source_pose(&plan.pose);
    let [x, y, z, w] = full.orientation_xyzw;
    let tilt = 2.0 * (x * x + y * y).sqrt().atan2((z * z + w * w).sqrt());
    let want = [
        0.0,
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_2,
    ][plan.rock];
    assert!(
        (tilt - want).abs() < 1e-9,
        "tilt {tilt} for face {}",
        plan.rock
    );
}

#[test]
fn a_rock_settled_by_simulation_comes_to_rest_on_what_is_below_it() {
    let mut s = scene();
    s.add_rock(&cube(), Pose::at([0.2, 0.2, 0.02])).unwrap();
    // Released 3 cm inside the first cube's top, which add_rock refuses...
    let release = Pose::at([0.2, 0.205, 0.03]);
    assert!(matches!(
        s.add_rock(&cube(), release),
        Err(SceneError::Overlap { .. })
    ));
    // ...a release 5 cm above it settles onto it.
    let rest = s
        .settle_rock(&cube(), Pose::at([0.2, 0.205, 0.11]))
        .unwrap();
    assert_eq!(s.rocks().len(), 2);
    assert!((rest.position[2] - 0.06).abs() < 0.003, "{rest:?}");
    assert_eq!(s.rocks().nth(1).unwrap().1, rest);
    // The first cube is still where it stood, within a millimetre.
    let first = s.rocks().next().unwrap().1;
    assert!((first.position[2] - 0.02).abs() < 0.001, "{first:?}");
    // Off the map is refused before simulating.
    assert!(matches!(
        s.settle_rock(&cube(), Pose::at([0.9, 0.2, 0.1])),
        Err(SceneError::OutsideWorkspace { rock: 2, .. })
    ));
    assert_eq!(s.rocks().len(), 2);
}
