//! Line plots and stacked panels: series drawn in their looks, clipped to the plot
//! and marked where they leave it, axes and legends.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::legend::Rect;
use super::*;
use plotters::coord::types::RangedCoordf64;

pub(super) type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Splits a polyline at non-finite points, so a gap in the data is a gap in the line.
pub(super) fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Draws the series in their looks: bands first (behind everything), then the curves.
pub(super) fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    series: &[Series],
    yr: Span,
) -> Result<(), PlotError> {
    let looks = resolved_looks(series);
    for (s, look) in series.iter().zip(&looks) {
        if s.style != Style::Band {
            continue;
        }
        let fill = look.color.mix(BAND_ALPHA).filled();
        chart.draw_series(
            s.points
                .iter()
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|&(a, b)| Rectangle::new([(a, yr.0), (b, yr.1)], fill)),
        )?;
    }
    for (s, look) in series.iter().zip(&looks) {
        if s.style == Style::Area && s.points.len() >= 3 {
            let fill = look.color.mix(BAND_ALPHA).filled();
            chart.draw_series(std::iter::once(Polygon::new(s.points.clone(), fill)))?;
        }
    }
    for (s, &look) in series.iter().zip(&looks) {
        if matches!(s.style, Style::Band | Style::Area) {
            continue;
        }
        if s.style == Style::ErrorBars {
            // Caps a hundredth of the x range wide on each side.
            let (xr0, xr1) = {
                let r = chart.x_range();
                (r.start, r.end)
            };
            let cap = 0.01 * (xr1 - xr0);
            let line = look.color.stroke_width(look.width);
            for pair in s.points.chunks_exact(2) {
                let ((x, lo), (_, hi)) = (pair[0], pair[1]);
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    line,
                )))?;
                for y in [lo, hi] {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(x - cap, y), (x + cap, y)],
                        line,
                    )))?;
                }
            }
            continue;
        }
        let line = look.color.stroke_width(look.width);
        let (xr, yr) = {
            let (x, y) = (chart.x_range(), chart.y_range());
            ((x.start, x.end), (y.start, y.end))
        };
        let inside = |p: &(f64, f64)| within(p.0, xr) && within(p.1, yr);
        for run in finite_runs(&s.points) {
            let lone = run.len() == 1;
            if !lone {
                for piece in clip_polyline(&run, xr, yr) {
                    let pts = piece.into_iter();
                    match look.line {
                        Line::None => {}
                        Line::Solid => {
                            chart.draw_series(LineSeries::new(pts, line))?;
                        }
                        Line::Dashed => {
                            chart.draw_series(DashedLineSeries::new(pts, 9, 6, line))?;
                        }
                        Line::Dotted => {
                            chart.draw_series(DashedLineSeries::new(pts, 2, 4, line))?;
                        }
                        Line::LongDashed => {
                            chart.draw_series(DashedLineSeries::new(pts, 15, 5, line))?;
                        }
                    }
                }
            }
            draw_off_scale(chart, &run, look.color, (xr, yr))?;
            // A lone point of a line is still drawn, as a dot.
            let marker = match look.marker {
                Marker::None if lone || look.line == Line::None => Marker::Circle,
                m => m,
            };
            if marker == Marker::None {
                continue;
            }
            let at: Vec<(f64, f64)> = if look.marker_gap_px > 0 && !lone {
                let rightwards = run.windows(2).all(|w| w[1].0 >= w[0].0);
                let px: Vec<(f64, f64)> = run
                    .iter()
                    .map(|p| {
                        let (x, y) = chart.backend_coord(p);
                        (x as f64, if rightwards { 0.0 } else { y as f64 })
                    })
                    .collect();
                spaced_along(&run, &px, look.marker_phase_px, look.marker_gap_px)
            } else {
                match look.marker_every {
                    0 => run.first().copied().into_iter().collect(),
                    n => run.iter().step_by(n).copied().collect(),
                }
            };
            let area = chart.plotting_area();
            for p in at.into_iter().filter(inside) {
                draw_marker(area, p, marker, look.marker_size as i32, look.color)?;
            }
        }
    }
    Ok(())
}

pub(super) fn within(v: f64, (lo, hi): Span) -> bool {
    lo <= v && v <= hi
}

/// The part of the segment `a`-`b` inside the rectangle `xr` by `yr` (Liang-Barsky), or
/// `None` when it misses it.
pub(super) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    xr: Span,
    yr: Span,
) -> Option<[(f64, f64); 2]> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - xr.0),
        (dx, xr.1 - a.0),
        (-dy, a.1 - yr.0),
        (dy, yr.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some([at(t0), at(t1)])
}

/// The pieces of a polyline inside the plot's ranges: a curve that leaves the plot ends
/// at its edge instead of running over the axes, the legend or the title.
pub(super) fn clip_polyline(run: &[(f64, f64)], xr: Span, yr: Span) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], xr, yr) {
            Some([p, q]) => {
                if cur.last() != Some(&p) {
                    if cur.len() > 1 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(p);
                }
                cur.push(q);
            }
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Points every `gap` pixels along a polyline (`data` with its pixel positions `px`),
/// the first `phase` pixels in.
pub(super) fn spaced_along(
    data: &[(f64, f64)],
    px: &[(f64, f64)],
    phase: u32,
    gap: u32,
) -> Vec<(f64, f64)> {
    let gap = f64::from(gap.max(1));
    let mut next = f64::from(phase);
    let mut walked = 0.0;
    let mut out = Vec::new();
    for i in 1..data.len() {
        let len = (px[i].0 - px[i - 1].0).hypot(px[i].1 - px[i - 1].1);
        while len > 0.0 && next <= walked + len {
            let f = (next - walked) / len;
            let (a, b) = (data[i - 1], data[i]);
            out.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
            next += gap;
        }
        walked += len;
    }
    out
}

/// Marks the points of `run` that lie above or below the plot (inside its x range) with
/// a triangle at that edge pointing off the scale, at most one per 12 pixels of edge, so
/// a curve the axes leave out is still seen to be there.
pub(super) fn draw_off_scale<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    run: &[(f64, f64)],
    color: RGBColor,
    (xr, yr): (Span, Span),
) -> Result<(), PlotError> {
    let mut last: [Option<i32>; 2] = [None, None];
    for &(x, y) in run {
        if !within(x, xr) || within(y, yr) {
            continue;
        }
        let above = y > yr.1;
        let edge = if above { yr.1 } else { yr.0 };
        let (px, _) = chart.backend_coord(&(x, edge));
        let k = usize::from(above);
        if last[k].is_some_and(|l| (px - l).abs() < 12) {
            continue;
        }
        last[k] = Some(px);
        // Tip on the edge, base 9 px inside the plot.
        let (tip, base) = if above { (0, 9) } else { (0, -9) };
        let shape = Polygon::new(vec![(0, tip), (-5, base), (5, base)], color.filled());
        chart
            .plotting_area()
            .draw(&(EmptyElement::at((x, edge)) + shape))?;
    }
    Ok(())
}

pub(super) fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart2d<'a, DB>,
    x_label: &str,
    y_label: &str,
    grid: bool,
    (xr, yr): (Span, Span),
) -> Result<(), PlotError> {
    let fx = move |v: &f64| tick_label(*v, xr.1 - xr.0);
    let fy = move |v: &f64| tick_label(*v, yr.1 - yr.0);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label)
        .y_desc(y_label)
        .label_style(text(13.0))
        .axis_desc_style(text(16.0))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_labels(8)
        .y_labels(8)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240));
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw()?;
    Ok(())
}

pub(super) fn build_2d<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    xr: (f64, f64),
    yr: (f64, f64),
) -> Result<Chart2d<'a, DB>, PlotError> {
    Ok(ChartBuilder::on(area)
        .margin(12)
        .margin_right(24)
        .x_label_area_size(52)
        .y_label_area_size(78)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?)
}

/// Widens the shorter-scaled range so both axes have the same units per pixel.
pub(super) fn equalize(
    xr: (f64, f64),
    yr: (f64, f64),
    (w, h): (f64, f64),
) -> ((f64, f64), (f64, f64)) {
    let per_px = ((xr.1 - xr.0) / w).max((yr.1 - yr.0) / h);
    let grow = |r: (f64, f64), px: f64| {
        let mid = 0.5 * (r.0 + r.1);
        let half = 0.5 * per_px * px;
        (mid - half, mid + half)
    };
    (grow(xr, w), grow(yr, h))
}

/// Where a drawn plot put its parts, in figure pixels (the figure tests check them).
#[derive(Debug, Clone, Copy)]
#[cfg_attr(not(test), allow(dead_code))]
pub(super) struct Layout {
    /// The data rectangle inside the axes.
    pub(super) plot: Rect,
    /// The legend box, if there is a legend.
    pub(super) legend: Option<Rect>,
}

pub(super) fn area_rect<DB: DrawingBackend, CT: CoordTranslate>(a: &DrawingArea<DB, CT>) -> Rect {
    let (x, y) = a.get_pixel_range();
    Rect {
        x0: x.start,
        y0: y.start,
        x1: x.end,
        y1: y.end,
    }
}

impl LinePlot {
    pub(super) fn ranges(&self) -> Result<(Span, Span), PlotError> {
        let pts = || {
            self.series
                .iter()
                .filter(|s| s.style != Style::Band)
                .flat_map(|s| s.points.iter().copied())
                .filter(|(x, y)| x.is_finite() && y.is_finite())
        };
        if pts().next().is_none() {
            return Err(PlotError::Empty(format!(
                "line plot \"{}\" has no finite points",
                self.title
            )));
        }
        let xr = match self.x_range {
            Some(r) => check_range("x_range", r)?,
            None => pad_range(
                finite_extent(pts().map(|p| p.0)).unwrap_or((0.0, 1.0)),
                0.05,
            ),
        };
        let yr = match self.y_range {
            Some(r) => check_range("y_range", r)?,
            None => {
                // With a zoomed x range, fit y to what is visible rather than to all data.
                let inside = finite_extent(
                    pts()
                        .filter(|p| self.x_range.is_none() || (xr.0..=xr.1).contains(&p.0))
                        .map(|p| p.1),
                );
                let ext = inside.or_else(|| finite_extent(pts().map(|p| p.1)));
                pad_range(ext.unwrap_or((0.0, 1.0)), 0.05)
            }
        };
        Ok((xr, yr))
    }

    pub(super) fn legend(&self) -> Option<LegendBlock> {
        LegendBlock::new(legend_entries(&self.series), &self.legend_title)
    }

    /// The vertical range that the series for which `keep` holds span (inside `x_range`
    /// when set), with the usual 5 % margin; `None` when they have no finite point. Set
    /// as `y_range`, it lets the meaningful curves set the scale while the others run off
    /// it, clipped at the edge and marked there.
    pub fn y_range_of(&self, keep: impl Fn(&Series) -> bool) -> Option<Span> {
        let ext = finite_extent(
            self.series
                .iter()
                .filter(|s| s.style != Style::Band && keep(s))
                .flat_map(|s| s.points.iter())
                .filter(|p| p.0.is_finite())
                .filter(|p| self.x_range.is_none_or(|r| within(p.0, r)))
                .map(|p| p.1),
        )?;
        Some(pad_range(ext, 0.05))
    }

    /// Width of the legend column at the right of the plot; 0 without a legend.
    pub(super) fn legend_column_w(&self) -> u32 {
        self.legend().map_or(0, |b| b.column_w())
    }

    /// Draws the plot into `area`, keeping a legend column `column_w` pixels wide at its
    /// right (at least as wide as this plot's own legend needs).
    pub(super) fn draw_in<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        column_w: u32,
    ) -> Result<Layout, PlotError> {
        let (mut xr, mut yr) = self.ranges()?;
        let legend = self.legend();
        let column_w = column_w.max(legend.as_ref().map_or(0, LegendBlock::column_w));
        let (w, _) = area.dim_in_pixel();
        let (main, _) = area.split_horizontally(w.saturating_sub(column_w));
        let mut chart = build_2d(&main, xr, yr)?;
        if self.equal_aspect {
            // The plotting area's pixel size is only known once the chart is laid out;
            // building the chart draws nothing, so it can simply be rebuilt.
            let (px, py) = chart.plotting_area().get_pixel_range();
            let dims = (
                (px.end - px.start).max(1) as f64,
                (py.end - py.start).max(1) as f64,
            );
            (xr, yr) = equalize(xr, yr, dims);
            chart = build_2d(&main, xr, yr)?;
        }
        draw_mesh(&mut chart, &self.x_label, &self.y_label, true, (xr, yr))?;
        draw_series(&mut chart, &self.series, yr)?;
        let plot = area_rect(chart.plotting_area());
        let legend = match legend {
            Some(block) => {
                let r = legend_rect(area_rect(&main), plot.y0, block.box_size(), area_rect(area));
                draw_legend_box(area, r, &block)?;
                Some(r)
            }
            None => None,
        };
        Ok(Layout { plot, legend })
    }
}

impl Figure for LinePlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let body = frame(root, &self.title, self.note.as_deref())?;
        self.draw_in(&body, 0)?;
        Ok(())
    }

    fn size(&self) -> (u32, u32) {
        (SIZE.0 + self.legend_column_w(), SIZE.1)
    }
}
