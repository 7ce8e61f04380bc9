//! Puts memory.x on the linker path and embeds the weights file named by `BOARD_WEIGHTS`
//! (default: the repository's int8 default policy).
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=BOARD_WEIGHTS");
    let weights = env::var_os("BOARD_WEIGHTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../../weights/default-int8.postcard"));
    let weights = fs::canonicalize(&weights).unwrap_or_else(|e| panic!("{}: {e}", weights.display()));
    println!("cargo:rerun-if-changed={}", weights.display());
    println!("cargo:rustc-env=BOARD_WEIGHTS_PATH={}", weights.display());
}
