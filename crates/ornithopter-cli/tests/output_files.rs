//! All-or-nothing output, output paths of every kind, bounded reads, broken pipes, and
//! files a user can open as they are: end-to-end tests of the built binary.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ornithopter"))
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    bin().current_dir(dir).args(args).output().expect("runs")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ornithopter-out-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Every file under `dir` (relative path, including hidden ones) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            let t = std::fs::symlink_metadata(&p).unwrap().file_type();
            if t.is_dir() {
                out.insert(p.strip_prefix(root).unwrap().join(""), Vec::new());
                walk(root, &p, out);
            } else if t.is_file() {
                out.insert(
                    p.strip_prefix(root).unwrap().into(),
                    std::fs::read(&p).unwrap(),
                );
            } else {
                out.insert(p.strip_prefix(root).unwrap().into(), b"<special>".to_vec());
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

fn hidden_entries(dir: &Path) -> Vec<String> {
    snapshot(dir)
        .keys()
        .map(|p| p.display().to_string())
        .filter(|p| p.split('/').any(|c| c.starts_with('.')))
        .collect()
}

#[test]
fn regress_a_failing_command_leaves_its_folder_byte_identical() {
    let d = scratch("fail");
    std::fs::create_dir_all(d.join("out")).unwrap();
    std::fs::write(d.join("out/flight.csv"), b"old data\n").unwrap();
    std::fs::write(d.join("out/flight.svg"), b"old picture").unwrap();
    let before = snapshot(&d);
    // The plot fails after the CSV has been produced: nothing may be written.
    let o = run_in(
        &d,
        &[
            "yaw",
            "simulate",
            "--set",
            "window.plane_y_m=inf",
            "--out",
            "out/flight.csv",
        ],
    );
    assert!(!o.status.success());
    assert_eq!(snapshot(&d), before, "the folder changed: {}", stderr(&o));
    // A failure in a folder that does not exist yet leaves no folder behind either.
    let o = run_in(
        &d,
        &[
            "yaw",
            "simulate",
            "--set",
            "window.plane_y_m=inf",
            "--out",
            "new/deeper/flight.csv",
        ],
    );
    assert!(!o.status.success());
    assert_eq!(snapshot(&d), before);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_an_output_path_of_the_wrong_kind_is_refused_before_work() {
    let d = scratch("kind");
    std::fs::write(d.join("flight.svg"), b"keep").unwrap();
    for args in [
        &["yaw", "simulate", "--out", "flight.svg"][..],
        &["yaw", "reachable", "--grid-m", "0.5", "--out", "r.png"][..],
        &["yaw", "montecarlo", "--trials", "1", "--out", "m"][..],
    ] {
        let o = run_in(&d, args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let e = stderr(&o);
        assert!(e.contains("--out") && e.contains(".csv"), "{args:?}: {e}");
    }
    assert_eq!(std::fs::read(d.join("flight.svg")).unwrap(), b"keep");
    assert_eq!(snapshot(&d).len(), 1);

    // --figure names a stem; a trailing .svg is taken off, and every file is announced.
    let o = run_in(&d, &["yaw", "sysid", "--figure", "fig.svg"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["fig.svg", "fig.png", "fig.csv"] {
        assert!(d.join(f).is_file(), "{f} missing");
        assert!(stdout(&o).contains(f), "{f} not announced: {}", stdout(&o));
    }
    assert!(!d.join("fig.svg.svg").exists());
    // In JSON mode standard output stays JSON and the files are named on standard error.
    let o = run_in(
        &d,
        &["yaw", "sysid", "--format", "json", "--figure", "j/fig4.1"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str::<serde_json::Value>(&stdout(&o)).expect("JSON on stdout");
    for f in ["j/fig4.1.svg", "j/fig4.1.png", "j/fig4.1.csv"] {
        assert!(d.join(f).is_file(), "{f} missing");
        assert!(stderr(&o).contains(f), "{f} not announced");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_symlinks_fifos_dev_null_and_long_names_are_written_as_a_user_expects() {
    let d = scratch("kinds");
    let sim = |out: &str| {
        run_in(
            &d,
            &[
                "simulate",
                "--duty-pct",
                "80",
                "--duration-s",
                "0.5",
                "--out",
                out,
            ],
        )
    };
    // Through a symlink: the target is written, the link stays a link.
    std::fs::create_dir_all(d.join("data")).unwrap();
    std::fs::write(d.join("data/real.csv"), b"old").unwrap();
    std::os::unix::fs::symlink("data/real.csv", d.join("link.csv")).unwrap();
    let o = sim("link.csv");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(d.join("link.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    let text = std::fs::read_to_string(d.join("data/real.csv")).unwrap();
    assert!(text.starts_with("t_s,x_m,z_m,"), "{text:.40}");

    // /dev/null works.
    let o = sim("/dev/null");
    assert!(o.status.success(), "{}", stderr(&o));

    // A FIFO is written directly (a rename would replace it).
    let fifo = d.join("pipe.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let o = sim("pipe.csv");
    assert!(o.status.success(), "{}", stderr(&o));
    let got = reader.join().unwrap();
    assert!(
        got.starts_with("t_s,") && got.lines().count() == 52,
        "{got:.80}"
    );
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo_like());

    // A 250-byte name (the temporary names must stay within NAME_MAX).
    let long = format!("{}.csv", "n".repeat(246));
    assert_eq!(long.len(), 250);
    let o = run_in(&d, &["yaw", "simulate", "--out", &long]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stem = &long[..246];
    for ext in ["csv", "svg", "png"] {
        assert!(d.join(format!("{stem}.{ext}")).is_file());
    }
    assert!(hidden_entries(&d).is_empty(), "{:?}", hidden_entries(&d));
    let _ = std::fs::remove_dir_all(&d);
}

trait FifoLike {
    fn is_fifo_like(&self) -> bool;
}
impl FifoLike for std::fs::FileType {
    fn is_fifo_like(&self) -> bool {
        std::os::unix::fs::FileTypeExt::is_fifo(self)
    }
}

/// Runs `reproduce --sagittal-only --out r` in `d` and sends `signal` after `delay`.
fn interrupted_reproduce(d: &Path, delay: Duration, signal: &str) -> std::process::ExitStatus {
    let mut child = bin()
        .current_dir(d)
        .args(["reproduce", "--sagittal-only", "--out", "r"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(delay);
    let _ = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status();
    child.wait().unwrap()
}

#[test]
fn regress_reproduce_writes_the_whole_report_or_leaves_the_old_one() {
    let d = scratch("repro");
    // A complete report first.
    let o = run_in(&d, &["reproduce", "--sagittal-only", "--out", "r"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("files in r"), "{}", stdout(&o));
    let complete = snapshot(&d.join("r")).len();
    assert!(d.join("r/index.html").is_file() && d.join("r/summary.json").is_file());
    // Mark the old report: a new one replaces the folder as a whole, marker included.
    std::fs::write(d.join("r/old-report-marker"), b"old").unwrap();
    let old = snapshot(&d.join("r"));

    for (ms, signal) in [(50, "-INT"), (300, "-INT"), (600, "-TERM"), (900, "-INT")] {
        let status = interrupted_reproduce(&d, Duration::from_millis(ms), signal);
        let now = snapshot(&d.join("r"));
        if now.contains_key(Path::new("old-report-marker")) {
            assert_eq!(
                now, old,
                "a mix of old and new files after {signal} at {ms} ms"
            );
            assert!(!status.success(), "interrupted but exit {status}");
        } else {
            // The signal came after the swap: the complete new report.
            assert_eq!(now.len(), complete, "incomplete report after {ms} ms");
            assert!(now.contains_key(Path::new("index.html")));
            std::fs::write(d.join("r/old-report-marker"), b"old").unwrap();
        }
        let stray: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "r")
            .collect();
        assert!(
            stray.is_empty(),
            "staging left after {signal} at {ms} ms: {stray:?}"
        );
    }

    // A folder that is not a report is never replaced.
    std::fs::create_dir_all(d.join("mine")).unwrap();
    std::fs::write(d.join("mine/thesis.tex"), b"precious").unwrap();
    let o = run_in(&d, &["reproduce", "--sagittal-only", "--out", "mine"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("not an earlier output"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(d.join("mine/thesis.tex")).unwrap(),
        b"precious"
    );
    assert_eq!(snapshot(&d.join("mine")).len(), 1);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_every_csv_of_reproduce_opens_with_its_header_and_no_machine_path_is_recorded() {
    let d = scratch("csv");
    let o = run_in(&d, &["reproduce", "--out", "r"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let files = snapshot(&d.join("r"));
    let mut csvs = 0;
    for (p, bytes) in &files {
        if p.extension().is_some_and(|e| e == "csv") {
            csvs += 1;
            let text = String::from_utf8_lossy(bytes);
            let first = text.lines().next().unwrap_or("");
            assert!(
                !text.lines().any(|l| l.starts_with('#')),
                "{} has a comment line",
                p.display()
            );
            assert!(
                first.split(',').all(|c| !c.is_empty() && !c.contains(' ')),
                "{}: header `{first}`",
                p.display()
            );
        }
    }
    assert!(csvs > 100, "only {csvs} CSV files");
    // The comparison's errors carry their unit in the column name.
    let cc = String::from_utf8_lossy(&files[Path::new("control_compare.csv")]).into_owned();
    let header = cc.lines().next().unwrap();
    for c in [
        "peak_error_m",
        "peak_error_mps",
        "final_error_m",
        "settle_band_mps",
    ] {
        assert!(header.split(',').any(|h| h == c), "{c} missing: {header}");
    }
    assert!(!header.split(',').any(|h| h == "peak_error"));
    // No machine path: not the folder, not the source tree, not a staging folder.
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .display()
        .to_string();
    for name in ["summary.json", "index.html"] {
        let text = String::from_utf8_lossy(&files[Path::new(name)]).into_owned();
        for bad in [workspace.as_str(), d.to_str().unwrap(), ".staging", "/tmp/"] {
            assert!(!text.contains(bad), "{name} records `{bad}`");
        }
    }
    assert!(hidden_entries(&d).is_empty(), "{:?}", hidden_entries(&d));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn val_the_binary_works_when_copied_elsewhere() {
    let d = scratch("copy");
    let exe = d.join("ornithopter");
    std::fs::copy(env!("CARGO_BIN_EXE_ornithopter"), &exe).unwrap();
    let o = Command::new(&exe)
        .current_dir(&d)
        .args(["trim", "--duty-pct", "85", "--format", "json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!((j["airspeed_mps"].as_f64().unwrap() - 1.3).abs() < 1e-6);
    let o = Command::new(&exe)
        .current_dir(&d)
        .args(["model", "show"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("bundled:data/h2bird/model.toml"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_endless_and_oversized_inputs_are_refused_quickly() {
    let d = scratch("zero");
    let cases: &[&[&str]] = &[
        &["trim", "--duty-pct", "80", "--model", "/dev/zero"],
        &["trim", "--duty-pct", "80", "--model", "/dev/urandom"],
        &[
            "yaw",
            "simulate",
            "--scenario",
            "/dev/zero",
            "--out",
            "a.csv",
        ],
    ];
    for args in cases {
        let o = run_in(&d, args);
        assert!(!o.status.success(), "{args:?}");
        let e = stderr(&o);
        assert!(
            e.contains("/dev/") && e.contains("limit") && e.contains("MiB"),
            "{args:?}: {e}"
        );
    }
    // A table above the limit is refused from its size alone, without reading it.
    let big = d.join("big.csv");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(ornithopter::formats::io::MAX_TABLE_BYTES + 1)
        .unwrap();
    let o = run_in(&d, &["trim", "--duty-pct", "80", "--model", "big.csv"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("limit"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn regress_a_closed_pipe_ends_quietly_and_the_files_are_still_written() {
    let d = scratch("pipe");
    let mut child = bin()
        .current_dir(&d)
        .args([
            "yaw",
            "montecarlo",
            "--grid-m",
            "0.4",
            "--trials",
            "1",
            "--out",
            "x.csv",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before anything is printed
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "exit {status}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for f in ["x.csv", "x.svg", "x.png"] {
        assert!(d.join(f).is_file(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Runs the binary under a file-size limit, as a stand-in for a full disk: every write
/// past the limit fails (EFBIG; SIGXFSZ ignored so the write returns the error).
fn run_with_full_disk(dir: &Path, args: &[&str]) -> Output {
    let mut cmd = Command::new("sh");
    cmd.current_dir(dir).arg("-c").arg(format!(
        "trap '' XFSZ; ulimit -f 64; exec \"{}\" \"$@\"",
        env!("CARGO_BIN_EXE_ornithopter")
    ));
    cmd.arg("ornithopter").args(args);
    cmd.output().expect("runs")
}

#[test]
fn regress_a_full_disk_leaves_no_temporary_file_and_no_partial_output() {
    let d = scratch("full");
    std::fs::write(d.join("keep.csv"), b"old").unwrap();
    let before = snapshot(&d);
    // A streamed CSV larger than the limit (32 KiB): about 400 kB of rows.
    let o = run_with_full_disk(
        &d,
        &[
            "simulate",
            "--duty-pct",
            "80",
            "--duration-s",
            "30",
            "--out",
            "keep.csv",
        ],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("keep.csv"), "{}", stderr(&o));
    assert_eq!(snapshot(&d), before);
    // A report whose figures do not fit: no staging folder, no partial report.
    let o = run_with_full_disk(&d, &["reproduce", "--sagittal-only", "--out", "r"]);
    assert!(!o.status.success());
    assert_eq!(snapshot(&d), before, "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}
