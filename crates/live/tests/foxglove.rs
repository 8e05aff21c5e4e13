//! The Foxglove WebSocket protocol (`--foxglove`) against a simulated run,
//! with a client written here from the protocol's specification
//! (`foxglove.websocket.v1`: the subprotocol named back, `serverInfo`,
//! `advertise`, `subscribe`/`unsubscribe`, binary Message Data frames with
//! opcode 1, subscription id and receive time, Time frames with opcode 2):
//! the channels advertised are the recording's (topics, encodings, schema
//! names, schemas), the messages that arrive are byte for byte the
//! recording's messages of the same frame at the same log time, an
//! unsubscribed channel stops, a client that never reads does not slow the
//! loop, and the refusals (no token, a wrong one, no subprotocol, plain
//! HTTP, garbage) say why.

mod common;

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use common::{http, wait_status};
use serde_json::{json, Value};
use testkit::foxglove::{binaries, next_text, open, Binary};
use tungstenite::{Message, WebSocket};

const TOKEN: &str = "foxglove-token-0123456789abcdef";

/// A Foxglove client as Foxglove opens one: the token in the URL's query.
fn client(addr: SocketAddr) -> WebSocket<TcpStream> {
    let (head, socket) = open(addr, &format!("/?token={TOKEN}"), "foxglove.websocket.v1");
    assert!(
        head.to_ascii_lowercase()
            .contains("sec-websocket-protocol: foxglove.websocket.v1"),
        "{head}"
    );
    socket.unwrap_or_else(|| panic!("no upgrade: {head}"))
}

#[test]
fn foxglove_sees_a_simulated_run_as_its_recording_holds_it() {
    let dir = common::scratch("foxglove");
    let (station, link) = common::station(TOKEN, Some(&dir), |options| {
        options.foxglove = Some("127.0.0.1:0".parse().unwrap());
    });
    let addr = station.addr();
    let fox = station.foxglove_addr().unwrap();
    assert_eq!(station.foxglove_url(), Some(format!("ws://{fox}/")));
    let mut live: BTreeMap<(String, u64), Vec<Vec<u8>>> = BTreeMap::new();
    std::thread::scope(|scope| {
        let run = common::simulate(scope, &link, &dir, 60.0);
        let mut socket = client(fox);
        let info = next_text(&mut socket);
        assert_eq!(info["op"], "serverInfo", "{info}");
        assert!(info["name"].as_str().unwrap().starts_with("walkertrack"));
        assert_eq!(info["capabilities"], json!(["time"]));
        assert!(!info["sessionId"].as_str().unwrap().is_empty());
        let advertised = next_text(&mut socket);
        assert_eq!(advertised["op"], "advertise", "{advertised}");

        // The recording's channels, as the recording has them.
        let mut topics = BTreeMap::new();
        for channel in advertised["channels"].as_array().unwrap() {
            let topic = channel["topic"].as_str().unwrap();
            let spec = recording::channels::ALL
                .iter()
                .find(|s| s.topic == topic)
                .unwrap_or_else(|| panic!("{topic} is not a recording channel"));
            assert_eq!(channel["encoding"], spec.message_encoding, "{topic}");
            assert_eq!(channel["schemaName"], spec.schema_name, "{topic}");
            assert_eq!(channel["schemaEncoding"], spec.schema_encoding, "{topic}");
            let schema = channel["schema"].as_str().unwrap();
            let schema = if spec.schema_encoding == "protobuf" {
                testkit::decode_base64(schema).expect("base64")
            } else {
                schema.as_bytes().to_vec()
            };
            assert_eq!(schema, &*spec.schema_data(), "{topic}'s schema");
            topics.insert(topic.to_string(), channel["id"].as_u64().unwrap());
        }
        for topic in [
            "/camera/image",
            "/camera/calibration",
            "/camera/annotations",
            "/robot/odometry",
            "/tf",
            "/tracker/state",
            "/robot/command",
            "/events",
        ] {
            assert!(topics.contains_key(topic), "{topic} not advertised: {topics:?}");
        }

        // A client that subscribes to the images and never reads again.
        let mut stalled = client(fox);
        stalled
            .send(Message::text(
                json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": topics["/camera/image"]}]})
                    .to_string(),
            ))
            .unwrap();

        // Subscription ids of the client's choosing, one per channel.
        let subscriptions: Vec<Value> = topics
            .values()
            .map(|id| json!({"id": 100 + id, "channelId": id}))
            .collect();
        let topic_of: BTreeMap<u32, String> = topics
            .iter()
            .map(|(topic, id)| (100 + *id as u32, topic.clone()))
            .collect();
        socket
            .send(Message::text(
                json!({"op": "subscribe", "subscriptions": subscriptions}).to_string(),
            ))
            .unwrap();
        let mut texts = Vec::new();
        let mut times = Vec::new();
        let record =
            |frames: Vec<Binary>, live: &mut BTreeMap<(String, u64), Vec<Vec<u8>>>, times: &mut Vec<u64>| {
                for frame in frames {
                    match frame {
                        Binary::Time(t) => times.push(t),
                        Binary::Data {
                            subscription,
                            time_ns,
                            payload,
                        } => {
                            let topic = topic_of
                                .get(&subscription)
                                .unwrap_or_else(|| panic!("subscription {subscription} was never made"));
                            live.entry((topic.clone(), time_ns)).or_default().push(payload);
                        }
                    }
                }
            };
        record(binaries(&mut socket, 200, &mut texts), &mut live, &mut times);
        assert!(texts.is_empty(), "the server complained: {texts:?}");
        assert!(
            times.windows(2).all(|w| w[1] >= w[0]),
            "time goes back: {times:?}"
        );
        let images: Vec<_> = live.keys().filter(|(t, _)| t == "/camera/image").collect();
        assert!(images.len() >= 10, "{} images in 200 frames", images.len());
        let (_, first_image_ns) = images[0];
        let pixels = &live[&("/camera/image".to_string(), *first_image_ns)][0];
        let image = recording::protobuf::decode_raw_image(pixels).unwrap();
        assert_eq!(
            (image.width, image.height, image.encoding),
            (512, 512, &b"mono8"[..])
        );
        assert_eq!(image.data.len(), 512 * 512);
        assert_eq!(image.time_ns, *first_image_ns, "stamped with its log time");

        // The operator arms on the station: the event arrives on /events.
        let status = wait_status(addr, TOKEN, Duration::from_secs(10), |s| {
            s["walker_px"].is_array()
        });
        let walker = &status["walker_px"];
        let body = format!(r#"{{"u": {}, "v": {}}}"#, walker[0], walker[1]);
        assert_eq!(
            http(addr, "POST", "/api/start-pixel", Some(TOKEN), &body).status,
            200
        );
        assert_eq!(http(addr, "POST", "/api/arm", Some(TOKEN), "").status, 200);
        wait_status(addr, TOKEN, Duration::from_secs(10), |s| s["state"] == "tracking");

        // Unsubscribed, the images stop (once what was in flight arrived).
        socket
            .send(Message::text(
                json!({"op": "unsubscribe", "subscriptionIds": [100 + topics["/camera/image"]]}).to_string(),
            ))
            .unwrap();
        let mut after = BTreeMap::new();
        let mut tail = Vec::new();
        let mut bundles = 0;
        while bundles < 5 {
            let frame = binaries(&mut socket, 1, &mut texts).remove(0);
            bundles += usize::from(matches!(frame, Binary::Time(_)));
            tail.push(frame);
        }
        record(tail, &mut live, &mut times);
        record(binaries(&mut socket, 60, &mut texts), &mut after, &mut times);
        assert!(texts.is_empty(), "the server complained: {texts:?}");
        assert!(
            !after.keys().any(|(t, _)| t == "/camera/image"),
            "images after the unsubscribe"
        );
        assert!(after.keys().any(|(t, _)| t == "/camera/annotations"));
        live.append(&mut after);

        // The stalled client never slowed the loop.
        let status = wait_status(addr, TOKEN, Duration::from_secs(5), |_| true);
        assert_eq!(status["foxglove_clients"], 2, "{status}");
        let fps = status["fps"].as_f64().unwrap();
        assert!(fps > 27.0, "the loop at {fps} fps with a stalled Foxglove client");
        assert_eq!(http(addr, "POST", "/api/stop", Some(TOKEN), "").status, 200);
        let summary = run.join().unwrap().unwrap();
        assert_eq!(summary.stop_reason, experiment::SimStopReason::OperatorStop);
        // The events, and the run's end, came while subscribed.
        let mut late = Vec::new();
        let mut end = BTreeMap::new();
        while !end.keys().any(|(t, _)| t == "/events") || end.len() < 3 {
            record(binaries(&mut socket, 1, &mut late), &mut end, &mut times);
        }
        live.append(&mut end);
        drop(stalled);
    });

    // Every message that came live is the recording's of the same channel
    // at the same log time, byte for byte.
    let bytes = std::fs::read(dir.join(experiment::RECORDING_FILE)).unwrap();
    let mut recorded: BTreeMap<(String, u64), Vec<Vec<u8>>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        recorded
            .entry((message.channel.topic.clone(), message.log_time))
            .or_default()
            .push(message.data.into_owned());
    }
    let mut compared = BTreeMap::<&str, usize>::new();
    for ((topic, time_ns), payloads) in &live {
        let Some(in_file) = recorded.get(&(topic.clone(), *time_ns)) else {
            panic!("{topic} at {time_ns} ns came live but is not in the recording");
        };
        for payload in payloads {
            assert!(
                in_file.contains(payload),
                "{topic} at {time_ns} ns differs from the recording's"
            );
        }
        *compared.entry(topic).or_default() += payloads.len();
    }
    println!("compared with the recording, messages per topic: {compared:?}");
    for topic in [
        "/camera/image",
        "/camera/annotations",
        "/tf",
        "/events",
        "/tracker/state",
    ] {
        assert!(
            compared.get(topic).is_some_and(|&n| n > 0),
            "no {topic}: {compared:?}"
        );
    }
    let events = &live
        .iter()
        .filter(|((t, _), _)| t == "/events")
        .flat_map(|(_, p)| p)
        .map(|p| {
            serde_json::from_slice::<Value>(p).unwrap()["kind"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect::<Vec<_>>();
    assert!(events.contains(&"operator_arm".to_string()), "{events:?}");
    assert!(events.contains(&"operator_stop".to_string()), "{events:?}");
}

#[test]
fn foxglove_refusals_say_why() {
    let (station, _link) = common::station(TOKEN, None, |options| {
        options.foxglove = Some("127.0.0.1:0".parse().unwrap());
    });
    let fox = station.foxglove_addr().unwrap();
    let (head, socket) = open(fox, "/", "foxglove.websocket.v1");
    assert!(socket.is_none() && head.starts_with("HTTP/1.1 401"), "{head}");
    let (head, socket) = open(fox, "/?token=not-the-token-0123456789", "foxglove.websocket.v1");
    assert!(socket.is_none() && head.starts_with("HTTP/1.1 401"), "{head}");
    let (head, socket) = open(fox, &format!("/?token={TOKEN}"), "walkertrack.v1");
    assert!(
        socket.is_none() && head.starts_with("HTTP/1.1 400") && head.contains("foxglove.websocket.v1"),
        "{head}"
    );
    let plain = common::raw(
        fox,
        format!("GET /?token={TOKEN} HTTP/1.1\r\nHost: x\r\n\r\n").as_bytes(),
    );
    assert_eq!(plain.status, 426, "{plain:?}");
    assert!(plain.body.contains("Foxglove WebSocket server"), "{}", plain.body);
    // The token as a header does too (a script's client).
    let mut stream = TcpStream::connect(fox).unwrap();
    stream
        .write_all(
            format!(
                "GET / HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {TOKEN}\r\nUpgrade: websocket\r\n\
                 Connection: Upgrade\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: x\r\n\
                 Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n"
            )
            .as_bytes(),
        )
        .unwrap();
    let mut head = [0u8; 12];
    stream.read_exact(&mut head).unwrap();
    assert_eq!(&head, b"HTTP/1.1 101");

    // Garbage: each answered with an error status, then the client closed.
    let mut socket = client(fox);
    assert_eq!(next_text(&mut socket)["op"], "serverInfo");
    assert_eq!(next_text(&mut socket)["op"], "advertise");
    for garbage in [
        Message::text("not json"),
        Message::text(r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":999}]}"#),
        Message::text(r#"{"op":"setParameters","parameters":[]}"#),
        Message::binary(vec![1u8, 0, 0, 0, 0]),
    ] {
        socket.send(garbage).unwrap();
        let status = next_text(&mut socket);
        assert_eq!(
            (status["op"].as_str(), status["level"].as_u64()),
            (Some("status"), Some(2))
        );
        println!("{}", status["message"]);
    }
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
    assert_eq!(
        u16::from(closed.expect("closed").expect("with a reason").code),
        1008
    );
}
