//! Builds the C and C++ programs in `ffi-tests/` against `include/drystack.h`
//! and the cdylib cargo built for this test run, and runs them.

use std::path::{Path, PathBuf};
use std::process::Command;

fn lib_dir() -> PathBuf {
    // Integration tests run from target/<profile>/deps, where cargo also puts
    // the crate's cdylib (libdrystack.so) for this build.
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps dir").to_path_buf();
    assert!(
        deps.join("libdrystack.so").is_file(),
        "libdrystack.so not found in {}; cargo builds the cdylib alongside the tests",
        deps.display()
    );
    deps
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("drystack-ffi-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Compiles `source` (relative to the crate root) with `compiler` and `flags`,
/// links the library, runs the program,
/// and returns its standard output.
fn build_and_run(compiler: &str, flags: &[&str], source: &str) -> String {
    let lib = lib_dir();
    let exe = out_dir().join(Path::new(source).file_stem().unwrap());
    let mut cmd = Command::new(compiler);
    cmd.args(flags)
        .arg("-I")
        .arg(root().join("include"))
        .arg("-I")
        .arg(root().join("ffi-tests"))
        .arg(root().join(source))
        .arg("-o")
        .arg(&exe);
    cmd.arg(format!("-L{}", lib.display()))
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-ldrystack")
        .arg("-lm")
        .arg("-lpthread");
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {compiler}: {e} (install gcc/g++)"));
    assert!(
        out.status.success(),
        "{compiler} failed on {source}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().expect("run the ffi test");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{source} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    stdout
}

const C_FLAGS: &[&str] = &["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic"];
const CXX_FLAGS: &[&str] = &["-std=c++17", "-Wall", "-Wextra", "-Werror", "-pedantic"];

#[test]
fn header_compiles_as_c11() {
    build_and_run("cc", C_FLAGS, "ffi-tests/header_c.c");
}

#[test]
fn header_compiles_as_cxx17_with_matching_layout() {
    let out = build_and_run("c++", CXX_FLAGS, "ffi-tests/header_cpp.cpp");
    assert!(out.contains("0 failed"), "{out}");
}

#[test]
fn c_basic_version_status_and_errors() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_basic.c");
    assert!(out.contains(", 0 failed"), "{out}");
}

#[test]
fn c_example_controller_runs() {
    let out = build_and_run("cc", C_FLAGS, "examples/c/drop_rock.c");
    assert!(
        out.contains("rests at") && out.contains("DRYSTACK_ERR_INVALID_ARGUMENT"),
        "{out}"
    );
}

#[test]
fn c_rocks_generate_read_write_and_errors() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_rock.c");
    assert!(out.contains(", 0 failed"), "{out}");
}

#[test]
fn c_environment_episode_errors_vectorised_and_threads() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_env.c");
    assert!(out.contains(", 0 failed"), "{out}");
}

#[test]
fn c_policies_act_plan_and_errors() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_policy.c");
    assert!(out.contains(", 0 failed"), "{out}");
}

#[test]
fn c_maps_from_a_controllers_mesh_and_point_cloud() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_sensors.c");
    assert!(out.contains(", 0 failed"), "{out}");
}

#[test]
fn c_environment_over_the_callers_own_rocks() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_own_rocks.c");
    assert!(out.contains(", 0 failed"), "{out}");
}
