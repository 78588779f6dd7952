//! Where `ten enhance` writes a batch's outputs: planned before any work, so two inputs never
//! share one output. A collision (same file names in two folders, a side picture of one input
//! landing on another's name) is refused up front with both inputs named, exit 2 and nothing
//! written, with or without `--overwrite` and `--manifest`; `--keep-tree` keeps them apart.

mod common;

use std::path::Path;

use common::cli::*;

/// Every file under `dir`, relative, sorted.
fn tree(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    v.sort();
    v
}

#[test]
fn same_names_in_two_folders_are_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let a = gray_pngs(d.path(), "a", &[("x.png", 9, 7), ("y.png", 9, 7)]);
    let b = gray_pngs(d.path(), "b", &[("x.png", 11, 5)]);
    let out = d.path().join("out");
    let manifest = d.path().join("m.jsonl");
    for extra in [&[][..], &["--overwrite"][..], &["--manifest", s(&manifest)][..]] {
        let mut args = vec!["enhance", s(&a), s(&b), "-o", s(&out), "--method", "bicubic", "--scale", "2"];
        args.extend_from_slice(extra);
        let o = ten(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: a collision is a usage error: {e}");
        assert!(
            e.contains(&format!("{}", a.join("x.png").display())) && e.contains(&format!("{}", b.join("x.png").display())),
            "{extra:?}: both inputs named: {e}"
        );
        assert!(e.contains("--keep-tree"), "{extra:?}: the fix is named: {e}");
        assert_eq!(e.trim().lines().count(), 1, "{extra:?}: one line: {e}");
        assert!(!out.exists(), "{extra:?}: nothing written (not even the folder)");
        assert!(std::fs::read(&manifest).map_or(true, |m| m.is_empty()), "{extra:?}: no manifest line");
    }
    // An output folder that already holds the first result: still refused, the file untouched.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("x.png"), b"precious").unwrap();
    let o = ten(&["enhance", s(&a), s(&b), "-o", s(&out), "--method", "bicubic", "--overwrite"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("x.png")).unwrap(), b"precious");
    assert_eq!(tree(&out), ["x.png"]);
}

#[test]
fn keep_tree_mirrors_the_input_folders_and_loses_nothing() {
    let d = tempfile::tempdir().unwrap();
    gray_pngs(d.path(), "a", &[("x.png", 9, 7)]);
    gray_pngs(d.path(), "b", &[("x.png", 11, 5)]);
    let out = d.path().join("out");
    // Paths as a user types them, relative to the working directory.
    let o = bin()
        .current_dir(d.path())
        .args(["enhance", "a", "b", "./b/../a/x.png", "-o", "out", "--method", "bicubic", "--scale", "2", "--keep-tree"])
        .output()
        .unwrap();
    // ./b/../a/x.png keeps its normal components (b/a/x.png): no collision with a/x.png.
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&out), ["a/x.png", "b/a/x.png", "b/x.png"]);
    let size = |p: &Path| image::image_dimensions(p).unwrap();
    assert_eq!(size(&out.join("a/x.png")), (18, 14));
    assert_eq!(size(&out.join("b/x.png")), (22, 10));
}

#[test]
fn a_side_picture_may_not_land_on_another_inputs_output() {
    let d = tempfile::tempdir().unwrap();
    // x.png's comparison picture is x.compare.png, which is also the input x.compare.png's output;
    // x.png and x.tif share their comparison picture.
    let dir = gray_pngs(d.path(), "in", &[("x.png", 9, 7), ("x.compare.png", 9, 7)]);
    let out = d.path().join("out");
    let w = weights(d.path(), 2);
    let o = ten(&["enhance", s(&dir), "-o", s(&out), "--weights", s(&w), "--compare"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("x.compare.png"), "{}", stderr(&o));
    assert!(!out.exists());
    let dir2 = gray_pngs(d.path(), "in2", &[("x.png", 9, 7)]);
    image::GrayImage::from_fn(9, 7, |x, _| image::Luma([x as u8 * 20])).save(dir2.join("x.tif")).unwrap();
    let o = ten(&["enhance", s(&dir2), "-o", s(&out), "--weights", s(&w), "--colormap", "inferno"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("x.inferno.png"), "{}", stderr(&o));
    // Without side pictures the two are apart (x.png, x.tif) and both are written.
    let o = ten(&["enhance", s(&dir2), "-o", s(&out), "--weights", s(&w)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&out), ["x.png", "x.tif"]);
}

#[test]
fn a_file_ten_cannot_name_by_extension_collides_with_its_png_twin() {
    let d = tempfile::tempdir().unwrap();
    let dir = gray_pngs(d.path(), "in", &[("x.png", 9, 7)]);
    // An input given by name with an extension ten does not write (a PNG under another name)
    // is written as STEM.png: the same name as x.png's output.
    std::fs::copy(dir.join("x.png"), dir.join("x.bin")).unwrap();
    let out = d.path().join("out");
    let o = ten(&["enhance", s(&dir.join("x.png")), s(&dir.join("x.bin")), "-o", s(&out), "--method", "bicubic", "--overwrite"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn a_collision_across_shards_is_refused_by_every_shard() {
    let d = tempfile::tempdir().unwrap();
    let a = gray_pngs(d.path(), "a", &[("x.png", 9, 7)]);
    let b = gray_pngs(d.path(), "b", &[("x.png", 11, 5)]);
    let out = d.path().join("out");
    // a/x.png and b/x.png hash apart (their paths relative to their folders are both x.png, so
    // they may also land in one shard): whatever the split, each task refuses.
    for shard in ["0/2", "1/2"] {
        let o = ten(&["enhance", s(&a), s(&b), "-o", s(&out), "--method", "bicubic", "--scale", "2", "--shard", shard]);
        assert_eq!(o.status.code(), Some(2), "shard {shard}: {}", stderr(&o));
        assert!(!out.exists(), "shard {shard}: nothing written");
    }
}
