//! The operator's page in a real browser: headless Chromium, driven over
//! the DevTools protocol as a person would use it, against a simulated run
//! at the camera's rate. The page loads with no console error, the live
//! image updates, a click with the mouse on the image sets the start pixel
//! (the loop takes it: `/events`), Arm starts the tracking, the Stop
//! button stops the run.
//!
//! `--dump-dom` cannot do this: it prints the page at its `load` event,
//! before any live image. So the test drives Chromium over the DevTools
//! protocol (`testkit::chromium`): `Runtime.evaluate` to read the page,
//! `Input.dispatchMouseEvent` to click, `Page.captureScreenshot` for
//! `docs/images/operator-page.png` (written when `WALKERTRACK_SCREENSHOT`
//! names a file).
//!
//! Skipped, saying so, where no Chromium is installed (`.ci/run` installs
//! Debian's `chromium` when it can; `WALKERTRACK_CHROMIUM` names another).

mod common;

use std::path::PathBuf;
use std::time::Duration;

use common::{http, wait_status};
use serde_json::json;
use testkit::chromium::{Browser, Cdp};

const TOKEN: &str = "browser-token-0123456789abcdef";

#[test]
fn the_page_shows_the_run_live_and_its_buttons_act() {
    let Some(browser) = testkit::chromium::find() else {
        eprintln!("{}", testkit::chromium::SKIPPED);
        return;
    };
    let dir = common::scratch("browser");
    let profile = dir.join("profile");
    std::fs::create_dir_all(&profile).unwrap();
    let (station, link) = common::station(TOKEN, Some(&dir), |_| {});
    let addr = station.addr();
    std::thread::scope(|scope| {
        let run = common::simulate(scope, &link, &dir, 120.0);
        let _stop = common::StopOnDrop(vec![(addr, TOKEN)]);
        let chrome = Browser::launch(&browser, &profile, &["--window-size=1400,1000"]);
        let mut cdp = Cdp::open(&chrome, 1280, 900, &format!("http://{addr}/#token={TOKEN}"));

        // The live image updates.
        assert!(
            cdp.until("app.images >= 5", Duration::from_secs(30)),
            "no live images: {:?}, images {}",
            cdp.errors(),
            cdp.eval("app.images")
        );
        let first = cdp.eval("app.meta.frame").as_u64().unwrap();
        assert!(
            cdp.until(
                &format!("app.meta.frame > {first} && app.images >= 10"),
                Duration::from_secs(10)
            ),
            "the image stopped at frame {first}"
        );
        assert_eq!(
            cdp.eval("location.hash"),
            json!(""),
            "the token left in the address bar"
        );
        assert_eq!(cdp.eval("$('state').textContent"), json!("waiting"));

        // A click on the walker in the image sets the start pixel.
        let walker = cdp.eval("app.meta.status.walker_px");
        let (u, v) = (walker[0].as_f64().unwrap(), walker[1].as_f64().unwrap());
        let at = cdp.eval(&format!(
            "(() => {{ const c = $('live'), b = c.getBoundingClientRect(); \
             return [b.left + ({u} + 0.5) * b.width / c.width, b.top + ({v} + 0.5) * b.height / c.height]; }})()"
        ));
        cdp.click(at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
        let (x, y) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
        assert!(
            cdp.until("app.lastClick !== undefined", Duration::from_secs(5)),
            "the click at ({x}, {y}) reached no handler: {}",
            cdp.eval(&format!(
                "[String(document.elementFromPoint({x}, {y})), innerWidth, innerHeight, JSON.stringify($('live').getBoundingClientRect())]"
            ))
        );
        let answer = cdp.eval("app.lastClick.then((r) => [r.status, r.data])");
        assert_eq!(answer[0], 200, "the start pixel: {answer}");
        let clicked = cdp.eval("app.startPixel");
        let (cu, cv) = (clicked[0].as_f64().unwrap(), clicked[1].as_f64().unwrap());
        assert!(
            (cu - u).abs() <= 1.0 && (cv - v).abs() <= 1.0,
            "clicked ({u}, {v}), the page took ({cu}, {cv})"
        );
        let events = http(addr, "GET", "/api/events", Some(TOKEN), "").json();
        assert!(
            events
                .as_array()
                .unwrap()
                .iter()
                .any(|e| e["kind"] == "start_pixel"),
            "{events}"
        );
        assert!(
            cdp.until("app.robot.length > 5", Duration::from_secs(5)),
            "the map has no path"
        );

        // Arm, with the mouse: the wheels follow the walker.
        let (x, y) = cdp.centre_of("arm");
        cdp.click(x, y);
        assert!(
            cdp.until("app.status.state === 'tracking'", Duration::from_secs(15)),
            "the page never showed tracking: {}",
            cdp.eval("[app.status.state, $('message').textContent]")
        );
        assert_eq!(cdp.eval("$('arm').disabled"), json!(true));

        if let Some(out) = std::env::var_os("WALKERTRACK_SCREENSHOT") {
            // A few seconds of tracking on the map first.
            std::thread::sleep(Duration::from_secs(6));
            cdp.screenshot(&PathBuf::from(out));
        }

        // Stop, with the mouse: the run ends cleanly, the page says so.
        let (x, y) = cdp.centre_of("stop");
        cdp.click(x, y);
        let summary = run.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::OperatorStop);
        assert!(
            cdp.until("app.status.state === 'stopped'", Duration::from_secs(10)),
            "the page never showed the stop: {}",
            cdp.eval("app.status.state")
        );
        assert_eq!(cdp.eval("$('stop').disabled"), json!(true));
        // The state may read stopped a moment before the hub has the stop's reason.
        let stopped = wait_status(addr, TOKEN, Duration::from_secs(5), |s| {
            s["state"] == "stopped" && !s["stop_reason"].is_null()
        });
        assert_eq!(stopped["stop_reason"]["kind"], "operator_stop", "{stopped}");

        // No console error from the start to here.
        cdp.call("Runtime.evaluate", json!({"expression": "0"}));
        let errors = cdp.errors();
        assert!(errors.is_empty(), "the page's console: {errors:#?}");
        drop(chrome);
    });
}
