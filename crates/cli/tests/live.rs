//! The live link through the binary, as a lab starts it: `walkertrack
//! simulate --serve --foxglove` as a process, a Foxglove client (written
//! from the protocol's specification: `testkit::foxglove`) that connects,
//! subscribes to the camera and receives its images, and `walkertrack
//! station` as a second process over that robot, which shows it live and
//! relays the operator's stop to it: the run ends cleanly with the
//! operator's stop in `summary.json`, and the station ends on SIGTERM.
//! The station's refusals of a token on its command line and of a missing
//! token file are checked too.

#![cfg(unix)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::time::{Duration, Instant};

mod common;
use common::{json_file, s, scratch, stderr, walkertrack, Background};

const ROBOT_TOKEN: &str = "cli-robot-token-0123456789abcdef";

/// Kills the process `pid` when a failing test unwinds, so that a station
/// (which serves until told) never outlives its test.
struct KillOnPanic(u32);

impl Drop for KillOnPanic {
    fn drop(&mut self) {
        if std::thread::panicking() {
            let _ = std::process::Command::new("kill")
                .args(["-KILL", &self.0.to_string()])
                .status();
        }
    }
}

/// The `HOST:PORT` after `prefix` in what `run` said, once it said it.
fn address_after(run: &Background, prefix: &str) -> SocketAddr {
    let start = Instant::now();
    loop {
        let said = run.said();
        let found = said
            .split(prefix)
            .nth(1)
            .and_then(|rest| rest.split(['/', '\n', '?']).next())
            .and_then(|text| text.parse().ok());
        if let Some(addr) = found {
            return addr;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "`{prefix}` never printed: {said}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `method path` with the bearer `token`: the status and the body as JSON.
fn http(addr: SocketAddr, method: &str, path: &str, token: &str) -> (u16, serde_json::Value) {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {token}\r\nContent-Length: 0\r\n\r\n"
    );
    stream.write_all(request.as_bytes()).unwrap();
    let mut answer = String::new();
    let _ = stream.read_to_string(&mut answer);
    let (head, body) = answer
        .split_once("\r\n\r\n")
        .unwrap_or_else(|| panic!("{answer}"));
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    (
        status,
        serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}")),
    )
}

fn token_of(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap().trim().to_string()
}

#[test]
fn foxglove_and_the_station_see_a_simulated_run_served_by_the_binary() {
    let dir = scratch("served");
    let run_dir = dir.join("run");
    let robot_token = dir.join("robot.token");
    std::fs::write(&robot_token, format!("{ROBOT_TOKEN}\n")).unwrap();
    let robot = Background::start(&[
        "simulate",
        "--scenario",
        "atta",
        "--duration",
        "120",
        "--out",
        s(&run_dir),
        "--serve",
        "127.0.0.1:0",
        "--foxglove",
        "127.0.0.1:0",
        "--token-file",
        s(&robot_token),
        "--linger",
        "0",
    ]);
    let station_addr = address_after(&robot, "the operator's station: http://");
    let foxglove_addr = address_after(&robot, "Foxglove: open connection ws://");

    // A Foxglove client, as Foxglove opens one: the token in the query.
    let (head, socket) = testkit::foxglove::open(
        foxglove_addr,
        &format!("/?token={ROBOT_TOKEN}"),
        "foxglove.websocket.v1",
    );
    let mut socket = socket.unwrap_or_else(|| panic!("no upgrade: {head}"));
    let info = testkit::foxglove::next_text(&mut socket);
    assert_eq!(info["op"], "serverInfo", "{info}");
    let advertise = testkit::foxglove::next_text(&mut socket);
    assert_eq!(advertise["op"], "advertise", "{advertise}");
    testkit::foxglove::subscribe(&mut socket, &advertise, "/camera/image", 7);
    let mut images = Vec::new();
    let mut texts = Vec::new();
    while images.len() < 3 {
        for frame in testkit::foxglove::binaries(&mut socket, 1, &mut texts) {
            if let testkit::foxglove::Binary::Data {
                subscription,
                time_ns,
                payload,
            } = frame
            {
                assert_eq!(subscription, 7, "only the camera was subscribed to");
                images.push((time_ns, payload.len()));
            }
        }
    }
    assert!(
        images.windows(2).all(|w| w[1].0 > w[0].0),
        "log times rise: {images:?}"
    );
    // A 512 x 512 mono8 RawImage: the pixels and the message's other fields.
    assert!(images.iter().all(|&(_, n)| n > 512 * 512), "{images:?}");
    drop(socket);

    // The station over that robot, as a second process.
    let station_token = dir.join("station.token");
    let robot_url = format!("http://{station_addr}#token-file={}", robot_token.display());
    let station = Background::start(&[
        "station",
        "--robot",
        &robot_url,
        "--listen",
        "127.0.0.1:0",
        "--token-file",
        s(&station_token),
    ]);
    let _kill = KillOnPanic(station.pid());
    let lab = address_after(&station, "the station: http://");
    let station_key = token_of(&station_token);
    let start = Instant::now();
    loop {
        let (status, robots) = http(lab, "GET", "/api/robots", &station_key);
        assert_eq!(status, 200, "{robots}");
        let robot = &robots["robots"][0];
        if robot["link"] == "up" && robot["status"]["frames"].as_u64() > Some(0) {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "never live: {robots:#}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let (status, answer) = http(lab, "POST", "/api/robots/0/stop", &station_key);
    assert_eq!(status, 200, "{answer}");
    let robot = robot.finish();
    assert!(robot.status.success(), "{}", stderr(&robot));
    let summary = json_file(&run_dir.join("summary.json"));
    assert_eq!(summary["stop_reason"], "operator_stop", "{summary:#}");

    station.signal("TERM");
    let station = station.finish();
    assert!(station.status.success(), "{}", stderr(&station));
    assert!(
        stderr(&station).contains("the robots go on"),
        "{}",
        stderr(&station)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_station_refuses_a_token_on_its_command_line_and_a_missing_token_file() {
    let o = walkertrack(&[
        "station",
        "--robot",
        "http://127.0.0.1:8080#token=0123456789abcdef0123",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--robot") && stderr(&o).contains("(ps)"),
        "{}",
        stderr(&o)
    );
    let o = walkertrack(&[
        "station",
        "--robot",
        "http://127.0.0.1:8080#token-file=/no/such/robot.token",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("/no/such/robot.token"), "{}", stderr(&o));
    let o = walkertrack(&["station"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--robot"), "{}", stderr(&o));
}
