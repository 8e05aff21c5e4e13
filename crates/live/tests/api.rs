//! The station's API as an operator's laptop would use it, on loopback:
//! against a simulated run going at the camera's rate (live images to 20
//! viewers at once and one that stops reading, start pixel, arm, the
//! emergency stop within 250 ms and on the recording's `/events`), and,
//! with no run behind it, the refusals (401 and the lockout, bodies too
//! large, malformed or with unknown fields, garbage on the WebSocket).

mod common;

use std::io::Write;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::{http, next_image, raw, viewer, wait_status};
use tungstenite::Message;

const TOKEN: &str = "test-token-0123456789abcdef";

#[test]
fn a_simulated_run_is_watched_and_commanded_live() {
    let dir = common::scratch("simulated");
    let (station, link) = common::station(TOKEN, Some(&dir), |_| {});
    let addr = station.addr();
    std::thread::scope(|scope| {
        let run = common::simulate(scope, &link, &dir, 60.0);
        // The page needs no token; everything else does.
        let page = http(addr, "GET", "/", None, "");
        assert_eq!(page.status, 200);
        assert!(page.body.contains("<canvas id=\"live\""));
        assert!(page
            .header("content-security-policy")
            .unwrap()
            .contains("default-src 'none'"));
        assert_eq!(http(addr, "GET", "/api/status", None, "").status, 401);

        let status = wait_status(addr, TOKEN, Duration::from_secs(30), |s| {
            s["frames"].as_u64() > Some(5)
        });
        assert_eq!(status["state"], "waiting", "{status}");
        for key in [
            "t_s",
            "frames",
            "lost_frames",
            "fps",
            "zone",
            "mode",
            "walker_px",
            "robot_pose",
            "disk_free_bytes",
            "recording_bytes",
            "board",
            "stop_reason",
        ] {
            assert!(status.get(key).is_some(), "{key} missing from {status}");
        }

        // 20 viewers at once, and one that never reads.
        let mut stalled = viewer(addr, TOKEN);
        let _ = stalled.get_mut().set_read_timeout(Some(Duration::from_millis(1)));
        let viewers: Vec<_> = (0..20)
            .map(|_| {
                scope.spawn(move || {
                    let mut socket = viewer(addr, TOKEN);
                    let mut texts = Vec::new();
                    let images: Vec<_> = (0..5).map(|_| next_image(&mut socket, &mut texts)).collect();
                    (images, texts)
                })
            })
            .collect();
        for viewer in viewers {
            let (images, texts) = viewer.join().unwrap();
            let frames: Vec<u64> = images.iter().map(|i| i.meta["frame"].as_u64().unwrap()).collect();
            assert!(
                frames.windows(2).all(|w| w[1] > w[0]),
                "images in order: {frames:?}"
            );
            let first = &images[0].meta;
            assert_eq!(first["width_px"], 512);
            assert_eq!(first["scale"], 2);
            assert!(first["overlay"]["inner_px"].as_f64().unwrap() > 0.0);
            assert!(images.iter().all(|i| i.jpeg_bytes > 1000));
            assert!(texts.iter().any(|t| t["type"] == "status"), "{texts:?}");
        }
        // A viewer that acknowledges gets at most two images ahead of what
        // it acknowledged (fewer, never late), the status all the same.
        let mut acking = viewer(addr, TOKEN);
        next_image(&mut acking, &mut Vec::new());
        acking.send(Message::text("{\"type\":\"ack\"}")).unwrap();
        acking
            .get_mut()
            .set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let listen = |socket: &mut tungstenite::WebSocket<TcpStream>, for_s: f64| {
            let (mut images, mut statuses) = (0, 0);
            let until = Instant::now() + Duration::from_secs_f64(for_s);
            while Instant::now() < until {
                match socket.read() {
                    Ok(Message::Binary(_)) => images += 1,
                    Ok(Message::Text(t)) if t.contains("\"status\"") => statuses += 1,
                    _ => {}
                }
            }
            (images, statuses)
        };
        // What was sent before the acknowledgement arrived, then its two.
        listen(&mut acking, 1.5);
        let (images, statuses) = listen(&mut acking, 1.5);
        assert_eq!(images, 0, "unacknowledged images went on coming");
        assert!(statuses >= 2, "the status stopped with the images: {statuses}");
        acking.send(Message::text("{\"type\":\"ack\"}")).unwrap();
        let (images, _) = listen(&mut acking, 1.5);
        assert_eq!(images, 1, "one acknowledgement, one image");
        drop(acking);

        // Viewers never slow the loop: still at the camera's rate.
        let status = wait_status(addr, TOKEN, Duration::from_secs(5), |_| true);
        let fps = status["fps"].as_f64().unwrap();
        assert!(fps > 27.0, "the loop at {fps} fps with 21 viewers: {status}");
        let after = wait_status(addr, TOKEN, Duration::from_secs(5), |s| {
            s["frames"].as_u64() > Some(status["frames"].as_u64().unwrap() + 10)
        });
        println!(
            "with 21 viewers: {fps:.1} fps; frames {} -> {}",
            status["frames"], after["frames"]
        );

        // A wrong token stops nothing.
        assert_eq!(
            http(addr, "POST", "/api/estop", Some("not-the-token-0123456789"), "").status,
            401
        );
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(
            wait_status(addr, TOKEN, Duration::from_secs(1), |_| true)["state"],
            "waiting"
        );

        // The start pixel: inside the frame and while the wheels are still.
        let outside = http(
            addr,
            "POST",
            "/api/start-pixel",
            Some(TOKEN),
            r#"{"u": 700, "v": 10}"#,
        );
        assert_eq!(outside.status, 409, "{outside:?}");
        // Where the walker is now, as an operator clicks on the live image:
        // the status read above is a second or more old, and the walker walks.
        let now = wait_status(addr, TOKEN, Duration::from_secs(5), |s| !s["walker_px"].is_null());
        let walker = now["walker_px"].clone();
        let body = format!(r#"{{"u": {}, "v": {}}}"#, walker[0], walker[1]);
        let start = http(addr, "POST", "/api/start-pixel", Some(TOKEN), &body);
        assert_eq!(start.status, 200, "{start:?}");
        let arm = http(addr, "POST", "/api/arm", Some(TOKEN), "");
        assert_eq!(arm.status, 200, "{arm:?}");
        let tracking = wait_status(addr, TOKEN, Duration::from_secs(10), |s| s["state"] == "tracking");
        assert_eq!(tracking["mode"], "tracking");
        let late = http(addr, "POST", "/api/start-pixel", Some(TOKEN), &body);
        assert_eq!(
            late.status, 409,
            "no start pixel with the wheels enabled: {late:?}"
        );

        // The emergency stop: answered once the wheels were told.
        let sent = Instant::now();
        let estop = http(addr, "POST", "/api/estop", Some(TOKEN), "{}");
        let round_trip_ms = sent.elapsed().as_secs_f64() * 1e3;
        assert_eq!(estop.status, 200, "{estop:?}");
        let message = estop.json()["message"].as_str().unwrap().to_string();
        let latency_ms: f64 = message
            .split(" ms after")
            .next()
            .and_then(|m| m.rsplit(' ').next())
            .and_then(|m| m.parse().ok())
            .unwrap_or_else(|| panic!("no latency in {message}"));
        println!("estop: {message} (round trip {round_trip_ms:.1} ms)");
        assert!(latency_ms < 250.0 && round_trip_ms < 250.0, "{message}");
        let summary = run.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::EmergencyStop);

        // The state may read stopped a moment before the hub has the stop's reason.
        let stopped = wait_status(addr, TOKEN, Duration::from_secs(5), |s| {
            s["state"] == "stopped" && !s["stop_reason"].is_null()
        });
        assert_eq!(stopped["stop_reason"]["kind"], "estop", "{stopped}");
        assert_eq!(http(addr, "POST", "/api/arm", Some(TOKEN), "").status, 409);
        drop(stalled);

        let recording = recording::Recording::open(&dir.join(experiment::RECORDING_FILE)).unwrap();
        let events: Vec<_> = recording
            .frames()
            .unwrap()
            .flat_map(|f| f.unwrap().events)
            .collect();
        // The operator's events in order; a loss and its end may come between
        // them on a loaded machine, where the pointed pixel is a few frames old.
        let operator = |kind: &&str| !matches!(*kind, "lost" | "reacquired");
        let kinds: Vec<&str> = events.iter().map(|e| e.kind.as_str()).filter(operator).collect();
        assert_eq!(
            kinds,
            ["start_pixel", "operator_arm", "armed", "estop"],
            "{events:?}"
        );
        let estop = events.last().unwrap();
        assert!(
            estop.message.contains("operator 127.0.0.1 (POST /api/estop)"),
            "{estop:?}"
        );
        let live_events = http(addr, "GET", "/api/events", Some(TOKEN), "").json();
        assert_eq!(
            live_events.as_array().unwrap().len(),
            events.len(),
            "the live events are the recording's: {live_events}"
        );
        let paths = http(addr, "GET", "/api/path", Some(TOKEN), "").json();
        assert!(!paths["walker"].as_array().unwrap().is_empty());
    });
}

#[test]
fn wrong_tokens_bad_bodies_and_garbage_are_refused() {
    let (station, _link) = common::station(TOKEN, None, |_| {});
    let addr = station.addr();
    // Bodies: too large, malformed, unknown fields, wrong method, unknown routes.
    let big = format!(
        "POST /api/start-pixel HTTP/1.1\r\nAuthorization: Bearer {TOKEN}\r\nContent-Length: 100000\r\n\r\n"
    );
    assert_eq!(raw(addr, big.as_bytes()).status, 413);
    let cases = [
        (
            "POST",
            "/api/start-pixel",
            r#"{"u": 1, "v": 2, "force": true}"#,
            400,
            "unknown field",
        ),
        (
            "POST",
            "/api/start-pixel",
            r#"{"u": "left", "v": 2}"#,
            400,
            "invalid type",
        ),
        ("POST", "/api/start-pixel", "{", 400, "EOF"),
        ("POST", "/api/stop", r#"{"now": 1}"#, 400, "unknown field"),
        ("GET", "/api/arm", "", 405, "POST it"),
        ("POST", "/api/status", "", 405, "GET"),
        ("GET", "/api/nothing", "", 404, "no such API"),
        ("GET", "/api/live", "", 426, "WebSocket"),
    ];
    for (method, path, body, status, words) in cases {
        let reply = http(addr, method, path, Some(TOKEN), body);
        assert_eq!(reply.status, status, "{method} {path} {body}: {reply:?}");
        assert!(
            reply.body.contains(words),
            "{method} {path} {body}: {}",
            reply.body
        );
    }
    let chunked =
        format!("POST /api/arm HTTP/1.1\r\nAuthorization: Bearer {TOKEN}\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n");
    assert_eq!(raw(addr, chunked.as_bytes()).status, 411);
    assert_eq!(raw(addr, b"NONSENSE\r\n\r\n").status, 400);

    // Garbage on the WebSocket: answered, then the viewer closed; the
    // server goes on.
    let mut socket = viewer(addr, TOKEN);
    socket.send(Message::text("{\"type\":\"ping\"}")).unwrap();
    socket.send(Message::text("not json")).unwrap();
    socket.send(Message::binary(vec![0u8; 100])).unwrap();
    let mut replies = Vec::new();
    while replies.len() < 3 {
        if let Message::Text(t) = socket.read().unwrap() {
            let value: serde_json::Value = serde_json::from_str(&t).unwrap();
            if value["type"] != "status" {
                replies.push(value["type"].as_str().unwrap().to_string());
            }
        }
    }
    assert_eq!(replies, ["pong", "error", "error"]);
    for _ in 0..30 {
        if socket.send(Message::text("garbage")).is_err() {
            break;
        }
    }
    let closed = (0..200).find_map(|_| match socket.read() {
        Ok(Message::Close(frame)) => Some(frame),
        Ok(_) => None,
        Err(_) => Some(None),
    });
    let frame = closed.expect("closed").expect("with a reason");
    assert_eq!(u16::from(frame.code), 1008);
    // A WebSocket frame over the limit closes at once.
    let mut big = viewer(addr, TOKEN);
    let _ = big.send(Message::binary(vec![1u8; 64 * 1024]));
    assert!((0..200).any(|_| matches!(big.read(), Ok(Message::Close(_)) | Err(_))));
    assert_eq!(http(addr, "GET", "/api/status", Some(TOKEN), "").status, 200);

    // A WebSocket without the token.
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .write_all(
            b"GET /api/live HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: x\r\n\r\n",
        )
        .unwrap();
    let mut answer = String::new();
    std::io::Read::read_to_string(&mut stream, &mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 401"), "{answer}");

    // Wrong tokens: 401 and nothing happens; beyond the free failures the
    // address is locked out (429), the right token included, for a while.
    let commands_before = http(addr, "GET", "/api/events", Some(TOKEN), "").json();
    let mut statuses = Vec::new();
    for _ in 0..live::auth::FREE_FAILURES {
        statuses.push(http(addr, "POST", "/api/estop", Some("wrong-token-0123456789"), "").status);
    }
    assert!(statuses.iter().all(|&s| s == 401), "{statuses:?}");
    let locked = http(addr, "POST", "/api/estop", Some("wrong-token-0123456789"), "");
    assert_eq!(locked.status, 401, "the failure that locks");
    let refused = http(addr, "GET", "/api/status", Some(TOKEN), "");
    assert_eq!(refused.status, 429, "{refused:?}");
    assert_eq!(refused.header("retry-after"), Some("1"));
    std::thread::sleep(Duration::from_millis(1100));
    assert_eq!(http(addr, "GET", "/api/status", Some(TOKEN), "").status, 200);
    assert_eq!(
        http(addr, "GET", "/api/events", Some(TOKEN), "").json(),
        commands_before
    );
}
