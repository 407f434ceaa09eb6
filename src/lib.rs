//! # drystack
//!
//! Learn and plan dry-stone walls built from irregular rocks: a rock
//! generator, Bullet physics that behaves like PyBullet bit for bit, the
//! stacking environment of the thesis "From rocks to walls", policies, and a
//! C ABI for robot controllers.
//!
//! The layers, lowest first; each imports only those before it
//! (`docs/architecture.md` has the rules and the path of a step, a plan and
//! a training round through them):
//!
//! 1. [`bullet`]: the only code that talks to Bullet (C++ shim, safe `World`).
//! 2. [`rock`]: meshes, hulls, mass properties, the generator, OBJ/URDF.
//! 3. [`mod@env`]: the scene, maps, goal, metrics and `StackEnv`.
//! 4. [`policy`]: what decides from the maps: baselines, the Q-network, the
//!    registry of policy names.
//! 5. [`plan`]: what runs episodes and simulates candidates: the evaluation
//!    over episodes and the look-ahead planner.
//! 6. [`learn`]: what trains: replay, collectors, the DQN learner, checkpoints.
//!
//! [`single_drop`] and [`render`] are tools over [`mod@env`]; [`capi`] and the
//! `drystack` command line sit on top of everything. Units are SI
//! throughout (metres, seconds, kilograms, radians); z points up.
//!
//! Errors are typed enums per layer with their causes as sources; only the
//! edges (the command line, the C ABI's last-error message) turn them into
//! text, with [`report`].
//!
//! Unsafe code lives only in [`bullet`] (the Bullet shim) and [`capi`].
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod bullet;
pub mod capi;
pub mod env;
pub mod learn;
pub mod plan;
pub mod policy;
pub mod render;
pub mod rock;
pub mod single_drop;

/// An error and its chain of sources on one line, `outer: inner: …`: how the
/// command line and the C ABI's `drystack_last_error` show an error. Inside
/// the library errors stay typed; only these edges make strings of them.
pub fn report(error: &(dyn std::error::Error + 'static)) -> String {
    let mut out = error.to_string();
    let mut source = error.source();
    while let Some(e) = source {
        let s = e.to_string();
        // A wrapper that already prints its source (`{0}`) is not repeated.
        if !out.ends_with(&s) {
            out.push_str(": ");
            out.push_str(&s);
        }
        source = e.source();
    }
    out
}

/// The crate version, as in Cargo.toml.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
