//! The fast physics mode: the rigid engine, its settings and their checks,
//! and how closely it follows the exact mode.

use drystack::bullet::{
    Engine, HullBody, PhysicsError, PhysicsMode, PhysicsSettings, PlaceSettings, Pose, World,
};
use drystack::env::SPAWN_POSITION;
use drystack::env::{Action, EnvConfig, StackEnv};
use drystack::rock::{RockSet, TriMesh};
use drystack::single_drop::drop_on_ground;

fn box_body(mass: f64) -> HullBody {
    let m = TriMesh::cuboid([0.04, 0.025, 0.015]);
    HullBody::from_mesh(&m.vertices, &m.triangles, mass, [0.003, -0.002, 0.001], 0.6).unwrap()
}

fn fast_world() -> World {
    World::new(PhysicsSettings::fast()).unwrap()
}

/// Adds a 0.3 kg box and places its centre of mass at `at` (m).
fn place_box(w: &mut World, at: [f64; 3]) -> drystack::bullet::Body {
    let b = w
        .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
        .unwrap();
    w.place(b, Pose::at(at), &PlaceSettings::default()).unwrap();
    b
}

#[test]
fn the_modes_parse_and_name_themselves() {
    assert_eq!("fast".parse::<PhysicsMode>(), Ok(PhysicsMode::Fast));
    assert_eq!("exact".parse::<PhysicsMode>(), Ok(PhysicsMode::Exact));
    let e = "quick".parse::<PhysicsMode>().unwrap_err();
    assert_eq!(e, drystack::bullet::UnknownMode("quick".into()));
    assert!(e.to_string().contains("exact or fast"), "{e}");
    assert_eq!(PhysicsMode::Exact.settings(), PhysicsSettings::default());
    assert_eq!(PhysicsMode::Fast.settings(), PhysicsSettings::fast());
    assert_eq!(PhysicsSettings::fast().engine, Engine::Rigid);
    assert_eq!(PhysicsMode::default(), PhysicsMode::Exact);
}

#[test]
fn rigid_only_settings_are_refused_on_the_multibody_engine() {
    for s in [
        PhysicsSettings {
            bare_shapes: true,
            ..PhysicsSettings::default()
        },
        PhysicsSettings {
            contact_reuse: 1e-4,
            ..PhysicsSettings::default()
        },
        PhysicsSettings {
            aabb_padding: 0.005,
            ..PhysicsSettings::default()
        },
        PhysicsSettings {
            contact_reuse: -1.0,
            ..PhysicsSettings::fast()
        },
        PhysicsSettings {
            aabb_padding: f64::NAN,
            ..PhysicsSettings::fast()
        },
    ] {
        assert!(
            matches!(World::new(s.clone()), Err(PhysicsError::BadSettings(_))),
            "{s:?} was accepted"
        );
    }
    // A settings file with a misspelt field is refused, not half read.
    let err = serde_json::from_str::<PhysicsSettings>(r#"{"engine": "rigid", "bare_shape": true}"#)
        .unwrap_err();
    assert!(err.to_string().contains("bare_shape"), "{err}");
    let s: PhysicsSettings = serde_json::from_str(r#"{"engine": "rigid"}"#).unwrap();
    assert_eq!(s.engine, Engine::Rigid);
    assert_eq!(s.num_solver_iterations, 50);
}

#[test]
fn a_rigid_body_has_the_exact_modes_mass_and_inertia() {
    let hull = box_body(0.288);
    let mut exact = World::new(PhysicsSettings::default()).unwrap();
    let be = exact.add_hull(&hull, Pose::at(SPAWN_POSITION)).unwrap();
    for settings in [
        PhysicsSettings::fast(),
        PhysicsSettings {
            bare_shapes: false,
            ..PhysicsSettings::fast()
        },
    ] {
        let mut w = World::new(settings).unwrap();
        let b = w.add_hull(&hull, Pose::at(SPAWN_POSITION)).unwrap();
        let (m, i) = w.mass_properties(b).unwrap();
        let (me, ie) = exact.mass_properties(be).unwrap();
        assert_eq!(m, me);
        for k in 0..3 {
            assert!((i[k] - ie[k]).abs() <= 1e-12 * ie[k], "{i:?} vs {ie:?}");
        }
        // The same centre-of-mass pose after creation.
        let p = w.pose(b).unwrap();
        let pe = exact.pose(be).unwrap();
        assert!(p.distance_to(&pe) < 1e-12 && p.angle_to(&pe) < 1e-9);
    }
}

#[test]
fn a_fast_drop_rests_on_the_ground_with_contacts_and_repeats_bit_for_bit() {
    let run = || {
        let mut w = fast_world();
        let b = w
            .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
            .unwrap();
        let p = w
            .place(b, Pose::at([0.25, 0.25, 0.03]), &PlaceSettings::default())
            .unwrap();
        let contacts = w.contacts(b).unwrap();
        (p, w.state(b).unwrap(), contacts)
    };
    let (p, state, contacts) = run();
    // Half the box's 3 cm height (plus the collision margins) above the ground.
    let z = state.pose.position[2];
    assert!((z - 0.015).abs() < 0.003, "rests at z = {z}");
    // Flat on its face, held up by the ground alone.
    assert!(state.pose.angle_to(&Pose::at([0.0; 3])) < 0.01, "{state:?}");
    assert!(!contacts.is_empty());
    assert!(contacts
        .iter()
        .all(|c| c.other.is_none() && c.normal_on_other[2] > 0.99 && c.normal_impulse > 0.0));
    let speed: f64 = state
        .linear_velocity
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    assert!(speed <= PlaceSettings::default().velocity_threshold);
    let (p2, state2, _) = run();
    assert_eq!(
        (p.placed, p.final_poses[0].1),
        (p2.placed, p2.final_poses[0].1)
    );
    assert_eq!(
        (p.steps_controlled, p.steps_free),
        (p2.steps_controlled, p2.steps_free)
    );
    assert_eq!(state, state2);
}

#[test]
fn removing_a_resting_rock_lets_the_one_above_fall() {
    // The reused contacts of a removed body must go with it.
    let mut w = fast_world();
    let lower = place_box(&mut w, [0.25, 0.25, 0.016]);
    let upper = place_box(&mut w, [0.25, 0.25, 0.05]);
    let on_top = w.pose(upper).unwrap().position[2];
    assert!(on_top > 0.04, "the upper box rests at z = {on_top}");
    w.remove(lower).unwrap();
    for _ in 0..100 {
        w.step().unwrap();
    }
    let after = w.pose(upper).unwrap().position[2];
    assert!((after - 0.015).abs() < 0.003, "fell to z = {after}");
    // A new body may take the freed memory; it still collides.
    let again = place_box(&mut w, [0.25, 0.25, 0.05]);
    assert!(w.pose(again).unwrap().position[2] > 0.04);
}

#[test]
fn single_drops_of_held_out_rocks_rest_close_to_the_exact_modes() {
    let set = RockSet::standard().test();
    let mut mm = Vec::new();
    let mut deg = Vec::new();
    for k in (0..set.len()).step_by(set.len() / 12) {
        let rock = set.get(k).unwrap();
        let spec = rock;
        let place = PlaceSettings::default();
        let exact = drop_on_ground(spec, 0.25, 0.25, None, &PhysicsSettings::default(), &place)
            .unwrap()
            .final_pose;
        let fast = drop_on_ground(spec, 0.25, 0.25, None, &PhysicsSettings::fast(), &place)
            .unwrap()
            .final_pose;
        mm.push(fast.distance_to(&exact) * 1e3);
        deg.push(fast.angle_to(&exact).to_degrees());
    }
    mm.sort_by(f64::total_cmp);
    deg.sort_by(f64::total_cmp);
    let (m, d) = (mm[mm.len() / 2], deg[deg.len() / 2]);
    assert!(
        m < 1.0 && d < 1.0,
        "median {m} mm, {d}°; all: {mm:?} {deg:?}"
    );
}

#[test]
fn fast_episodes_are_deterministic_and_reach_their_end() {
    let run = || {
        let mut env = StackEnv::new(EnvConfig {
            episode_length: 6,
            physics: PhysicsSettings::fast(),
            ..EnvConfig::default()
        })
        .unwrap();
        env.reset(Some(3)).unwrap();
        let mut out = Vec::new();
        for a in [4000, 4100, 4800, 3900, 4050, 4700] {
            let s = env.step(Action::Flat(a)).unwrap();
            out.push((s.reward, s.info.iou, s.info.ad));
            if s.terminated {
                break;
            }
        }
        (out, env.poses().unwrap())
    };
    let (a, pa) = run();
    let (b, pb) = run();
    assert_eq!(a.len(), 6);
    assert_eq!(a, b);
    assert_eq!(pa, pb);
    assert!(a.last().unwrap().1 > 0.0, "nothing in the goal: {a:?}");
}

#[test]
fn a_fast_blow_up_is_a_typed_error_stepping_on_too_and_reset_recovers() {
    // 80 m/s passes the speed bound; 1e9 m/s also makes an absurd
    // broadphase box, which must not reach the broadphase.
    for speed in [80.0, 1e9] {
        let mut w = fast_world();
        let b = w
            .add_hull(&box_body(0.3), Pose::at(SPAWN_POSITION))
            .unwrap();
        w.reset_pose(b, Pose::at([0.25, 0.25, 0.2])).unwrap();
        w.set_velocity(b, [speed, 0.0, 0.0], [0.0; 3]).unwrap();
        assert!(
            matches!(w.step(), Err(PhysicsError::BlowUp { body, step: 1 }) if body == b.index())
        );
        for _ in 0..2 {
            assert!(matches!(w.step(), Err(PhysicsError::BlowUp { .. })));
        }
        w.reset().unwrap();
        let b = place_box(&mut w, [0.25, 0.25, 0.02]);
        assert!(w.pose(b).unwrap().position[2] > 0.01);
    }
}
