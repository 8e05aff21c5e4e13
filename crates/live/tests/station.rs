//! The lab's station (`walkertrack station`, `live::Station`) over robots
//! on loopback, as a laptop in the lab would use it: two simulated robots
//! going at the camera's rate, a third whose station refuses the token the
//! lab gave for it, and a fourth that is not there. The station shows the
//! status of each and how its link stands (up, refused, down), relays the
//! live images of both running robots to its own viewers (one of which
//! never reads), relays a stop to one robot that stops only that one,
//! refuses what a robot would refuse before it travels, and shows a robot
//! that went away as down with its last status kept.

mod common;

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use common::{http, viewer, wait_status};
use live::robot_link::RobotSpec;
use live::{Station, StationOptions, Token};
use serde_json::Value;
use tungstenite::Message;

const ROBOT_A: &str = "robot-a-token-0123456789abcdef";
const ROBOT_B: &str = "robot-b-token-0123456789abcdef";
const ROBOT_C: &str = "robot-c-token-0123456789abcdef";
const STATION: &str = "station-token-0123456789abcdef";

/// The station's `/api/robots` once `test` holds of it, within `timeout`.
fn wait_robots(station: SocketAddr, timeout: Duration, test: impl Fn(&[Value]) -> bool) -> Vec<Value> {
    let start = Instant::now();
    loop {
        let reply = http(station, "GET", "/api/robots", Some(STATION), "");
        assert_eq!(reply.status, 200, "{reply:?}");
        let robots = reply.json()["robots"].as_array().unwrap().clone();
        if test(&robots) {
            return robots;
        }
        assert!(
            start.elapsed() < timeout,
            "the station never showed it: {robots:#?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn the_station_shows_each_robot_and_stops_only_the_one_asked() {
    let dir = common::scratch("station");
    let (dir_a, dir_b) = (dir.join("a"), dir.join("b"));
    std::fs::create_dir_all(&dir_a).unwrap();
    std::fs::create_dir_all(&dir_b).unwrap();
    let (a, link_a) = common::station(ROBOT_A, Some(&dir_a), |_| {});
    let (b, link_b) = common::station(ROBOT_B, Some(&dir_b), |_| {});
    let (c, _link_c) = common::station(ROBOT_C, None, |_| {});
    let dead = common::nobody_there();
    let robots = vec![
        common::robot_spec(&dir, "a.token", a.addr(), ROBOT_A),
        common::robot_spec(&dir, "b.token", b.addr(), ROBOT_B),
        common::robot_spec(&dir, "c.token", c.addr(), "not-robot-c-token-0123456789"),
        common::robot_spec(&dir, "d.token", dead, ROBOT_A),
    ];
    let station = common::lab_station(STATION, robots);
    let addr = station.addr();
    let (a_addr, b_addr) = (a.addr(), b.addr());
    std::thread::scope(|scope| {
        let run_a = common::simulate(scope, &link_a, &dir_a, 60.0);
        let run_b = common::simulate(scope, &link_b, &dir_b, 60.0);
        let _stop = common::StopOnDrop(vec![(a_addr, ROBOT_A), (b_addr, ROBOT_B)]);

        // The page needs no token; the API does.
        let page = http(addr, "GET", "/", None, "");
        assert_eq!(page.status, 200);
        assert!(page.body.contains("walkertrack station"));
        assert_eq!(http(addr, "GET", "/api/robots", None, "").status, 401);
        assert_eq!(
            http(addr, "GET", "/api/robots", Some("wrong-station-token-0123"), "").status,
            401
        );

        // Each robot as it stands.
        let robots = wait_robots(addr, Duration::from_secs(30), |r| {
            let running = |i: usize| r[i]["link"] == "up" && r[i]["status"]["frames"].as_u64() > Some(5);
            running(0) && running(1) && r[2]["link"] == "refused" && r[3]["link"] == "down"
        });
        assert_eq!(robots[0]["name"], a_addr.to_string());
        assert_eq!(robots[0]["status"]["state"], "waiting", "{:#}", robots[0]);
        let refused = robots[2]["message"].as_str().unwrap();
        assert!(refused.contains("refused the station's token"), "{refused}");
        let down = robots[3]["message"].as_str().unwrap();
        assert!(down.contains("cannot connect"), "{down}");
        assert!(robots[3]["status"].is_null());

        // Live images of both running robots, in order, on one socket,
        // beside a viewer that never reads.
        let stalled = viewer(addr, STATION);
        let mut socket = viewer(addr, STATION);
        let mut frames: [Vec<u64>; 2] = [Vec::new(), Vec::new()];
        let mut views = 0;
        let start = Instant::now();
        while frames.iter().any(|f| f.len() < 5) {
            assert!(start.elapsed() < Duration::from_secs(20), "images: {frames:?}");
            match socket.read().expect("a message") {
                Message::Binary(data) => {
                    let index = u32::from_le_bytes(data[..4].try_into().unwrap()) as usize;
                    let n = u32::from_le_bytes(data[4..8].try_into().unwrap()) as usize;
                    let meta: Value = serde_json::from_slice(&data[8..8 + n]).unwrap();
                    assert_eq!(&data[8 + n..10 + n], &[0xFF, 0xD8], "a JPEG follows");
                    assert!(index < 2, "an image from robot {index}, which has no run");
                    frames[index].push(meta["frame"].as_u64().unwrap());
                    socket.send(Message::text(r#"{"type":"ack"}"#)).unwrap();
                }
                Message::Text(text) => {
                    let value: Value = serde_json::from_str(&text).unwrap();
                    if value["type"] == "robots" {
                        assert_eq!(value["robots"].as_array().unwrap().len(), 4);
                        views += 1;
                    }
                }
                _ => {}
            }
        }
        for f in &frames {
            assert!(f.windows(2).all(|w| w[1] > w[0]), "images in order: {frames:?}");
        }
        assert!(views >= 1, "no robots message");
        drop(stalled);

        // A viewer that reads but never acknowledges gets its window of
        // images and no more, and still the robots' news.
        let mut silent = viewer(addr, STATION);
        silent
            .get_mut()
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let (mut images, mut news) = (0, 0);
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(1500) {
            match silent.read() {
                Ok(Message::Binary(_)) => images += 1,
                Ok(Message::Text(_)) => news += 1,
                _ => {}
            }
        }
        let window = live::station::IMAGES_IN_FLIGHT_PER_ROBOT * 4;
        assert_eq!(images, window, "images without acknowledgement");
        assert!(news >= 2, "{news} news in 1.5 s");
        drop(silent);

        // What a robot would refuse is refused here; robots away say why.
        let post = |path: &str, token: Option<&str>, body: &str| http(addr, "POST", path, token, body);
        let answer = post("/api/robots/2/stop", Some(STATION), "");
        assert_eq!(answer.status, 502, "{answer:?}");
        assert!(answer.json()["error"]
            .as_str()
            .unwrap()
            .contains("refused the station's token"));
        let answer = post("/api/robots/3/estop", Some(STATION), "");
        assert_eq!(answer.status, 502, "{answer:?}");
        assert!(answer.json()["error"].as_str().unwrap().contains("is down"));
        assert_eq!(post("/api/robots/9/stop", Some(STATION), "").status, 404);
        assert_eq!(post("/api/robots/0/jump", Some(STATION), "").status, 404);
        assert_eq!(post("/api/robots/0/stop", None, "").status, 401);
        assert_eq!(
            http(addr, "GET", "/api/robots/0/stop", Some(STATION), "").status,
            405
        );
        let answer = post("/api/robots/0/start-pixel", Some(STATION), r#"{"u": 1}"#);
        assert_eq!(answer.status, 400, "{answer:?}");
        assert!(answer.body.contains("missing field"), "{answer:?}");
        let answer = post("/api/robots/0/stop", Some(STATION), r#"{"now": true}"#);
        assert_eq!(answer.status, 400, "{answer:?}");

        // A start pixel relayed to robot 0 reaches its loop.
        let answer = post(
            "/api/robots/0/start-pixel",
            Some(STATION),
            r#"{"u": 255, "v": 256}"#,
        );
        assert_eq!(answer.status, 200, "{answer:?}");
        assert_eq!(answer.json()["robot"], a_addr.to_string());

        // A stop relayed to robot 1 stops robot 1 only.
        let answer = post("/api/robots/1/stop", Some(STATION), "");
        assert_eq!(answer.status, 200, "{answer:?}");
        assert_eq!(answer.json()["command"], "stop");
        assert_eq!(answer.json()["robot"], b_addr.to_string());
        let summary = run_b.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::OperatorStop);
        let before = wait_status(a_addr, ROBOT_A, Duration::from_secs(5), |_| true);
        std::thread::sleep(Duration::from_millis(1000));
        let after = wait_status(a_addr, ROBOT_A, Duration::from_secs(5), |_| true);
        assert_ne!(after["state"], "stopped", "robot 0 was stopped too: {after}");
        assert!(
            after["frames"].as_u64() > before["frames"].as_u64(),
            "robot 0 stood still: {before} then {after}"
        );
        let robots = wait_robots(addr, Duration::from_secs(10), |r| {
            r[1]["status"]["state"] == "stopped" && r[0]["status"]["state"] != "stopped"
        });
        assert_eq!(robots[1]["status"]["stop_reason"]["kind"], "operator_stop");

        // Robot 1 going away shows as down, its last status kept; robot 0 goes on.
        drop(b);
        let robots = wait_robots(addr, Duration::from_secs(15), |r| r[1]["link"] == "down");
        assert_eq!(robots[1]["status"]["state"], "stopped");
        assert_eq!(robots[0]["link"], "up");

        let answer = post("/api/robots/0/stop", Some(STATION), "");
        assert_eq!(answer.status, 200, "{answer:?}");
        let summary = run_a.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::OperatorStop);
    });
    drop(station);
}

#[test]
fn a_station_without_a_robots_token_does_not_start() {
    let dir = common::scratch("station-refusals");
    let refusal = |robots: Vec<RobotSpec>| {
        let options = StationOptions::new(
            "127.0.0.1:0".parse().unwrap(),
            Token::parse(STATION).unwrap(),
            robots,
        );
        Station::start(options).err().expect("refused").to_string()
    };
    let nowhere: SocketAddr = "127.0.0.1:9".parse().unwrap();
    let missing = dir.join("no-such.token");
    let missing = RobotSpec::parse(&format!("http://{nowhere}#token-file={}", missing.display())).unwrap();
    let error = refusal(vec![missing]);
    assert!(error.contains("no-such.token"), "{error}");
    let error = refusal(vec![common::robot_spec(&dir, "short.token", nowhere, "short")]);
    assert!(
        error.contains("short.token") && error.contains("at least 16"),
        "{error}"
    );
    let error = refusal(vec![]);
    assert!(error.contains("at least one robot"), "{error}");
}
