//! `ornithopter reproduce`: every study of the report, as figures (SVG + PNG), CSV data,
//! `summary.json` and an `index.html` that shows them.

use std::path::{Path, PathBuf};

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use ornithopter::pipeline::model_file::read_free_flight;
use serde_json::json;

use crate::shared::load;

use crate::args::ModelArg;
use crate::plot::RECONSTRUCTED_NOTE;

/// Arguments of `reproduce`.
#[derive(clap::Args, Debug)]
pub struct ReproduceArgs {
    /// Output folder. The report is built in a hidden folder beside it and swapped in at
    /// the end, so the folder holds either the old report or the complete new one. An
    /// existing folder must be empty or an earlier report (it holds summary.json).
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,
    #[command(flatten)]
    pub model: ModelArg,
    /// Only the sagittal-plane studies (Chapters 2 and 3).
    #[arg(long)]
    pub sagittal_only: bool,
}

/// Files under `dir`, recursively.
fn count_files(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |rd| {
        rd.filter_map(|e| e.ok())
            .map(|e| match e.file_type() {
                Ok(t) if t.is_dir() => count_files(&e.path()),
                _ => 1,
            })
            .sum()
    })
}

/// `ornithopter reproduce`.
pub fn run(a: ReproduceArgs) -> Result<()> {
    let m = load(&a.model)?;
    // Everything is written into a staging folder beside `--out`; `main` swaps it in
    // when every study has succeeded.
    let staging = crate::output::stage_dir(&a.out, "summary.json")?;
    let ff = match &m.free_flight {
        Some(ff) => ff.clone(),
        None => {
            let p = PathBuf::from(crate::args::BUNDLED_MODEL).with_file_name("free_flight.csv");
            eprintln!(
                "note: the model names no free-flight table; comparing with the bundled reconstructed one ({})",
                p.display()
            );
            read_free_flight(&p)?
        }
    };
    // One bar over the chapters, with the chapter (and within the sagittal studies the
    // step) as its message; indicatif draws it only on a terminal.
    let chapters: u64 = if a.sagittal_only { 2 } else { 7 };
    let pb = ProgressBar::new(chapters);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:20}] {pos}/{len} {elapsed} {wide_msg}")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_prefix("reproduce");
    pb.enable_steady_tick(std::time::Duration::from_millis(250));
    let mut r = crate::report::sagittal::Report {
        figures: crate::report::Figures::new(
            &staging,
            m.reconstructed.then_some(RECONSTRUCTED_NOTE),
        ),
        pb,
    };
    let summary = crate::report::sagittal::sagittal(&m, &ff, &mut r)?;
    r.pb.inc(1);
    r.pb.set_message("the virtual lab, the pipeline and the validation (Figures L.1 to V.10)");
    let (lab_figures, validation) = crate::report::lab::chapter(&staging)?;
    r.figures.list.extend(lab_figures);
    r.pb.inc(1);
    let mut summary = summary;
    if !a.sagittal_only {
        r.pb.set_message("the yaw plane (Figures 4.1 to 4.5)");
        let (figs, yaw) = crate::report::yaw::reproduce(&staging)?;
        r.figures.list.extend(figs);
        summary["yaw"] = yaw;
        r.pb.inc(1);
    }
    if !a.sagittal_only {
        r.pb.set_message("the controller comparison (Figures C.1 to C.5)");
        let (figs, control) = crate::report::control::reproduce(&m, &staging)?;
        r.figures.list.extend(figs);
        summary["control"] = control;
        r.pb.inc(1);
    }
    if !a.sagittal_only {
        r.pb.set_message("the 3-D body (Figures 3D.1 to 3D.6)");
        let (figs, three_d) = crate::report::body3d::reproduce(&m, &staging)?;
        r.figures.list.extend(figs);
        summary["three_d"] = three_d;
        r.pb.inc(1);
    }
    let mut sections = Vec::new();
    let mut also = String::new();
    if !a.sagittal_only {
        r.pb.set_message("the interactive 3-D view");
        let (section, csv, flights3d) = crate::report::viewer3d::reproduce(&m, &staging)?;
        sections.push(section);
        summary["flights3d"] = flights3d;
        also = format!(", {csv} (the interactive 3-D view's flights)");
        r.pb.inc(1);
    }
    if !a.sagittal_only {
        r.pb.set_message("the blade-element truth (Figures T.1 to T.8)");
        let (figs, truth) = crate::report::truth::reproduce(&staging)?;
        r.figures.list.extend(figs);
        summary["blade_element_truth"] = truth;
        r.pb.inc(1);
    }
    r.pb.finish_and_clear();
    let figure_ids: Vec<&str> = r.figures.list.iter().map(|f| f.id.as_str()).collect();
    summary["figures"] = json!(figure_ids);
    summary["validation"] = validation;
    summary["model"]["path"] = json!(ornithopter::studies::reproduce::index::model_label(&m));
    crate::output::write(
        &staging.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    crate::output::write(
        &staging.join("index.html"),
        crate::report::index_html(&m, &r.figures.list, &sections).as_bytes(),
    )?;
    let files = count_files(&staging);
    crate::output::commit()?;
    println!(
        "wrote {} figures (SVG + PNG), their CSV data{also}, summary.json, index.html and the \
         virtual lab's logs and models (lab/): {files} files in {}",
        r.figures.list.len(),
        a.out.display()
    );
    Ok(())
}
