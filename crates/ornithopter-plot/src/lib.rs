//! Figures for the reproduced report: line plots, 3-D surfaces and heat maps.
//!
//! Every writer renders the same figure twice, as SVG (for the HTML report) and as PNG
//! (for quick viewing), entirely in memory, and only then hands both files to the caller's
//! sink (the command line stages them in its all-or-nothing output set), so a drawing
//! error surfaces before anything is written and a failing run never leaves a half-drawn
//! figure next to good ones.
//!
//! Legends sit in a column to the right of the plot area (the figure widens for it), so
//! they never cover data; series with the same label and look share one entry. Models,
//! controllers and kinds of curve take their colour, line and marker from one style
//! table, [`looks`], so each keeps its look in every figure. Tick labels carry as many
//! decimals as the axis's spacing needs, so rounding noise prints as 0.
//!
//! Text uses the bundled DejaVu Sans through `ab_glyph`, because plotters' default font
//! lookup needs fontconfig, which is not available everywhere the simulator runs.

mod heatmap;
mod legend;
mod line;
mod style;
mod surface;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Footnote printed on every figure built from the bundled data set.
pub const RECONSTRUCTED_NOTE: &str =
    "Reconstructed H2Bird data set (not the report's measurements)";

/// An axis or value interval `(low, high)`.
type Span = (f64, f64);
/// Pixel size of the PNG (and the SVG view box).
const SIZE: (u32, u32) = (900, 650);
/// The only font family registered; every text style must name it.
const FONT: &str = "sans-serif";
/// Width reserved to the right of heat maps and surfaces for the colour bar.
const COLORBAR_WIDTH: u32 = 120;

/// How a series is drawn when it has no [`Look`] of its own.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Style {
    /// Solid line through the points.
    #[default]
    Line,
    /// Dashed line through the points.
    Dashed,
    /// A filled circle at each point, no line.
    Markers,
    /// Solid line with a circle at each point.
    LineMarkers,
    /// Shaded vertical bands over the whole height of the plot: each point `(x0, x1)` is
    /// one band from `x0` to `x1` (e.g. duty cycles without an equilibrium). Bands are
    /// drawn behind the data and do not count towards the axis ranges.
    Band,
    /// A filled area between two curves (e.g. a 5 to 95 % band): the points run along
    /// the lower curve and back along the upper one, a closed polygon. Drawn behind the
    /// curves (after [`Style::Band`]s), counted in the axis ranges. See [`Series::area`].
    Area,
    /// Vertical error bars: the points come in pairs `(x, low), (x, high)`, one capped
    /// bar per pair, counted in the axis ranges. See [`Series::error_bars`].
    ErrorBars,
}

/// Line pattern of a [`Look`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    /// No line, markers only.
    None,
    /// Solid line.
    Solid,
    /// Long dashes.
    Dashed,
    /// Short dots.
    Dotted,
    /// Long dashes with short gaps.
    LongDashed,
}

/// Marker shape of a [`Look`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// No marker.
    None,
    /// Filled circle.
    Circle,
    /// Circle outline, for points that must not hide what lies below them.
    HollowCircle,
    /// Filled square.
    Square,
    /// Filled triangle pointing up.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Diagonal cross.
    Cross,
}

/// Colour, line and marker of a series: what stays the same for one model, controller or
/// kind of curve in every figure (see [`looks`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// Line and marker colour.
    pub color: RGBColor,
    /// Line pattern.
    pub line: Line,
    /// Line width, pixels.
    pub width: u32,
    /// Marker shape.
    pub marker: Marker,
    /// Marker radius, pixels.
    pub marker_size: u32,
    /// A marker on every n-th point (1 = each point); 0 = on the first point only
    /// (e.g. the launch point of a trajectory). Used when `marker_gap_px` is 0.
    pub marker_every: usize,
    /// Markers every this many pixels instead of by point count (0 = by count), the first
    /// `marker_phase_px` pixels in: along the horizontal axis for a curve that runs left
    /// to right (a time history), along the curve otherwise (a path). Dense curves get
    /// evenly spaced markers, and curves of one family shifted phases, so where two
    /// coincide both their markers show.
    pub marker_gap_px: u32,
    /// Where along the curve the first marker sits, pixels (with `marker_gap_px`).
    pub marker_phase_px: u32,
}

impl Look {
    const fn new(color: RGBColor, line: Line, marker: Marker) -> Self {
        Look {
            color,
            line,
            width: 2,
            marker,
            marker_size: 4,
            marker_every: 1,
            marker_gap_px: 0,
            marker_phase_px: 0,
        }
    }

    /// The look of a series without one: its [`Style`] in palette colour `color`.
    fn of_style(style: Style, color: RGBColor) -> Self {
        let (line, marker) = match style {
            Style::Line | Style::Band | Style::Area | Style::ErrorBars => {
                (Line::Solid, Marker::None)
            }
            Style::Dashed => (Line::Dashed, Marker::None),
            Style::Markers => (Line::None, Marker::Circle),
            Style::LineMarkers => (Line::Solid, Marker::Circle),
        };
        Look {
            marker_size: 3,
            ..Look::new(color, line, marker)
        }
    }
}

pub use style::family_look;
pub use style::looks;
pub use style::sentence_case;

pub use legend::legend_labels;
use legend::*;
use line::*;

/// One named curve of a line plot (or an overlay on a heat map).
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend text; empty for no legend entry. Series with the same label and look share
    /// one entry (e.g. every successful trajectory of Figure 4.2).
    pub label: String,
    /// Data points `(x, y)`; a non-finite coordinate breaks the line there.
    pub points: Vec<(f64, f64)>,
    /// How the series is drawn when `look` is `None`.
    pub style: Style,
    /// Colour, line and marker from the style table; `None` = `style` in the palette
    /// colour of the series' position.
    pub look: Option<Look>,
}

impl Series {
    /// A series drawn with a look from the style table [`looks`].
    pub fn with_look(label: impl Into<String>, points: Vec<(f64, f64)>, look: Look) -> Self {
        Series {
            label: label.into(),
            points,
            style: if look.line == Line::None {
                Style::Markers
            } else {
                Style::Line
            },
            look: Some(look),
        }
    }

    /// Shaded bands from `x0` to `x1` for each `(x0, x1)` in `intervals` (see [`Style::Band`]).
    pub fn bands(label: impl Into<String>, intervals: Vec<(f64, f64)>, look: Look) -> Self {
        Series {
            label: label.into(),
            points: intervals,
            style: Style::Band,
            look: Some(look),
        }
    }

    /// The area between `lower` and `upper`, matched point by point (see
    /// [`Style::Area`]); points where either is not finite are left out.
    pub fn area(
        label: impl Into<String>,
        lower: &[(f64, f64)],
        upper: &[(f64, f64)],
        look: Look,
    ) -> Self {
        let keep: Vec<((f64, f64), (f64, f64))> = lower
            .iter()
            .zip(upper)
            .filter(|(a, b)| {
                a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite()
            })
            .map(|(a, b)| (*a, *b))
            .collect();
        let mut points: Vec<(f64, f64)> = keep.iter().map(|p| p.0).collect();
        points.extend(keep.iter().rev().map(|p| p.1));
        Series {
            label: label.into(),
            points,
            style: Style::Area,
            look: Some(look),
        }
    }

    /// Vertical error bars `(x, low, high)` (see [`Style::ErrorBars`]); bars with a
    /// non-finite end are left out.
    pub fn error_bars(label: impl Into<String>, bars: &[(f64, f64, f64)], look: Look) -> Self {
        Series {
            label: label.into(),
            points: bars
                .iter()
                .filter(|b| b.0.is_finite() && b.1.is_finite() && b.2.is_finite())
                .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])
                .collect(),
            style: Style::ErrorBars,
            look: Some(look),
        }
    }
}

/// A 2-D plot of one or more series against shared axes.
#[derive(Debug, Clone, Default)]
pub struct LinePlot {
    /// Title drawn above the plot.
    pub title: String,
    /// Horizontal axis label, with units.
    pub x_label: String,
    /// Vertical axis label, with units.
    pub y_label: String,
    /// The curves, drawn in order (bands first).
    pub series: Vec<Series>,
    /// Heading of the legend (e.g. "duty [%]" when the entries are bare numbers); empty
    /// for none.
    pub legend_title: String,
    /// Footnote drawn at the bottom (e.g. [`RECONSTRUCTED_NOTE`]).
    pub note: Option<String>,
    /// Horizontal axis range; `None` = from the data with a 5 % margin.
    pub x_range: Option<(f64, f64)>,
    /// Vertical axis range; `None` = from the data (inside `x_range` when set) with a 5 % margin.
    pub y_range: Option<(f64, f64)>,
    /// Same data units per pixel on both axes (for paths and maps); the ranges are widened
    /// as needed, never narrowed.
    pub equal_aspect: bool,
}

/// A 3-D surface over a rectilinear grid, like MATLAB's `surf` in its default view.
#[derive(Debug, Clone, Default)]
pub struct SurfacePlot {
    /// Title drawn above the plot.
    pub title: String,
    /// Label of the first grid coordinate.
    pub x_label: String,
    /// Label of the second grid coordinate.
    pub y_label: String,
    /// Label of the surface height (also used for the colour bar).
    pub z_label: String,
    /// Grid coordinates along x (at least two, increasing).
    pub xs: Vec<f64>,
    /// Grid coordinates along y (at least two, increasing).
    pub ys: Vec<f64>,
    /// `z[j][i]` is the value at `(xs[i], ys[j])`; patches touching a non-finite value are left out.
    pub z: Vec<Vec<f64>>,
    /// Footnote drawn at the bottom.
    pub note: Option<String>,
}

/// A map of cells coloured by value, with a colour bar.
#[derive(Debug, Clone, Default)]
pub struct HeatmapPlot {
    /// Title drawn above the plot.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// Label of the colour bar (the mapped quantity, with units).
    pub colorbar_label: String,
    /// Cell centres along x (uniformly spaced).
    pub xs: Vec<f64>,
    /// Cell centres along y (uniformly spaced).
    pub ys: Vec<f64>,
    /// `values[j][i]` at `(xs[i], ys[j])`; NaN = no cell (left blank).
    pub values: Vec<Vec<f64>>,
    /// Value mapped to the ends of the colour map; `None` = min/max of the finite values.
    pub value_range: Option<(f64, f64)>,
    /// Lines/markers drawn on top (e.g. camera field of view, window).
    pub overlay: Vec<Series>,
    /// Footnote drawn at the bottom.
    pub note: Option<String>,
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Creating or renaming an output file failed.
    #[error("cannot write figure")]
    Io(#[from] std::io::Error),
    /// The sink refused the figure's files (its message).
    #[error("{0}")]
    Output(String),
    /// The plotting library failed while drawing or encoding.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// There is no finite data to plot.
    #[error("nothing to plot: {0}")]
    Empty(String),
    /// The input is inconsistent (grid sizes, ranges).
    #[error("invalid plot input: {0}")]
    Invalid(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw(e.to_string())
    }
}

/// Where a figure's two files go: called with each path and its bytes, after both are
/// drawn; an `Err` is the sink's message.
pub type Sink<'a> = dyn FnMut(&Path, &[u8]) -> Result<(), String> + 'a;

/// Hands `{stem}.svg` and `{stem}.png` to `sink` and returns the two paths (SVG first).
pub fn write_line_plot(
    p: &LinePlot,
    stem: &Path,
    sink: &mut Sink,
) -> Result<Vec<PathBuf>, PlotError> {
    write_figure(p, stem, sink)
}

/// Line plots stacked vertically under one title, sharing nothing but the figure (each
/// panel has its own axes): e.g. speed, angle of attack and pitch against duty cycle.
#[derive(Debug, Clone, Default)]
pub struct PanelPlot {
    /// Title drawn above the panels.
    pub title: String,
    /// The panels, top to bottom; their own titles and notes are ignored.
    pub panels: Vec<LinePlot>,
    /// Footnote drawn at the bottom.
    pub note: Option<String>,
}

impl PanelPlot {
    /// Width of the legend column, the same for every panel so their axes line up.
    fn legend_column_w(&self) -> u32 {
        self.panels
            .iter()
            .map(LinePlot::legend_column_w)
            .max()
            .unwrap_or(0)
    }
}

impl Figure for PanelPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        if self.panels.is_empty() {
            return Err(PlotError::Empty(format!(
                "panel plot \"{}\" has no panels",
                self.title
            )));
        }
        let body = frame(root, &self.title, self.note.as_deref())?;
        let column_w = self.legend_column_w();
        for (area, p) in body
            .split_evenly((self.panels.len(), 1))
            .iter()
            .zip(&self.panels)
        {
            p.draw_in(area, column_w)?;
        }
        Ok(())
    }

    fn size(&self) -> (u32, u32) {
        (
            SIZE.0 + self.legend_column_w(),
            120 + 300 * self.panels.len() as u32,
        )
    }
}

/// Hands `{stem}.svg` and `{stem}.png` to `sink` and returns the two paths (SVG first).
pub fn write_panel_plot(
    p: &PanelPlot,
    stem: &Path,
    sink: &mut Sink,
) -> Result<Vec<PathBuf>, PlotError> {
    write_figure(p, stem, sink)
}

/// Hands `{stem}.svg` and `{stem}.png` to `sink` and returns the two paths (SVG first).
pub fn write_surface_plot(
    p: &SurfacePlot,
    stem: &Path,
    sink: &mut Sink,
) -> Result<Vec<PathBuf>, PlotError> {
    write_figure(p, stem, sink)
}

/// Hands `{stem}.svg` and `{stem}.png` to `sink` and returns the two paths (SVG first).
pub fn write_heatmap(
    p: &HeatmapPlot,
    stem: &Path,
    sink: &mut Sink,
) -> Result<Vec<PathBuf>, PlotError> {
    write_figure(p, stem, sink)
}

// ---------------------------------------------------------------------------------------
// Output

/// A figure that can be drawn on any plotters backend, so SVG and PNG share one code path.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
    /// Pixel size of the PNG and the SVG view box.
    fn size(&self) -> (u32, u32) {
        SIZE
    }
}

fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw(
            "the bundled DejaVu Sans font is invalid".into(),
        ))
    }
}

/// Appends the extension instead of replacing it, so stems such as `fig3.1` keep their dot.
fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn write_figure<F: Figure>(
    fig: &F,
    stem: &Path,
    sink: &mut Sink,
) -> Result<Vec<PathBuf>, PlotError> {
    let svg_path = with_suffix(stem, "svg");
    let png_path = with_suffix(stem, "png");
    let (svg, png) = render_figure(fig)?;
    sink(&svg_path, svg.as_bytes()).map_err(PlotError::Output)?;
    sink(&png_path, &png).map_err(PlotError::Output)?;
    Ok(vec![svg_path, png_path])
}

/// Draws the figure as SVG text and PNG bytes, entirely in memory: a drawing error
/// surfaces before anything touches the file system.
fn render_figure<F: Figure>(fig: &F) -> Result<(String, Vec<u8>), PlotError> {
    ensure_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
        fig.draw(&root)?;
        root.present()?;
    }
    let (w, h) = fig.size();
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present()?;
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &rgb,
        w,
        h,
        image::ColorType::Rgb8,
    )
    .map_err(|e| PlotError::Draw(format!("cannot encode the PNG: {e}")))?;
    Ok((svg, png))
}

// ---------------------------------------------------------------------------------------
// Shared drawing helpers

/// Distinguishable line colours (MATLAB's default order, then grey and black).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 189),
    RGBColor(217, 83, 25),
    RGBColor(237, 177, 32),
    RGBColor(126, 47, 142),
    RGBColor(119, 172, 48),
    RGBColor(77, 190, 238),
    RGBColor(162, 20, 47),
    RGBColor(64, 64, 64),
];

fn text(size: f64) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

fn anchored(size: f64, h: HPos, v: VPos) -> TextStyle<'static> {
    text(size).pos(Pos::new(h, v))
}

/// Fills the background, draws the title and the footnote, and returns the area left
/// for the plot itself.
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    note: Option<&str>,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    root.fill(&WHITE)?;
    let (w, h) = root.dim_in_pixel();
    let top = if title.is_empty() { 10 } else { 44 };
    let bottom = if note.is_some() { 26 } else { 4 };
    if !title.is_empty() {
        root.draw(&Text::new(
            title.to_string(),
            (w as i32 / 2, 24),
            anchored(21.0, HPos::Center, VPos::Center),
        ))?;
    }
    if let Some(note) = note {
        root.draw(&Text::new(
            note.to_string(),
            (w as i32 / 2, h as i32 - 13),
            text(13.0)
                .color(&RGBColor(90, 90, 90))
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    let (_, rest) = root.split_vertically(top);
    let (body, _) = rest.split_vertically(h.saturating_sub(top + bottom));
    Ok(body)
}

/// Tick text for `v` on an axis (or colour bar) spanning `span`: as many decimals as
/// ticks that far apart can need and no more, trailing zeros removed, so a tick the
/// plotting library computes as `-1.39e-17` prints "0" and `0.30000000000000004` "0.3".
/// Scientific notation only for axes whose values are all huge or all tiny.
fn tick_label(v: f64, span: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let span = if span.is_finite() && span > 0.0 {
        span
    } else {
        v.abs().max(1e-300)
    };
    // An axis carries at most about 20 ticks, so they are at least span/20 apart; one
    // more decimal than that spacing needs covers 2.5-type steps.
    let resolution = span / 200.0;
    if v.abs() < resolution {
        return "0".into();
    }
    let big = v.abs().max(span);
    if !(1e-3..1e6).contains(&big) {
        let digits = (big / resolution).log10().ceil().clamp(1.0, 6.0) as usize - 1;
        return format!("{v:.digits$e}");
    }
    let decimals = (-resolution.log10()).ceil().clamp(0.0, 12.0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// Round tick values (1, 2 or 5 times a power of ten) covering `lo..=hi`, about `target` of them.
fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    ticks_every(lo, hi, nice_step(hi - lo, target))
}

/// Multiples of `step` inside `lo..=hi`, computed as integer multiples so they stay round.
fn ticks_every(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn nice_step(span: f64, target: usize) -> f64 {
    let raw = (span / target.max(1) as f64).abs();
    if !raw.is_finite() || raw == 0.0 {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Min and max of the finite values, or `None` when there are none.
fn finite_extent(vals: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    vals.into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens a range by `frac` of its span on each side; a zero-width range gets a width
/// so the axis still has ticks.
fn pad_range((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    let span = hi - lo;
    let pad = if span > 0.0 {
        span * frac
    } else if lo != 0.0 {
        lo.abs() * 0.05
    } else {
        1.0
    };
    (lo - pad, hi + pad)
}

fn check_range(name: &str, r: (f64, f64)) -> Result<(f64, f64), PlotError> {
    if r.0.is_finite() && r.1.is_finite() && r.0 < r.1 {
        Ok(r)
    } else {
        Err(PlotError::Invalid(format!(
            "{name} must be finite and increasing, got {r:?}"
        )))
    }
}

/// Viridis control points, evenly spaced on 0..=1; linear interpolation between them is
/// close enough to the real map to keep it perceptually uniform and colour-blind safe.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// Colour of `t` in 0..=1 (clamped).
fn colormap(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn normalized(v: f64, (lo, hi): (f64, f64)) -> f64 {
    (v - lo) / (hi - lo)
}

/// Vertical colour bar at the left of `area`, spanning pixel rows `y0..y1` of that area.
fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (y0, y1): (i32, i32),
    range: (f64, f64),
    label: &str,
) -> Result<(), PlotError> {
    let (x0, x1) = (14, 34);
    let len = (y1 - y0).max(1);
    for k in 0..len {
        let c = colormap(1.0 - (k as f64 + 0.5) / len as f64);
        area.draw(&Rectangle::new(
            [(x0, y0 + k), (x1, y0 + k + 1)],
            c.filled(),
        ))?;
    }
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
    let style = anchored(13.0, HPos::Left, VPos::Center);
    let mut widest = 0;
    for t in nice_ticks(range.0, range.1, 6) {
        let y = y1 - (normalized(t, range) * len as f64).round() as i32;
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 5, y)], BLACK))?;
        let s = tick_label(t, range.1 - range.0);
        widest = widest.max(area.estimate_text_size(&s, &style)?.0 as i32);
        area.draw(&Text::new(s, (x1 + 8, y), style.clone()))?;
    }
    if !label.is_empty() {
        area.draw(&Text::new(
            label.to_string(),
            (x1 + 8 + widest + 10, (y0 + y1) / 2),
            text(15.0)
                .transform(FontTransform::Rotate270)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
    }
    Ok(())
}
