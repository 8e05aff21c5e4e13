//! The lab's station page (`walkertrack station`) in a real browser:
//! headless Chromium driven over the DevTools protocol (`testkit`), over
//! two simulated robots at the camera's rate and a third that is not
//! there. The page loads with no console error, both robots' live images
//! update, the absent robot shows as down, and the Stop button of one
//! robot, clicked with the mouse, stops that robot and not the other.
//!
//! `docs/images/station-page.png` is this test's screenshot, written when
//! `WALKERTRACK_SCREENSHOT` names a file. Skipped, saying so, where no
//! Chromium is installed.

mod common;

use std::path::PathBuf;
use std::time::Duration;

use common::{http, wait_status};
use serde_json::json;
use testkit::chromium::{Browser, Cdp};

const ROBOT_A: &str = "page-robot-a-0123456789abcdef";
const ROBOT_B: &str = "page-robot-b-0123456789abcdef";
const STATION: &str = "page-station-0123456789abcdef";

#[test]
fn the_station_page_shows_both_robots_live_and_stops_the_one_clicked() {
    let Some(browser) = testkit::chromium::find() else {
        eprintln!("{}", testkit::chromium::SKIPPED);
        return;
    };
    let dir = common::scratch("station-browser");
    let profile = dir.join("profile");
    let (dir_a, dir_b) = (dir.join("a"), dir.join("b"));
    for d in [&profile, &dir_a, &dir_b] {
        std::fs::create_dir_all(d).unwrap();
    }
    let (a, link_a) = common::station(ROBOT_A, Some(&dir_a), |_| {});
    let (b, link_b) = common::station(ROBOT_B, Some(&dir_b), |_| {});
    let dead = common::nobody_there();
    let robots = vec![
        common::robot_spec(&dir, "a.token", a.addr(), ROBOT_A),
        common::robot_spec(&dir, "b.token", b.addr(), ROBOT_B),
        common::robot_spec(&dir, "c.token", dead, ROBOT_A),
    ];
    let station = common::lab_station(STATION, robots);
    let addr = station.addr();
    let (a_addr, b_addr) = (a.addr(), b.addr());
    std::thread::scope(|scope| {
        let run_a = common::simulate(scope, &link_a, &dir_a, 120.0);
        let run_b = common::simulate(scope, &link_b, &dir_b, 120.0);
        let _stop = common::StopOnDrop(vec![(a_addr, ROBOT_A), (b_addr, ROBOT_B)]);
        let chrome = Browser::launch(&browser, &profile, &["--window-size=1400,1000"]);
        let mut cdp = Cdp::open(&chrome, 1000, 650, &format!("http://{addr}/#token={STATION}"));

        // Both live images update.
        assert!(
            cdp.until(
                "app.robots.length === 3 && app.robots[0].images >= 5 && app.robots[1].images >= 5",
                Duration::from_secs(60)
            ),
            "no live images: {:?}, {}, {}",
            cdp.errors(),
            cdp.eval("JSON.stringify([app.robots.map((r) => r.images), app.views, $('link').textContent])"),
            cdp.eval("location.href")
        );
        let first = cdp.eval("app.robots.map((r) => r.meta ? r.meta.frame : null)");
        let expression = format!(
            "app.robots[0].meta.frame > {} && app.robots[1].meta.frame > {}",
            first[0], first[1]
        );
        assert!(
            cdp.until(&expression, Duration::from_secs(10)),
            "an image stopped: {first}"
        );
        assert_eq!(
            cdp.eval("location.hash"),
            json!(""),
            "the token left in the address bar"
        );
        assert!(
            cdp.until(
                "$('link-2').textContent === 'down' && $('link-0').textContent === 'up'",
                Duration::from_secs(10)
            ),
            "{}",
            cdp.eval("[$('link-0').textContent, $('link-2').textContent, $('why-2').textContent]")
        );
        assert_eq!(cdp.eval("$('stop-2').disabled"), json!(true));
        assert_eq!(cdp.eval("app.robots[2].images"), json!(0));

        if let Some(out) = std::env::var_os("WALKERTRACK_SCREENSHOT") {
            cdp.screenshot(&PathBuf::from(out));
        }

        // Stop on robot 1, with the mouse: robot 1 stops, robot 0 goes on.
        let (x, y) = cdp.centre_of("stop-1");
        cdp.click(x, y);
        let summary = run_b.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::OperatorStop);
        assert!(
            cdp.until("$('state-1').textContent === 'stopped'", Duration::from_secs(10)),
            "the page never showed robot 1 stopped: {}",
            cdp.eval("$('state-1').textContent")
        );
        assert_eq!(cdp.eval("$('stop-1').disabled"), json!(true));
        let before = cdp.eval("app.robots[0].images").as_u64().unwrap();
        assert!(
            cdp.until(
                &format!("app.robots[0].images > {before} + 5"),
                Duration::from_secs(10)
            ),
            "robot 0's image stopped with robot 1"
        );
        let status = wait_status(a_addr, ROBOT_A, Duration::from_secs(5), |_| true);
        assert_eq!(status["state"], "waiting", "robot 0 was touched: {status}");
        assert_eq!(cdp.eval("$('state-0').textContent"), json!("waiting"));

        // No console error from the start to here.
        cdp.call("Runtime.evaluate", json!({"expression": "0"}));
        let errors = cdp.errors();
        assert!(errors.is_empty(), "the page's console: {errors:#?}");
        drop(chrome);

        http(a_addr, "POST", "/api/stop", Some(ROBOT_A), "");
        let summary = run_a.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::OperatorStop);
    });
    drop(station);
}
