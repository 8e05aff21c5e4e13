//! The WebSocket `/api/live`: the upgrade (RFC 6455's handshake, done here
//! so the HTTP side stays this crate's) and one viewer's session.
//!
//! A browser cannot set `Authorization` on a WebSocket, so the token may
//! also come as a subprotocol, `walkertrack.token.TOKEN`, beside
//! [`SUBPROTOCOL`] (`walkertrack.v1`), which the server then names back.
//!
//! The session sends, as they come:
//! - binary messages, one per live image: a little-endian u32 length `n`,
//!   `n` bytes of JSON (`frame`, `t_s`, `width_px`, `height_px`, `scale`:
//!   frame pixels per image pixel, `overlay`, `status`), then a JPEG;
//! - text messages, JSON with a `type`: `status` (as `/api/status`, when it
//!   changes, at most [`STATUS_PERIOD`] apart), `event` (each `/events`
//!   record of the run as it happens: `time_s`, `kind`, `message`).
//!
//! It reads what the viewer sends between images: `{"type":"ping"}` is
//! answered `{"type":"pong"}`; `{"type":"ack"}` acknowledges one image as
//! drawn: a viewer that has acknowledged once is sent images only while it
//! has fewer than [`IMAGES_IN_FLIGHT`] unacknowledged, so a slow browser
//! gets fewer images, never late ones (its socket and its own queue of
//! messages would otherwise hold seconds of them); the status and the
//! events go on regardless. A viewer that never acknowledges (a script, the
//! station's link) gets every image the hub makes for it, latest first.
//! Anything else gets `{"type":"error"}` and,
//! after [`MAX_BAD_MESSAGES`], the connection is closed (code 1008); a
//! violation of the protocol closes it at once. A viewer that does not
//! read is dropped once a write has waited [`WRITE_TIMEOUT`].

use std::time::{Duration, Instant};

use tungstenite::protocol::{frame::coding::CloseCode, CloseFrame, Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

use crate::http::{is_timeout, Request, Response, Stream};
use crate::hub::Hub;

/// The subprotocol of this API.
pub const SUBPROTOCOL: &str = "walkertrack.v1";
/// The prefix of the subprotocol that carries the token.
pub const TOKEN_PREFIX: &str = "walkertrack.token.";
/// The largest message a viewer may send.
pub const MAX_MESSAGE_BYTES: usize = 4 * 1024;
/// Messages a viewer may get wrong before it is closed.
pub const MAX_BAD_MESSAGES: u32 = 20;
/// How long one write may wait for a viewer that does not read.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// The status is sent at least this often, changed or not.
pub const STATUS_PERIOD: Duration = Duration::from_millis(500);
/// Images an acknowledging viewer may have unacknowledged.
pub const IMAGES_IN_FLIGHT: u32 = 2;
/// How long a session waits for a new image before reading.
const FRAME_WAIT: Duration = Duration::from_millis(40);
/// How long a read waits for what the viewer sends.
const READ_WAIT: Duration = Duration::from_millis(2);

const ACCEPT_GUID: &str = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";

/// Whether `request` asks to upgrade to a WebSocket.
pub fn is_upgrade(request: &Request) -> bool {
    request
        .header("upgrade")
        .is_some_and(|u| u.eq_ignore_ascii_case("websocket"))
}

/// The token a WebSocket request carries in its subprotocols, if any.
pub fn token_of(request: &Request) -> Option<&str> {
    request
        .header("sec-websocket-protocol")?
        .split(',')
        .map(str::trim)
        .find_map(|p| p.strip_prefix(TOKEN_PREFIX))
}

/// The handshake's answer to a valid upgrade request, or the refusal.
pub fn handshake(request: &Request) -> Result<Response, Response> {
    handshake_with(request, SUBPROTOCOL, false)
}

/// The handshake naming `subprotocol` back where the client offered it;
/// refused (400) where it did not and `required`.
pub fn handshake_with(request: &Request, subprotocol: &str, required: bool) -> Result<Response, Response> {
    if request.method != "GET" {
        return Err(Response::error(405, "a WebSocket is opened with GET"));
    }
    let connection = request.header("connection").unwrap_or_default();
    if !connection
        .split(',')
        .any(|t| t.trim().eq_ignore_ascii_case("upgrade"))
    {
        return Err(Response::error(400, "Connection must include Upgrade"));
    }
    if request.header("sec-websocket-version") != Some("13") {
        return Err(
            Response::error(426, "only WebSocket version 13 is spoken").with("Sec-WebSocket-Version", "13")
        );
    }
    let Some(key) = request.header("sec-websocket-key") else {
        return Err(Response::error(400, "Sec-WebSocket-Key is missing"));
    };
    let mut response = Response {
        status: 101,
        headers: vec![
            ("Upgrade", "websocket".into()),
            ("Sec-WebSocket-Accept", accept_key(key)),
        ],
        body: Vec::new(),
    };
    let offered = request.header("sec-websocket-protocol").unwrap_or_default();
    if offered.split(',').any(|p| p.trim() == subprotocol) {
        response
            .headers
            .push(("Sec-WebSocket-Protocol", subprotocol.into()));
    } else if required {
        return Err(Response::error(
            400,
            &format!("offer the subprotocol {subprotocol} (Sec-WebSocket-Protocol)"),
        ));
    }
    Ok(response)
}

/// Writes the 101 (without the `Connection: close` of other answers).
pub fn write_switch(response: &Response, stream: &mut Stream) -> std::io::Result<()> {
    use std::io::Write;
    let mut head = String::from("HTTP/1.1 101 Switching Protocols\r\nConnection: Upgrade\r\n");
    for (name, value) in &response.headers {
        head.push_str(&format!("{name}: {value}\r\n"));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes())?;
    stream.flush()
}

/// `Sec-WebSocket-Accept` for `key`: base64 of SHA-1 of the key and the GUID.
pub fn accept_key(key: &str) -> String {
    let mut sha = sha1_smol::Sha1::new();
    sha.update(key.as_bytes());
    sha.update(ACCEPT_GUID.as_bytes());
    base64(&sha.digest().bytes())
}

pub(crate) fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// One viewer's session over `stream` (already switched), until it goes,
/// fails, or the server shuts down.
pub fn session(stream: Stream, hub: &Hub) {
    let tcp = stream.tcp();
    if tcp.set_write_timeout(Some(WRITE_TIMEOUT)).is_err() || tcp.set_read_timeout(Some(READ_WAIT)).is_err() {
        return;
    }
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_MESSAGE_BYTES));
    let mut socket = WebSocket::from_raw_socket(stream, Role::Server, Some(config));
    hub.viewer(true);
    let _ = serve(&mut socket, hub);
    hub.viewer(false);
}

/// What ended a session.
#[derive(Debug)]
enum End {
    Gone,
    Closed,
}

fn serve(socket: &mut WebSocket<Stream>, hub: &Hub) -> Result<(), End> {
    let mut seen_image = 0u64;
    let mut seen_status = u64::MAX;
    let mut last_status: Option<Instant> = None;
    let (_, mut seen_events) = hub.events_since(usize::MAX);
    let mut bad = 0u32;
    // `None` until the viewer first acknowledges: then the images sent and
    // not yet acknowledged.
    let mut in_flight: Option<u32> = None;
    let send = |socket: &mut WebSocket<Stream>, message: Message| socket.send(message).map_err(|_| End::Gone);
    while !hub.shutting_down() {
        let (status, status_seq) = hub.status();
        if status_seq != seen_status || last_status.is_none_or(|t| t.elapsed() >= STATUS_PERIOD) {
            let mut value = serde_json::to_value(&status).unwrap_or_default();
            value["type"] = "status".into();
            send(socket, Message::text(value.to_string()))?;
            seen_status = status_seq;
            last_status = Some(Instant::now());
        }
        let (events, count) = hub.events_since(seen_events);
        seen_events = count;
        for event in events {
            let value = serde_json::json!({
                "type": "event",
                "time_s": event.time_s,
                "kind": event.kind,
                "message": event.message,
            });
            send(socket, Message::text(value.to_string()))?;
        }
        if in_flight.is_none_or(|n| n < IMAGES_IN_FLIGHT) {
            if let Some(image) = hub.wait_frame(seen_image, FRAME_WAIT) {
                seen_image = image.seq;
                send(socket, Message::Binary(image.message))?;
                if let Some(n) = &mut in_flight {
                    *n += 1;
                }
            }
        } else {
            std::thread::sleep(READ_WAIT);
        }
        match socket.read() {
            Ok(Message::Text(text)) => {
                let reply = match serde_json::from_str::<serde_json::Value>(&text) {
                    Ok(v) if v["type"] == "ping" => Some(serde_json::json!({"type": "pong"})),
                    Ok(v) if v["type"] == "ack" => {
                        in_flight = Some(in_flight.map_or(0, |n| n.saturating_sub(1)));
                        None
                    }
                    Ok(_) => Some(bad_message(
                        &mut bad,
                        "unknown message: only {\"type\":\"ping\"} and {\"type\":\"ack\"} are read here; commands go to POST /api/...",
                    )),
                    Err(e) => Some(bad_message(&mut bad, &format!("not JSON: {e}"))),
                };
                if let Some(reply) = reply {
                    send(socket, Message::text(reply.to_string()))?;
                }
            }
            Ok(Message::Binary(_)) => {
                let reply = bad_message(&mut bad, "binary messages are not read here");
                send(socket, Message::text(reply.to_string()))?;
            }
            Ok(Message::Close(_)) => return Err(End::Closed),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if is_timeout(&e) => {}
            Err(_) => return Err(End::Gone),
        }
        if bad >= MAX_BAD_MESSAGES {
            close(
                socket,
                CloseCode::Policy,
                "too many messages this server does not read",
            );
            return Err(End::Closed);
        }
    }
    close(socket, CloseCode::Away, "the server is shutting down");
    Ok(())
}

fn bad_message(bad: &mut u32, message: &str) -> serde_json::Value {
    *bad += 1;
    serde_json::json!({ "type": "error", "message": message })
}

/// Closes `socket` with `code` and `reason`, as far as the peer still
/// listens (a peer already gone is no error: the connection ends either way).
pub(crate) fn close<S: std::io::Read + std::io::Write>(
    socket: &mut WebSocket<S>,
    code: CloseCode,
    reason: &str,
) {
    let _ = socket.close(Some(CloseFrame {
        code,
        reason: reason.to_string().into(),
    }));
    let _ = socket.flush();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_accept_key_is_rfc_6455s() {
        // The example of RFC 6455, section 1.3.
        assert_eq!(
            accept_key("dGhlIHNhbXBsZSBub25jZQ=="),
            "s3pPLMBiTxaQ9kYGzzhZRbK+xOo="
        );
    }

    #[test]
    fn base64_pads() {
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
    }
}
