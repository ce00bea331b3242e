//! The interactive 3-D view of flights in `index.html`: one `<section>` with a
//! `<canvas>` and an inline script (hand-written, 2-D canvas, own perspective
//! projection), so the page works from the file alone, with no network and no library.
//!
//! The data goes in as JSON inside the script, decimated to at most [`VIEW_RATE_HZ`]
//! and rounded to millimetres and milliradians; every `<`, `>` and `&` is written as a
//! `\u` escape so no label can close the script element.

use std::fmt::Write as _;

use serde_json::json;

/// Largest sample rate kept in the embedded data, Hz (the recorded 100 Hz would make
/// the page five times larger and look no different).
pub const VIEW_RATE_HZ: f64 = 20.0;

/// Most samples per track accepted (1 hour at 100 Hz): keeps the CSV and page bounded.
pub const MAX_SAMPLES: usize = 360_000;

/// Most tracks in one view (the legend has room for this many).
pub const MAX_TRACKS: usize = 12;

/// One sample of a flight, world frame of [`ornithopter::models::body3d`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSample {
    /// Time, s.
    pub t_s: f64,
    /// Position forward, m.
    pub x_m: f64,
    /// Position to the left, m.
    pub y_m: f64,
    /// Height (up), m.
    pub z_m: f64,
    /// Roll, rad, positive right wing down.
    pub roll_rad: f64,
    /// Pitch, rad, positive nose up.
    pub pitch_rad: f64,
    /// Heading, rad, positive to the right (clockwise seen from above).
    pub heading_rad: f64,
}

impl TrackSample {
    /// The sample of a 3-D simulation's recorded sample.
    pub fn from_sim(s: &ornithopter::sim::simulate3d::Sample3d) -> Self {
        let p = s.state.position_m;
        let (roll_rad, pitch_rad, heading_rad) = s.state.euler_rad();
        Self {
            t_s: s.t_s,
            x_m: p[0],
            y_m: p[1],
            z_m: p[2],
            roll_rad,
            pitch_rad,
            heading_rad,
        }
    }
}

/// One flight to show.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Legend label (any text; shown as text, never as markup).
    pub label: String,
    /// Colour, `#rrggbb`.
    pub colour: String,
    /// Samples in increasing time.
    pub samples: Vec<TrackSample>,
}

/// Checks the tracks: count, colours, finite values, increasing times.
fn validate(tracks: &[Track]) -> Result<(), String> {
    if tracks.is_empty() || tracks.len() > MAX_TRACKS {
        return Err(format!(
            "the 3-D view takes 1 to {MAX_TRACKS} tracks, got {}",
            tracks.len()
        ));
    }
    for tr in tracks {
        let c = tr.colour.as_bytes();
        if !(c.len() == 7 && c[0] == b'#' && c[1..].iter().all(u8::is_ascii_hexdigit)) {
            return Err(format!(
                "track {:?}: colour {:?} is not #rrggbb",
                tr.label, tr.colour
            ));
        }
        if tr.samples.is_empty() || tr.samples.len() > MAX_SAMPLES {
            return Err(format!(
                "track {:?}: {} samples, expected 1 to {MAX_SAMPLES}",
                tr.label,
                tr.samples.len()
            ));
        }
        for (i, s) in tr.samples.iter().enumerate() {
            let v = [
                s.t_s,
                s.x_m,
                s.y_m,
                s.z_m,
                s.roll_rad,
                s.pitch_rad,
                s.heading_rad,
            ];
            // 1e6 m and 1e6 s keep every rounded integer exact in JavaScript.
            if v.iter().any(|x| !x.is_finite() || x.abs() > 1e6) {
                return Err(format!(
                    "track {:?}: sample {i} has a non-finite or out-of-range value (limit 1e6): {v:?}",
                    tr.label
                ));
            }
            if i > 0 && s.t_s <= tr.samples[i - 1].t_s {
                return Err(format!(
                    "track {:?}: sample {i} at t = {} s does not follow t = {} s",
                    tr.label,
                    s.t_s,
                    tr.samples[i - 1].t_s
                ));
            }
        }
    }
    Ok(())
}

/// Samples at least `1 / VIEW_RATE_HZ` apart, always keeping the first and last.
fn decimate(samples: &[TrackSample]) -> Vec<TrackSample> {
    let min_dt = 1.0 / VIEW_RATE_HZ - 1e-9;
    let mut out: Vec<TrackSample> = Vec::new();
    for s in samples {
        if out.last().is_none_or(|l| s.t_s - l.t_s >= min_dt) {
            out.push(*s);
        }
    }
    let last = samples[samples.len() - 1];
    if out.last() != Some(&last) {
        out.push(last);
    }
    out
}

/// JSON that is safe inside `<script>`: no `<`, `>`, `&` or line separators in clear.
fn script_safe_json(v: &serde_json::Value) -> String {
    let s = v.to_string();
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            '\u{2028}' => out.push_str("\\u2028"),
            '\u{2029}' => out.push_str("\\u2029"),
            c => out.push(c),
        }
    }
    out
}

/// The embedded data: per track the label, colour and a flat integer array of
/// `t_ms, x_mm, y_mm, z_mm, roll_mrad, pitch_mrad, heading_mrad` per sample.
fn data_json(tracks: &[Track]) -> serde_json::Value {
    let tracks: Vec<serde_json::Value> = tracks
        .iter()
        .map(|tr| {
            let mut flat = Vec::new();
            for s in decimate(&tr.samples) {
                for v in [
                    s.t_s,
                    s.x_m,
                    s.y_m,
                    s.z_m,
                    s.roll_rad,
                    s.pitch_rad,
                    s.heading_rad,
                ] {
                    flat.push((v * 1e3).round() as i64);
                }
            }
            json!({ "label": tr.label, "colour": tr.colour, "s": flat })
        })
        .collect();
    json!({ "tracks": tracks })
}

/// The Content-Security-Policy under which the viewer runs: inline script and style,
/// images from the page's own folder or data URLs, nothing else (no fetch, no fonts,
/// no scripts from anywhere).
pub const CSP: &str =
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src 'self' file: data:";

/// The `<meta>` element that applies [`CSP`]; goes in the page's `<head>`.
pub fn csp_meta() -> String {
    format!("<meta http-equiv=\"Content-Security-Policy\" content=\"{CSP}\">")
}

/// The HTML section with the viewer for `tracks`. `id` names the section (letters,
/// digits, `-` and `_`; must be unique in the page), `title` is its heading.
pub fn section_html(
    id: &str,
    title: &str,
    caption: &str,
    tracks: &[Track],
) -> Result<String, String> {
    if id.is_empty()
        || !id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
    {
        return Err(format!(
            "viewer id {id:?}: expected letters, digits, - and _"
        ));
    }
    validate(tracks)?;
    let data = script_safe_json(&data_json(tracks));
    let mut s = String::with_capacity(data.len() + VIEWER_JS.len() + 2048);
    let _ = write!(
        s,
        "<section id=\"{id}\" class=\"viewer3d\" data-ready=\"0\">\n<h2>{title}</h2>\n<p>{caption}</p>\n",
        title = crate::html::escape(title),
        caption = crate::html::escape(caption)
    );
    s.push_str(VIEWER_HTML);
    let _ = write!(
        s,
        "<script>\n(function(){{\n\"use strict\";\nvar ROOT=document.getElementById(\"{id}\");\nvar DATA={data};\n{VIEWER_JS}}})();\n</script>\n</section>\n"
    );
    Ok(s)
}

/// A whole page with only the viewer (for tests and for looking at it alone).
#[cfg(test)]
pub fn standalone_page(tracks: &[Track]) -> Result<String, String> {
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">{}<title>3-D flights</title></head><body>\n{}</body></html>\n",
        csp_meta(),
        section_html("flights3d", "3-D flights (interactive)", "Test tracks.", tracks)?
    ))
}

/// The tracks at their full rate as CSV (header first, units in the names).
pub fn tracks_csv(tracks: &[Track]) -> Result<String, String> {
    validate(tracks)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let map = |e: csv::Error| e.to_string();
    w.write_record([
        "flight",
        "t_s",
        "x_m",
        "y_m",
        "z_m",
        "roll_deg",
        "pitch_deg",
        "heading_deg",
    ])
    .map_err(map)?;
    // + 0.0 turns a rounded -0 into 0.
    let r9 = |v: f64| format!("{}", (v * 1e9).round() / 1e9 + 0.0);
    for tr in tracks {
        for s in &tr.samples {
            w.write_record([
                tr.label.clone(),
                r9(s.t_s),
                r9(s.x_m),
                r9(s.y_m),
                r9(s.z_m),
                r9(s.roll_rad.to_degrees()),
                r9(s.pitch_rad.to_degrees()),
                r9(s.heading_rad.to_degrees()),
            ])
            .map_err(map)?;
        }
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// File name of the 3-D flights' data written by `reproduce`.
pub const FLIGHTS_CSV: &str = "flights3d.csv";

/// Duration of each 3-D flight in `reproduce`, s.
const FLIGHT_S: f64 = 10.0;

/// `reproduce`'s part: flies three 3-D flights with the loaded model (the 85 % level
/// trim with a 90-degree heading step at 0.5 s, and the 70 % and 100 % open-loop
/// flights from the report's initial condition), writes their data to
/// [`FLIGHTS_CSV`] in `out_dir` (staged, as every output) and returns the `index.html` section with the viewer,
/// the CSV's name and a summary for `summary.json`.
pub fn reproduce(
    m: &ornithopter::pipeline::LoadedModel,
    out_dir: &std::path::Path,
) -> anyhow::Result<(String, String, serde_json::Value)> {
    use anyhow::Context as _;
    use ornithopter::control::ControlError;
    use ornithopter::models::body3d::Input3d;
    use ornithopter::models::body3d::State3d;
    use ornithopter::models::body3d::Vehicle3d;
    use ornithopter::models::sagittal::SagittalState;
    use ornithopter::models::wind::WindField;

    use ornithopter::sim::simulate3d::simulate3d;

    use ornithopter::sim::simulate3d::Sim3dConfig;

    let v2 = ornithopter::models::Vehicle {
        body: m.body,
        aero: m.aero.clone(),
    };
    let v3 = Vehicle3d::with_default_lateral(m.body, m.aero.clone());
    let cfg = Sim3dConfig {
        duration_s: FLIGHT_S,
        ..Sim3dConfig::default()
    };
    let trim = ornithopter::analysis::trim::solve_trim(&v2, 85.0)
        .context("3-D flights: trim at 85 % duty")?;
    let step_rad = 90f64.to_radians();
    let step_at_s = 0.5;
    // (label, colour, duty, initial state, heading step)
    let flights = [
        (
            "85 % trim, 90 deg heading step at 0.5 s",
            "#0072b2",
            85.0,
            State3d::from_sagittal(&trim.state()),
            step_rad,
        ),
        (
            "70 % open loop from the report's launch",
            "#009e73",
            70.0,
            State3d::from_sagittal(&SagittalState::report_initial()),
            0.0,
        ),
        (
            "100 % open loop from the report's launch",
            "#d55e00",
            100.0,
            State3d::from_sagittal(&SagittalState::report_initial()),
            0.0,
        ),
    ];
    let mut tracks = Vec::new();
    let mut summary = Vec::new();
    for (label, colour, duty, init, step) in flights {
        // The heading loop follows K / (1 + R s) of its command: command step / K so
        // the heading settles at the step.
        let command = step / v3.heading.k;
        let mut pilot = |t: f64, _s: &State3d| -> Result<Input3d, ControlError> {
            Ok(Input3d {
                duty_pct: duty,
                heading_command_rad: if t >= step_at_s { command } else { 0.0 },
                elevator_rad: 0.0,
            })
        };
        let out = simulate3d(&v3, &mut pilot, init, &WindField::calm(), &cfg)
            .with_context(|| format!("3-D flight {label:?}"))?;
        let samples: Vec<TrackSample> = out.samples.iter().map(TrackSample::from_sim).collect();
        let last = samples[samples.len() - 1];
        summary.push(json!({
            "flight": label,
            "duty_pct": duty,
            "heading_step_deg": step.to_degrees(),
            "duration_s": FLIGHT_S,
            "final": {
                "x_m": last.x_m, "y_m": last.y_m, "z_m": last.z_m,
                "heading_deg": last.heading_rad.to_degrees(),
            },
            "out_of_grid_lookups": out.out_of_grid.total(),
        }));
        tracks.push(Track {
            label: label.into(),
            colour: colour.into(),
            samples,
        });
    }
    let csv = tracks_csv(&tracks).map_err(anyhow::Error::msg)?;
    crate::output::write(&out_dir.join(FLIGHTS_CSV), csv.as_bytes())?;
    let caption = format!(
        "Three 10 s flights of the 3-D body (docs/3d.md), no wind{}: the 85 % level trim with a 90-degree heading step (right turn) at 0.5 s, and the open-loop 70 % and 100 % flights from the report's initial condition (0.85 m/s level, 40 degrees pitch; they stay in the x-z plane). Drag to rotate, wheel or buttons to zoom, Play or the slider to move in time; the ground grid is at the lowest height flown, with the paths' shadows on it. Works offline: everything is in this file. Data: {FLIGHTS_CSV} (100 Hz; the view keeps 20 Hz).",
        if m.reconstructed { ", reconstructed H2Bird data set" } else { "" }
    );
    let section = section_html("flights3d", "3-D flights (interactive)", &caption, &tracks)
        .map_err(anyhow::Error::msg)?;
    Ok((
        section,
        FLIGHTS_CSV.to_string(),
        json!({ "flights": summary, "csv": FLIGHTS_CSV }),
    ))
}

/// Controls and canvas; the script finds them by class inside its section.
const VIEWER_HTML: &str = r#"<style>
.viewer3d .v3d-bar{display:flex;flex-wrap:wrap;gap:.4em;align-items:center;margin:.4em 0}
.viewer3d canvas{width:100%;aspect-ratio:16/10;border:1px solid #ccc;touch-action:none;cursor:grab;display:block;background:#fff}
.viewer3d .v3d-slider{flex:1;min-width:10em}
.viewer3d output{font-variant-numeric:tabular-nums;min-width:11em}
.viewer3d .v3d-errors{color:#a00;white-space:pre-wrap}
</style>
<div class="v3d-bar"><button type="button" class="v3d-play">Play</button>
<input type="range" class="v3d-slider" min="0" max="1000" value="0" step="1" aria-label="time">
<output class="v3d-time">t = 0.00 s</output>
<label>speed <select class="v3d-speed"><option value="0.5">0.5x</option><option value="1" selected>1x</option><option value="2">2x</option><option value="4">4x</option></select></label></div>
<canvas class="v3d-canvas" width="960" height="600" tabindex="0" aria-label="3-D view of the flights: drag or arrow keys to rotate, wheel or + and - to zoom, space to play">A 3-D view of the flights (needs JavaScript).</canvas>
<div class="v3d-bar"><button type="button" class="v3d-zoomin">Zoom +</button><button type="button" class="v3d-zoomout">Zoom &minus;</button>
<button type="button" class="v3d-view" data-az="-60" data-el="25">3-D</button><button type="button" class="v3d-view" data-az="-90" data-el="0">Side (x-z)</button><button type="button" class="v3d-view" data-az="-90" data-el="90">Top (x-y)</button>
<small>Drag or arrow keys to rotate, wheel, buttons or + and &minus; to zoom, space to play. Vehicles drawn enlarged.</small></div>
<p class="v3d-errors"></p>
"#;

/// The viewer. `ROOT` (the section) and `DATA` are defined before it.
const VIEWER_JS: &str = include_str!("viewer3d.js");

#[cfg(test)]
mod tests {
    use super::*;

    mod browser;
    #[allow(dead_code)]
    #[path = "../../../../tests/support/webdriver.rs"]
    mod webdriver;

    pub(crate) fn synthetic_tracks() -> Vec<Track> {
        // A climbing right turn and a straight descending glide, 100 Hz for 6 s.
        let turn = (0..=600)
            .map(|i| {
                let t = i as f64 * 0.01;
                let psi = 0.5 * t;
                TrackSample {
                    t_s: t,
                    x_m: 2.0 * psi.sin(),
                    y_m: -2.0 * (1.0 - psi.cos()),
                    z_m: 0.2 * t,
                    roll_rad: 0.3,
                    pitch_rad: 0.1,
                    heading_rad: psi,
                }
            })
            .collect();
        let glide = (0..=600)
            .map(|i| {
                let t = i as f64 * 0.01;
                TrackSample {
                    t_s: t,
                    x_m: 1.3 * t,
                    y_m: 0.5,
                    z_m: -0.15 * t,
                    roll_rad: 0.0,
                    pitch_rad: -0.1,
                    heading_rad: 0.0,
                }
            })
            .collect();
        vec![
            Track {
                label: "turn </script><b>&".into(),
                colour: "#0072b2".into(),
                samples: turn,
            },
            Track {
                label: "glide".into(),
                colour: "#d55e00".into(),
                samples: glide,
            },
        ]
    }

    #[test]
    fn val_labels_cannot_close_the_script() {
        let html = section_html("v", "T", "C", &synthetic_tracks()).unwrap();
        let script = html.split("<script>").nth(1).unwrap();
        assert_eq!(script.matches("</script>").count(), 1);
        assert!(script.contains("turn \\u003c/script\\u003e\\u003cb\\u003e\\u0026"));
        // The JSON itself still parses back to the label.
        let json = script
            .split("var DATA=")
            .nth(1)
            .unwrap()
            .split(";\n")
            .next()
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        assert_eq!(v["tracks"][0]["label"], "turn </script><b>&");
    }

    #[test]
    fn val_the_viewer_script_has_no_closing_tag() {
        assert!(!VIEWER_JS.to_ascii_lowercase().contains("</"));
    }

    #[test]
    fn val_data_is_decimated_to_20_hz_and_rounded_to_mm() {
        let v = data_json(&synthetic_tracks());
        let s = v["tracks"][1]["s"].as_array().unwrap();
        assert_eq!(s.len(), 7 * 121, "6 s at 20 Hz plus t = 0");
        // Sample 20 is t = 1 s: x = 1.3 m, y = 0.5 m, z = -0.15 m, pitch -0.1 rad.
        let row: Vec<i64> = s[7 * 20..7 * 21]
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        assert_eq!(row, vec![1000, 1300, 500, -150, 0, -100, 0]);
    }

    #[test]
    fn regress_bad_tracks_are_refused_with_the_reason() {
        let mut t = synthetic_tracks();
        t[0].colour = "red".into();
        assert!(section_html("v", "T", "C", &t)
            .unwrap_err()
            .contains("#rrggbb"));
        let mut t = synthetic_tracks();
        t[1].samples[3].z_m = f64::NAN;
        assert!(tracks_csv(&t).unwrap_err().contains("sample 3"));
        let mut t = synthetic_tracks();
        t[1].samples[5].t_s = 0.0;
        assert!(section_html("v", "T", "C", &t)
            .unwrap_err()
            .contains("does not follow"));
        assert!(section_html("v", "T", "C", &[]).is_err());
        assert!(section_html("a\"b", "T", "C", &synthetic_tracks()).is_err());
    }

    #[test]
    fn val_csv_has_the_header_first_and_every_sample() {
        let csv = tracks_csv(&synthetic_tracks()).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "flight,t_s,x_m,y_m,z_m,roll_deg,pitch_deg,heading_deg"
        );
        assert_eq!(lines.count(), 2 * 601);
        let mut r = csv::Reader::from_reader(csv.as_bytes());
        let first = r.records().next().unwrap().unwrap();
        assert_eq!(&first[0], "turn </script><b>&");
    }
}
