//! The integration tests, one module per suite, in one test binary so that
//! a clean build links the library once for all of them (run one suite with
//! `cargo test --test it SUITE::`, e.g. `cargo test --test it parity_stack::`).

mod common;

mod abi2;
mod cli;
mod cli_bench;
mod cli_generate;
mod cli_noise;
mod cli_scans;
mod concave;
mod dqn;
mod env;
mod fast_physics;
mod ffi;
mod header;
mod imitate;
mod kernels;
mod labels;
mod layers;
mod learn;
mod lookahead;
mod noise;
mod observer;
mod parity_single_drop;
mod parity_stack;
mod physics_api;
mod policy;
mod qnet;
mod resolution;
mod robust;
mod rock_stats;
mod rocks;
mod scanned;
mod scene;
mod sensors;
mod site;
mod turned_map;
mod wall;
