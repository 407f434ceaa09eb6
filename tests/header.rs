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
