//! Builds the C and C++ programs in `ffi-tests/` against `include/drystack.h`
//! and the cdylib cargo built for this test run, and runs them.

use std::path::{Path, PathBuf};
use std::process::Command;

pub(crate) fn lib_dir() -> PathBuf {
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

/// The program at `exe`, loading the library of this test run: cargo's
/// LD_LIBRARY_PATH also names target/<profile>, where an older
/// `cargo build` may have left a stale libdrystack.so that would win over
/// the rpath.
pub(crate) fn program(exe: &Path) -> Command {
    let mut cmd = Command::new(exe);
    cmd.env("LD_LIBRARY_PATH", lib_dir());
    cmd
}

pub(crate) fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub(crate) fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("drystack-ffi-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Compiles `source` into `exe` against the library, without running it.
fn build_only(compiler: &str, flags: &[&str], source: &str, exe: &Path) {
    let lib = lib_dir();
    let out = Command::new(compiler)
        .args(flags)
        .arg("-I")
        .arg(root().join("include"))
        .arg(root().join(source))
        .arg("-o")
        .arg(exe)
        .arg(format!("-L{}", lib.display()))
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-ldrystack", "-lm", "-lpthread"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {compiler}: {e}"));
    assert!(
        out.status.success(),
        "{compiler} failed on {source}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
    let run = program(&exe).output().expect("run the ffi test");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{source} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    stdout
}

pub(crate) const C_FLAGS: &[&str] = &["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic"];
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
fn c_controller_example_plans_from_a_point_cloud_and_a_scanned_mesh() {
    let exe = out_dir().join("controller");
    build_only("cc", C_FLAGS, "examples/c/controller.c", &exe);
    for policy in ["learned", "cross-correlation"] {
        let run = program(&exe)
            .args([policy, "4"])
            .output()
            .expect("run controller");
        let out = String::from_utf8_lossy(&run.stdout);
        assert!(
            run.status.success(),
            "{out}{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let rows: Vec<Vec<f64>> = out
            .lines()
            .filter(|l| {
                l.split_whitespace()
                    .next()
                    .is_some_and(|t| t.parse::<u32>().is_ok())
            })
            .map(|l| {
                l.replace(['(', ')', ','], " ")
                    .split_whitespace()
                    .map(|x| x.parse().unwrap())
                    .collect()
            })
            .collect();
        assert_eq!(rows.len(), 4, "{out}");
        for r in &rows {
            // t, action, x, y, z, IoU_t, AD_t: the pose lies over the map, the metrics in [0, 1].
            assert!(r[1] < 9409.0 && (0.0..0.5).contains(&r[2]) && (0.0..0.5).contains(&r[3]));
            assert!(
                (0.0..=1.0).contains(&r[5]) && (0.0..=1.0).contains(&r[6]),
                "{out}"
            );
        }
        assert!(rows[3][5] > 0.0, "{out}");
    }
}

#[test]
fn cpp_controller_example_runs_through_the_raii_wrapper() {
    let exe = out_dir().join("controller_cpp");
    build_only("c++", CXX_FLAGS, "examples/cpp/controller.cpp", &exe);
    let run = program(&exe)
        .args(["cross-correlation", "3"])
        .output()
        .expect("run");
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let rows = out
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|t| t.parse::<u32>().is_ok())
        })
        .count();
    assert_eq!(rows, 3, "{out}");
    // The episode is over: the extra step throws an Error carrying the status.
    assert!(
        out.contains("a bad step throws") && out.contains("status -"),
        "{out}"
    );
}

#[test]
fn cpp_scene_planner_example_builds_a_wall_by_simulation() {
    let exe = out_dir().join("scene_planner_cpp");
    build_only("c++", CXX_FLAGS, "examples/cpp/scene_planner.cpp", &exe);
    let run = program(&exe)
        .args(["3", "lookahead-learned"])
        .output()
        .expect("run");
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(out.contains("scene holds 3 rocks"), "{out}");
    assert!(
        out.contains("is refused: ") && out.contains("inside rock 0"),
        "{out}"
    );
    // IoU_t grows with each rock placed.
    let ious: Vec<f64> = out
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|t| t.parse::<u32>().is_ok())
        })
        .map(|l| l.split_whitespace().nth(5).unwrap().parse().unwrap())
        .collect();
    assert_eq!(ious.len(), 3, "{out}");
    assert!(ious.windows(2).all(|w| w[1] > w[0]), "{out}");
    assert!(
        out.contains("planning without a goal throws") && out.contains("DRYSTACK_ERR_STATE"),
        "{out}"
    );
}

#[test]
fn c_robust_controller_places_under_error_and_corrects_its_scene() {
    let exe = out_dir().join("robust_controller");
    build_only("cc", C_FLAGS, "examples/c/robust_controller.c", &exe);
    let run = program(&exe).arg("3").output().expect("run");
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        out.contains("3 stones placed under error and corrected"),
        "{out}"
    );
    // Each stone's row: a sampled spread (std ≥ 0) and a growing IoU.
    let rows: Vec<Vec<f64>> = out
        .lines()
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|w| w.parse::<f64>())
                .collect::<Result<_, _>>()
                .ok()?;
            (v.len() == 7).then_some(v)
        })
        .collect();
    assert_eq!(rows.len(), 3, "{out}");
    assert!(rows.iter().all(|r| r[2] >= 0.0 && r[3] > 0.0), "{out}");
    assert!(rows.windows(2).all(|w| w[1][6] > w[0][6]), "{out}");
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
    // The scan test reads the fixtures where the Rust tests find them.
    if crate::common::fixtures_dir().is_some() {
        assert!(!out.contains("SKIPPED"), "{out}");
    }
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

/// The scanned stones' folder, or `None` (the test skips) outside CI.
fn scanned_dir() -> Option<PathBuf> {
    crate::common::fixtures_dir().map(|d| d.join("scanned"))
}

#[test]
fn c_wall_of_the_scans_in_their_own_units_and_frames() {
    let Some(dir) = scanned_dir() else { return };
    let exe = out_dir().join("test_wall");
    build_only("cc", C_FLAGS, "ffi-tests/test_wall.c", &exe);
    let run = program(&exe).arg(&dir).output().expect("run test_wall");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains(", 0 failed") && stdout.contains("slab_A0_mm.ply: face"),
        "{stdout}"
    );
}

#[test]
fn c_pile_generations_goals_sizes_and_a_ground_file() {
    let Some(dir) = scanned_dir() else { return };
    let exe = out_dir().join("test_pile");
    build_only("cc", C_FLAGS, "ffi-tests/test_pile.c", &exe);
    let run = program(&exe).arg(&dir).output().expect("run test_pile");
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains(", 0 failed") && stdout.contains("pile order"),
        "{stdout}"
    );
}

/// The example controller plans a pile of scans on a scanned site end to
/// end: its ground read from the scan file, each stone chosen from the pile,
/// placed with an error and the scene corrected to the measured poses.
#[test]
fn c_pile_controller_builds_on_a_scanned_site() {
    let Some(dir) = scanned_dir() else { return };
    let exe = out_dir().join("pile_controller");
    build_only("cc", C_FLAGS, "examples/c/pile_controller.c", &exe);
    let stones = ["stone_0.ply", "stone_E34_mm.ply", "slab_A0_mm.ply"];
    let run = program(&exe)
        .arg(dir.join("landscape_a.ply"))
        .args(stones.iter().map(|s| dir.join(s)))
        .output()
        .expect("run pile_controller");
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        out.contains("ground ") && out.contains("up to 0.457 m"),
        "{out}"
    );
    let summary = out
        .lines()
        .find_map(|l| l.strip_prefix("pile_controller: 3 of 3 stones placed, in the order "))
        .unwrap_or_else(|| panic!("{out}"));
    let mut order: Vec<usize> = summary
        .split_whitespace()
        .map(|w| w.parse().unwrap())
        .collect();
    order.sort_unstable();
    assert_eq!(order, vec![0, 1, 2], "{out}");
}

#[test]
fn c_placement_error_robust_planning_and_pose_correction() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_noise.c");
    assert!(out.contains(", 0 failed"), "{out}");
    assert!(out.contains("robust plans of 3 samples"), "{out}");
}

#[test]
fn c_controller_plans_in_its_own_scene() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_scene.c");
    assert!(out.contains(", 0 failed"), "{out}");
    assert!(out.contains("scene: 5 rocks built"), "{out}");
}

/// `scripts/install.sh` (what `make install` runs) into a temporary prefix;
/// then the C example and the C++ header test build with nothing but
/// `pkg-config --cflags --libs drystack`, shared and `--static`, and run.
/// The installed shared library in `lib`: its versioned file and links,
/// its soname (the C ABI version `major`), and no debug info.
fn check_installed_library(lib: &Path, version: &str, major: u32) {
    assert!(lib.join(format!("libdrystack.so.{version}")).is_file());
    assert_eq!(
        std::fs::read_link(lib.join(format!("libdrystack.so.{major}"))).unwrap(),
        PathBuf::from(format!("libdrystack.so.{version}"))
    );
    assert_eq!(
        std::fs::read_link(lib.join("libdrystack.so")).unwrap(),
        PathBuf::from(format!("libdrystack.so.{major}"))
    );
    let dynamic = Command::new("readelf")
        .arg("-d")
        .arg(lib.join(format!("libdrystack.so.{version}")))
        .output()
        .expect("readelf (binutils)");
    assert!(
        String::from_utf8_lossy(&dynamic.stdout).contains(&format!("[libdrystack.so.{major}]")),
        "soname: {}",
        String::from_utf8_lossy(&dynamic.stdout)
    );
    // Installed without debug info: far smaller, and still linkable.
    let sections = Command::new("readelf")
        .arg("-S")
        .arg(lib.join(format!("libdrystack.so.{version}")))
        .output()
        .expect("readelf (binutils)");
    assert!(
        !String::from_utf8_lossy(&sections.stdout).contains(".debug_info"),
        "the installed shared library keeps its debug info"
    );
}

#[test]
fn installed_library_builds_with_pkg_config_shared_and_static() {
    let prefix = out_dir().join("prefix");
    let _ = std::fs::remove_dir_all(&prefix);
    let st = Command::new("bash")
        .arg(root().join("scripts/install.sh"))
        .arg(&prefix)
        .arg(lib_dir())
        .output()
        .expect("run scripts/install.sh");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let lib = prefix.join("lib");
    let version = env!("CARGO_PKG_VERSION");
    // The soname's number is the C ABI version.
    let major = drystack::capi::DRYSTACK_ABI_VERSION;
    assert_eq!(major, 2);
    check_installed_library(&lib, version, major);
    let pc_path = format!(
        "{}:{}",
        lib.join("pkgconfig").display(),
        std::env::var("PKG_CONFIG_PATH").unwrap_or_default()
    );
    let flags = |extra: &[&str], module: &str| -> Vec<String> {
        let out = Command::new("pkg-config")
            .env("PKG_CONFIG_PATH", &pc_path)
            .args(extra)
            .args(["--cflags", "--libs", module])
            .output()
            .expect("pkg-config");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout)
            .split_whitespace()
            .map(str::to_string)
            .collect()
    };
    for (compiler, source, link) in [
        ("cc", "examples/c/drop_rock.c", "shared"),
        ("cc", "examples/c/drop_rock.c", "static"),
        ("c++", "ffi-tests/header_cpp.cpp", "shared"),
    ] {
        let exe = out_dir().join(format!("installed-{link}-{compiler}"));
        let mut cmd = Command::new(compiler);
        cmd.arg(root().join(source)).arg("-o").arg(&exe);
        if link == "static" {
            // The link line as pkg-config gives it, nothing filtered.
            cmd.args(flags(&["--static"], "drystack-static"));
        } else {
            cmd.args(flags(&[], "drystack"))
                .arg(format!("-Wl,-rpath,{}", lib.display()));
        }
        let out = cmd.output().expect("compile");
        assert!(
            out.status.success(),
            "{compiler} {source} ({link}): {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let run = program(&exe).output().expect("run");
        assert!(
            run.status.success(),
            "{source} ({link}) failed: {}{}",
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
        );
        // The static program really holds the library; the shared one loads it.
        let ldd = Command::new("ldd").arg(&exe).output().expect("ldd");
        let needs = String::from_utf8_lossy(&ldd.stdout).contains("libdrystack.so");
        assert_eq!(
            needs,
            link == "shared",
            "{link}: {}",
            String::from_utf8_lossy(&ldd.stdout)
        );
    }
    let _ = std::fs::remove_dir_all(&prefix);
}

/// With DRYSTACK_INJECT_PANIC=3 every third call panics inside the library:
/// each comes back as DRYSTACK_ERR_INTERNAL, and, retried, the episode's
/// results are those of a run without injection, bit for bit.
#[test]
fn c_internal_panics_are_statuses_and_the_library_goes_on() {
    let exe = out_dir().join("test_panic");
    build_only("cc", C_FLAGS, "ffi-tests/test_panic.c", &exe);
    let run = |inject: Option<&str>| {
        let mut cmd = program(&exe);
        cmd.arg("3").current_dir(root());
        match inject {
            Some(n) => cmd.env("DRYSTACK_INJECT_PANIC", n),
            None => cmd.env_remove("DRYSTACK_INJECT_PANIC"),
        };
        let out = cmd.output().expect("run test_panic");
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(
            out.status.success(),
            "{text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        text
    };
    let plain = run(None);
    let injected = run(Some("3"));
    let caught = |t: &str| -> usize {
        t.lines()
            .find_map(|l| l.strip_prefix("internal errors caught: "))
            .and_then(|n| n.trim().parse().ok())
            .expect("the count line")
    };
    assert_eq!(caught(&plain), 0, "{plain}");
    assert!(caught(&injected) >= 5, "{injected}");
    let results = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| l.starts_with("step ") || l.starts_with("rock "))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(results(&plain).len(), 4, "{plain}");
    assert_eq!(results(&plain), results(&injected));
}

#[test]
fn c_thousands_of_bad_arguments_get_statuses_and_messages() {
    let out = build_and_run("cc", C_FLAGS, "ffi-tests/test_fuzz.c");
    assert!(out.contains(", 0 failed"), "{out}");
    // Every status a function returned is one its documentation lists.
    let header = std::fs::read_to_string(root().join("include/drystack.h")).unwrap();
    let documented = documented_statuses(&header);
    let mut undocumented = Vec::new();
    let mut pairs = 0;
    for line in out.lines().filter_map(|l| l.strip_prefix("status-seen ")) {
        let (function, text) = line.split_once(' ').unwrap();
        let status = text.split(':').next().unwrap();
        pairs += 1;
        match documented.get(function) {
            Some(listed) if listed.iter().any(|s| s == status) => {}
            _ => undocumented.push(format!("{function} returned {status}")),
        }
    }
    assert!(
        pairs > 150,
        "only {pairs} (function, status) pairs seen:\n{out}"
    );
    assert!(
        undocumented.is_empty(),
        "statuses missing from the functions' documentation:\n{}",
        undocumented.join("\n")
    );
}

/// Each function of `header` and the status names (`DRYSTACK_OK`,
/// `DRYSTACK_ERR_*`) its doc comment mentions.
fn documented_statuses(header: &str) -> std::collections::BTreeMap<String, Vec<String>> {
    let lines: Vec<&str> = header.lines().collect();
    let mut out = std::collections::BTreeMap::new();
    for (k, l) in lines.iter().enumerate() {
        if l.starts_with("//") || l.starts_with("typedef") || l.starts_with('#') {
            continue;
        }
        // The declared name: the identifier just before the first parenthesis.
        let Some(paren) = l.find('(') else {
            continue;
        };
        let name = l[..paren]
            .rsplit(|c: char| c.is_whitespace() || c == '*')
            .next()
            .unwrap_or("");
        if !name.starts_with("drystack_")
            || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            continue;
        }
        let mut doc = String::new();
        let mut j = k;
        while j > 0 && lines[j - 1].starts_with("//") {
            j -= 1;
            doc.insert_str(0, lines[j]);
        }
        let statuses: Vec<String> = doc
            .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .filter(|w| *w == "DRYSTACK_OK" || w.starts_with("DRYSTACK_ERR_"))
            .map(str::to_string)
            .collect();
        out.insert(name.to_string(), statuses);
    }
    out
}

/// Every C program of the ffi tests and the C controller, under valgrind's
/// memcheck: no error and no definitely lost byte (`--error-exitcode`), on
/// short variants (the fuzz test at 600 combinations, a 2-rock controller).
/// valgrind comes with `make test`'s dependencies; without it the test says
/// so and passes, except in CI.
#[test]
fn c_programs_are_memcheck_clean() {
    if Command::new("valgrind").arg("--version").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "valgrind is missing in CI: scripts/install-deps.sh installs it"
        );
        eprintln!("valgrind not installed: skipping the memcheck pass (apt-get install valgrind)");
        return;
    }
    let programs: Vec<(&str, Vec<&str>)> = vec![
        ("ffi-tests/test_basic.c", vec![]),
        ("ffi-tests/test_rock.c", vec![]),
        ("ffi-tests/test_env.c", vec![]),
        ("ffi-tests/test_policy.c", vec![]),
        ("ffi-tests/test_sensors.c", vec![]),
        ("ffi-tests/test_own_rocks.c", vec![]),
        ("ffi-tests/test_fuzz.c", vec![]),
        ("ffi-tests/test_scene.c", vec!["quick"]),
        ("ffi-tests/test_noise.c", vec!["quick"]),
        ("examples/c/controller.c", vec!["learned", "2"]),
    ];
    let scanned = scanned_dir().map(|d| d.display().to_string());
    let programs: Vec<(&str, Vec<&str>)> = programs
        .into_iter()
        .chain(scanned.as_deref().into_iter().flat_map(|d| {
            [
                ("ffi-tests/test_wall.c", vec![d, "quick"]),
                ("ffi-tests/test_pile.c", vec![d, "quick"]),
            ]
        }))
        .collect();
    let failures: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = programs
            .iter()
            .map(|(source, args)| {
                s.spawn(move || {
                    let stem = Path::new(source).file_stem().unwrap().to_string_lossy();
                    let exe = out_dir().join(format!("memcheck-{stem}"));
                    build_only("cc", C_FLAGS, source, &exe);
                    let t0 = std::time::Instant::now();
                    let run = Command::new("valgrind")
                        .env("LD_LIBRARY_PATH", lib_dir())
                        .args(["-q", "--error-exitcode=99", "--leak-check=full"])
                        .arg("--errors-for-leak-kinds=definite")
                        .arg(&exe)
                        .args(args)
                        .env("DRYSTACK_FUZZ_ITERATIONS", "600")
                        .current_dir(root())
                        .output()
                        .expect("run valgrind");
                    eprintln!("memcheck {source}: {:.1} s", t0.elapsed().as_secs_f64());
                    (!run.status.success()).then(|| {
                        format!(
                            "{source}: exit {:?}\n{}",
                            run.status.code(),
                            String::from_utf8_lossy(&run.stderr)
                        )
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .filter_map(|h| h.join().unwrap())
            .collect()
    });
    assert!(
        failures.is_empty(),
        "memcheck found problems:\n{}",
        failures.join("\n")
    );
}

#[test]
fn stepping_through_the_c_abi_gives_the_rust_results() {
    let (c, rust, same) = drystack::capi::bench::step_cost(1, 3).unwrap();
    assert!(same, "drystack_env_step and StackEnv::step disagree");
    assert!(c > 0.0 && rust > 0.0);
}
