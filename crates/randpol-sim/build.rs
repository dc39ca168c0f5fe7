//! Doctests are linked by rustdoc into a temporary folder, where neither
//! the rustflags nor the $ORIGIN-relative rpath of .cargo/config.toml reach
//! MuJoCo; cargo hands them this crate's own link arguments, so an absolute
//! rpath here lets this crate's doc examples run (randpol-go2's build
//! script does the same for its own, and checks that the library is there).

fn main() {
    println!("cargo::rerun-if-env-changed=RANDPOL_MUJOCO_LIB_DIR");
    if let Some(dir) = std::env::var_os("RANDPOL_MUJOCO_LIB_DIR") {
        println!(
            "cargo::rustc-link-arg=-Wl,-rpath,{}",
            std::path::Path::new(&dir).display()
        );
    }
}
