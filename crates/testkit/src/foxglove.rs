//! A Foxglove WebSocket client written from the protocol's specification
//! (`foxglove.websocket.v1`), for the tests of `live` and of the binary's
//! `--foxglove`: the upgrade offering subprotocols, the server's text
//! messages, and its binary frames (Message Data with opcode 1,
//! subscription id and log time; Time with opcode 2).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use serde_json::Value;
use tungstenite::protocol::Role;
use tungstenite::{Message, WebSocket};

/// Sends the upgrade for `target` offering `protocols`; the answer's head
/// and, on 101, the socket.
pub fn open(addr: SocketAddr, target: &str, protocols: &str) -> (String, Option<WebSocket<TcpStream>>) {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let protocols = if protocols.is_empty() {
        String::new()
    } else {
        format!("Sec-WebSocket-Protocol: {protocols}\r\n")
    };
    let request = format!(
        "GET {target} HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n{protocols}\r\n"
    );
    stream.write_all(request.as_bytes()).unwrap();
    let mut head = Vec::new();
    let mut byte = [0u8];
    while !head.ends_with(b"\r\n\r\n") {
        if stream.read_exact(&mut byte).is_err() {
            break;
        }
        head.push(byte[0]);
    }
    let head = String::from_utf8_lossy(&head).into_owned();
    if head.starts_with("HTTP/1.1 101") {
        (head, Some(WebSocket::from_raw_socket(stream, Role::Client, None)))
    } else {
        let mut rest = String::new();
        let _ = stream.read_to_string(&mut rest);
        (head + &rest, None)
    }
}

/// The next text message, as JSON (binary ones skipped).
pub fn next_text(socket: &mut WebSocket<TcpStream>) -> Value {
    loop {
        if let Message::Text(text) = socket.read().expect("a message") {
            return serde_json::from_str(&text).unwrap();
        }
    }
}

/// A binary frame as the specification lays it out.
#[derive(Debug)]
pub enum Binary {
    /// Message Data (opcode 1).
    Data {
        /// The client's subscription id.
        subscription: u32,
        /// The message's log time, ns.
        time_ns: u64,
        /// The message as the channel encodes it.
        payload: Vec<u8>,
    },
    /// Time (opcode 2), ns.
    Time(u64),
}

/// A binary frame read as the specification lays it out; a panic for an
/// opcode the server does not send.
pub fn parse(frame: &[u8]) -> Binary {
    match frame[0] {
        1 => Binary::Data {
            subscription: u32::from_le_bytes(frame[1..5].try_into().unwrap()),
            time_ns: u64::from_le_bytes(frame[5..13].try_into().unwrap()),
            payload: frame[13..].to_vec(),
        },
        2 => {
            assert_eq!(frame.len(), 9, "a Time frame is 9 bytes");
            Binary::Time(u64::from_le_bytes(frame[1..9].try_into().unwrap()))
        }
        op => panic!("opcode {op} is not the server's"),
    }
}

/// The next `count` binary frames (text ones, the server's status, kept).
pub fn binaries(socket: &mut WebSocket<TcpStream>, count: usize, texts: &mut Vec<Value>) -> Vec<Binary> {
    let mut frames = Vec::new();
    while frames.len() < count {
        match socket.read().expect("a message") {
            Message::Binary(data) => frames.push(parse(&data)),
            Message::Text(text) => texts.push(serde_json::from_str(&text).unwrap()),
            _ => {}
        }
    }
    frames
}

/// Subscribes to the advertised channel of `topic` (in `advertise`, the
/// server's advertise message) under subscription `id`; the channel's id.
pub fn subscribe(socket: &mut WebSocket<TcpStream>, advertise: &Value, topic: &str, id: u32) -> u64 {
    let channel = advertise["channels"]
        .as_array()
        .and_then(|channels| channels.iter().find(|c| c["topic"] == topic))
        .unwrap_or_else(|| panic!("{topic} is not advertised: {advertise}"))["id"]
        .as_u64()
        .unwrap();
    let message = serde_json::json!({
        "op": "subscribe",
        "subscriptions": [{ "id": id, "channelId": channel }],
    });
    socket.send(Message::text(message.to_string())).unwrap();
    channel
}
