//! Build script: embeds every shipped model `weights/ten_x<s>.safetensors` (and the models for
//! noisy frames, `weights/ten_x<s>_noisy.safetensors`) into the binary, so `ten enhance --scale
//! s` works with no `--weights`, from any directory.

use std::fmt::Write;
use std::path::PathBuf;

fn main() {
    // The commit the binary is built from, recorded in every checkpoint it writes.
    let commit = std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=12"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=TEN_GIT_COMMIT={commit}");
    for p in [".git/HEAD", ".git/refs/heads", ".git/index", "src", "shaders"] {
        println!("cargo:rerun-if-changed={p}");
    }
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let dir = root.join("weights");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut code =
        String::from("/// (scale, noisy, safetensors bytes) of the shipped models.\npub static EMBEDDED: &[(u32, bool, &[u8])] = &[\n");
    for s in 2..=8u32 {
        for (noisy, suffix) in [(false, ""), (true, "_noisy")] {
            let f = dir.join(format!("ten_x{s}{suffix}.safetensors"));
            // Only files that exist: cargo reruns a build script on every build while a path
            // it watches is missing (a new model shows through the directory watched above).
            if f.is_file() {
                println!("cargo:rerun-if-changed={}", f.display());
                writeln!(code, "    ({s}, {noisy}, include_bytes!({:?})),", f.display().to_string()).unwrap();
            }
        }
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("embedded.rs");
    std::fs::write(out, code).expect("write embedded.rs");
}
