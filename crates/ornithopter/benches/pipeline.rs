//! Raw-data pipeline benchmarks: the whole model build from the virtual lab's raw logs
//! (142 force-torque trials, 15 motion-capture flights), per correction, the two
//! campaigns separately, and the lab generating its logs.
//!
//! Run: `cargo bench -p ornithopter --bench pipeline`. Results: docs/performance.md.

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::OnceLock;

use ornithopter::pipeline::mocap::process_campaign;

use ornithopter::analysis::calibrate::CorrectionMethod;
use ornithopter::lab::lab_files::write_lab;
use ornithopter::lab::virtual_lab::run_lab;
use ornithopter::lab::virtual_lab::VirtualLab;
use ornithopter::pipeline::mocap::MocapProcessing;
use ornithopter::pipeline::model_build::build_model;
use ornithopter::pipeline::model_build::BuildOptions;
use ornithopter::pipeline::wind_tunnel::ingest_campaign;

fn main() {
    divan::main();
}

fn logs() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("ornithopter-bench-{}", std::process::id()));
        let lab = VirtualLab::h2bird();
        write_lab(&d, &run_lab(&lab), lab.seed).expect("lab logs");
        d
    })
}

#[divan::bench(args = ["report", "calibrated"], sample_count = 20)]
fn build_from_raw_logs(method: &str) {
    let m = if method == "report" {
        CorrectionMethod::Report
    } else {
        CorrectionMethod::Calibrated
    };
    let d = logs();
    black_box(
        build_model(
            &d.join("wind_tunnel"),
            &d.join("free_flight"),
            &BuildOptions::h2bird(m),
        )
        .expect("build"),
    );
}

#[divan::bench(sample_count = 20)]
fn ingest_wind_tunnel() {
    black_box(ingest_campaign(&logs().join("wind_tunnel")).expect("ingest"));
}

#[divan::bench(sample_count = 20)]
fn process_free_flight() {
    black_box(
        process_campaign(&logs().join("free_flight"), &MocapProcessing::default())
            .expect("process"),
    );
}

#[divan::bench(sample_count = 20)]
fn lab_generate_in_memory() {
    black_box(run_lab(&VirtualLab::h2bird()));
}
