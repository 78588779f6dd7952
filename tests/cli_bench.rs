//! `ten bench`: the per-layer table, its JSON, one layer alone.

mod common;

use common::cli::*;

#[test]
fn bench_prints_the_per_layer_table() {
    let o = ten(&["bench", "--size", "48x40", "--runs", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    for row in [
        "fma_peak (ceiling)",
        "bicubic",
        "lanczos-2 48x40 -> 36x30",
        "lanczos-2 48x40 -> 36x30 (+io)",
        "area 48x40 -> 36x30",
        "area 48x40 -> 36x30 (+io)",
        "conv2d c1 1->64 7x7",
        "conv2d c2 64->32 5x5",
        "conv2d c3 32->32 3x3",
        "conv2d c4 32->1 3x3",
        "winograd c2 64->32 5x5 F(4,5)",
        "winograd c3 32->32 3x3 F(2,3)",
        "whole forward",
    ] {
        assert!(t.contains(row), "bench table lacks {row}:\n{t}");
    }
}

#[test]
fn bench_json_has_every_row() {
    let o = ten(&["bench", "--size", "40x24", "--runs", "1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let variants = v["conv2d_variants"].as_array().unwrap().len();
    assert_eq!(variants, if v["subgroups"].as_bool().unwrap() { 6 } else { 5 });
    // The ROWS family (ROWS, ROWS2, ROWS8: one output channel per invocation) is timed for c4 only.
    // Winograd at both tile sizes on the 5x5 and 3x3 layers (c2, c3, c4).
    let winograd = 3 * ten::kernels::winograd::TILES.len();
    assert_eq!(
        rows.len(),
        1 + 1 + 4 + 3 * (variants - 3) + variants + winograd + 1,
        "ceiling, bicubic, lanczos and area (kernel, +io each), c1..c3 without the 3 ROWS variants, c4 with all {variants}, {winograd} Winograd rows, whole"
    );
    assert!(v["ceiling_gflops"].as_f64().unwrap() > 0.0 && v["frames_per_second"].as_f64().unwrap() > 0.0);
    assert!(v["peak_rss_mib"].as_f64().unwrap() > 0.0);
}

#[test]
fn bench_layer_times_only_that_layer() {
    let o = ten(&["bench", "--size", "40x24", "--runs", "1", "--json", "--layer", "c4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = v["rows"].as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert!(names.iter().any(|n| n.contains("c4") && n.contains("ROWS")), "{names:?}");
    assert!(!names.iter().any(|n| n.contains("c1") || n.contains("c2") || n.contains("c3")), "{names:?}");
    let o = ten(&["bench", "--size", "40x24", "--layer", "c9"]);
    assert_eq!(o.status.code(), Some(2), "a usage error");
    assert!(stderr(&o).contains("'c9'") && stderr(&o).contains("--layer"), "{}", stderr(&o));
    // --train and --frames time other things: --layer with them is refused, not ignored.
    let o = ten(&["bench", "--train", "--layer", "c1"]);
    assert!(!o.status.success() && stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
}
