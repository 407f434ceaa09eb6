//! Bullet physics through drystack's C++ shim, behaving like PyBullet.
//!
//! This is the only module that talks to Bullet. [`World`] owns a
//! `btMultiBodyDynamicsWorld` (PyBullet's `btSoftMultiBodyDynamicsWorld` with a
//! `btMultiBodyConstraintSolver`) built exactly as PyBullet's physics server
//! builds it, so that the same drop ends in the same pose, bit for bit. With
//! [`Engine::Rigid`] (the fast mode, [`PhysicsSettings::fast`]) it holds plain
//! rigid bodies in a `btDiscreteDynamicsWorld` instead: the same bodies and
//! contact parameters, other bits, the same statistics.
//!
//! # Frames and units
//! Lengths are metres, times seconds, masses kilograms, angles radians.
//! z points up and the ground's top face is the plane z = 0. Every [`Pose`] is
//! the pose of a body's centre-of-mass frame, as PyBullet's
//! `getBasePositionAndOrientation` reports it: a mesh vertex `v` lands in the
//! world at `p + R(q)·(v − com)`.
//!
//! # Threads
//! A [`World`] is `Send` but not `Sync`: move it to another thread freely, but
//! use it from one thread at a time. Separate worlds are independent and can
//! be stepped on separate threads at once.
#![allow(unsafe_code)]

mod ffi;
mod placing;
mod settings;
mod static_mesh;
mod world;

pub use placing::{Phase, PlaceSettings, Placement, PlacementTask};
pub use settings::{Engine, PhysicsMode, PhysicsSettings, SettingsError, UnknownMode};
pub use static_mesh::StaticMesh;
pub use world::{Body, BodyState, Contact, HullBody, PhysicsError, Pose, World};
