//! The viewer in a real headless browser (chromium over WebDriver): draws, plays,
//! seeks, rotates, zooms, and cannot reach the network. Skipped with a message when
//! chromium is missing, a failure under `CI=true`.

use std::net::TcpListener;
use std::time::Duration;

use serde_json::json;

use super::webdriver::find_browser;

use super::webdriver::pixels;

use super::webdriver::state;

use super::webdriver::Browser;

use super::webdriver::ELEMENT;

const COLOURS: [[u8; 3]; 2] = [[0, 114, 178], [213, 94, 0]];

#[test]
fn val_viewer_draws_plays_rotates_zooms_offline_in_headless_chromium() {
    let Some((chromium, driver)) =
        find_browser("val_viewer_draws_plays_rotates_zooms_offline_in_headless_chromium")
    else {
        return;
    };
    // One fixed folder, replaced on every run, so the screenshots are there to look at.
    let dir = std::env::temp_dir().join("ornithopter-viewer3d-test");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let page = dir.join("viewer.html");
    let html = super::super::standalone_page(&super::synthetic_tracks()).unwrap();
    std::fs::write(&page, html).unwrap();
    let b = Browser::start(&chromium, &driver).unwrap_or_else(|e| panic!("{e}"));
    b.cmd(
        "POST",
        "/url",
        json!({"url": format!("file://{}", page.display())}),
    );
    b.wait_for(
        "the first frame",
        "var r=document.getElementById('flights3d');return !!r&&r.dataset.ready==='1';",
    );

    // Drawn without errors, nothing fetched.
    let s0 = state(&b);
    assert_eq!(s0["errors"], "", "script errors: {}", s0["errors"]);
    assert_eq!(s0["time"], 0.0);
    assert_eq!(s0["shown"], "t = 0.00 s / 6.00 s");
    let resources =
        b.js("return performance.getEntriesByType('resource').map(function(e){return e.name;});");
    assert_eq!(resources, json!([]), "the page loaded resources");
    let p0 = pixels(&b, &COLOURS);
    eprintln!("pixels at t = 0: {p0}");
    let (ink, total) = (p0["ink"].as_f64().unwrap(), p0["total"].as_f64().unwrap());
    assert!(ink > 0.01 * total, "only {ink} of {total} pixels drawn");
    for k in 0..2 {
        assert!(
            p0["near"][k].as_u64().unwrap() > 100,
            "track {k} colour barely drawn: {p0}"
        );
    }
    b.screenshot(&dir.join("viewer_t0.png"));

    // Playing advances the time shown; pausing holds it.
    b.click("#flights3d .v3d-play");
    b.wait_for(
        "playback to pass t = 0.5 s",
        "return +document.getElementById('flights3d').dataset.time>0.5;",
    );
    let s1 = state(&b);
    assert_eq!(s1["playing"], "1");
    let t1 = s1["time"].as_f64().unwrap();
    assert!(t1 < 6.0, "t = {t1}");
    assert_ne!(s1["shown"], s0["shown"]);
    b.click("#flights3d .v3d-play");
    let t2 = state(&b)["time"].as_f64().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let s3 = state(&b);
    assert_eq!(s3["playing"], "0");
    assert_eq!(s3["time"].as_f64().unwrap(), t2, "time moved while paused");
    assert_ne!(
        pixels(&b, &COLOURS)["sum"],
        p0["sum"],
        "the vehicles did not move"
    );
    b.screenshot(&dir.join("viewer_played.png"));

    // The slider seeks; the flown part of each path is drawn in full colour, the rest
    // faint.
    let seek = |v: u32| {
        b.js(&format!("var s=document.querySelector('#flights3d .v3d-slider');s.value='{v}';s.dispatchEvent(new Event('input'));"));
    };
    seek(1000);
    let p_end = pixels(&b, &COLOURS);
    eprintln!("pixels at the end: {p_end}");
    assert_eq!(state(&b)["shown"], "t = 6.00 s / 6.00 s");
    for k in 0..2 {
        let (a, z) = (
            p0["near"][k].as_u64().unwrap(),
            p_end["near"][k].as_u64().unwrap(),
        );
        assert!(
            z > 3 * a,
            "track {k}: {a} pixels of its colour at t = 0, {z} at the end"
        );
    }
    seek(500);
    let s4 = state(&b);
    assert!((s4["time"].as_f64().unwrap() - 3.0).abs() < 1e-9, "{s4}");
    assert_eq!(s4["shown"], "t = 3.00 s / 6.00 s");

    // Dragging orbits the camera: 120 px right turns the azimuth by -1.2 rad.
    let canvas = b.element("#flights3d canvas");
    let origin = json!({ELEMENT: canvas});
    let before = pixels(&b, &COLOURS)["sum"].clone();
    b.cmd(
        "POST",
        "/actions",
        json!({"actions": [{"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "duration": 0, "origin": origin, "x": 0, "y": 0},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerMove", "duration": 200, "origin": "pointer", "x": 120, "y": 40},
                {"type": "pointerUp", "button": 0}
            ]}]}),
    );
    let s5 = state(&b);
    let daz = s5["az"].as_f64().unwrap() - s4["az"].as_f64().unwrap();
    let del = s5["el"].as_f64().unwrap() - s4["el"].as_f64().unwrap();
    assert!((daz + 68.75).abs() < 1.0, "azimuth moved {daz} deg");
    assert!((del - 22.9).abs() < 1.0, "elevation moved {del} deg");
    assert_ne!(
        pixels(&b, &COLOURS)["sum"],
        before,
        "rotating did not redraw"
    );

    // The wheel and the buttons zoom.
    b.cmd(
        "POST",
        "/actions",
        json!({"actions": [{"type": "wheel", "id": "wheel",
            "actions": [{"type": "scroll", "origin": origin, "x": 0, "y": 0, "deltaX": 0, "deltaY": -200}]}]}),
    );
    let z1 = state(&b)["zoom"].as_f64().unwrap();
    assert!(z1 > 1.2, "wheel zoom {z1}");
    b.click("#flights3d .v3d-zoomout");
    let z2 = state(&b)["zoom"].as_f64().unwrap();
    assert!((z2 - 0.8 * z1).abs() < 2e-3, "zoom-out {z1} -> {z2}");
    // Keys on the focused canvas: ArrowRight turns the azimuth by -5 degrees.
    let az = state(&b)["az"].as_f64().unwrap();
    b.js("document.querySelector('#flights3d canvas').focus();");
    b.cmd(
        "POST",
        "/actions",
        json!({"actions": [{"type": "key", "id": "keyboard",
            "actions": [{"type": "keyDown", "value": "\u{E014}"}, {"type": "keyUp", "value": "\u{E014}"}]}]}),
    );
    let daz = state(&b)["az"].as_f64().unwrap() - az;
    assert!(
        (daz + 5.0).abs() < 0.11,
        "ArrowRight turned the azimuth by {daz} deg"
    );
    b.click("#flights3d .v3d-view[data-el='0']");
    let s6 = state(&b);
    assert_eq!(
        (s6["az"].as_f64(), s6["el"].as_f64()),
        (Some(-90.0), Some(0.0))
    );
    b.element_screenshot("#flights3d canvas", &dir.join("viewer_side.png"));
    let s7 = state(&b);
    assert_eq!(s7["errors"], "", "script errors: {}", s7["errors"]);

    // Last: the page cannot reach the network. A server on localhost sees no request,
    // fetch fails, and the viewer reports the blocked attempt.
    let probe = TcpListener::bind("127.0.0.1:0").unwrap();
    probe.set_nonblocking(true).unwrap();
    let url = format!(
        "http://127.0.0.1:{}/probe",
        probe.local_addr().unwrap().port()
    );
    let res = b.js_async(&format!(
        "var done=arguments[arguments.length-1];\
         fetch('{url}').then(function(){{done('fetched');}},function(e){{done('refused: '+e);}});"
    ));
    assert!(res.as_str().unwrap().starts_with("refused"), "fetch: {res}");
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        probe.accept().is_err(),
        "the page opened a connection to {url}"
    );
    b.wait_for(
        "the viewer to report the blocked fetch",
        "return document.querySelector('#flights3d .v3d-errors').textContent.indexOf('connect-src')>=0;",
    );
    drop(b);
    eprintln!("viewer screenshots in {}", dir.display());
}
