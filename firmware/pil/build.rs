//! Puts memory.x on the linker path and rebuilds when the embedded files change.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    for var in ["PIL_WEIGHTS", "PIL_INPUTS", "PIL_CYCLES"] {
        println!("cargo:rerun-if-env-changed={var}");
        if let Some(path) = env::var_os(var) {
            println!("cargo:rerun-if-changed={}", PathBuf::from(path).display());
        }
    }
}
