//! Tests of the figure writers.

use super::legend::Rect;
use super::legend::*;
use super::line::*;
use super::style::FAMILY_SIZE;
use super::*;

/// A scratch folder removed when the test ends.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

fn sample_dir(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("ornithopter-plot-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// The crate's writers with a sink that writes each file to disk at once.
fn to_disk(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn write_line_plot(p: &LinePlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    super::write_line_plot(p, stem, &mut to_disk)
}

fn write_surface_plot(p: &SurfacePlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    super::write_surface_plot(p, stem, &mut to_disk)
}

fn write_heatmap(p: &HeatmapPlot, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    super::write_heatmap(p, stem, &mut to_disk)
}

fn check_outputs(paths: &[PathBuf]) {
    assert_eq!(paths.len(), 2);
    let svg = std::fs::read_to_string(&paths[0]).unwrap();
    assert!(svg.len() > 2000, "svg too small: {}", svg.len());
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
    let png = std::fs::read(&paths[1]).unwrap();
    assert!(png.len() > 5000, "png too small: {}", png.len());
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

fn no_stray_files(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

fn line_sample() -> LinePlot {
    let xs: Vec<f64> = (0..200).map(|k| k as f64 * 0.05).collect();
    let mut s3: Vec<(f64, f64)> = xs.iter().map(|&x| (x, 0.5 * (0.7 * x).cos())).collect();
    s3[80].1 = f64::NAN;
    s3[81].1 = f64::INFINITY;
    LinePlot {
        title: "Pitch response to a 5 deg elevator step".into(),
        x_label: "time (s)".into(),
        y_label: "pitch angle (deg)".into(),
        series: vec![
            Series {
                label: "simulation".into(),
                points: xs.iter().map(|&x| (x, x.sin())).collect(),
                style: Style::Line,
                look: None,
            },
            Series {
                label: "reference".into(),
                points: xs.iter().map(|&x| (x, 0.8 * x.sin() + 0.1)).collect(),
                style: Style::Dashed,
                look: None,
            },
            Series {
                label: "with a gap".into(),
                points: s3,
                style: Style::Line,
                look: None,
            },
            Series {
                label: "measured".into(),
                points: xs
                    .iter()
                    .step_by(10)
                    .map(|&x| (x, x.sin() + 0.15))
                    .collect(),
                style: Style::Markers,
                look: None,
            },
            Series {
                label: "trim points".into(),
                points: xs
                    .iter()
                    .step_by(25)
                    .map(|&x| (x, -0.6 + 0.02 * x))
                    .collect(),
                style: Style::LineMarkers,
                look: None,
            },
        ],
        note: Some(RECONSTRUCTED_NOTE.into()),
        ..Default::default()
    }
}

fn surface_sample(n: usize) -> SurfacePlot {
    let xs: Vec<f64> = (0..n)
        .map(|k| -3.0 + 6.0 * k as f64 / (n - 1) as f64)
        .collect();
    let ys: Vec<f64> = (0..n)
        .map(|k| 2.0 + 8.0 * k as f64 / (n - 1) as f64)
        .collect();
    let z = ys
        .iter()
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    let y = (y - 6.0) / 1.4;
                    3.0 * (1.0 - x).powi(2) * (-x * x - (y + 1.0).powi(2)).exp()
                        - 10.0 * (x / 5.0 - x.powi(3) - y.powi(5)) * (-x * x - y * y).exp()
                        - (-(x + 1.0).powi(2) - y * y).exp() / 3.0
                })
                .collect()
        })
        .collect();
    SurfacePlot {
        title: "Lift coefficient over flapping frequency and speed".into(),
        x_label: "angle of attack (deg)".into(),
        y_label: "flight speed (m/s)".into(),
        z_label: "lift coefficient C_L".into(),
        xs,
        ys,
        z,
        note: Some(RECONSTRUCTED_NOTE.into()),
    }
}

fn heatmap_sample() -> HeatmapPlot {
    let xs: Vec<f64> = (0..40).map(|k| -10.0 + 0.5 * k as f64 + 0.25).collect();
    let ys: Vec<f64> = (0..30).map(|k| 0.5 * k as f64 + 0.25).collect();
    let values = ys
        .iter()
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    if x * x + (y - 7.5).powi(2) > 81.0 {
                        f64::NAN
                    } else {
                        (-(x * x + (y - 7.0).powi(2)) / 30.0).exp() * 2.5
                    }
                })
                .collect()
        })
        .collect();
    HeatmapPlot {
        title: "Position error over the room".into(),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        colorbar_label: "RMS error (m)".into(),
        xs,
        ys,
        values,
        value_range: None,
        overlay: vec![
            Series {
                label: "camera field of view".into(),
                points: vec![(0.0, 0.0), (-8.0, 14.0), (8.0, 14.0), (0.0, 0.0)],
                style: Style::Line,
                look: None,
            },
            Series {
                label: "window".into(),
                points: vec![(-2.0, 12.0), (2.0, 12.0)],
                style: Style::LineMarkers,
                look: None,
            },
        ],
        note: Some(RECONSTRUCTED_NOTE.into()),
    }
}

/// Also leaves copies in /tmp/plot-samples for looking at.
fn keep_sample(paths: &[PathBuf]) {
    let dir = Path::new("/tmp/plot-samples");
    if std::fs::create_dir_all(dir).is_ok() {
        for p in paths {
            let _ = std::fs::copy(p, dir.join(p.file_name().unwrap()));
        }
    }
}

#[test]
fn line_plot_writes_both_files() {
    let dir = sample_dir("line");
    let paths = write_line_plot(&line_sample(), &dir.join("line")).unwrap();
    assert_eq!(paths, vec![dir.join("line.svg"), dir.join("line.png")]);
    check_outputs(&paths);
    no_stray_files(&dir);
    keep_sample(&paths);
}

#[test]
fn equal_aspect_path() {
    let dir = sample_dir("path");
    let circle: Vec<(f64, f64)> = (0..=100)
        .map(|k| {
            let t = k as f64 / 100.0 * std::f64::consts::TAU;
            (3.0 * t.cos(), 1.0 + 3.0 * t.sin())
        })
        .collect();
    let p = LinePlot {
        title: "Ground track (equal aspect)".into(),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        series: vec![Series {
            label: String::new(),
            points: circle,
            style: Style::Line,
            look: None,
        }],
        equal_aspect: true,
        ..Default::default()
    };
    let paths = write_line_plot(&p, &dir.join("path.v1")).unwrap();
    assert_eq!(paths[0], dir.join("path.v1.svg"));
    check_outputs(&paths);
    keep_sample(&paths);
}

#[test]
fn surface_writes_both_files() {
    let dir = sample_dir("surf");
    let paths = write_surface_plot(&surface_sample(25), &dir.join("surface")).unwrap();
    check_outputs(&paths);
    no_stray_files(&dir);
    keep_sample(&paths);
    let mut fine = surface_sample(90);
    fine.title = "Fine grid".into();
    fine.z[40][40] = f64::NAN;
    let paths = write_surface_plot(&fine, &dir.join("surface_fine")).unwrap();
    check_outputs(&paths);
    keep_sample(&paths);
}

#[test]
fn heatmap_writes_both_files() {
    let dir = sample_dir("heat");
    let paths = write_heatmap(&heatmap_sample(), &dir.join("heatmap")).unwrap();
    check_outputs(&paths);
    no_stray_files(&dir);
    keep_sample(&paths);
}

#[test]
fn empty_data_is_an_error_and_writes_nothing() {
    let dir = sample_dir("empty");
    let mut line = line_sample();
    for s in &mut line.series {
        for p in &mut s.points {
            p.1 = f64::NAN;
        }
    }
    assert!(matches!(
        write_line_plot(&line, &dir.join("a")),
        Err(PlotError::Empty(_))
    ));
    assert!(matches!(
        write_line_plot(&LinePlot::default(), &dir.join("b")),
        Err(PlotError::Empty(_))
    ));
    let mut surf = surface_sample(5);
    surf.z.iter_mut().flatten().for_each(|v| *v = f64::NAN);
    assert!(matches!(
        write_surface_plot(&surf, &dir.join("c")),
        Err(PlotError::Empty(_))
    ));
    assert!(matches!(
        write_surface_plot(&SurfacePlot::default(), &dir.join("d")),
        Err(PlotError::Empty(_))
    ));
    let mut heat = heatmap_sample();
    heat.values.iter_mut().flatten().for_each(|v| *v = f64::NAN);
    assert!(matches!(
        write_heatmap(&heat, &dir.join("e")),
        Err(PlotError::Empty(_))
    ));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn inconsistent_input_is_rejected() {
    let mut heat = heatmap_sample();
    heat.values.pop();
    assert!(matches!(
        write_heatmap(&heat, Path::new("/nonexistent/never")),
        Err(PlotError::Invalid(_))
    ));
    let mut line = line_sample();
    line.x_range = Some((1.0, 1.0));
    assert!(matches!(
        write_line_plot(&line, Path::new("/nonexistent/never")),
        Err(PlotError::Invalid(_))
    ));
}

#[test]
fn ticks_and_labels() {
    let labels: Vec<String> = nice_ticks(0.0, 1.0, 5)
        .into_iter()
        .map(|v| tick_label(v, 1.0))
        .collect();
    assert_eq!(labels, ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
    assert_eq!(
        nice_ticks(-6.5, 8.1, 5),
        [-6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0, 8.0]
    );
    assert_eq!(tick_label(0.30000000000000004, 1.0), "0.3");
    assert_eq!(tick_label(-0.0, 1.0), "0");
    assert_eq!(tick_label(10.0, 50.0), "10");
    assert_eq!(tick_label(2.5e7, 1e7), "2.50e7");
    // Ticks the plotting library computes with rounding error in them.
    assert_eq!(tick_label(-1.39e-17, 0.25), "0");
    assert_eq!(tick_label(6.94e-18, 0.06), "0");
    assert_eq!(tick_label(0.1 + 0.2 - 0.3, 1.0), "0");
    assert_eq!(tick_label(-0.05000000000000001, 0.25), "-0.05");
    // Enough decimals for the axis's steps, none beyond.
    assert_eq!(tick_label(0.0025, 0.01), "0.0025");
    assert_eq!(tick_label(52.5, 3.0), "52.5");
    assert_eq!(tick_label(1500.0, 3000.0), "1500");
    // An axis of tiny values keeps them apart instead of printing them as 0.
    assert_eq!(tick_label(2e-4, 5e-4), "2.00e-4");
    assert_ne!(tick_label(1e-4, 5e-4), tick_label(2e-4, 5e-4));
    assert_eq!(colormap(0.0), RGBColor(68, 1, 84));
    assert_eq!(colormap(1.0), RGBColor(253, 231, 37));
    assert_eq!(colormap(f64::NAN), RGBColor(68, 1, 84));
}

/// Draws `p` in memory and returns where its parts went, with the figure's size.
fn layout_of(p: &LinePlot) -> (Layout, (u32, u32)) {
    ensure_font().unwrap();
    let size = p.size();
    let mut svg = String::new();
    let layout = {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let body = frame(&root, &p.title, p.note.as_deref()).unwrap();
        p.draw_in(&body, 0).unwrap()
    };
    (layout, size)
}

#[test]
fn legend_lies_outside_the_plot_area() {
    let mut samples = vec![line_sample()];
    // Long labels (wrapped), a legend title, and a plot with equal aspect.
    let mut long = line_sample();
    long.series[0].label = "Geometric and simulation infeasible region of the study".into();
    long.legend_title = "duty [%]".into();
    long.equal_aspect = true;
    samples.push(long);
    for p in &samples {
        let (layout, (w, h)) = layout_of(p);
        let legend = layout.legend.expect("five labelled series have a legend");
        assert!(
            !legend.overlaps(&layout.plot),
            "{legend:?} covers {:?}",
            layout.plot
        );
        assert!(legend.x0 >= layout.plot.x1, "legend not right of the plot");
        let figure = Rect {
            x0: 0,
            y0: 0,
            x1: w as i32,
            y1: h as i32,
        };
        assert!(
            figure.contains(&legend),
            "{legend:?} leaves the {w}x{h} figure"
        );
        // The plot keeps the width it has without a legend.
        assert!(layout.plot.x1 - layout.plot.x0 > 700, "{:?}", layout.plot);
    }
    // Without labels there is no legend and no column for one.
    let mut bare = line_sample();
    bare.series.iter_mut().for_each(|s| s.label.clear());
    assert_eq!(bare.size(), SIZE);
    assert!(layout_of(&bare).0.legend.is_none());
}

#[test]
fn legend_rect_stays_clear_of_the_chart_and_inside_the_figure() {
    let figure = Rect {
        x0: 0,
        y0: 0,
        x1: 1200,
        y1: 600,
    };
    let chart = Rect {
        x0: 0,
        y0: 40,
        x1: 900,
        y1: 600,
    };
    for (top, size) in [(56, (200, 100)), (590, (200, 100)), (0, (250, 600))] {
        let r = legend_rect(chart, top, size, figure);
        assert!(!r.overlaps(&chart), "{r:?}");
        assert!(figure.contains(&r), "{r:?}");
        assert_eq!((r.x1 - r.x0, r.y1 - r.y0), (size.0 as i32, size.1 as i32));
    }
}

#[test]
fn trajectories_of_two_outcomes_give_two_legend_entries() {
    let mut series = vec![
        Series::with_look(
            "Camera field of view",
            vec![(0.0, 0.0), (1.0, 1.0)],
            looks::FIELD_OF_VIEW,
        ),
        Series::with_look("Window", vec![(0.0, 2.0), (1.0, 2.0)], looks::WINDOW),
    ];
    for k in 0..60 {
        let pts = vec![(k as f64, 0.0), (k as f64, 1.0)];
        series.push(if k % 3 == 0 {
            Series::with_look("Failure", pts, looks::FAILURE)
        } else {
            Series::with_look("Success", pts, looks::SUCCESS)
        });
    }
    // Unlabelled curves get no entry (no made-up "series N" label).
    series.push(Series {
        points: vec![(0.0, 0.5)],
        ..Default::default()
    });
    let labels: Vec<String> = legend_entries(&series)
        .into_iter()
        .map(|e| e.label)
        .collect();
    assert_eq!(
        labels,
        ["Camera field of view", "Window", "Failure", "Success"]
    );
    // Success and failure differ in colour, line and marker.
    let (s, f) = (looks::SUCCESS, looks::FAILURE);
    assert!(s.color != f.color && s.line != f.line && s.marker != f.marker);
}

#[test]
fn the_style_table_keeps_models_and_coinciding_controllers_apart() {
    let models = [
        looks::FREE_FLIGHT,
        looks::UNCORRECTED,
        looks::REPORT_CORRECTED,
        looks::CALIBRATED,
    ];
    for (i, a) in models.iter().enumerate() {
        for b in &models[i + 1..] {
            assert_ne!(a.color, b.color);
            assert_ne!(a.marker, b.marker);
        }
    }
    // The MPC drawn over an identical LQR curve leaves the LQR showing at its sides
    // and between its dashes, and carries markers of its own.
    const { assert!(looks::LQR.width > looks::MPC.width) };
    assert_eq!(looks::MPC.line, Line::Dashed);
    assert_ne!(looks::MPC.marker, Marker::None);
    assert_ne!(looks::LQR.color, looks::MPC.color);
}

#[test]
fn family_members_differ_in_colour_and_in_line_or_marker() {
    let dist = |a: RGBColor, b: RGBColor| {
        let d = |p: u8, q: u8| (p as f64 - q as f64).powi(2);
        (d(a.0, b.0) + d(a.1, b.1) + d(a.2, b.2)).sqrt()
    };
    for i in 0..FAMILY_SIZE {
        for j in i + 1..FAMILY_SIZE {
            let (a, b) = (family_look(i), family_look(j));
            // Apart in colour and in line pattern or marker shape, close colours in
            // both (seven viridis shades were 35 to 97 apart from their neighbours,
            // all solid lines without markers).
            let d = dist(a.color, b.color);
            assert!(d > 60.0, "{i} and {j}: {a:?} {b:?}");
            assert!(a.line != b.line || a.marker != b.marker, "{i} and {j}");
            if d < 90.0 {
                assert!(a.line != b.line && a.marker != b.marker, "{i} and {j}");
            }
            // Markers at different places along coinciding curves.
            assert_ne!(a.marker_phase_px, b.marker_phase_px);
        }
        let l = family_look(i);
        assert!(l.line != Line::None && l.marker != Marker::None && l.marker_gap_px > 0);
        assert!(l.marker_phase_px < l.marker_gap_px);
        // Not the faint yellow end of the palette: every colour reads on white.
        assert!(u32::from(l.color.0) + u32::from(l.color.1) + u32::from(l.color.2) < 600);
    }
    assert_eq!(family_look(FAMILY_SIZE), family_look(0));
}

#[test]
fn markers_are_spaced_by_pixels_and_shifted_by_phase() {
    // A dense straight curve, 100 data points over 300 px.
    let data: Vec<(f64, f64)> = (0..=100).map(|k| (k as f64, 0.0)).collect();
    let px: Vec<(f64, f64)> = (0..=100).map(|k| (3.0 * k as f64, 0.0)).collect();
    let a = spaced_along(&data, &px, 6, 84);
    let b = spaced_along(&data, &px, 18, 84);
    assert_eq!(a.len(), 4, "{a:?}");
    assert!(
        (a[0].0 - 2.0).abs() < 1e-9 && (a[1].0 - 30.0).abs() < 1e-9,
        "{a:?}"
    );
    // Two coinciding curves of a family never put their markers on each other.
    for p in &a {
        assert!(b.iter().all(|q| (p.0 - q.0).abs() > 3.0), "{a:?} {b:?}");
    }
}

#[test]
fn lines_are_clipped_to_the_plot_and_off_scale_points_marked_at_its_edge() {
    let seg = clip_segment((0.0, 0.0), (2.0, 4.0), (0.0, 10.0), (0.0, 2.0)).unwrap();
    assert_eq!(seg, [(0.0, 0.0), (1.0, 2.0)]);
    assert!(clip_segment((0.0, 3.0), (2.0, 5.0), (0.0, 10.0), (0.0, 2.0)).is_none());
    // In, out above, back in: two pieces, each ending on the edge.
    let run = [(0.0, 1.0), (1.0, 3.0), (2.0, 1.0), (3.0, 1.5)];
    let pieces = clip_polyline(&run, (0.0, 3.0), (0.0, 2.0));
    assert_eq!(pieces.len(), 2, "{pieces:?}");
    assert_eq!(pieces[0], vec![(0.0, 1.0), (0.5, 2.0)]);
    assert_eq!(pieces[1], vec![(1.5, 2.0), (2.0, 1.0), (3.0, 1.5)]);

    // A curve far above a range set by another one: nothing of it outside the plot
    // area but its legend symbol, and triangles of its colour at the top edge.
    let xs: Vec<f64> = (0..=20).map(|k| k as f64).collect();
    let wild = RGBColor(213, 94, 0);
    let mut p = LinePlot {
        title: "Clip".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        series: vec![
            Series::with_look(
                "Kept",
                xs.iter().map(|&x| (x, x / 20.0)).collect(),
                looks::CALIBRATED,
            ),
            Series::with_look(
                "Wild",
                xs.iter()
                    .map(|&x| (x, 50.0 + 100.0 * (x / 3.0).sin()))
                    .collect(),
                Look::new(wild, Line::Solid, Marker::None),
            ),
        ],
        ..LinePlot::default()
    };
    p.y_range = p.y_range_of(|s| s.label == "Kept");
    assert_eq!(p.y_range, Some((-0.05, 1.05)));
    let (layout, _) = layout_of(&p);
    let (_, png) = render_figure(&p).unwrap();
    let img = image::load_from_memory(&png).unwrap().to_rgb8();
    let r = layout.plot;
    let legend = layout.legend.unwrap();
    let mut at_edge = 0;
    for (x, y, px) in img.enumerate_pixels() {
        if px.0 != [wild.0, wild.1, wild.2] {
            continue;
        }
        let (x, y) = (x as i32, y as i32);
        let inside = |q: &Rect| q.x0 <= x && x < q.x1 && q.y0 <= y && y < q.y1;
        assert!(
            inside(&r) || inside(&legend),
            "off-scale curve drawn at ({x}, {y})"
        );
        if inside(&r) && y < r.y0 + 12 {
            at_edge += 1;
        }
    }
    assert!(
        at_edge > 50,
        "{at_edge} pixels of off-scale marks at the top edge"
    );
}

#[test]
fn areas_and_error_bars_count_in_the_axes_and_skip_non_finite_points() {
    let band = Series::area(
        "5-95 % band",
        &[(70.0, 1.0), (85.0, f64::NAN), (100.0, 1.5)],
        &[(70.0, 1.2), (85.0, 1.4), (100.0, 1.9)],
        looks::REPORT_CORRECTED,
    );
    // Lower curve out, upper curve back, the NaN duty left out of both.
    assert_eq!(
        band.points,
        vec![(70.0, 1.0), (100.0, 1.5), (100.0, 1.9), (70.0, 1.2)]
    );
    let bars = Series::error_bars(
        "",
        &[(70.0, 0.8, 2.5), (80.0, f64::INFINITY, 1.0)],
        looks::FREE_FLIGHT,
    );
    assert_eq!(bars.points, vec![(70.0, 0.8), (70.0, 2.5)]);
    let p = LinePlot {
        series: vec![
            band,
            bars,
            Series::with_look("mean", vec![(70.0, 1.1), (100.0, 1.7)], looks::FREE_FLIGHT),
        ],
        ..Default::default()
    };
    let (_, yr) = p.ranges().unwrap();
    assert!(yr.0 < 0.8 && yr.1 > 2.5, "{yr:?}");
    let entries = legend_entries(&p.series);
    assert_eq!(entries.len(), 2);
    assert!(entries[0].band && !entries[1].band);
    let dir = sample_dir("area");
    check_outputs(&write_line_plot(&p, &dir.join("area")).unwrap());
}

#[test]
fn bands_are_drawn_behind_and_do_not_stretch_the_axes() {
    let p = LinePlot {
        series: vec![
            Series::bands("no equilibrium", vec![(0.0, 48.75)], looks::NO_EQUILIBRIUM),
            Series::with_look(
                "equilibrium",
                vec![(50.0, 1.14), (100.0, 1.18)],
                looks::FREE_FLIGHT,
            ),
        ],
        ..Default::default()
    };
    let (xr, yr) = p.ranges().unwrap();
    assert!(xr.0 > 45.0 && yr.0 > 1.0 && yr.1 < 1.2, "{xr:?} {yr:?}");
    let entries = legend_entries(&p.series);
    assert!(entries[0].band && !entries[1].band);
    let dir = sample_dir("band");
    check_outputs(&write_line_plot(&p, &dir.join("band")).unwrap());
}

#[test]
fn palette_colours_skip_bands_and_styled_series() {
    let plain = |label: &str| Series {
        label: label.into(),
        points: vec![(0.0, 0.0), (1.0, 1.0)],
        ..Default::default()
    };
    let series = vec![
        Series {
            style: Style::Band,
            ..plain("band")
        },
        Series::with_look("styled", vec![(0.0, 1.0)], looks::CALIBRATED),
        plain("first"),
        plain("second"),
    ];
    let looks = resolved_looks(&series);
    assert_eq!(looks[2].color, PALETTE[0]);
    assert_eq!(looks[3].color, PALETTE[1]);
    assert_eq!(looks[1], looks::CALIBRATED);
}
