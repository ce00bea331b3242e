//! The figures of `ornithopter-plot`, staged in the command's output set: a figure's SVG
//! and PNG appear with the command's other outputs at its end, or not at all.

use std::path::{Path, PathBuf};

pub use ornithopter_plot::*;

fn stage(path: &Path, bytes: &[u8]) -> Result<(), String> {
    crate::output::write(path, bytes).map_err(|e| format!("{e:#}"))
}

/// Stages `{stem}.svg` and `{stem}.png` and returns the two paths (SVG first).
pub fn write_line_plot(p: &LinePlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ornithopter_plot::write_line_plot(p, stem, &mut stage)
}

/// Stages `{stem}.svg` and `{stem}.png` and returns the two paths (SVG first).
pub fn write_panel_plot(p: &PanelPlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ornithopter_plot::write_panel_plot(p, stem, &mut stage)
}

/// Stages `{stem}.svg` and `{stem}.png` and returns the two paths (SVG first).
pub fn write_surface_plot(p: &SurfacePlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ornithopter_plot::write_surface_plot(p, stem, &mut stage)
}

/// Stages `{stem}.svg` and `{stem}.png` and returns the two paths (SVG first).
pub fn write_heatmap(p: &HeatmapPlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ornithopter_plot::write_heatmap(p, stem, &mut stage)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line() -> LinePlot {
        LinePlot {
            title: "t".into(),
            series: vec![Series {
                points: (0..50)
                    .map(|k| (k as f64, (k as f64 * 0.1).sin()))
                    .collect(),
                ..Default::default()
            }],
            ..Default::default()
        }
    }

    #[test]
    fn failing_write_leaves_no_file() {
        let err = write_line_plot(&line(), Path::new("/proc/xyz")).unwrap_err();
        assert!(matches!(err, PlotError::Output(_)), "{err:?}");
        assert!(!Path::new("/proc/xyz.svg").exists());
        assert!(!Path::new("/proc/xyz.png").exists());

        // A folder that cannot be created because a file is in the way.
        let dir =
            std::env::temp_dir().join(format!("ornithopter-plot-{}-blocked", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("file"), b"x").unwrap();
        assert!(write_line_plot(&line(), &dir.join("file").join("fig")).is_err());
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("file")]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
