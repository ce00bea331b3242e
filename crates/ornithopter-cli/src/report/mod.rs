//! The reproduced report: its chapters (one module each, drawing the figures and writing
//! their data into the report's folder) and the `index.html` that shows them.

pub mod body3d;
pub mod control;
pub mod lab;
pub mod sagittal;
pub mod truth;
pub mod viewer3d;

/// One figure of the reproduced report.
#[derive(Debug, Clone)]
pub struct FigureEntry {
    /// The report's figure number, e.g. "3.1" or "4.5".
    pub id: String,
    /// Short title.
    pub title: String,
    /// Caption shown under the figure in `index.html`.
    pub caption: String,
    /// File stem relative to the output folder; `{stem}.svg` and `{stem}.png` exist.
    pub stem: String,
    /// CSV files (relative to the output folder) holding the figure's data.
    pub csv: Vec<String>,
}

/// File stem of Figure `id` in a report's folder: `fig` and the number with `_` for `.`
/// (`3.1` -> `fig3_1`, `3D.2` -> `fig3d_2`, `C.2` -> `figC_2`). Every figure of
/// `reproduce` is named by this one rule.
pub fn figure_stem(id: &str) -> String {
    let (chapter, n) = id.split_once('.').unwrap_or((id, ""));
    // "3D" is written "3d", as the 3-D figures always were; letters alone stay capital.
    let chapter = if chapter.starts_with(|c: char| c.is_ascii_digit()) {
        chapter.to_ascii_lowercase()
    } else {
        chapter.to_string()
    };
    if n.is_empty() {
        format!("fig{chapter}")
    } else {
        format!("fig{chapter}_{n}")
    }
}

/// Draws a one-panel line figure `fig{id}` (title "Figure {id}: {title}", footnote
/// `note`, axis labels `(x, y)`) into `out` and returns its entry, with `csv` as its data.
#[allow(clippy::too_many_arguments)]
pub fn line_figure(
    out: &std::path::Path,
    note: &str,
    id: &str,
    title: &str,
    caption: &str,
    (x, y): (&str, &str),
    series: Vec<crate::plot::Series>,
    csv: &str,
) -> anyhow::Result<FigureEntry> {
    let p = crate::plot::LinePlot {
        x_label: x.into(),
        y_label: y.into(),
        series,
        ..crate::plot::LinePlot::default()
    };
    figure(out, note, id, (title, caption), vec![p], csv)
}

/// Draws Figure `id` (title "Figure {id}: {title}", footnote `note`) into `out`: one line
/// plot, or several stacked as panels of one figure, and returns its entry with `csv`
/// as its data.
pub fn figure(
    out: &std::path::Path,
    note: &str,
    id: &str,
    (title, caption): (&str, &str),
    mut panels: Vec<crate::plot::LinePlot>,
    csv: &str,
) -> anyhow::Result<FigureEntry> {
    use anyhow::Context as _;
    let stem = figure_stem(id);
    let full_title = format!("Figure {id}: {title}");
    let path = out.join(&stem);
    if panels.len() == 1 {
        let mut p = panels.remove(0);
        p.title = full_title;
        p.note = Some(note.into());
        crate::plot::write_line_plot(&p, &path)
    } else {
        let p = crate::plot::PanelPlot {
            title: full_title,
            panels,
            note: Some(note.into()),
        };
        crate::plot::write_panel_plot(&p, &path)
    }
    .with_context(|| format!("Figure {id}"))?;
    Ok(FigureEntry {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        stem,
        csv: vec![csv.into()],
    })
}

/// How a report names its model file: the bundled one by its place in the source tree,
/// another by its file name only, so no machine path ends up in a shared report.
pub fn model_label(m: &ornithopter::pipeline::LoadedModel) -> String {
    let p = m.path.to_string_lossy();
    match p.strip_prefix(ornithopter::formats::io::BUNDLED_PREFIX) {
        Some(rest) => format!("bundled {rest}"),
        None => m
            .path
            .file_name()
            .map_or_else(|| p.to_string(), |n| n.to_string_lossy().into_owned()),
    }
}

/// The `index.html` that shows every figure with its caption and data, and extra HTML
/// sections (e.g. the interactive 3-D view) after the figures. The page's
/// Content-Security-Policy forbids any network access.
pub fn index_html(
    m: &ornithopter::pipeline::LoadedModel,
    figs: &[FigureEntry],
    sections: &[String],
) -> String {
    let mut s = String::from("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    s.push_str(&crate::report::viewer3d::csp_meta());
    s.push_str(
        "<title>ornithopter: reproduced studies</title>\n<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em}figure{margin:2em 0;border-top:1px solid #ccc;padding-top:1em}img{max-width:100%}figcaption{margin-top:.5em}.warn{background:#fff3cd;padding:.7em;border:1px solid #e0c060}</style></head><body>\n",
    );
    s.push_str("<h1>Flight Simulation of an Ornithopter: reproduced studies</h1>\n");
    s.push_str("<p>After C. Rose and R. S. Fearing, <i>Flight Simulation of an Ornithopter</i>, UC Berkeley EECS-2013-60 (2013). Produced by <code>ornithopter reproduce</code>. Numbers: <a href=\"summary.json\">summary.json</a>.</p>\n");
    s.push_str(&format!(
        "<p>Model: <b>{}</b> ({})</p>\n",
        crate::html::escape(&m.name),
        crate::html::escape(&model_label(m))
    ));
    if m.reconstructed {
        s.push_str("<p class=\"warn\"><b>Reconstructed data.</b> The report's measurements are not public; every figure here is computed from the bundled <i>reconstructed</i> H2Bird data set (documented generator: docs/data.md), not from the report's measurements.</p>\n");
    }
    for f in figs {
        let links: Vec<String> = f
            .csv
            .iter()
            .map(|c| format!("<a href=\"{0}\">{0}</a>", crate::html::escape(c)))
            .collect();
        s.push_str(&format!(
            "<figure id=\"fig{id}\"><img src=\"{stem}.svg\" alt=\"Figure {id}: {title}\"><figcaption><b>Figure {id}.</b> {cap} <br><small>Data: {links} &middot; <a href=\"{stem}.png\">PNG</a></small></figcaption></figure>\n",
            id = crate::html::escape(&f.id),
            stem = crate::html::escape(&f.stem),
            title = crate::html::escape(&f.title),
            cap = crate::html::escape(&f.caption),
            links = links.join(", ")
        ));
    }
    for sec in sections {
        s.push_str(sec);
    }
    s.push_str("</body></html>\n");
    s
}
