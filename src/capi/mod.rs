//! The C ABI. Every exported function starts with `drystack_`, returns a
//! [`drystack_status`] (0 = OK, negative = error) and writes results through
//! out-parameters. Each body runs inside one `catch_unwind` guard, so no
//! panic crosses the boundary; after a failure, [`drystack_last_error`] gives
//! a message for the calling thread.
//!
//! Buffers are owned by the caller and passed as a pointer plus a length.
//! A handle is used from one thread at a time.
//!
//! The header `include/drystack.h` is generated from this module by cbindgen
//! (`make header`); a test fails when the two drift apart.
#![allow(unsafe_code)]
#![allow(non_camel_case_types)]

mod alloc;
#[doc(hidden)]
pub mod bench;
mod config;
mod config_planner;
mod env;
mod ground;
mod guard;
mod handles;
mod noise;
mod physics;
mod policy;
mod rock;
mod scene;
mod sensors;

// Every public item of the ABI's modules, so that the Rust paths
// (`drystack::capi::drystack_env_new`) list exactly what the header does and
// cannot drift from it: a function is exported where it is defined.
pub use alloc::*;
pub use config::*;
pub use config_planner::*;
pub use env::*;
pub use ground::*;
pub use guard::*;
pub use noise::*;
pub use physics::*;
pub use policy::*;
pub use rock::*;
pub use scene::*;
pub use sensors::*;
