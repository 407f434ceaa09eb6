//! ABI 2's frozen header (`ffi-tests/abi2/drystack.h`): today's header is it
//! plus new functions and types only, and a program built against it runs
//! against this library.

use crate::ffi::{lib_dir, out_dir, program, root, C_FLAGS};
use std::process::Command;

/// Functions added to the C ABI since ABI 2's header was frozen in
/// `ffi-tests/abi2/drystack.h` (new options are new functions).
const ADDED_SINCE_ABI2: &[&str] = &[
    "drystack_env_config_set_place_time_limit",
    "drystack_policy_act_with_yaw",
    "drystack_planner_config_set_value_weight",
    "drystack_planner_config_new_preset",
    "drystack_policy_propose_yaw",
    "drystack_rock_from_file",
    "drystack_rock_source_offset",
    "drystack_rock_convex_pieces",
    "drystack_scene_set_tolerance",
    "drystack_scene_rock_pose",
    "drystack_rock_stable_poses",
    "drystack_rock_resting",
    "drystack_rock_source_pose",
    "drystack_scene_settle_rock",
    "drystack_env_config_set_site",
    "drystack_site_for_stones",
    "drystack_env_site",
    "drystack_scene_plan_faces",
    "drystack_scene_site",
    "drystack_scene_iou",
    "drystack_env_config_set_ground",
    "drystack_env_config_set_ground_points",
    "drystack_env_config_set_placement_noise",
    "drystack_planner_config_set_robust",
    "drystack_planner_config_set_noise",
    "drystack_planner_config_use_scene_noise",
    "drystack_planner_config_set_screening",
    "drystack_planner_config_set_physics",
    "drystack_env_last_placement_error",
    "drystack_scene_set_rock_pose",
    "drystack_scene_last_spread",
    "drystack_scene_plan_pile",
    "drystack_env_config_set_ground_file",
];

/// The structs added since ABI 2 was frozen: new types only (no struct of
/// ABI 2 changed), written by the functions added with them.
const TYPES_ADDED_SINCE_ABI2: &[&str] = &["drystack_placement_error", "drystack_spread"];

/// `header` without the struct typedefs (and their doc comments) of `names`.
fn without_types(header: &str, names: &[&str]) -> String {
    let lines: Vec<&str> = header.lines().collect();
    let mut drop = vec![false; lines.len()];
    for name in names {
        let open = format!("typedef struct {name} {{");
        let at = lines
            .iter()
            .position(|l| l.starts_with(&open))
            .unwrap_or_else(|| panic!("{name} is not defined in the header"));
        let mut start = at;
        while start > 0 && lines[start - 1].starts_with("//") {
            start -= 1;
        }
        let close = format!("}} {name};");
        let mut end = at;
        while lines[end].trim_end() != close {
            end += 1;
        }
        if lines.get(end + 1).is_some_and(|l| l.is_empty()) {
            end += 1;
        }
        for d in &mut drop[start..=end] {
            *d = true;
        }
    }
    lines
        .iter()
        .zip(&drop)
        .filter(|(_, d)| !**d)
        .map(|(l, _)| format!("{l}\n"))
        .collect()
}

/// `header` without the declarations (and their doc comments) of `names`.
fn without_functions(header: &str, names: &[&str]) -> String {
    let lines: Vec<&str> = header.lines().collect();
    let mut drop = vec![false; lines.len()];
    for name in names {
        let call = format!(" {name}(");
        let at = lines
            .iter()
            .position(|l| l.contains(&call))
            .unwrap_or_else(|| panic!("{name} is not declared in the header"));
        let mut start = at;
        while start > 0 && lines[start - 1].starts_with("//") {
            start -= 1;
        }
        let mut end = at;
        while !lines[end].trim_end().ends_with(';') {
            end += 1;
        }
        if lines.get(end + 1).is_some_and(|l| l.is_empty()) {
            end += 1;
        }
        for d in &mut drop[start..=end] {
            *d = true;
        }
    }
    let mut out: String = lines
        .iter()
        .zip(&drop)
        .filter(|(_, d)| !**d)
        .map(|(l, _)| format!("{l}\n"))
        .collect();
    if !header.ends_with('\n') {
        out.pop();
    }
    out
}

#[test]
fn a_program_built_against_the_frozen_abi2_header_runs_against_this_library() {
    let current = std::fs::read_to_string(root().join("include/drystack.h")).unwrap();
    let frozen = std::fs::read_to_string(root().join("ffi-tests/abi2/drystack.h")).unwrap();
    // The library has grown only by new functions: ABI 2's header is this
    // one without them, declaration for declaration (doc comments may say
    // more, e.g. of a refusal added since).
    for name in ADDED_SINCE_ABI2.iter().chain(TYPES_ADDED_SINCE_ABI2) {
        assert!(current.contains(name) && !frozen.contains(name), "{name}");
    }
    let code = |h: &str| -> Vec<String> {
        h.lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .map(str::to_owned)
            .collect()
    };
    assert!(
        code(&without_types(
            &without_functions(&current, ADDED_SINCE_ABI2),
            TYPES_ADDED_SINCE_ABI2
        )) == code(&frozen),
        "include/drystack.h changed in more than new functions since ABI 2 was frozen"
    );
    // Built against the frozen header alone, linked and run against this library.
    let lib = lib_dir();
    let exe = out_dir().join("test_abi2");
    let out = Command::new("cc")
        .args(C_FLAGS)
        .arg("-I")
        .arg(root().join("ffi-tests/abi2"))
        .arg(root().join("ffi-tests/test_abi2.c"))
        .arg("-o")
        .arg(&exe)
        .arg(format!("-L{}", lib.display()))
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-ldrystack", "-lm", "-lpthread"])
        .output()
        .expect("cc");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = program(&exe).output().expect("run test_abi2");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success() && stdout.contains(", 0 failed"),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

#[test]
fn removing_a_function_from_the_header_drops_its_comment_and_declaration() {
    let header = "// a\nint x;\n\n// Does b.\n// More.\ndrystack_status drystack_b(int a,\n                           int b);\n\n// c\nint y;\n";
    assert_eq!(
        without_functions(header, &["drystack_b"]),
        "// a\nint x;\n\n// c\nint y;\n"
    );
}
