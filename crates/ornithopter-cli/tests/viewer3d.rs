//! `reproduce`'s interactive 3-D view in a real headless browser: the page that
//! `reproduce` writes, opened from disk under its Content-Security-Policy, shows every
//! figure, draws the three 3-D flights and plays them, with no script error and no
//! request beyond the page's own folder; screenshots of the default and the Top view
//! after Play show a clock that never reads a negative time, tick labels that do not
//! overlap, and no height ticks seen from above. Skipped with a message when chromium
//! is missing, a failure under `CI=true` (`.ci/run` installs it).

#[allow(dead_code)]
#[path = "support/webdriver.rs"]
mod webdriver;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::{json, Value};
use webdriver::{find_browser, pixels, state, Browser};

/// The three flights' colours, in `viewer3d::reproduce`'s order.
const COLOURS: [[u8; 3]; 3] = [[0, 114, 178], [0, 158, 115], [213, 94, 0]];

/// One `reproduce` run shared by the tests of this file (it takes most of their time).
fn reproduced() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewer3d_index");
        let _ = std::fs::remove_dir_all(&d);
        let o = Command::new(env!("CARGO_BIN_EXE_ornithopter"))
            .args(["reproduce", "--out", d.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("flights3d.csv"));
        d
    })
}

/// Opens `reproduce`'s `index.html` and waits for the viewer's first frame and the figures.
fn open_index(b: &Browser, d: &Path) {
    b.cmd(
        "POST",
        "/url",
        json!({"url": format!("file://{}", d.join("index.html").display())}),
    );
    b.wait_for(
        "the viewer's first frame",
        "var r=document.querySelector('section.viewer3d');return !!r&&r.dataset.ready==='1';",
    );
    b.wait_for(
        "the figures",
        "return Array.prototype.every.call(document.images,function(i){return i.complete;});",
    );
}

#[test]
fn val_reproduced_index_shows_figures_and_plays_the_3d_flights_offline() {
    let name = "val_reproduced_index_shows_figures_and_plays_the_3d_flights_offline";
    let d = reproduced();
    let csv = std::fs::read_to_string(d.join("flights3d.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "flight,t_s,x_m,y_m,z_m,roll_deg,pitch_deg,heading_deg"
    );
    // Three 10 s flights at 100 Hz, t = 0 included.
    assert_eq!(csv.lines().count(), 1 + 3 * 1001);
    let index = std::fs::read_to_string(d.join("index.html")).unwrap();
    assert!(index.contains("<h2>3-D flights (interactive)</h2>"));
    assert!(index.contains("Content-Security-Policy"));

    let Some((chromium, driver)) = find_browser(name) else {
        return;
    };
    let b = Browser::start(&chromium, &driver).unwrap_or_else(|e| panic!("{e}"));
    open_index(&b, d);
    // Every figure loads under the policy (the viewer would report a refused one).
    let broken = b.js(
        "return Array.prototype.filter.call(document.images,function(i){return !(i.naturalWidth>0);})\
         .map(function(i){return i.getAttribute('src');});",
    );
    assert_eq!(broken, json!([]), "figures that did not load");
    let n_images = b.js("return document.images.length;").as_u64().unwrap();
    assert!(n_images > 30, "{n_images} figures");
    let s0 = state(&b);
    assert_eq!(s0["errors"], "", "viewer errors: {}", s0["errors"]);
    assert_eq!(s0["shown"], "t = 0.00 s / 10.00 s");
    // Nothing but the page's own files was requested (chromium lists network loads
    // here, not file: ones, so in practice the list is empty).
    let names =
        b.js("return performance.getEntriesByType('resource').map(function(e){return e.name;});");
    let names = names.as_array().unwrap();
    let folder = format!("file://{}/", d.display());
    for n in names {
        assert!(
            n.as_str().unwrap().starts_with(&folder),
            "requested {n} outside {folder}"
        );
    }
    // All three flights are in the legend, and playing draws their paths.
    let p0 = pixels(&b, &COLOURS);
    for k in 0..3 {
        assert!(
            p0["near"][k].as_u64().unwrap() > 30,
            "flight {k} not drawn: {p0}"
        );
    }
    b.click("section.viewer3d .v3d-speed option[value='2']");
    b.click("section.viewer3d .v3d-play");
    b.wait_for(
        "playback to pass t = 5 s",
        "return +document.querySelector('section.viewer3d').dataset.time>5;",
    );
    pause(&b);
    let t1 = state(&b)["time"].as_f64().unwrap();
    assert!(t1 > 5.0, "paused at t = {t1}");
    let p1 = pixels(&b, &COLOURS);
    for k in 0..3 {
        let (a, z) = (
            p0["near"][k].as_u64().unwrap(),
            p1["near"][k].as_u64().unwrap(),
        );
        assert!(
            z > a + 100,
            "flight {k}: {a} pixels of its colour at t = 0, {z} at t = {t1}"
        );
    }
    let s2 = state(&b);
    assert_eq!(
        s2["errors"],
        Value::from(""),
        "viewer errors: {}",
        s2["errors"]
    );
    b.js("document.querySelector('section.viewer3d').scrollIntoView();");
    b.screenshot(&d.join("viewer3d_screenshot.png"));
}

/// Pauses the playback if it is still running. Play toggles, so a blind click on a
/// playback that has reached its end (on a loaded machine) would start it again.
fn pause(b: &Browser) {
    if state(b)["playing"] == "1" {
        b.click("section.viewer3d .v3d-play");
    }
    b.wait_for(
        "the playback to pause",
        "return document.querySelector('section.viewer3d').dataset.playing==='0';",
    );
}

/// The labels the viewer drew in its last frame, as it records them (`data-labels`:
/// text, axis and pixel box), each checked against the canvas: a box must hold the
/// label's dark pixels, so the record cannot drift from the drawing.
fn drawn_labels(b: &Browser) -> Vec<Value> {
    let v = b.js(
        "var r=document.querySelector('section.viewer3d'),c=r.querySelector('canvas'),x=c.getContext('2d');\
         var s=c.width/c.clientWidth,ls=JSON.parse(r.dataset.labels||'null');\
         if(!ls)return null;\
         return ls.map(function(l){\
           var x0=Math.max(0,Math.floor(l.x0*s)),y0=Math.max(0,Math.floor(l.y0*s)),\
               w=Math.max(1,Math.ceil((l.x1-l.x0)*s)),h=Math.max(1,Math.ceil((l.y1-l.y0)*s));\
           var d=x.getImageData(x0,y0,w,h).data,ink=0;\
           for(var i=0;i<d.length;i+=4){if(d[i]<170&&d[i+1]<170&&d[i+2]<170)ink++;}\
           l.ink=ink;return l;});",
    );
    let labels = v
        .as_array()
        .unwrap_or_else(|| panic!("the viewer records no labels: {v}"))
        .clone();
    for l in &labels {
        assert!(
            l["ink"].as_u64().unwrap() > 3,
            "label not drawn where recorded: {l}"
        );
    }
    labels
}

/// Pairs of labels too close to be read apart: boxes that overlap or come within 2 px,
/// and labels of different axes within 12 px of each other, where a reader could take
/// a tick for the wrong axis's.
fn overlapping(labels: &[Value]) -> Vec<(String, String)> {
    let f = |l: &Value, k: &str| l[k].as_f64().unwrap();
    let mut out = Vec::new();
    for (i, a) in labels.iter().enumerate() {
        for b in &labels[i + 1..] {
            let gap = if a["axis"] == b["axis"] { 2.0 } else { 12.0 };
            if f(a, "x0") - gap < f(b, "x1")
                && f(b, "x0") - gap < f(a, "x1")
                && f(a, "y0") - gap < f(b, "y1")
                && f(b, "y0") - gap < f(a, "y1")
            {
                out.push((a.to_string(), b.to_string()));
            }
        }
    }
    out
}

fn count_axis(labels: &[Value], axis: &str) -> usize {
    labels.iter().filter(|l| l["axis"] == axis).count()
}

/// Share of pixels of a PNG screenshot that are not near-white.
fn ink_share(png: &[u8]) -> f64 {
    let img = image::load_from_memory(png).unwrap().to_rgb8();
    let ink = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 235))
        .count();
    ink as f64 / (img.width() * img.height()) as f64
}

/// Plays from t = 0 a few times (the first frame after Play is where a clock can run
/// backwards), then for two seconds; returns every text the clock showed meanwhile.
fn play_and_record_clock(b: &Browser) -> Vec<String> {
    b.js("var o=document.querySelector('section.viewer3d .v3d-time');window.v3dClock=[o.textContent];\
          new MutationObserver(function(){window.v3dClock.push(o.textContent);})\
          .observe(o,{childList:true,characterData:true,subtree:true});");
    let frames = || state(b)["frames"].as_f64().unwrap();
    for _ in 0..5 {
        b.js("var s=document.querySelector('section.viewer3d .v3d-slider');s.value='0';s.dispatchEvent(new Event('input'));");
        let f0 = frames();
        b.click("section.viewer3d .v3d-play");
        b.wait_for(
            "three frames of playback",
            &format!(
                "return +document.querySelector('section.viewer3d').dataset.frames>{};",
                f0 + 3.0
            ),
        );
        pause(b);
    }
    b.click("section.viewer3d .v3d-play");
    b.wait_for(
        "playback to pass t = 2 s",
        "return +document.querySelector('section.viewer3d').dataset.time>2;",
    );
    pause(b);
    let v = b.js("return window.v3dClock;");
    v.as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn val_viewer_screenshots_after_play_have_a_true_clock_clear_ticks_and_a_flat_top_view() {
    let name =
        "val_viewer_screenshots_after_play_have_a_true_clock_clear_ticks_and_a_flat_top_view";
    let d = reproduced();
    let Some((chromium, driver)) = find_browser(name) else {
        return;
    };
    let b = Browser::start(&chromium, &driver).unwrap_or_else(|e| panic!("{e}"));
    open_index(&b, d);
    b.js("document.querySelector('section.viewer3d').scrollIntoView();");

    // Default (3-D) view after Play.
    let clock = play_and_record_clock(&b);
    assert!(
        clock.len() > 20,
        "the clock changed only {} times",
        clock.len()
    );
    for t in &clock {
        let shown: f64 = t
            .strip_prefix("t = ")
            .and_then(|r| r.split(" s").next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("clock shows {t:?}"));
        assert!(!t.contains('-') && shown >= 0.0, "clock shows {t:?}");
    }
    let png = b.element_screenshot("section.viewer3d canvas", &d.join("viewer3d_default.png"));
    let share = ink_share(&png);
    assert!(
        share > 0.02,
        "the default view is blank: {share} of its pixels drawn"
    );
    let labels = drawn_labels(&b);
    for axis in ["x", "y", "z"] {
        assert!(
            count_axis(&labels, axis) >= 2,
            "{axis} ticks in the 3-D view: {labels:?}"
        );
    }
    assert_eq!(
        overlapping(&labels),
        vec![],
        "overlapping labels in the 3-D view"
    );

    // Top view after Play: x and y ticks, none of z (its axis points at the viewer).
    b.click("section.viewer3d .v3d-view[data-el='90']");
    let clock = play_and_record_clock(&b);
    assert!(
        clock.iter().all(|t| !t.contains('-')),
        "clock in the Top view: {clock:?}"
    );
    let png = b.element_screenshot("section.viewer3d canvas", &d.join("viewer3d_top.png"));
    let share = ink_share(&png);
    assert!(
        share > 0.02,
        "the Top view is blank: {share} of its pixels drawn"
    );
    let labels = drawn_labels(&b);
    assert!(
        count_axis(&labels, "x") >= 2 && count_axis(&labels, "y") >= 2,
        "{labels:?}"
    );
    assert_eq!(
        count_axis(&labels, "z"),
        0,
        "z ticks in the Top view: {labels:?}"
    );
    assert_eq!(
        overlapping(&labels),
        vec![],
        "overlapping labels in the Top view"
    );
    let s = state(&b);
    assert_eq!(s["errors"], "", "viewer errors: {}", s["errors"]);
    eprintln!("viewer screenshots: {}", d.display());
}
