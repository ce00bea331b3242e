//! Legends: their entries, layout in the column right of the plot, and symbols.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::*;

/// The look each series is drawn in: its own, or else its style in the next palette
/// colour (counting only the series that take one, so a band or a styled series in
/// front does not shift the colours of the rest).
pub(super) fn resolved_looks(series: &[Series]) -> Vec<Look> {
    let mut next = 0;
    series
        .iter()
        .map(|s| match s.look {
            Some(l) => l,
            None => {
                let c = if s.style == Style::Band {
                    RGBColor(150, 150, 150)
                } else {
                    next += 1;
                    PALETTE[(next - 1) % PALETTE.len()]
                };
                Look::of_style(s.style, c)
            }
        })
        .collect()
}

/// One legend row: the label and how its symbol is drawn.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LegendEntry {
    pub(super) label: String,
    pub(super) look: Look,
    /// A shaded band rather than a line or marker.
    pub(super) band: bool,
}

/// The legend's entries: one per distinct label and look, in order of first appearance,
/// so sixty trajectories of two outcomes give two entries; unlabelled series have none.
pub(super) fn legend_entries(series: &[Series]) -> Vec<LegendEntry> {
    let mut out: Vec<LegendEntry> = Vec::new();
    for (s, look) in series.iter().zip(resolved_looks(series)) {
        if s.label.is_empty() {
            continue;
        }
        let e = LegendEntry {
            label: s.label.clone(),
            look,
            band: matches!(s.style, Style::Band | Style::Area),
        };
        if !out.contains(&e) {
            out.push(e);
        }
    }
    out
}

/// The legend's labels, in order: what a reader finds in the legend of these series
/// (for callers' tests of their figures).
pub fn legend_labels(series: &[Series]) -> Vec<String> {
    legend_entries(series)
        .into_iter()
        .map(|e| e.label)
        .collect()
}

pub(super) const LEGEND_FONT: f64 = 13.0;
pub(super) const LEGEND_TITLE_FONT: f64 = 14.0;
/// Longer labels are wrapped onto several lines.
pub(super) const LEGEND_MAX_TEXT_W: u32 = 210;
pub(super) const LEGEND_SYMBOL_W: i32 = 30;
pub(super) const LEGEND_PAD: i32 = 8;
pub(super) const LEGEND_ROW_H: i32 = 18;
/// Space between the plot area's right edge and the legend box.
pub(super) const LEGEND_GAP: u32 = 6;
/// Space right of the legend box.
pub(super) const LEGEND_MARGIN: u32 = 12;

pub(super) fn text_width(s: &str, size: f64) -> u32 {
    (FONT, size)
        .into_font()
        .box_size(s)
        .map(|(w, _)| w)
        .unwrap_or((s.chars().count() as f64 * size * 0.6) as u32)
}

/// Greedy word wrap to `max_w` pixels; a single word longer than that keeps its line.
pub(super) fn wrap(label: &str, size: f64, max_w: u32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in label.split_whitespace() {
        let candidate = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if !cur.is_empty() && text_width(&candidate, size) > max_w {
            lines.push(std::mem::replace(&mut cur, word.to_string()));
        } else {
            cur = candidate;
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// A legend laid out as text lines: its title and one wrapped label per entry.
#[derive(Debug, Clone)]
pub(super) struct LegendBlock {
    pub(super) title: Vec<String>,
    pub(super) rows: Vec<(LegendEntry, Vec<String>)>,
    pub(super) text_w: u32,
}

impl LegendBlock {
    /// `None` when there is nothing to show.
    pub(super) fn new(entries: Vec<LegendEntry>, title: &str) -> Option<Self> {
        if entries.is_empty() {
            return None;
        }
        let title: Vec<String> = if title.is_empty() {
            Vec::new()
        } else {
            wrap(
                title,
                LEGEND_TITLE_FONT,
                LEGEND_MAX_TEXT_W + LEGEND_SYMBOL_W as u32,
            )
        };
        let rows: Vec<(LegendEntry, Vec<String>)> = entries
            .into_iter()
            .map(|e| {
                let lines = wrap(&e.label, LEGEND_FONT, LEGEND_MAX_TEXT_W);
                (e, lines)
            })
            .collect();
        let label_w = rows
            .iter()
            .flat_map(|(_, l)| l.iter())
            .map(|l| text_width(l, LEGEND_FONT))
            .max()
            .unwrap_or(0);
        let title_w = title
            .iter()
            .map(|l| text_width(l, LEGEND_TITLE_FONT))
            .max()
            .unwrap_or(0)
            .saturating_sub((LEGEND_SYMBOL_W + LEGEND_PAD) as u32);
        Some(LegendBlock {
            title,
            rows,
            text_w: label_w.max(title_w),
        })
    }

    /// Pixel size of the framed box.
    pub(super) fn box_size(&self) -> (u32, u32) {
        let lines = self.title.len() + self.rows.iter().map(|(_, l)| l.len()).sum::<usize>();
        (
            (3 * LEGEND_PAD + LEGEND_SYMBOL_W) as u32 + self.text_w,
            (2 * LEGEND_PAD + LEGEND_ROW_H * lines as i32) as u32,
        )
    }

    /// Width of the column it needs beside the plot.
    pub(super) fn column_w(&self) -> u32 {
        LEGEND_GAP + self.box_size().0 + LEGEND_MARGIN
    }
}

/// Pixel rectangle in figure coordinates, right and bottom edges exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Rect {
    pub(super) x0: i32,
    pub(super) y0: i32,
    pub(super) x1: i32,
    pub(super) y1: i32,
}

#[cfg(test)]
impl Rect {
    pub(super) fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    pub(super) fn contains(&self, o: &Rect) -> bool {
        self.x0 <= o.x0 && o.x1 <= self.x1 && self.y0 <= o.y0 && o.y1 <= self.y1
    }
}

/// Where a legend box of `size` goes: in the column at the right of `chart` (the area the
/// axes, ticks and data are drawn in), beside the plot's top edge `plot_top`, and
/// shifted up if needed to stay inside `figure`. It never overlaps `chart`, so it can
/// cover no data.
pub(super) fn legend_rect(chart: Rect, plot_top: i32, size: (u32, u32), figure: Rect) -> Rect {
    let (w, h) = (size.0 as i32, size.1 as i32);
    let x0 = chart.x1 + LEGEND_GAP as i32;
    let y0 = plot_top.min(figure.y1 - h).max(figure.y0);
    Rect {
        x0,
        y0,
        x1: x0 + w,
        y1: y0 + h,
    }
}

/// Draws `block` framed at `r` (figure pixel coordinates) on `root`.
pub(super) fn draw_legend_box<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: Rect,
    block: &LegendBlock,
) -> Result<(), PlotError> {
    let (bx, by) = area.get_base_pixel();
    let (x0, y0) = (r.x0 - bx, r.y0 - by);
    area.draw(&Rectangle::new(
        [(x0, y0), (r.x1 - bx, r.y1 - by)],
        WHITE.filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x0, y0), (r.x1 - bx - 1, r.y1 - by - 1)],
        RGBColor(150, 150, 150).stroke_width(1),
    ))?;
    let mut y = y0 + LEGEND_PAD + LEGEND_ROW_H / 2;
    for line in &block.title {
        area.draw(&Text::new(
            line.clone(),
            (x0 + LEGEND_PAD, y),
            anchored(LEGEND_TITLE_FONT, HPos::Left, VPos::Center),
        ))?;
        y += LEGEND_ROW_H;
    }
    let tx = x0 + 2 * LEGEND_PAD + LEGEND_SYMBOL_W;
    for (e, lines) in &block.rows {
        draw_symbol(area, (x0 + LEGEND_PAD, y), e)?;
        for line in lines {
            area.draw(&Text::new(
                line.clone(),
                (tx, y),
                anchored(LEGEND_FONT, HPos::Left, VPos::Center),
            ))?;
            y += LEGEND_ROW_H;
        }
    }
    Ok(())
}

/// The legend symbol of `e`, `LEGEND_SYMBOL_W` wide, starting at `(x, y)` (pixels of `area`).
pub(super) fn draw_symbol<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    e: &LegendEntry,
) -> Result<(), PlotError> {
    let l = e.look;
    let w = LEGEND_SYMBOL_W;
    if e.band {
        area.draw(&Rectangle::new(
            [(x, y - 6), (x + w, y + 6)],
            l.color.mix(BAND_ALPHA).filled(),
        ))?;
        return Ok(());
    }
    let style = l.color.stroke_width(l.width);
    let segments: Vec<(i32, i32)> = match l.line {
        Line::None => vec![],
        Line::Solid => vec![(0, w)],
        Line::Dashed => vec![(0, 9), (14, 23), (28, w)],
        Line::Dotted => (0..w).step_by(6).map(|a| (a, (a + 2).min(w))).collect(),
        Line::LongDashed => vec![(0, 13), (17, w)],
    };
    for (a, b) in segments {
        area.draw(&PathElement::new(vec![(x + a, y), (x + b, y)], style))?;
    }
    let marker = match (l.marker, l.line) {
        (Marker::None, Line::None) => Marker::Circle,
        (m, _) => m,
    };
    draw_marker(area, (x + w / 2, y), marker, l.marker_size as i32, l.color)
}

/// Opacity of shaded bands.
pub(super) const BAND_ALPHA: f64 = 0.3;

/// One marker centred on `at` (in the area's own coordinates).
pub(super) fn draw_marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    m: Marker,
    r: i32,
    c: RGBColor,
) -> Result<(), PlotError> {
    let base = EmptyElement::<CT::From, DB>::at(at);
    match m {
        Marker::None => {}
        Marker::Circle => area.draw(&(base + Circle::new((0, 0), r, c.filled())))?,
        Marker::HollowCircle => area.draw(&(base + Circle::new((0, 0), r, c.stroke_width(1))))?,
        Marker::Square => area.draw(&(base + Rectangle::new([(-r, -r), (r, r)], c.filled())))?,
        Marker::Triangle => area
            .draw(&(base + Polygon::new(vec![(0, -r - 1), (r + 1, r), (-r - 1, r)], c.filled())))?,
        Marker::Diamond => area.draw(
            &(base
                + Polygon::new(
                    vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
                    c.filled(),
                )),
        )?,
        Marker::Cross => area.draw(
            &(base
                + PathElement::new(vec![(-r, -r), (r, r)], c.stroke_width(2))
                + PathElement::new(vec![(-r, r), (r, -r)], c.stroke_width(2))),
        )?,
    }
    Ok(())
}
