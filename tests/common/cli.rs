//! Helpers of the tests that run the real `ten` binary (`tests/cli_*.rs`): running it, paths,
//! small images and weights files, a read-only directory, CRC-32 for patching PNG chunks.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Variables of the environment that change what `ten` does, which a test's child never
/// inherits (a test that wants one sets it on the command): the convolution algorithm, the
/// shader-directory hook, the subgroup switch, the adapter and backend choice, and the job-array
/// indices `--shard auto` reads.
const SEALED: [&str; 6] = ["TEN_CONV", "TEN_SHADER_DIR", "TEN_NO_SUBGROUPS", "WGPU_ADAPTER_NAME", "WGPU_BACKEND", "JOB_COMPLETION_INDEX"];

/// The `ten` binary with kernel tuning off (`TEN_TUNE=off`: the launchers' rules, so outputs
/// never depend on timings and no test waits for a tuning pass), a private cache directory and
/// a sealed environment ([`SEALED`], and every `SLURM_*` variable). Tests of tuning pass `--tune`
/// themselves, which wins over the variable.
pub fn bin() -> Command {
    // Only scripts/mutants.sh sets the shader hook, and only for tests/kernels.rs: anywhere else
    // it would run every CLI test on other shaders than the binary's.
    assert!(
        std::env::var_os("TEN_SHADER_DIR").is_none(),
        "TEN_SHADER_DIR is set: the CLI tests run the shaders compiled into ten (scripts/mutants.sh sets it for tests/kernels.rs only)"
    );
    let mut c = Command::new(env!("CARGO_BIN_EXE_ten"));
    for k in SEALED {
        c.env_remove(k);
    }
    for (k, _) in std::env::vars_os() {
        if k.to_string_lossy().starts_with("SLURM_") {
            c.env_remove(k);
        }
    }
    c.env("TEN_TUNE", "off").env("XDG_CACHE_HOME", std::env::temp_dir().join(format!("ten-test-cache-{}", std::process::id())));
    c
}

pub fn ten(args: &[&str]) -> Output {
    bin().args(args).output().expect("run ten")
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn gray_png(path: &Path, w: u32, h: u32) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7 + y * 13) % 256) as u8])).save(path).unwrap();
}

/// A folder `name` in `dir` holding a [`gray_png`] of each (file, width, height).
pub fn gray_pngs(dir: &Path, name: &str, files: &[(&str, u32, u32)]) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    for &(f, w, h) in files {
        gray_png(&d.join(f), w, h);
    }
    d
}

pub fn weights(dir: &Path, scale: u32) -> PathBuf {
    let p = dir.join(format!("w{scale}.safetensors"));
    let o = ten(&["init-weights", "--scale", &scale.to_string(), "--seed", "7", "-o", s(&p)]);
    assert!(o.status.success(), "init-weights: {}", stderr(&o));
    p
}

/// Makes `dir` unwritable for this process: mode 0555 for a normal user; for root (CI), which
/// ignores permission bits, the ext4 immutable attribute (`chattr +i`), which root obeys.
/// Undone on drop so the tempdir can be removed.
pub struct ReadOnly<'a>(&'a Path, bool);

impl<'a> ReadOnly<'a> {
    pub fn new(dir: &'a Path) -> ReadOnly<'a> {
        use std::os::unix::fs::PermissionsExt;
        let root = String::from_utf8_lossy(&Command::new("id").arg("-u").output().unwrap().stdout).trim() == "0";
        if root {
            let st = Command::new("chattr")
                .arg("+i")
                .arg(dir)
                .status()
                .expect("chattr (e2fsprogs) is needed to make a directory read-only for root");
            assert!(st.success(), "chattr +i {} failed: this test needs a filesystem with the immutable attribute (ext4)", dir.display());
        } else {
            std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o555)).unwrap();
        }
        // The precondition itself: creating a file there must fail.
        assert!(std::fs::write(dir.join("probe"), b"x").is_err(), "{} is still writable", dir.display());
        ReadOnly(dir, root)
    }
}

impl Drop for ReadOnly<'_> {
    fn drop(&mut self) {
        use std::os::unix::fs::PermissionsExt;
        if self.1 {
            let _ = Command::new("chattr").arg("-i").arg(self.0).status();
        } else {
            let _ = std::fs::set_permissions(self.0, std::fs::Permissions::from_mode(0o755));
        }
    }
}

pub fn dir_of_images(d: &Path, n: usize) -> PathBuf {
    let indir = d.join("in");
    std::fs::create_dir_all(&indir).unwrap();
    for i in 0..n {
        gray_png(&indir.join(format!("f{i:02}.png")), 6 + i as u32, 5);
    }
    indir
}

/// CRC-32 (IEEE) for patching PNG chunks.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}
