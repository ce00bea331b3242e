//! The reproduced report: its chapters (one module each, drawing the figures and writing
//! their data into the report's folder) and the `index.html` that shows them.

pub mod body3d;
pub mod control;
pub mod lab;
pub mod sagittal;
pub mod truth;
pub mod uncertainty;
pub mod viewer3d;
pub mod yaw;

pub use ornithopter::studies::reproduce::index::{figure_stem, FigureEntry};

/// Draws Figure `id` (title "Figure {id}: {title}", footnote `note`) into `out`: one line
/// plot, or several stacked as panels of one figure, and returns its entry (no data yet).
fn draw(
    out: &std::path::Path,
    note: Option<&str>,
    id: &str,
    (title, caption): (&str, &str),
    mut panels: Vec<crate::plot::LinePlot>,
) -> anyhow::Result<FigureEntry> {
    use anyhow::Context as _;
    let stem = figure_stem(id);
    let full_title = format!("Figure {id}: {title}");
    let path = out.join(&stem);
    if panels.len() == 1 {
        let mut p = panels.remove(0);
        p.title = full_title;
        p.note = note.map(str::to_string);
        crate::plot::write_line_plot(&p, &path)
    } else {
        let p = crate::plot::PanelPlot {
            title: full_title,
            panels,
            note: note.map(str::to_string),
        };
        crate::plot::write_panel_plot(&p, &path)
    }
    .with_context(|| format!("Figure {id}"))?;
    Ok(FigureEntry {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        stem,
        csv: Vec::new(),
    })
}

/// The figures of one chapter as they are drawn into the report's folder: each figure's
/// files staged in the output set, its entry kept for `index.html`, every figure with the
/// chapter's footnote (the data set's label, `None` for a user's own measured model).
pub struct Figures<'a> {
    /// The report's folder.
    pub out: &'a std::path::Path,
    /// Footnote of every figure.
    pub note: Option<String>,
    /// The entries, in the order drawn.
    pub list: Vec<FigureEntry>,
}

impl<'a> Figures<'a> {
    /// No figures yet, into `out`, with footnote `note`.
    pub fn new(out: &'a std::path::Path, note: Option<&str>) -> Self {
        Figures {
            out,
            note: note.map(str::to_string),
            list: Vec::new(),
        }
    }

    /// Figure `id`: one line plot, or several stacked as panels, titled "Figure {id}:
    /// {title}", with `csv` as its data.
    pub fn panels(
        &mut self,
        id: &str,
        (title, caption): (&str, &str),
        panels: Vec<crate::plot::LinePlot>,
        csv: Vec<String>,
    ) -> anyhow::Result<()> {
        let mut f = draw(self.out, self.note.as_deref(), id, (title, caption), panels)?;
        f.csv = csv;
        self.list.push(f);
        Ok(())
    }

    /// Figure `id`: one line plot of `series` against axes `(x, y)`, with `csv` as its data.
    #[allow(clippy::too_many_arguments)]
    pub fn line(
        &mut self,
        id: &str,
        title: &str,
        caption: &str,
        x: &str,
        y: &str,
        series: Vec<crate::plot::Series>,
        csv: &str,
    ) -> anyhow::Result<()> {
        let p = crate::plot::LinePlot {
            x_label: x.into(),
            y_label: y.into(),
            series,
            ..crate::plot::LinePlot::default()
        };
        self.panels(id, (title, caption), vec![p], vec![csv.into()])
    }

    /// Figure `id`: the line plot `plot` as given (its title and note set here), with
    /// `csv` as its data.
    pub fn plot(
        &mut self,
        id: &str,
        title: &str,
        caption: &str,
        plot: crate::plot::LinePlot,
        csv: Vec<String>,
    ) -> anyhow::Result<()> {
        self.panels(id, (title, caption), vec![plot], csv)
    }

    /// Figure `id`: a 3-D surface, with `csv` as its data.
    pub fn surface(
        &mut self,
        id: &str,
        title: &str,
        caption: &str,
        mut plot: crate::plot::SurfacePlot,
        csv: Vec<String>,
    ) -> anyhow::Result<()> {
        use anyhow::Context as _;
        let stem = figure_stem(id);
        plot.title = format!("Figure {id}: {title}");
        plot.note = self.note.clone();
        crate::plot::write_surface_plot(&plot, &self.out.join(&stem))
            .with_context(|| format!("Figure {id}"))?;
        self.list.push(FigureEntry {
            id: id.into(),
            title: title.into(),
            caption: caption.into(),
            stem,
            csv,
        });
        Ok(())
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
        crate::html::escape(&ornithopter::studies::reproduce::index::model_label(m))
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
