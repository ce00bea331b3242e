//! End-to-end tests of `--shard i/n` and `merge-shards` (docs/distributed.md): the merged
//! shards are the unsharded command's files byte for byte, for 1, 2 and 3 shards on 1
//! and 2 threads, and every malformed split or mismatched shard is refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("runs")
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let o = run_in(dir, args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn refused(dir: &Path, args: &[&str]) -> String {
    let o = run_in(dir, args);
    assert!(!o.status.success(), "{args:?} was accepted");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-shard-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn same_files(dir: &Path, whole: &str, merged: &str, suffixes: &[&str]) {
    for s in suffixes {
        let a = std::fs::read(dir.join(format!("{whole}{s}"))).unwrap();
        let b = std::fs::read(dir.join(format!("{merged}{s}"))).unwrap();
        assert!(a == b, "{merged}{s} differs from {whole}{s}");
    }
}

/// Runs `study` whole on one thread, then in 1, 2 and 3 shards (alternating 1 and 2
/// threads, shards given to the merge in reverse order), and compares every file.
fn check_study(tag: &str, study: &[&str], suffixes: &[&str]) {
    let d = scratch(tag);
    let with = |extra: &[&str]| -> Vec<String> {
        study
            .iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
    };
    // `yaw reachable` has no --threads (it is deterministic without a seed).
    let threaded = !(study[0] == "yaw" && study[1] == "reachable");
    let mut args = with(&["--out", "whole.csv"]);
    if threaded {
        args.extend(["--threads".to_string(), "1".to_string()]);
    }
    ok(&d, &args.iter().map(String::as_str).collect::<Vec<_>>());
    for n in 1..=3 {
        let mut shards = Vec::new();
        for i in 0..n {
            let threads = if (i + n) % 2 == 0 { "1" } else { "2" };
            let spec = format!("{i}/{n}");
            let out = format!("s{n}_{i}.csv");
            let mut a = with(&["--shard", &spec, "--out", &out]);
            if threaded {
                a.extend(["--threads".to_string(), threads.to_string()]);
            }
            ok(&d, &a.iter().map(String::as_str).collect::<Vec<_>>());
            let text = std::fs::read_to_string(d.join(&out)).unwrap();
            assert!(text.starts_with("cell_index,"), "{text}");
            assert!(d.join(format!("{out}.json")).exists());
            shards.push(out);
        }
        shards.reverse();
        let merged = format!("merged{n}.csv");
        let mut m = vec!["merge-shards", "--out", &merged];
        m.extend(shards.iter().map(String::as_str));
        ok(&d, &m);
        same_files(&d, "whole", &format!("merged{n}"), suffixes);
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_yaw_montecarlo_merged_shards_equal_the_single_run_byte_for_byte() {
    check_study(
        "yaw-mc",
        &[
            "yaw",
            "montecarlo",
            "--grid-m",
            "0.3",
            "--trials",
            "3",
            "--seed",
            "11",
        ],
        &[".csv", ".svg", ".png"],
    );
}

#[test]
fn val_yaw_reachable_merged_shards_equal_the_single_run_byte_for_byte() {
    check_study(
        "yaw-reach",
        &["yaw", "reachable", "--grid-m", "0.25"],
        &[".csv", ".svg", ".png"],
    );
}

#[test]
fn val_window3d_maps_merged_shards_equal_the_single_run_byte_for_byte() {
    check_study(
        "w3d-pos",
        &["window3d", "montecarlo", "--grid-m", "0.6", "--trials", "2"],
        &[".csv", ".json", ".svg", ".png", "_2d.svg", "_2d.png"],
    );
    check_study(
        "w3d-height",
        &[
            "window3d",
            "montecarlo",
            "--map",
            "height",
            "--grid-m",
            "0.6",
            "--trials",
            "2",
        ],
        &[".csv", ".json", ".svg", ".png"],
    );
}

#[test]
fn regress_malformed_shard_specs_are_refused_with_the_flag_and_nothing_written() {
    let d = scratch("bad-spec");
    let base = ["yaw", "montecarlo", "--grid-m", "0.3", "--trials", "2"];
    for (spec, says) in [
        (
            "3/2",
            "--shard 3/2: the index must be below the number of shards",
        ),
        ("2/2", "numbered 0 to 1"),
        (
            "0/0",
            "--shard 0/0: the number of shards must be at least 1",
        ),
        ("a/b", "--shard `a/b`: expected i/n"),
        ("1/2/3", "expected i/n"),
        ("1", "expected i/n"),
        ("", "expected i/n"),
        ("0/100001", "at most 100000 shards"),
        ("0/78", "the study has only 77 cells, so at most 77 shards"),
    ] {
        let mut a = base.to_vec();
        a.extend(["--shard", spec, "--out", "x.csv"]);
        let e = refused(&d, &a);
        assert!(e.contains(says), "{spec}: {e}");
    }
    // A shard of the 3-D map, too.
    let e = refused(
        &d,
        &[
            "window3d",
            "montecarlo",
            "--grid-m",
            "0.6",
            "--trials",
            "1",
            "--shard",
            "5/4",
            "--out",
            "x.csv",
        ],
    );
    assert!(e.contains("--shard 5/4"), "{e}");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0, "nothing written");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_merge_refuses_shards_that_do_not_belong_together() {
    let d = scratch("bad-merge");
    let mc = |extra: &[&str]| {
        let mut a = vec!["yaw", "montecarlo", "--grid-m", "0.3"];
        if !extra.contains(&"--trials") {
            a.extend(["--trials", "2"]);
        }
        a.extend(extra);
        ok(&d, &a);
    };
    mc(&["--shard", "0/2", "--out", "a0.csv"]);
    mc(&["--shard", "1/2", "--out", "a1.csv"]);
    mc(&["--seed", "5", "--shard", "1/2", "--out", "seed1.csv"]);
    mc(&["--trials", "3", "--shard", "1/2", "--out", "trials1.csv"]);
    mc(&[
        "--set",
        "camera.hfov_deg=50",
        "--shard",
        "1/2",
        "--out",
        "fov1.csv",
    ]);
    mc(&["--shard", "1/3", "--out", "c1.csv"]);
    mc(&["--out", "whole.csv"]);
    ok(
        &d,
        &[
            "yaw",
            "reachable",
            "--grid-m",
            "0.3",
            "--shard",
            "1/2",
            "--out",
            "r1.csv",
        ],
    );
    let merge = |files: &[&str]| {
        let mut a = vec!["merge-shards", "--out", "m.csv"];
        a.extend(files);
        refused(&d, &a)
    };
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["a0.csv", "seed1.csv"], "differ in shard.settings.seed"),
        (
            vec!["a0.csv", "fov1.csv"],
            "differ in shard.settings.scenario.camera.hfov_deg",
        ),
        (
            vec!["a0.csv", "trials1.csv"],
            "differ in shard.settings.trials",
        ),
        (vec!["a0.csv"], "shard 1/2 missing"),
        (
            vec!["a0.csv", "a0.csv", "a1.csv"],
            "shard 0/2 is given twice",
        ),
        (vec!["a0.csv", "c1.csv"], "shard.count 3 but"),
        (vec!["a0.csv", "r1.csv"], "not of one study"),
        (
            vec!["whole.csv"],
            "only files written with --shard can be merged",
        ),
        (vec!["a0.csv.json"], "a shard file"),
    ];
    for (files, says) in cases {
        let e = merge(&files);
        assert!(e.contains(says), "{files:?}: {e}");
    }
    // Edited rows, a truncated file, a row moved to the wrong shard, a sidecar that lies.
    let a1 = std::fs::read_to_string(d.join("a1.csv")).unwrap();
    let side = std::fs::read_to_string(d.join("a1.csv.json")).unwrap();
    let lines: Vec<&str> = a1.lines().collect();
    let variants: Vec<(String, String, &str)> = vec![
        (
            a1.replacen(",2,", ",1,", 1),
            side.clone(),
            "does not match the study it names",
        ),
        (
            lines[..5].join("\n") + "\n",
            side.clone(),
            "truncated file?",
        ),
        (
            a1.replacen("\n1,", "\n2,", 1),
            side.clone(),
            "cell_index 2, expected 1",
        ),
        (
            a1.replacen("cell_index,x_m", "cell_index,x", 1),
            side.clone(),
            "expected the header",
        ),
        (
            a1.clone(),
            side.replace("\"rows\": 38", "\"rows\": 37"),
            "says 37 rows, but shard 1/2 of 77 units holds 38",
        ),
        (
            a1.clone(),
            side.replace("\"format\": \"ornithopter-shard\"", "\"format\": \"x\""),
            "expected shard.format",
        ),
        (a1.clone(), "{".into(), "not valid JSON"),
        (
            a1.clone(),
            side.replace("\"units\": 77", "\"units\": 18446744073709551615")
                .replace("\"rows\": 38", "\"rows\": 9223372036854775808"),
            "not of one split",
        ),
    ];
    for (k, (csv, json, says)) in variants.into_iter().enumerate() {
        let name = format!("e{k}.csv");
        std::fs::write(d.join(&name), csv).unwrap();
        std::fs::write(d.join(format!("{name}.json")), json).unwrap();
        let e = merge(&["a0.csv", &name]);
        assert!(e.contains(says), "variant {k}: {e}");
    }
    // A lone shard whose sidecar claims 1e18 cells: refused from the file, no allocation.
    mc(&["--shard", "0/1", "--out", "one.csv"]);
    let side = std::fs::read_to_string(d.join("one.csv.json")).unwrap();
    std::fs::write(
        d.join("one.csv.json"),
        side.replace("\"units\": 77", "\"units\": 1000000000000000000")
            .replace("\"rows\": 77", "\"rows\": 1000000000000000000"),
    )
    .unwrap();
    let e = merge(&["one.csv"]);
    assert!(e.contains("ends after 77 rows"), "{e}");
    let e = refused(&d, &["merge-shards", "--out", "a0.csv", "a0.csv", "a1.csv"]);
    assert!(e.contains("is one of the shard files"), "{e}");
    assert!(!d.join("m.csv").exists() && !d.join("m.svg").exists());
    // The genuine pair still merges into the single run.
    ok(&d, &["merge-shards", "--out", "m.csv", "a1.csv", "a0.csv"]);
    same_files(&d, "whole", "m", &[".csv", ".svg", ".png"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_window3d_protocols_merged_shards_print_the_single_run_summary() {
    let d = scratch("protocols");
    let base = [
        "window3d",
        "protocols",
        "--repeats",
        "2",
        "--front-launches",
        "4",
    ];
    for format in ["text", "json"] {
        let mut whole_args = base.to_vec();
        whole_args.extend(["--format", format]);
        let whole = ok(&d, &whole_args);
        for n in 1..=3 {
            let mut files = Vec::new();
            for i in 0..n {
                let spec = format!("{i}/{n}");
                let out = format!("p{format}{n}_{i}.csv");
                let mut a = whole_args.clone();
                a.extend(["--shard", &spec, "--out", &out]);
                ok(&d, &a);
                files.push(out);
            }
            files.reverse();
            let mut m = vec!["merge-shards"];
            m.extend(files.iter().map(String::as_str));
            assert_eq!(ok(&d, &m), whole, "{format}, {n} shards");
        }
    }
    let mut a = base.to_vec();
    a.extend(["--out", "x.csv"]);
    assert!(refused(&d, &a).contains("--out does nothing without --shard"));
    let mut a = base.to_vec();
    a.extend(["--shard", "0/2"]);
    assert!(refused(&d, &a).contains("--shard needs --out"));
    let mut a = base.to_vec();
    a.extend(["--shard", "0/500", "--out", "x.csv"]);
    assert!(refused(&d, &a).contains("the study has only 128 launches"));
    let e = refused(
        &d,
        &[
            "merge-shards",
            "--out",
            "m.csv",
            "ptext2_0.csv",
            "ptext2_1.csv",
        ],
    );
    assert!(e.contains("--out does nothing when merging"), "{e}");
    ok(
        &d,
        &[
            "yaw",
            "montecarlo",
            "--grid-m",
            "0.5",
            "--trials",
            "1",
            "--shard",
            "0/1",
            "--out",
            "y.csv",
        ],
    );
    let e = refused(&d, &["merge-shards", "y.csv"]);
    assert!(e.contains("--out is needed"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_window3d_shards_of_different_arithmetic_are_not_merged() {
    let d = scratch("arith");
    let mc = |extra: &[&str]| {
        let mut a = vec!["window3d", "montecarlo", "--grid-m", "0.6", "--trials", "1"];
        a.extend(extra);
        ok(&d, &a);
    };
    mc(&["--math", "exact", "--shard", "0/2", "--out", "x0.csv"]);
    mc(&["--math", "exact", "--shard", "1/2", "--out", "x1.csv"]);
    mc(&["--math", "baseline", "--shard", "1/2", "--out", "b1.csv"]);
    let side = std::fs::read_to_string(d.join("x0.csv.json")).unwrap();
    assert!(side.contains("\"arithmetic\": \"exact\""), "{side}");
    let e = refused(&d, &["merge-shards", "--out", "m.csv", "x0.csv", "b1.csv"]);
    assert!(e.contains("differ in shard.settings.arithmetic"), "{e}");
    assert!(!d.join("m.csv").exists());
    mc(&["--math", "exact", "--out", "whole.csv"]);
    ok(&d, &["merge-shards", "--out", "m.csv", "x0.csv", "x1.csv"]);
    same_files(&d, "whole", "m", &[".csv"]);
    let _ = std::fs::remove_dir_all(&d);
}
