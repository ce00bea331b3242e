//! Heat maps: cells coloured by value, with a colour bar and overlays.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::*;

/// Cell pitch of uniformly spaced centres; a single cell gets a unit width.
pub(super) fn pitch(cs: &[f64]) -> f64 {
    if cs.len() < 2 {
        return 1.0;
    }
    let d = (cs[cs.len() - 1] - cs[0]) / (cs.len() - 1) as f64;
    if d.abs() > 0.0 {
        d.abs()
    } else {
        1.0
    }
}

pub(super) fn check_grid<T>(
    what: &str,
    xs: &[f64],
    ys: &[f64],
    rows: &[Vec<T>],
) -> Result<(), PlotError> {
    if xs.is_empty() || ys.is_empty() {
        return Err(PlotError::Empty(format!("{what} has an empty grid")));
    }
    if xs.iter().chain(ys).any(|v| !v.is_finite()) {
        return Err(PlotError::Invalid(format!(
            "{what} has non-finite grid coordinates"
        )));
    }
    if rows.len() != ys.len() || rows.iter().any(|r| r.len() != xs.len()) {
        return Err(PlotError::Invalid(format!(
            "{what}: values must be {} rows of {} (ys by xs)",
            ys.len(),
            xs.len()
        )));
    }
    Ok(())
}

impl Figure for HeatmapPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let what = format!("heat map \"{}\"", self.title);
        check_grid(&what, &self.xs, &self.ys, &self.values)?;
        let data = finite_extent(self.values.iter().flatten().copied())
            .ok_or_else(|| PlotError::Empty(format!("{what} has no finite values")))?;
        let vr = match self.value_range {
            Some(r) => check_range("value_range", r)?,
            None if data.1 > data.0 => data,
            None => pad_range(data, 0.05),
        };
        let (dx, dy) = (pitch(&self.xs), pitch(&self.ys));
        let grid_x = finite_extent(self.xs.iter().copied()).unwrap_or((0.0, 1.0));
        let grid_y = finite_extent(self.ys.iter().copied()).unwrap_or((0.0, 1.0));
        let over = |f: fn(&(f64, f64)) -> f64| {
            finite_extent(
                self.overlay
                    .iter()
                    .flat_map(|s| s.points.iter())
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(f),
            )
        };
        // The view covers the whole cells plus anything overlaid, so a field of view
        // reaching past the map is not silently cut.
        let union = |a: (f64, f64), b: Option<(f64, f64)>| match b {
            Some(b) => (a.0.min(b.0), a.1.max(b.1)),
            None => a,
        };
        let xr = union((grid_x.0 - dx / 2.0, grid_x.1 + dx / 2.0), over(|p| p.0));
        let yr = union((grid_y.0 - dy / 2.0, grid_y.1 + dy / 2.0), over(|p| p.1));

        let body = frame(root, &self.title, self.note.as_deref())?;
        let legend = self.legend();
        let (w, _) = body.dim_in_pixel();
        let column_w = legend.as_ref().map_or(0, LegendBlock::column_w);
        let (left, _) = body.split_horizontally(w.saturating_sub(column_w));
        let (lw, _) = left.dim_in_pixel();
        let (main, side) = left.split_horizontally(lw.saturating_sub(COLORBAR_WIDTH));
        let mut chart = build_2d(&main, xr, yr)?;
        chart.draw_series(self.ys.iter().zip(&self.values).flat_map(|(&y, row)| {
            self.xs
                .iter()
                .zip(row)
                .filter(|(_, v)| v.is_finite())
                .map(move |(&x, &v)| {
                    Rectangle::new(
                        [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                        colormap(normalized(v, vr)).filled(),
                    )
                })
        }))?;
        draw_mesh(&mut chart, &self.x_label, &self.y_label, false, (xr, yr))?;
        draw_series(&mut chart, &self.overlay, yr)?;
        // Align the bar with the plotting area rather than the whole panel.
        let (_, py) = chart.plotting_area().get_pixel_range();
        let base = side.get_base_pixel().1;
        draw_colorbar(
            &side,
            (py.start - base, py.end - base),
            vr,
            &self.colorbar_label,
        )?;
        if let Some(block) = legend {
            let r = legend_rect(
                area_rect(&left),
                py.start,
                block.box_size(),
                area_rect(&body),
            );
            draw_legend_box(&body, r, &block)?;
        }
        Ok(())
    }

    fn size(&self) -> (u32, u32) {
        (SIZE.0 + self.legend().map_or(0, |b| b.column_w()), SIZE.1)
    }
}

impl HeatmapPlot {
    pub(super) fn legend(&self) -> Option<LegendBlock> {
        LegendBlock::new(legend_entries(&self.overlay), "")
    }
}
