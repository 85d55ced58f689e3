//! Compiles the vendored Draco sources (vendor/draco/src, every `.cc` there) and the C shim
//! (cpp/teleecho_draco.cc) into one static library with the `cc` crate: a C++ compiler is
//! all the build needs.
//!
//! Draco is always compiled with `-O2 -DNDEBUG`, whatever the Cargo profile: unoptimised
//! Draco is many times slower, and without NDEBUG its DRACO_DCHECKs would abort on hostile
//! streams instead of returning errors. Its own warnings are silenced (it is third-party
//! code, kept unmodified); the shim is compiled with warnings on.

#![allow(
    clippy::print_stdout,
    reason = "cargo reads a build script's directives from its stdout"
)]

use std::error::Error;
use std::fs;
use std::path::{Path, PathBuf};

/// Draco's language level: its CMake build asks for C++11.
const CXX_STD: &str = "c++11";

fn main() -> Result<(), Box<dyn Error>> {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR")?);
    let draco_src = root.join("vendor/draco/src");
    let config = root.join("cpp/include");
    let shim = root.join("cpp/teleecho_draco.cc");

    let mut sources = Vec::new();
    collect_sources(&draco_src, &mut sources)?;
    sources.sort();
    if sources.is_empty() {
        return Err(format!("no Draco sources under {}", draco_src.display()).into());
    }

    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=cpp");
    println!("cargo:rerun-if-changed=vendor");

    let mut base = cc::Build::new();
    base.cpp(true)
        .std(CXX_STD)
        .opt_level(2)
        .debug(false)
        .define("NDEBUG", None)
        .include(&config);

    // The shim: warnings on, Draco's headers as system headers so theirs stay quiet.
    let mut shim_build = base.clone();
    shim_build.warnings(true).extra_warnings(true);
    if shim_build.get_compiler().is_like_msvc() {
        shim_build.include(&draco_src);
    } else {
        shim_build.flag("-isystem").flag(draco_src.as_os_str());
    }
    let shim_objects = shim_build.file(&shim).compile_intermediates();

    // Draco itself, and the shim's object, in one archive.
    let mut draco = base;
    draco
        .include(&draco_src)
        .warnings(false)
        .extra_warnings(false);
    if draco.get_compiler().is_like_msvc() {
        draco.flag("/w");
    } else {
        draco.flag("-w");
    }
    draco
        .files(&sources)
        .objects(&shim_objects)
        .compile("teleecho_draco");
    Ok(())
}

/// Every `.cc` file under `dir`.
fn collect_sources(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), Box<dyn Error>> {
    for entry in fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            collect_sources(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "cc") {
            out.push(path);
        }
    }
    Ok(())
}
