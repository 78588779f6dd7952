//! Build script: embeds every shipped model `weights/ten_x<s>.safetensors` (the models for noisy
//! frames, `weights/ten_x<s>_noisy.safetensors`, and the multi-scale `ten_multi.safetensors` and
//! `ten_multi_noisy.safetensors`) into the binary, so `ten enhance --scale s` works with no
//! `--weights`, from any directory.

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
    let mut code = String::from(
        "/// (name, safetensors bytes) of the shipped models: `ten_<name>.safetensors`, name x<s>, x<s>_noisy, multi or multi_noisy.\npub static EMBEDDED: &[(&str, &[u8])] = &[\n",
    );
    let names = (2..=8u32).flat_map(|s| [format!("x{s}"), format!("x{s}_noisy")]).chain(["multi".to_string(), "multi_noisy".to_string()]);
    for name in names {
        let f = dir.join(format!("ten_{name}.safetensors"));
        // Only files that exist: cargo reruns a build script on every build while a path it
        // watches is missing (a new model shows through the directory watched above).
        if f.is_file() {
            println!("cargo:rerun-if-changed={}", f.display());
            writeln!(code, "    ({name:?}, include_bytes!({:?})),", f.display().to_string()).unwrap();
        }
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("embedded.rs");
    std::fs::write(out, code).expect("write embedded.rs");
}
