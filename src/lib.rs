//! # drystack
//!
//! Learn and plan dry-stone walls built from irregular rocks: a rock
//! generator, Bullet physics that behaves like PyBullet bit for bit, the
//! stacking environment of the thesis "From rocks to walls", policies, and a
//! C ABI for robot controllers.
//!
//! Data flows one way: [`rock`] → [`bullet`] → [`env`]; [`capi`] and the
//! `drystack` command line sit on top. Units are SI throughout (metres,
//! seconds, kilograms, radians); z points up.
//!
//! Unsafe code lives only in [`bullet`] (the Bullet shim) and [`capi`].
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod bullet;
pub mod capi;
pub mod demo;
pub mod env;
pub mod learn;
pub mod policy;
pub mod render;
pub mod rock;
pub mod single_drop;

/// The crate version, as in Cargo.toml.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
