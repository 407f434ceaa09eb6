//! `include/drystack.h` is what cbindgen generates from `src/capi` with
//! `cbindgen.toml`. Run `make header` (DRYSTACK_BLESS_HEADER=1) to update it.

use std::path::PathBuf;

#[test]
fn checked_in_header_matches_cbindgen_output() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config =
        cbindgen::Config::from_file(root.join("cbindgen.toml")).expect("read cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_src(root.join("src/capi/mod.rs"))
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).expect("utf-8 header");
    let path = root.join("include/drystack.h");
    if std::env::var_os("DRYSTACK_BLESS_HEADER").is_some() {
        std::fs::write(&path, &generated).expect("write include/drystack.h");
        return;
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    if checked_in != generated {
        let first = checked_in
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| checked_in.lines().count().min(generated.lines().count()));
        panic!(
            "include/drystack.h is out of date (first difference at line {}); run `make header`",
            first + 1
        );
    }
}

/// Every `drystack_*` name the header mentions, in a declaration or in a
/// comment, is declared in it: a type (struct, enum, typedef), a function
/// or a macro. cbindgen drops enums that no function signature uses, which
/// left config fields documented with types C could not name.
#[test]
fn every_drystack_name_in_the_header_is_declared_in_it() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let header = std::fs::read_to_string(root.join("include/drystack.h")).expect("read the header");
    let mut used = std::collections::BTreeSet::new();
    let bytes = header.as_bytes();
    let is_ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut k = 0;
    while let Some(at) = header[k..].find("drystack_") {
        let start = k + at;
        let mut end = start;
        while end < bytes.len() && is_ident(bytes[end]) {
            end += 1;
        }
        if start == 0 || !is_ident(bytes[start - 1]) {
            used.insert(header[start..end].to_string());
        }
        k = end;
    }
    let declared = |name: &str| {
        [
            format!("struct {name} {{"),
            format!("struct {name} {name};"),
            format!("enum {name}\n"),
            format!("enum {name} {{"),
            format!(" {name};"),
            format!("}} {name};"),
            format!(" {name}("),
            format!("*{name}("),
            format!("#define {name}"),
        ]
        .iter()
        .any(|pattern| header.contains(pattern.as_str()))
    };
    let missing: Vec<&String> = used.iter().filter(|n| !declared(n)).collect();
    assert!(
        missing.is_empty(),
        "named in include/drystack.h but not declared there: {missing:?}"
    );
    assert!(
        used.len() > 30,
        "found only {} names: the scan is broken",
        used.len()
    );
}

/// The functions `include/drystack.h` declares: each `drystack_*` name
/// followed by `(` at the start of a declaration (after its return type).
fn declared_functions(header: &str) -> std::collections::BTreeSet<String> {
    header
        .lines()
        .filter(|l| !l.trim_start().starts_with("//") && !l.starts_with(' '))
        .filter_map(|l| {
            let open = l.find('(')?;
            let name = l[..open].rsplit([' ', '*']).next()?;
            name.starts_with("drystack_").then(|| name.to_string())
        })
        .collect()
}

/// The C++ wrapper reaches every C function (a call, or a deleter for the
/// `_free` functions), so that a C++ controller never needs the C API
/// beside it. Fails naming each function a new C call left unwrapped.
#[test]
fn the_cpp_wrapper_reaches_every_c_function() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let header = std::fs::read_to_string(root.join("include/drystack.h")).expect("read the header");
    let wrapper =
        std::fs::read_to_string(root.join("include/drystack.hpp")).expect("read the wrapper");
    let functions = declared_functions(&header);
    assert!(functions.len() >= 60, "{functions:?}");
    assert!(functions.contains("drystack_scene_plan") && functions.contains("drystack_version"));
    let named = |name: &str| {
        wrapper.match_indices(name).any(|(at, _)| {
            let next = wrapper.as_bytes().get(at + name.len()).copied();
            !next.is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
        })
    };
    let missing: Vec<&String> = functions.iter().filter(|f| !named(f)).collect();
    assert!(
        missing.is_empty(),
        "include/drystack.hpp does not wrap {missing:?}"
    );
}

/// The fuzz harness (`ffi-tests/test_fuzz.c`) throws bad arguments at every
/// C function: a new function that it never calls fails here by name.
#[test]
fn the_fuzz_harness_calls_every_c_function() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let header = std::fs::read_to_string(root.join("include/drystack.h")).expect("read the header");
    let fuzz =
        std::fs::read_to_string(root.join("ffi-tests/test_fuzz.c")).expect("read the fuzz harness");
    // Calls whose status it records go through its CALL(function, ...) macro.
    let called =
        |name: &str| fuzz.contains(&format!("{name}(")) || fuzz.contains(&format!("CALL({name},"));
    let missing: Vec<String> = declared_functions(&header)
        .into_iter()
        .filter(|f| !called(f))
        .collect();
    assert!(
        missing.is_empty(),
        "ffi-tests/test_fuzz.c never calls {missing:?}"
    );
}
