//! Geometry queries of a scene's rocks: their convex pieces in world
//! coordinates, how deep they reach into each other or into a scanned
//! ground, and whether two come within a gap (parry's queries).

use crate::bullet::Pose;
use crate::env::observe::PlacedMesh;
use crate::rock::Rock;
use parry3d_f64::math::{Pose as ParryPose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::ConvexPolyhedron;

/// True when some piece of `a` comes within `gap` m of some piece of `b`.
pub(super) fn within(a: &[ConvexPolyhedron], b: &[ConvexPolyhedron], gap: f64) -> bool {
    let id = ParryPose::IDENTITY;
    // Convex polyhedra are a supported pair: the query cannot fail.
    a.iter().any(|x| {
        b.iter()
            .any(|y| query::distance(&id, x, &id, y).is_ok_and(|d| d.distance <= gap))
    })
}

/// Each convex piece's points of `rock` (its hull's: all of its shape) with
/// its centre of mass at `pose`, in world coordinates, m.
pub(super) fn world_pieces(rock: &Rock, pose: Pose) -> Vec<Vec<[f64; 3]>> {
    let world = PlacedMesh {
        mesh: rock.shape(),
        com: rock.com,
        pose,
    }
    .world_vertices();
    match &rock.pieces {
        Some(p) => {
            let starts = std::iter::once(0).chain(p.ends.iter().copied());
            starts
                .zip(&p.ends)
                .map(|(a, &b)| world[a..b].to_vec())
                .collect()
        }
        None => vec![world],
    }
}

/// The rock's convex pieces at `pose`, for overlap queries.
pub(super) fn convex_polyhedra(rock: &Rock, pose: Pose) -> Vec<ConvexPolyhedron> {
    polyhedra(&world_pieces(rock, pose))
}

pub(super) fn polyhedra(world: &[Vec<[f64; 3]>]) -> Vec<ConvexPolyhedron> {
    world
        .iter()
        .filter_map(|pts| {
            let v: Vec<Vector> = pts.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
            ConvexPolyhedron::from_convex_hull(&v)
        })
        .collect()
}

/// The deepest penetration of a scanned ground's surface into any of
/// `pieces`, m (0 when apart).
pub(super) fn ground_penetration(
    ground: &crate::env::ground::Ground,
    pieces: &[ConvexPolyhedron],
    tolerance: f64,
) -> f64 {
    let Some(mesh) = ground.collider() else {
        return 0.0;
    };
    let id = ParryPose::IDENTITY;
    let mut deepest: f64 = 0.0;
    for piece in pieces {
        // A triangle mesh against a convex polyhedron is a supported pair.
        if let Ok(Some(c)) = query::contact(&id, mesh, &id, piece, 0.0) {
            deepest = deepest.max(-c.dist);
        }
        if deepest > tolerance {
            break;
        }
    }
    deepest
}

/// The deepest penetration between any piece of `a` and any of `b`, m (0
/// when apart). Pairs whose penetration stays under `tolerance` are not
/// refined further than parry's contact query.
pub(super) fn penetration(a: &[ConvexPolyhedron], b: &[ConvexPolyhedron], tolerance: f64) -> f64 {
    let id = ParryPose::IDENTITY;
    let mut deepest: f64 = 0.0;
    for pa in a {
        for pb in b {
            // Only a failed query for an unsupported pair of shapes is an
            // error, and convex polyhedra are always supported.
            // parry's contact degenerates to about 0 when the two pieces
            // are the same piece at the same pose (a rock added twice):
            // the deeper of it and one nudged by 1 µm is the depth.
            let nudged = ParryPose::translation(1e-6, 1e-6, 1e-6);
            let depth = [id, nudged]
                .iter()
                .filter_map(|at| query::contact(at, pa, &id, pb, 0.0).ok().flatten())
                .map(|c| -c.dist)
                .fold(0.0, f64::max);
            deepest = deepest.max(depth);
        }
        if deepest > tolerance {
            break;
        }
    }
    deepest
}
