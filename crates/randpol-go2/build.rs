//! The gate between a checkout and a linked MuJoCo: fails the build with a
//! fix-it message while third_party/ lacks MuJoCo 3.17.0, and puts its
//! folder on the library search path.
//!
//! It reruns whenever the library file changes or vanishes, so deleting
//! third_party/ after a build gives this message again instead of a linker
//! error about `-lmujoco`. Library search paths from a build script reach
//! every binary that depends on this crate; link arguments do not, which is
//! why the rpath for everything else lives in .cargo/config.toml.

use std::path::PathBuf;

const VERSION: &str = "3.17.0";

fn main() {
    println!("cargo::rerun-if-env-changed=RANDPOL_MUJOCO_LIB_DIR");
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let Some(dir) = std::env::var_os("RANDPOL_MUJOCO_LIB_DIR") else {
        // Not built through this workspace's .cargo/config.toml: whoever
        // builds links MuJoCo their own way (mujoco-rs checks that route).
        return;
    };
    let dir = PathBuf::from(dir);
    let lib = dir.join(format!("libmujoco.so.{VERSION}"));
    println!("cargo::rerun-if-changed={}", lib.display());
    if !lib.is_file() {
        panic!(
            "\n\nMuJoCo {VERSION} is not set up: {} does not exist.\n\
             Fix: run `make setup` (or `scripts/setup-mujoco.sh`) in the repository root, \
             then build again.\n\n",
            lib.display()
        );
    }
    println!("cargo::rustc-link-search=native={}", dir.display());
    // Doctests are linked by rustdoc into a temporary folder, where neither
    // the rustflags (rustdoc does not take them) nor an $ORIGIN-relative
    // rpath reach; cargo does hand them this crate's link arguments, so an
    // absolute rpath here lets this crate's doc examples run. (It also lands
    // in this crate's own test and example binaries, harmlessly.)
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}
