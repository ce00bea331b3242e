//! The index of `reproduce`'s report: each figure's entry (number, title, caption, file
//! stem, data files), the one rule that names a figure's files, how a report names its
//! model and input files, and the tables whose cells are plain numbers rounded to 1e-9.

use std::path::Path;

use crate::formats::io::BUNDLED_PREFIX;
use crate::pipeline::LoadedModel;

/// One figure of the reproduced report.
#[derive(Debug, Clone, PartialEq)]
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

/// How a report names its model file: the bundled one by its place in the source tree,
/// another by its file name only, so no machine path ends up in a shared report.
pub fn model_label(m: &LoadedModel) -> String {
    let p = m.path.to_string_lossy();
    match p.strip_prefix(BUNDLED_PREFIX) {
        Some(rest) => format!("bundled {rest}"),
        None => m
            .path
            .file_name()
            .map_or_else(|| p.to_string(), |n| n.to_string_lossy().into_owned()),
    }
}

/// A file as a study's summary names it: `bundled data/h2bird/...` for a compiled-in
/// one, any other by the path given.
pub fn path_label(p: &Path) -> String {
    let s = p.to_string_lossy();
    match s.strip_prefix(BUNDLED_PREFIX) {
        Some(rest) => format!("bundled {rest}"),
        None => s.into_owned(),
    }
}

/// What a table computed from `m` and written on its own says of its origin (its
/// `.csv.json` sidecar's provenance; in a report, summary.json states it once).
pub fn computed_from(m: &LoadedModel) -> String {
    format!(
        "computed by `ornithopter` from the model {}{}",
        model_label(m),
        if m.reconstructed {
            " (RECONSTRUCTED H2Bird data set, not the report's measurements)"
        } else {
            ""
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_is_named_by_one_rule() {
        assert_eq!(figure_stem("3.1"), "fig3_1");
        assert_eq!(figure_stem("3D.2"), "fig3d_2");
        assert_eq!(figure_stem("C.2"), "figC_2");
        assert_eq!(figure_stem("T"), "figT");
    }

    #[test]
    fn the_bundled_model_is_named_by_its_place_in_the_tree() {
        let m = crate::pipeline::load_model(Path::new(crate::formats::io::BUNDLED_MODEL)).unwrap();
        assert_eq!(model_label(&m), "bundled data/h2bird/model.toml");
        assert_eq!(path_label(&m.path), "bundled data/h2bird/model.toml");
        assert!(computed_from(&m)
            .ends_with("(RECONSTRUCTED H2Bird data set, not the report's measurements)"));
        assert_eq!(path_label(Path::new("/tmp/x.csv")), "/tmp/x.csv");
    }
}
