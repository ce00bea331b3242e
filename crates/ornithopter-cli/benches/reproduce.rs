//! The whole `ornithopter reproduce` command, figures and files included.
//!
//! Run: `cargo bench -p ornithopter-cli --bench reproduce`. Results: docs/performance.md.

use std::process::Command;

fn main() {
    divan::main();
}

fn run(extra: &[&str]) {
    let out = std::env::temp_dir().join(format!("ornithopter-bench-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_ornithopter"))
        .arg("reproduce")
        .arg("--out")
        .arg(&out)
        .args(extra)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("runs");
    assert!(status.success());
    let _ = std::fs::remove_dir_all(&out);
}

#[divan::bench(sample_count = 10)]
fn reproduce_sagittal_only() {
    run(&["--sagittal-only"]);
}

#[divan::bench(sample_count = 10)]
fn reproduce_everything() {
    run(&[]);
}
