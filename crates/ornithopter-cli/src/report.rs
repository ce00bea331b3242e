//! Report assembly: the figure list behind `index.html`.

/// One figure of the reproduced report.
#[derive(Debug, Clone)]
#[allow(dead_code)]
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
