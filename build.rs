//! Build script: generates the C header with cbindgen into OUT_DIR (the test suite compares it
//! with the committed `include/mrisph.h`) and, when `MRISPH_UPDATE_HEADER` is set, rewrites the
//! committed header.

use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-changed=src");
    println!("cargo::rerun-if-changed=cbindgen.toml");
    println!("cargo::rerun-if-env-changed=MRISPH_UPDATE_HEADER");

    // The soname names the ABI version: for 0.x releases the minor version is the ABI version
    // (libmrisph.so.0.MINOR), from 1.0 on the major version (libmrisph.so.MAJOR). Programs
    // linked against libmrisph.so record it, so a library with another ABI is never loaded in
    // its place. src/ffi/mod.rs's MRISPH_ABI_VERSION follows the same rule (the minor version
    // for 0.x, 1000 times the major version from 1.0 on; a unit test checks).
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        let major = std::env::var("CARGO_PKG_VERSION_MAJOR").expect("CARGO_PKG_VERSION_MAJOR");
        let minor = std::env::var("CARGO_PKG_VERSION_MINOR").expect("CARGO_PKG_VERSION_MINOR");
        let soname = if major == "0" {
            format!("libmrisph.so.0.{minor}")
        } else {
            format!("libmrisph.so.{major}")
        };
        println!("cargo::rustc-cdylib-link-arg=-Wl,-soname,{soname}");
    }

    let crate_dir = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml"))
        .expect("cbindgen.toml must be a valid cbindgen configuration");
    let bindings = cbindgen::Builder::new()
        .with_crate(&crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen could not generate the C header");
    bindings.write_to_file(out_dir.join("mrisph.h"));
    if std::env::var_os("MRISPH_UPDATE_HEADER").is_some() {
        bindings.write_to_file(crate_dir.join("include").join("mrisph.h"));
    }
}
