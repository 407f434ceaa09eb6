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

pub use alloc::{drystack_retain_freed_memory, retain_freed_memory};
pub use config::{
    drystack_env_config, drystack_env_config_free, drystack_env_config_new,
    drystack_env_config_set_episode_length, drystack_env_config_set_goal_ratio,
    drystack_env_config_set_physics, drystack_env_config_set_place_time_limit,
    drystack_env_config_set_reference_heights, drystack_env_config_set_reward_metric,
    drystack_env_config_set_reward_scale, drystack_env_config_set_rocks,
    drystack_env_config_set_solver_iterations, drystack_env_config_set_time_step, drystack_metric,
    drystack_physics, drystack_planner_config, drystack_planner_config_free,
    drystack_planner_config_new, drystack_planner_config_set_candidates,
    drystack_planner_config_set_choose_rock, drystack_planner_config_set_depth,
    drystack_planner_config_set_proposer, drystack_planner_config_set_score,
    drystack_planner_config_set_seed, drystack_planner_config_set_yaws, drystack_proposer,
    drystack_rocks,
};
pub use env::{
    drystack_env, drystack_env_dims, drystack_env_free, drystack_env_maps, drystack_env_new,
    drystack_env_new_from_dir, drystack_env_new_from_rocks, drystack_env_next_rock,
    drystack_env_reset, drystack_env_step, drystack_env_step_many, drystack_env_step_yaw,
    drystack_step_result,
};
pub use guard::{
    drystack_abi_version, drystack_last_error, drystack_status, drystack_status_str,
    drystack_version, DRYSTACK_ABI_VERSION, DRYSTACK_VERSION_MAJOR, DRYSTACK_VERSION_MINOR,
    DRYSTACK_VERSION_PATCH,
};
pub use noise::{
    drystack_env_config_set_placement_noise, drystack_env_last_placement_error,
    drystack_placement_error, drystack_planner_config_set_noise,
    drystack_planner_config_set_physics, drystack_planner_config_set_robust,
    drystack_planner_config_set_screening, drystack_planner_config_use_scene_noise,
};
pub use physics::{drystack_drop, drystack_drop_result, drystack_pose, drystack_rock_source_pose};
pub use policy::{
    drystack_policy, drystack_policy_act, drystack_policy_free, drystack_policy_load,
    drystack_policy_new, drystack_policy_propose,
};
pub use rock::{
    drystack_rock, drystack_rock_convex_pieces, drystack_rock_counts, drystack_rock_free,
    drystack_rock_from_file, drystack_rock_from_mesh, drystack_rock_generate,
    drystack_rock_mass_properties, drystack_rock_mesh, drystack_rock_resting,
    drystack_rock_source_offset, drystack_rock_stable_poses, drystack_rock_standard,
    drystack_rock_write_obj, drystack_rock_write_urdf,
};
pub use scene::{
    drystack_placement, drystack_scene, drystack_scene_add_rock, drystack_scene_free,
    drystack_scene_last_spread, drystack_scene_new, drystack_scene_plan, drystack_scene_rock_count,
    drystack_scene_rock_pose, drystack_scene_set_goal, drystack_scene_set_rock_pose,
    drystack_scene_set_tolerance, drystack_scene_settle_rock, drystack_spread,
};
pub use sensors::{drystack_elevation_map, drystack_empty_cells, drystack_object_map};
