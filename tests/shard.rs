//! Shards for job arrays (`--shard INDEX/COUNT | auto | auto/COUNT`, `ten::io::shard`) and the
//! manifest (`--manifest`): the partition covers every input exactly once and keeps every input
//! in its shard when others are added; Slurm arrays that start above 0 or step, and Kubernetes
//! Indexed Jobs, give the right index; missing or inconsistent variables are clear errors; four
//! array tasks of the binary enhance each input once, report their share, and their manifests
//! together list every input once with the hashes of the files written.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::cli::{bin, gray_png, s, stderr, weights};
use ten::io::shard::{shard_of, Shard, Source, COUNT_ENV};

fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
    let m: BTreeMap<String, String> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    move |k| m.get(k).cloned()
}

#[test]
fn shards_partition_exactly_and_stay_put_when_inputs_are_added() {
    let names: Vec<PathBuf> = (0..200).map(|i| PathBuf::from(format!("day{}/frame{i:05}.png", i % 3))).collect();
    for count in [1, 2, 3, 4, 7] {
        let mut seen = vec![0; names.len()];
        for index in 0..count {
            let sh = Shard { index, count, source: Source::Given };
            for (k, n) in names.iter().enumerate() {
                seen[k] += usize::from(sh.takes(n));
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "count {count}: an input in {:?} shards", seen.iter().find(|&&c| c != 1));
    }
    // Shares are even on average: 200 inputs over 4 shards, each within 30 % of 50.
    let mut sizes = [0; 4];
    for n in &names {
        sizes[shard_of(n, 4)] += 1;
    }
    assert!(sizes.iter().all(|&k| (35..=65).contains(&k)), "{sizes:?}");
    // Adding inputs (and removing some) moves none of the others.
    let before: Vec<usize> = names.iter().map(|n| shard_of(n, 4)).collect();
    let mut more = names.clone();
    more.extend((0..50).map(|i| PathBuf::from(format!("late/frame{i}.png"))));
    more.remove(17);
    for (n, b) in names.iter().zip(&before) {
        if more.contains(n) {
            assert_eq!(shard_of(n, 4), *b, "{n:?} moved");
        }
    }
}

#[test]
fn shard_indices_come_from_slurm_and_kubernetes() {
    let none = env(&[]);
    assert_eq!(Shard::parse("2/5", &none).unwrap(), Shard { index: 2, count: 5, source: Source::Given });
    for bad in ["5/5", "1/0", "x", "", "auto/0x", "-1/3"] {
        assert!(Shard::parse(bad, &none).is_err(), "{bad:?}");
    }
    // --array=0-3: task 2 of 4.
    let slurm = |id: &str, min: &str, step: &str, count: &str| {
        let mut v = vec![("SLURM_ARRAY_TASK_ID", id), ("SLURM_ARRAY_TASK_MIN", min), ("SLURM_ARRAY_TASK_COUNT", count)];
        if !step.is_empty() {
            v.push(("SLURM_ARRAY_TASK_STEP", step));
        }
        Shard::parse("auto", env(&v))
    };
    assert_eq!(slurm("2", "0", "", "4").unwrap(), Shard { index: 2, count: 4, source: Source::Slurm });
    // --array=1-7:2 (tasks 1, 3, 5, 7): task 5 is index 2 of 4.
    assert_eq!(slurm("5", "1", "2", "4").unwrap(), Shard { index: 2, count: 4, source: Source::Slurm });
    // --array=10-13: 13 is index 3.
    assert_eq!(slurm("13", "10", "1", "4").unwrap().index, 3);
    // Not one of the array's tasks.
    for (id, min, step, count) in [("4", "1", "2", "4"), ("9", "1", "2", "4"), ("0", "1", "1", "4")] {
        let e = slurm(id, min, step, count).unwrap_err().to_string();
        assert!(e.contains("array task") && e.contains("INDEX/COUNT"), "{e}");
    }
    let e = Shard::parse("auto", env(&[("SLURM_ARRAY_TASK_ID", "1")])).unwrap_err().to_string();
    assert!(e.contains("SLURM_ARRAY_TASK_COUNT"), "{e}");
    // Kubernetes: the index from the job, the count from the flag or the variable.
    let k8s = env(&[("JOB_COMPLETION_INDEX", "3")]);
    assert_eq!(Shard::parse("auto/8", &k8s).unwrap(), Shard { index: 3, count: 8, source: Source::Kubernetes });
    let e = Shard::parse("auto", &k8s).unwrap_err().to_string();
    assert!(e.contains(COUNT_ENV) && e.contains("auto/COUNT"), "{e}");
    let with_count = env(&[("JOB_COMPLETION_INDEX", "3"), (COUNT_ENV, "4")]);
    assert_eq!(Shard::parse("auto", &with_count).unwrap().count, 4);
    assert!(Shard::parse("auto/3", &k8s).is_err(), "index 3 of 3");
    // Neither scheduler.
    let e = Shard::parse("auto", &none).unwrap_err().to_string();
    assert!(e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"), "{e}");
}

fn images(dir: &Path, n: usize) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    (0..n)
        .map(|i| {
            let p = dir.join(format!("f{i:02}.png"));
            gray_png(&p, 9 + i as u32, 7);
            p
        })
        .collect()
}

#[test]
fn four_array_tasks_enhance_every_input_once_and_their_manifests_list_it() {
    let d = tempfile::tempdir().unwrap();
    let w = weights(d.path(), 2);
    let indir = d.path().join("in");
    let inputs = images(&indir, 11);
    let outdir = d.path().join("out");
    let mut done = Vec::new();
    let mut listed = Vec::new();
    // --array=1-7:2, as `sbatch --array=1-7:2` sets the variables.
    for id in [1, 3, 5, 7] {
        let manifest = d.path().join(format!("manifest-{id}.jsonl"));
        let o = bin()
            .args(["enhance", s(&indir), "-o", s(&outdir), "--weights", s(&w), "--device", "cpu", "--shard", "auto", "--json"])
            .args(["--manifest", s(&manifest)])
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_STEP", "2")
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .output()
            .unwrap();
        assert!(o.status.success(), "task {id}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let share = &v["summary"]["shard"];
        assert_eq!(
            (share["index"].as_u64(), share["count"].as_u64(), share["source"].as_str()),
            (Some((id as u64 - 1) / 2), Some(4), Some("slurm"))
        );
        assert_eq!(share["inputs"].as_u64(), Some(v["files"].as_array().unwrap().len() as u64));
        assert_eq!(share["of"].as_u64(), Some(11));
        for f in v["files"].as_array().unwrap() {
            done.push(f["input"].as_str().unwrap().to_string());
        }
        for line in std::fs::read_to_string(&manifest).unwrap_or_default().lines() {
            let r: serde_json::Value = serde_json::from_str(line).unwrap();
            let (input, output) = (PathBuf::from(r["input"].as_str().unwrap()), PathBuf::from(r["output"].as_str().unwrap()));
            assert_eq!(r["input_hash"].as_str().unwrap(), ten::io::manifest::file_hash(&input).unwrap());
            assert_eq!(r["output_hash"].as_str().unwrap(), ten::io::manifest::file_hash(&output).unwrap());
            assert_eq!(r["model_hash"].as_str().unwrap(), ten::io::manifest::model_hash(&ten::Weights::load(&w).unwrap()));
            assert_eq!(r["scale"].as_u64(), Some(2));
            assert!(r["ms"].as_f64().is_some() && r["device"].is_string() && r["model"].is_string(), "{r}");
            listed.push(input.display().to_string());
        }
    }
    let mut all: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    all.sort();
    done.sort();
    listed.sort();
    assert_eq!(done, all, "the four tasks must enhance every input exactly once");
    assert_eq!(listed, all, "the four manifests must list every input exactly once");
    // Without a scheduler, --shard auto is a usage error that names both.
    let o = bin()
        .args(["enhance", s(&indir), "-o", s(&outdir), "--weights", s(&w), "--shard", "auto"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("SLURM_ARRAY_TASK_ID"), "{}", stderr(&o));
}
