//! Builds the C++ shim over the system Bullet and generates its Rust bindings.
//!
//! Bullet must be Debian's double-precision build (`libbullet-dev`, pkg-config
//! module `bullet-float64`). Nothing falls back silently: when Bullet, a C++
//! compiler or libclang is missing, the build stops and names the package.

use std::env;
use std::path::PathBuf;

const SHIM_DIR: &str = "src/bullet/shim";

fn fail(msg: &str) -> ! {
    eprintln!("\nerror: {msg}\n");
    panic!("{msg}");
}

fn main() {
    println!("cargo:rerun-if-changed={SHIM_DIR}/drystack_shim.h");
    println!("cargo:rerun-if-changed={SHIM_DIR}/drystack_shim.cpp");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");

    let (bullet, defines) = probe_bullet();
    compile_shim(&bullet, &defines);
    link_soname();
    generate_bindings(&bullet, &defines);
}

/// Debian's double-precision Bullet through pkg-config, and its defines
/// (sorted), which must include BT_USE_DOUBLE_PRECISION.
fn probe_bullet() -> (pkg_config::Library, Vec<(String, Option<String>)>) {
    let bullet = match pkg_config::Config::new()
        .atleast_version("3.0")
        .cargo_metadata(true)
        .probe("bullet-float64")
    {
        Ok(lib) => lib,
        Err(e) => fail(&format!(
            "could not find Bullet (double precision) through pkg-config module `bullet-float64`.\n\
             Install it with:  apt-get install libbullet-dev pkg-config\n\
             (or run `make test`, which installs the missing packages)\n\
             pkg-config said: {e}"
        )),
    };

    let mut defines: Vec<(String, Option<String>)> = bullet
        .defines
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    defines.sort();
    if !defines.iter().any(|(k, _)| k == "BT_USE_DOUBLE_PRECISION") {
        fail(
            "pkg-config module `bullet-float64` does not define BT_USE_DOUBLE_PRECISION; \
             drystack needs the double-precision Bullet of Debian's libbullet-dev",
        );
    }

    (bullet, defines)
}

/// The C++ shim, compiled against `bullet` with `defines`.
fn compile_shim(bullet: &pkg_config::Library, defines: &[(String, Option<String>)]) {
    // The shim: always optimised, never contracted into FMA, so that Bullet's
    // inline header code computes exactly what the PyBullet build computes.
    let mut build = cc::Build::new();
    build
        .cpp(true)
        .file(format!("{SHIM_DIR}/drystack_shim.cpp"))
        .include(SHIM_DIR)
        .std("c++17")
        .opt_level(2)
        .flag("-ffp-contract=off")
        .flag("-fno-fast-math")
        .flag_if_supported("-Wno-unused-parameter")
        .flag_if_supported("-Wno-unused-variable")
        .flag_if_supported("-Wno-reorder")
        .flag_if_supported("-Wno-overloaded-virtual")
        .warnings(false);
    for path in &bullet.include_paths {
        build.include(path);
    }
    for (k, v) in defines {
        build.define(k, v.as_deref());
    }
    if let Err(e) = build.try_compile("drystack_bullet_shim") {
        fail(&format!(
            "could not compile the Bullet shim ({SHIM_DIR}/drystack_shim.cpp).\n\
             Install a C++ compiler and Bullet with:  apt-get install g++ libbullet-dev\n\
             compiler said: {e}"
        ));
    }
    // The shim is C++; it needs the C++ runtime after Bullet's libraries.
    println!("cargo:rustc-link-lib=stdc++");
}

/// The shared library's soname, and its links next to cargo's file.
fn link_soname() {
    // The shared library's soname is libdrystack.so.N with N the C ABI
    // version, the one number src/capi/guard.rs states (`make install` adds
    // the versioned file and the links): a program linked against one ABI
    // never loads a library of another.
    println!("cargo:rerun-if-changed=src/capi/guard.rs");
    let guard = std::fs::read_to_string("src/capi/guard.rs").unwrap_or_default();
    let major = guard
        .lines()
        .find_map(|l| l.strip_prefix("pub const DRYSTACK_ABI_VERSION: u32 = "))
        .and_then(|v| v.strip_suffix(';'))
        .map(str::to_string)
        .unwrap_or_else(|| fail("src/capi/guard.rs states no DRYSTACK_ABI_VERSION"));
    println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libdrystack.so.{major}");
    // A program linked with `-L target/<profile> -ldrystack` then asks for
    // libdrystack.so.MAJOR at run time: point that name at cargo's file in
    // the profile folder and in deps/ (OUT_DIR is <profile>/build/<pkg>/out).
    if let Some(profile) = PathBuf::from(env::var("OUT_DIR").unwrap_or_default())
        .ancestors()
        .nth(3)
    {
        for dir in [profile.to_path_buf(), profile.join("deps")] {
            let link = dir.join(format!("libdrystack.so.{major}"));
            if std::fs::symlink_metadata(&link).is_err() && dir.is_dir() {
                #[cfg(unix)]
                let _ = std::os::unix::fs::symlink("libdrystack.so", &link);
            }
        }
    }
}

/// The shim's Rust bindings, written to OUT_DIR.
fn generate_bindings(bullet: &pkg_config::Library, defines: &[(String, Option<String>)]) {
    let mut bindings = bindgen::Builder::default()
        .header(format!("{SHIM_DIR}/drystack_shim.h"))
        .allowlist_function("dsb_.*")
        .allowlist_type("dsb_.*")
        .allowlist_var("DSB_.*")
        .rustified_enum("dsb_status")
        .derive_default(true)
        .derive_debug(true)
        .layout_tests(true)
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()));
    for path in &bullet.include_paths {
        bindings = bindings.clang_arg(format!("-I{}", path.display()));
    }
    for (k, v) in defines {
        bindings = bindings.clang_arg(match v {
            Some(v) => format!("-D{k}={v}"),
            None => format!("-D{k}"),
        });
    }
    let bindings =
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| bindings.generate())) {
            Ok(Ok(b)) => b,
            Ok(Err(e)) => fail(&format!(
                "bindgen could not generate bindings for the Bullet shim: {e}\n\
             Install libclang with:  apt-get install libclang-dev"
            )),
            Err(_) => fail(
                "bindgen could not load libclang.\n\
             Install it with:  apt-get install libclang-dev  (or set LIBCLANG_PATH)",
            ),
        };
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    if let Err(e) = bindings.write_to_file(out.join("shim_bindings.rs")) {
        fail(&format!("could not write the shim bindings: {e}"));
    }
}
