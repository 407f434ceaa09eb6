//! The safe physics API: bodies, handles, contacts, and every bad input
//! giving a typed error rather than a crash or a hang.

use drystack::bullet::{HullBody, PhysicsError, PhysicsSettings, PlaceSettings, Pose, World};
use drystack::env::SPAWN_POSITION;
use drystack::rock::TriMesh;

fn box_body(mass: f64) -> HullBody {
    let m = TriMesh::cuboid([0.04, 0.025, 0.015]);
    HullBody::from_mesh(&m.vertices, &m.triangles, mass, [0.0; 3], 0.6).unwrap()
}

fn world() -> World {
    World::new(PhysicsSettings::default()).unwrap()
}

#[test]
fn a_resting_box_has_the_expected_pose_contacts_and_inertia() {
    let mut w = world();
    let b = w
        .add_hull(&box_body(0.288), Pose::at(SPAWN_POSITION))
        .unwrap();
    let (m, inertia) = w.mass_properties(b).unwrap();
    assert_eq!(m, 0.288);
    // PyBullet's rule: a solid box of the AABB, grown by 4 margins (4 mm) per side.
    let l = [0.08 + 0.008, 0.05 + 0.008, 0.03 + 0.008];
    let expect = [
        m / 12.0 * (l[1] * l[1] + l[2] * l[2]),
        m / 12.0 * (l[0] * l[0] + l[2] * l[2]),
        m / 12.0 * (l[0] * l[0] + l[1] * l[1]),
    ];
    for k in 0..3 {
        assert!(
            (inertia[k] - expect[k]).abs() <= 1e-12 * expect[k],
            "{inertia:?} vs {expect:?}"
        );
    }
    let p = w
        .place(b, Pose::at([0.1, 0.2, 0.05]), &PlaceSettings::default())
        .unwrap();
    let end = w.pose(b).unwrap();
    // On its face, one collision margin (1 mm) above the ground, as in PyBullet.
    assert!(
        (end.position[2] - 0.016).abs() < 2e-4,
        "rests on its face: {end:?}"
    );
    assert!((end.position[0] - 0.1).abs() < 2e-3 && (end.position[1] - 0.2).abs() < 2e-3);
    assert!(p.steps_controlled >= 1);
    let contacts = w.contacts(b).unwrap();
    assert_eq!(contacts.len(), w.contact_count(b).unwrap());
    assert!(!contacts.is_empty());
    for c in &contacts {
        assert!(c.other.is_none(), "touches only the ground");
        assert!(c.distance.abs() < 2e-3);
        assert!((c.normal_on_other[2] - 1.0).abs() < 1e-9);
    }
    assert!(w.at_rest(0.01).unwrap());
    assert_eq!(w.step_count(), p.steps_controlled + p.steps_free);
}

#[test]
fn degenerate_and_non_finite_hulls_are_rejected() {
    let mut w = world();
    let spawn = Pose::at(SPAWN_POSITION);
    let mut h = box_body(0.3);
    h.points.clear();
    assert!(matches!(
        w.add_hull(&h, spawn),
        Err(PhysicsError::DegenerateHull(_))
    ));
    let mut h = box_body(0.3);
    h.points.truncate(3);
    assert!(matches!(
        w.add_hull(&h, spawn),
        Err(PhysicsError::DegenerateHull(_))
    ));
    let mut h = box_body(0.3);
    for p in &mut h.points {
        p[2] = 0.0;
    }
    assert!(matches!(
        w.add_hull(&h, spawn),
        Err(PhysicsError::DegenerateHull(_))
    ));
    let mut h = box_body(0.3);
    h.points[2][1] = f64::NAN;
    assert_eq!(
        w.add_hull(&h, spawn),
        Err(PhysicsError::NonFinite("hull point"))
    );
    let mut h = box_body(0.3);
    h.points[0][0] = f64::INFINITY;
    assert_eq!(
        w.add_hull(&h, spawn),
        Err(PhysicsError::NonFinite("hull point"))
    );
    assert_eq!(
        w.add_hull(&box_body(0.0), spawn),
        Err(PhysicsError::NonPositiveMass(0.0))
    );
    assert_eq!(
        w.add_hull(&box_body(-1.0), spawn),
        Err(PhysicsError::NonPositiveMass(-1.0))
    );
    assert_eq!(
        w.add_hull(&box_body(f64::NAN), spawn),
        Err(PhysicsError::NonFinite("mass"))
    );
    let mut h = box_body(0.3);
    h.com[1] = f64::NAN;
    assert_eq!(
        w.add_hull(&h, spawn),
        Err(PhysicsError::NonFinite("centre of mass"))
    );
    let mut h = box_body(0.3);
    h.friction = -0.1;
    assert_eq!(w.add_hull(&h, spawn), Err(PhysicsError::BadFriction(-0.1)));
    // A mesh whose triangles point past the vertex list.
    let m = TriMesh::cuboid([0.01; 3]);
    let mut tris = m.triangles.clone();
    tris[0][2] = 99;
    assert!(matches!(
        HullBody::from_mesh(&m.vertices, &tris, 1.0, [0.0; 3], 0.6),
        Err(PhysicsError::DegenerateHull(_))
    ));
    // Nothing was added by the failed calls.
    assert!(w.bodies().is_empty());
}

#[test]
fn poses_must_be_finite_with_unit_quaternions() {
    let mut w = world();
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    let bad_q = Pose {
        position: [0.0, 0.0, 0.1],
        orientation_xyzw: [0.0, 0.0, 0.0, 2.0],
    };
    assert_eq!(
        w.reset_pose(b, bad_q),
        Err(PhysicsError::NonUnitQuaternion(2.0))
    );
    assert!(matches!(
        w.add_hull(&box_body(0.3), bad_q),
        Err(PhysicsError::NonUnitQuaternion(_))
    ));
    let nan = Pose::at([0.0, f64::NAN, 0.1]);
    assert_eq!(
        w.reset_pose(b, nan),
        Err(PhysicsError::NonFinite("pose position"))
    );
    assert_eq!(
        w.set_velocity(b, [f64::NAN, 0.0, 0.0], [0.0; 3]),
        Err(PhysicsError::NonFinite("velocity"))
    );
    // The body is unharmed: still where it spawned.
    assert_eq!(w.pose(b).unwrap().position[2], SPAWN_POSITION[2]);
}

#[test]
fn handles_from_another_world_or_removed_bodies_are_errors() {
    let mut a = world();
    let mut b = world();
    let ba = a
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    let bb = b
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    assert_eq!(ba.index(), bb.index());
    assert_eq!(a.pose(bb), Err(PhysicsError::ForeignBody));
    assert_eq!(
        b.reset_pose(ba, Pose::at([0.0; 3])),
        Err(PhysicsError::ForeignBody)
    );
    a.remove(ba).unwrap();
    assert_eq!(a.pose(ba), Err(PhysicsError::NoSuchBody(ba.index())));
    assert_eq!(a.remove(ba), Err(PhysicsError::NoSuchBody(ba.index())));
    assert!(a.bodies().is_empty());
    // A reset world disowns every old handle.
    b.reset().unwrap();
    assert_eq!(b.pose(bb), Err(PhysicsError::ForeignBody));
    assert!(b.bodies().is_empty());
    assert_eq!(b.step_count(), 0);
}

#[test]
fn a_blow_up_is_a_typed_error_and_reset_recovers() {
    let mut w = world();
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    w.reset_pose(b, Pose::at([0.25, 0.25, 0.2])).unwrap();
    w.set_velocity(b, [80.0, 0.0, 0.0], [0.0; 3]).unwrap();
    match w.step() {
        Err(PhysicsError::BlowUp { body, step }) => {
            assert_eq!(body, b.index());
            assert_eq!(step, 1);
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
    w.reset().unwrap();
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    w.place(b, Pose::at([0.25, 0.25, 0.015]), &PlaceSettings::default())
        .unwrap();
}

#[test]
fn the_time_limit_is_a_typed_error() {
    let mut w = world();
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    let settings = PlaceSettings {
        max_time: 0.05,
        ..PlaceSettings::default()
    };
    // Dropped from 30 cm it cannot settle within 5 steps.
    let err = w
        .place(b, Pose::at([0.25, 0.25, 0.3]), &settings)
        .unwrap_err();
    assert_eq!(
        err,
        PhysicsError::TimeLimit {
            limit_steps: 5,
            limit_s: 0.05
        }
    );
    // The thesis's limit: 300 s of 0.01 s steps.
    let mut w = world();
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    assert!(w
        .place(b, Pose::at([0.25, 0.25, 0.3]), &PlaceSettings::default())
        .is_ok());
}

#[test]
fn bad_settings_are_rejected() {
    let s = PhysicsSettings {
        time_step: 0.0,
        ..PhysicsSettings::default()
    };
    assert!(matches!(World::new(s), Err(PhysicsError::BadSettings(_))));
    let s = PhysicsSettings {
        gravity: [0.0, 0.0, f64::NAN],
        ..PhysicsSettings::default()
    };
    assert!(matches!(World::new(s), Err(PhysicsError::BadSettings(_))));
    assert!(matches!(
        World::new(PhysicsSettings::with_solver_iterations(0)),
        Err(PhysicsError::BadSettings(_))
    ));
}

#[test]
fn fewer_solver_iterations_stay_close_to_the_exact_mode() {
    let run = |iters| {
        let mut w = World::new(PhysicsSettings::with_solver_iterations(iters)).unwrap();
        let b = w
            .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
            .unwrap();
        w.place(b, Pose::at([0.25, 0.25, 0.05]), &PlaceSettings::default())
            .unwrap();
        w.pose(b).unwrap().position
    };
    let exact = run(50);
    let fast = run(20);
    let d = ((exact[0] - fast[0]).powi(2)
        + (exact[1] - fast[1]).powi(2)
        + (exact[2] - fast[2]).powi(2))
    .sqrt();
    assert!(d < 1e-3, "20 iterations moved the box by {d} m");
}

#[test]
fn worlds_move_between_threads_and_run_in_parallel() {
    let drop = |mut w: World| {
        let b = w
            .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
            .unwrap();
        w.place(b, Pose::at([0.2, 0.25, 0.05]), &PlaceSettings::default())
            .unwrap();
        w.pose(b).unwrap()
    };
    let alone = drop(world());
    let handles: Vec<_> = (0..2)
        .map(|_| {
            let w = world();
            std::thread::spawn(move || drop(w))
        })
        .collect();
    for h in handles {
        assert_eq!(
            h.join().unwrap(),
            alone,
            "a drop on another thread, concurrently, is bit-identical"
        );
    }
}

#[test]
fn a_placement_run_in_slices_equals_one_run_bit_for_bit() {
    // Two boxes, the second dropped off-centre onto the first so that it tips.
    let scene = |w: &mut World| {
        let a = w
            .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
            .unwrap();
        w.place(a, Pose::at([0.25, 0.25, 0.02]), &PlaceSettings::default())
            .unwrap();
        w.add_hull(&box_body(0.2), Pose::at(SPAWN_POSITION))
            .unwrap()
    };
    let target = Pose::at([0.27, 0.26, 0.09]);
    // Bodies name their world; compare what happened, not which world it was.
    let strip = |p: &drystack::bullet::Placement| {
        let poses = |v: &[(drystack::bullet::Body, Pose)]| {
            v.iter().map(|(b, p)| (b.index(), *p)).collect::<Vec<_>>()
        };
        (
            p.requested,
            p.placed,
            poses(&p.initial_poses),
            poses(&p.final_poses),
            p.steps_controlled,
            p.steps_free,
        )
    };
    for settings in [
        PlaceSettings::default(),
        PlaceSettings {
            smooth: false,
            ..PlaceSettings::default()
        },
    ] {
        let mut w = world();
        let b = scene(&mut w);
        let whole = w.place(b, target, &settings).unwrap();
        assert!(whole.steps_controlled + whole.steps_free > 10);
        for slice in [1, 3, 8] {
            let mut w = world();
            let b = scene(&mut w);
            let mut task = w.begin_place(b, target, &settings).unwrap();
            let mut calls = 0;
            let sliced = loop {
                calls += 1;
                if let Some(p) = task.advance(&mut w, slice).unwrap() {
                    break p;
                }
                assert!(task.steps() <= calls * slice);
            };
            assert_eq!(strip(&sliced), strip(&whole), "slices of {slice} steps");
            assert!(calls >= (whole.steps_controlled + whole.steps_free) / slice);
            // A finished task refuses to run again.
            assert!(matches!(
                task.advance(&mut w, 1),
                Err(PhysicsError::BadSettings(_))
            ));
        }
        if !settings.smooth {
            assert!(whole.steps_free > 10, "the free drop bounces");
        }
    }
    // The time limit is the same error in slices.
    let mut w = world();
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    let settings = PlaceSettings {
        max_time: 0.05,
        ..PlaceSettings::default()
    };
    let mut task = w
        .begin_place(b, Pose::at([0.25, 0.25, 0.3]), &settings)
        .unwrap();
    let err = loop {
        match task.advance(&mut w, 2) {
            Ok(None) => continue,
            Ok(Some(p)) => panic!("settled in {} steps", p.steps_free),
            Err(e) => break e,
        }
    };
    assert_eq!(
        err,
        PhysicsError::TimeLimit {
            limit_steps: 5,
            limit_s: 0.05
        }
    );
}
