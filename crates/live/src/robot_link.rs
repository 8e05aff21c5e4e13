//! The station's side of one robot (`walkertrack station`,
//! `crate::station`): the robot's own API spoken as a client, as a laptop
//! would, from a thread of its own. It holds the robot's `/api/live`
//! WebSocket open with the robot's token (read from its file at every
//! attempt, so a corrected file is taken without a restart), keeps the
//! robot's latest status, its latest live image (one slot, latest wins)
//! and its recent events, and says how the link stands: `connecting`,
//! `up`, `down` (no answer, the connection lost, or the robot silent for
//! [`SILENT_AFTER`]) or `refused` (the robot refused the token). A link
//! down is tried again every [`RETRY_DOWN`]; a refused one every
//! [`RETRY_REFUSED`], slower, so that the station does not run into the
//! robot's lockout of failing addresses.
//!
//! Commands go to the robot as one POST each ([`RobotLink::post`]), with
//! [`COMMAND_TIMEOUT`]: a robot that does not answer holds only the one
//! request that waits for it.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Bytes, Message, WebSocket};

use crate::auth::Token;
use crate::http::{is_timeout, Response};
use crate::LiveError;

/// How long a connection to a robot may take.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// A link with nothing from the robot for this long is down (the robot
/// sends its status at least every 0.5 s).
pub const SILENT_AFTER: Duration = Duration::from_secs(3);
/// How often a robot that is down is tried again.
pub const RETRY_DOWN: Duration = Duration::from_secs(1);
/// How often a robot that refused the token is tried again.
pub const RETRY_REFUSED: Duration = Duration::from_secs(5);
/// How long a relayed command waits for the robot's answer (the robot
/// itself answers within 2 s: `server::REPLY_WAIT`).
pub const COMMAND_TIMEOUT: Duration = Duration::from_secs(5);
/// Events kept per robot for the page.
const MAX_EVENTS: usize = 100;
/// The largest message taken from a robot (its live images are 10-20 kB).
const MAX_ROBOT_MESSAGE_BYTES: usize = 4 << 20;
/// How long one read of the robot's socket waits, so that the thread
/// notices the station shutting down.
const READ_WAIT: Duration = Duration::from_millis(200);

/// A robot as `--robot` names it: `http://HOST:PORT#token-file=FILE`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotSpec {
    /// `HOST:PORT`, as written: the robot's name on the page.
    pub name: String,
    /// The file holding the robot's token.
    pub token_file: PathBuf,
}

impl RobotSpec {
    /// Reads `--robot`'s text. The token is named by its file, never
    /// written on the command line, where every user of the machine sees
    /// it (`ps`): `#token=` is refused saying so.
    pub fn parse(text: &str) -> Result<Self, LiveError> {
        let refuse = |message: String| LiveError::Address {
            flag: "--robot".into(),
            text: text.to_string(),
            message,
        };
        let (url, fragment) = text.split_once('#').unwrap_or((text, ""));
        let rest = if let Some(rest) = url.strip_prefix("http://") {
            rest
        } else if url.starts_with("https://") {
            return Err(refuse(
                "the station reaches robots over http:// only for now (a robot serving TLS cannot be relayed yet)"
                    .into(),
            ));
        } else {
            return Err(refuse(
                "write the robot's address as http://HOST:PORT#token-file=FILE".into(),
            ));
        };
        let host_port = rest.strip_suffix('/').unwrap_or(rest);
        if host_port.is_empty() || host_port.contains('/') {
            return Err(refuse(
                "the robot's station is at the root of its address: http://HOST:PORT".into(),
            ));
        }
        let name = if host_port
            .rsplit_once(':')
            .is_some_and(|(_, p)| p.parse::<u16>().is_ok())
        {
            host_port.to_string()
        } else {
            format!("{host_port}:{}", crate::DEFAULT_PORT)
        };
        let token_file = match fragment.split_once('=') {
            Some(("token-file", path)) if !path.is_empty() => PathBuf::from(path),
            Some(("token", _)) => {
                return Err(refuse(
                    "a token on the command line is seen by every user of this machine (ps): write it into a file \
                     (chmod 600) and give #token-file=FILE"
                        .into(),
                ))
            }
            _ => {
                return Err(refuse(
                    "name the file holding the robot's token: http://HOST:PORT#token-file=FILE".into(),
                ))
            }
        };
        Ok(Self { name, token_file })
    }
}

/// How the link to a robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    /// Not tried yet.
    Connecting,
    /// The robot's live socket is open.
    Up,
    /// No connection, or it was lost.
    Down,
    /// The robot refused the token (or locked the station out).
    Refused,
}

/// What the station knows of one robot, as `/api/robots` and the page show it.
#[derive(Debug, Clone, Serialize)]
pub struct RobotView {
    /// `HOST:PORT`.
    pub name: String,
    /// The robot's own page.
    pub url: String,
    /// How the link stands.
    pub link: LinkState,
    /// Why, in words (the error, the refusal, the close).
    pub message: String,
    /// The robot's last status (its `/api/status`), kept while it is down.
    pub status: Option<serde_json::Value>,
    /// Live images relayed so far.
    pub images: u64,
    /// Seconds since the last message from the robot; `None` before one.
    pub last_message_age_s: Option<f64>,
}

/// One robot's latest live image, as the station's viewers get it: a
/// little-endian u32 robot index, then the robot's message as it sent it.
#[derive(Debug, Clone)]
pub struct RobotImage {
    /// Increases by one per image of this robot.
    pub seq: u64,
    /// The station's binary WebSocket message.
    pub message: Bytes,
}

struct LinkInner {
    link: LinkState,
    message: String,
    status: Option<serde_json::Value>,
    last_message: Option<Instant>,
    image: Option<RobotImage>,
    /// The last [`MAX_EVENTS`] events, and how many came in all.
    events: Vec<serde_json::Value>,
    event_count: usize,
    /// Increases whenever the link, the status or the events change (not
    /// for an image alone).
    status_seq: u64,
}

/// Tells the station's viewers that something of some robot changed.
#[derive(Default)]
pub struct Changes {
    count: Mutex<u64>,
    ready: Condvar,
}

impl Changes {
    /// Notes a change and wakes whoever waits.
    pub fn bump(&self) {
        *self.count.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        self.ready.notify_all();
    }

    /// The count now, or once it has passed `seen`, waiting up to `timeout`.
    pub fn wait(&self, seen: u64, timeout: Duration) -> u64 {
        let count = self.count.lock().unwrap_or_else(|p| p.into_inner());
        let (count, _) = self
            .ready
            .wait_timeout_while(count, timeout, |c| *c <= seen)
            .unwrap_or_else(|p| p.into_inner());
        *count
    }
}

/// One robot, as the station holds it; see the module documentation.
pub struct RobotLink {
    index: u32,
    spec: RobotSpec,
    inner: Mutex<LinkInner>,
    changes: Arc<Changes>,
    shutdown: Arc<AtomicBool>,
}

impl RobotLink {
    /// The link to robot number `index`, not started.
    pub fn new(index: u32, spec: RobotSpec, changes: Arc<Changes>, shutdown: Arc<AtomicBool>) -> Self {
        Self {
            index,
            spec,
            inner: Mutex::new(LinkInner {
                link: LinkState::Connecting,
                message: "not tried yet".into(),
                status: None,
                last_message: None,
                image: None,
                events: Vec::new(),
                event_count: 0,
                status_seq: 0,
            }),
            changes,
            shutdown,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, LinkInner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// What the station knows of the robot now.
    pub fn view(&self) -> RobotView {
        let inner = self.lock();
        RobotView {
            name: self.spec.name.clone(),
            url: format!("http://{}/", self.spec.name),
            link: inner.link,
            message: inner.message.clone(),
            status: inner.status.clone(),
            images: inner.image.as_ref().map_or(0, |i| i.seq),
            last_message_age_s: inner.last_message.map(|t| t.elapsed().as_secs_f64()),
        }
    }

    /// Increases whenever what [`RobotLink::view`] shows changes, but for
    /// the image count and the age.
    pub fn status_seq(&self) -> u64 {
        self.lock().status_seq
    }

    /// The latest image after `seen`, if there is one.
    pub fn image_after(&self, seen: u64) -> Option<RobotImage> {
        self.lock().image.clone().filter(|i| i.seq > seen)
    }

    /// The events after the first `seen`, and how many came in all.
    pub fn events_since(&self, seen: usize) -> (Vec<serde_json::Value>, usize) {
        let inner = self.lock();
        let kept_from = inner.event_count - inner.events.len();
        let skip = seen.saturating_sub(kept_from).min(inner.events.len());
        (inner.events[skip..].to_vec(), inner.event_count)
    }

    fn set_link(&self, link: LinkState, message: impl Into<String>) {
        {
            let mut inner = self.lock();
            inner.link = link;
            inner.message = message.into();
            inner.status_seq += 1;
        }
        self.changes.bump();
    }

    /// Keeps the link to the robot until the station shuts down.
    pub fn run(&self) {
        while !self.shutdown.load(Ordering::SeqCst) {
            let wait = match self.session() {
                Ok(()) => RETRY_DOWN,
                Err((LinkState::Refused, message)) => {
                    self.set_link(LinkState::Refused, message);
                    RETRY_REFUSED
                }
                Err((link, message)) => {
                    self.set_link(link, message);
                    RETRY_DOWN
                }
            };
            let until = Instant::now() + wait;
            while Instant::now() < until && !self.shutdown.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }

    /// One connection to the robot's live socket, read until it ends.
    fn session(&self) -> Result<(), (LinkState, String)> {
        let token = Token::read(&self.spec.token_file)
            .map_err(|e| (LinkState::Refused, format!("the robot's token: {e}")))?;
        let down = |message: String| (LinkState::Down, message);
        let mut stream = connect(&self.spec.name).map_err(down)?;
        let key = crate::ws::base64(&random_key());
        let request = format!(
            "GET /api/live HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {}\r\nUpgrade: websocket\r\n\
             Connection: Upgrade\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: {key}\r\n\
             Sec-WebSocket-Protocol: {}\r\n\r\n",
            self.spec.name,
            token.reveal(),
            crate::ws::SUBPROTOCOL
        );
        stream
            .write_all(request.as_bytes())
            .map_err(|e| down(format!("sending to the robot: {e}")))?;
        let (status, head, body) = read_head(&mut stream).map_err(down)?;
        match status {
            101 => {}
            401 | 429 => {
                return Err((
                    LinkState::Refused,
                    format!(
                        "the robot refused the station's token ({status}: {})",
                        error_of(&body)
                    ),
                ))
            }
            _ => return Err(down(format!("the robot answered {status}: {}", error_of(&body)))),
        }
        let accept = header_of(&head, "sec-websocket-accept");
        if accept.as_deref() != Some(crate::ws::accept_key(&key).as_str()) {
            return Err(down(
                "the robot's WebSocket answer is not one (Sec-WebSocket-Accept)".into(),
            ));
        }
        stream
            .set_read_timeout(Some(READ_WAIT))
            .map_err(|e| down(e.to_string()))?;
        let config = WebSocketConfig::default()
            .max_message_size(Some(MAX_ROBOT_MESSAGE_BYTES))
            .max_frame_size(Some(MAX_ROBOT_MESSAGE_BYTES));
        let mut socket = WebSocket::from_partially_read(stream, body, Role::Client, Some(config));
        {
            let mut inner = self.lock();
            inner.last_message = Some(Instant::now());
        }
        self.set_link(LinkState::Up, "live");
        self.read_socket(&mut socket).map_err(down)
    }

    /// Reads the robot's messages into the slots until the link ends.
    fn read_socket(&self, socket: &mut WebSocket<TcpStream>) -> Result<(), String> {
        let mut last = Instant::now();
        while !self.shutdown.load(Ordering::SeqCst) {
            let message = match socket.read() {
                Ok(message) => message,
                Err(tungstenite::Error::Io(e)) if is_timeout(&e) => {
                    if last.elapsed() >= SILENT_AFTER {
                        return Err(format!(
                            "the robot sent nothing for {:.0} s",
                            SILENT_AFTER.as_secs_f64()
                        ));
                    }
                    continue;
                }
                Err(e) => return Err(format!("the link was lost: {e}")),
            };
            last = Instant::now();
            match message {
                Message::Binary(data) => {
                    let mut relayed = Vec::with_capacity(4 + data.len());
                    relayed.extend_from_slice(&self.index.to_le_bytes());
                    relayed.extend_from_slice(&data);
                    let mut inner = self.lock();
                    let seq = inner.image.as_ref().map_or(0, |i| i.seq) + 1;
                    inner.image = Some(RobotImage {
                        seq,
                        message: Bytes::from(relayed),
                    });
                    inner.last_message = Some(last);
                }
                Message::Text(text) => {
                    let Ok(mut value) = serde_json::from_str::<serde_json::Value>(&text) else {
                        continue;
                    };
                    let kind = value["type"].as_str().unwrap_or_default().to_string();
                    let mut inner = self.lock();
                    inner.last_message = Some(last);
                    inner.status_seq += 1;
                    if kind == "status" {
                        if let Some(object) = value.as_object_mut() {
                            object.remove("type");
                        }
                        inner.status = Some(value);
                    } else if kind == "event" {
                        inner.events.push(value);
                        inner.event_count += 1;
                        let excess = inner.events.len().saturating_sub(MAX_EVENTS);
                        inner.events.drain(..excess);
                    }
                }
                Message::Close(frame) => {
                    let why = frame.map(|f| f.reason.to_string()).unwrap_or_default();
                    return Err(format!("the robot closed the link ({why})"));
                }
                _ => continue,
            }
            self.changes.bump();
        }
        crate::ws::close(
            socket,
            tungstenite::protocol::frame::coding::CloseCode::Away,
            "the station is shutting down",
        );
        Ok(())
    }

    /// Relays the command `path` (`arm`, `stop`, `estop`, `start-pixel`)
    /// with `body` to the robot: the robot's answer (200, 202, 400, 409,
    /// 503 as it gave them, with `robot` added), or 502 saying why the
    /// robot could not be asked (down, or the token refused).
    pub fn post(&self, path: &str, body: &[u8]) -> Response {
        let name = &self.spec.name;
        let bad_gateway =
            |message: String| Response::json(502, &serde_json::json!({ "error": message, "robot": name }));
        let token = match Token::read(&self.spec.token_file) {
            Ok(token) => token,
            Err(e) => return bad_gateway(format!("robot {name}: its token: {e}")),
        };
        let answer = connect(name).and_then(|mut stream| {
            stream
                .set_read_timeout(Some(COMMAND_TIMEOUT))
                .and_then(|()| stream.set_write_timeout(Some(COMMAND_TIMEOUT)))
                .map_err(|e| e.to_string())?;
            let request = format!(
                "POST /api/{path} HTTP/1.1\r\nHost: {name}\r\nAuthorization: Bearer {}\r\n\
                 Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                token.reveal(),
                body.len()
            );
            stream
                .write_all(request.as_bytes())
                .and_then(|()| stream.write_all(body))
                .map_err(|e| format!("sending to the robot: {e}"))?;
            let mut answer = Vec::new();
            stream
                .take(64 * 1024)
                .read_to_end(&mut answer)
                .map_err(|e| format!("no answer within {} s: {e}", COMMAND_TIMEOUT.as_secs()))?;
            let (status, _, body) = read_head(&mut answer.as_slice())?;
            Ok((status, body))
        });
        match answer {
            Err(message) => bad_gateway(format!("robot {name} is down: {message}")),
            Ok((401 | 429, body)) => bad_gateway(format!(
                "robot {name} refused the station's token: {}",
                error_of(&body)
            )),
            Ok((status, body)) => {
                let mut value = serde_json::from_slice::<serde_json::Value>(&body)
                    .unwrap_or_else(|_| serde_json::json!({ "error": String::from_utf8_lossy(&body) }));
                if let Some(object) = value.as_object_mut() {
                    object.insert("robot".into(), name.as_str().into());
                }
                Response::json(status, &value)
            }
        }
    }

    /// The robot's token file.
    pub fn token_file(&self) -> &Path {
        &self.spec.token_file
    }
}

/// A connection to `name` (`HOST:PORT`), resolved at each attempt (a
/// robot's address may change on the lab's network).
fn connect(name: &str) -> Result<TcpStream, String> {
    let addrs: Vec<SocketAddr> = name
        .to_socket_addrs()
        .map_err(|e| format!("{name} is not an address: {e}"))?
        .collect();
    let mut last = format!("{name} names no address");
    for addr in addrs {
        match TcpStream::connect_timeout(&addr, CONNECT_TIMEOUT) {
            Ok(stream) => {
                let _ = stream.set_nodelay(true);
                stream
                    .set_read_timeout(Some(CONNECT_TIMEOUT))
                    .map_err(|e| e.to_string())?;
                return Ok(stream);
            }
            Err(e) => last = format!("cannot connect to {addr}: {e}"),
        }
    }
    Err(last)
}

/// Reads an HTTP answer's head from `stream`: the status, the head's
/// text, and what came after it.
fn read_head(stream: &mut impl Read) -> Result<(u16, String, Vec<u8>), String> {
    let mut head = Vec::new();
    let mut buffer = [0u8; 1024];
    let end = loop {
        if let Some(end) = head.windows(4).position(|w| w == b"\r\n\r\n") {
            break end;
        }
        if head.len() > crate::http::MAX_HEAD_BYTES {
            return Err("the robot's answer has no end to its head".into());
        }
        let n = stream
            .read(&mut buffer)
            .map_err(|e| format!("no answer from the robot: {e}"))?;
        if n == 0 {
            return Err("the robot closed the connection without answering".into());
        }
        head.extend_from_slice(&buffer[..n]);
    };
    let body = head.split_off(end + 4);
    let text = String::from_utf8_lossy(&head[..end]).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("the robot's answer is not HTTP: {:.60}", text))?;
    Ok((status, text, body))
}

fn header_of(head: &str, name: &str) -> Option<String> {
    head.split("\r\n").skip(1).find_map(|line| {
        let (n, v) = line.split_once(':')?;
        n.trim().eq_ignore_ascii_case(name).then(|| v.trim().to_string())
    })
}

/// The `error` of a JSON answer, or its text.
fn error_of(body: &[u8]) -> String {
    serde_json::from_slice::<serde_json::Value>(body)
        .ok()
        .and_then(|v| v["error"].as_str().map(str::to_string))
        .unwrap_or_else(|| String::from_utf8_lossy(body).trim().to_string())
}

/// 16 random bytes for `Sec-WebSocket-Key` (not a secret: any will do
/// when the system has none to give).
fn random_key() -> [u8; 16] {
    let mut key = [0u8; 16];
    let _ = getrandom::fill(&mut key);
    key
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_robot_is_named_with_its_token_file() {
        let spec = RobotSpec::parse("http://10.0.0.5:8080/#token-file=/home/lab/a.token").unwrap();
        assert_eq!(spec.name, "10.0.0.5:8080");
        assert_eq!(spec.token_file, PathBuf::from("/home/lab/a.token"));
        let spec = RobotSpec::parse("http://robot-b.local#token-file=b.token").unwrap();
        assert_eq!(spec.name, "robot-b.local:8080");
    }

    #[test]
    fn a_token_on_the_command_line_and_odd_addresses_are_refused() {
        let refused = |text: &str| RobotSpec::parse(text).unwrap_err().to_string();
        assert!(refused("http://10.0.0.5:8080#token=0123456789abcdef").contains("(ps)"));
        assert!(refused("http://10.0.0.5:8080").contains("#token-file=FILE"));
        assert!(refused("10.0.0.5:8080#token-file=a").contains("http://HOST:PORT"));
        assert!(refused("https://10.0.0.5:8080#token-file=a").contains("http:// only"));
        assert!(refused("http://10.0.0.5:8080/run#token-file=a").contains("root"));
        assert!(refused("http://10.0.0.5:8080#token-file=").starts_with("--robot "));
    }

    #[test]
    fn answers_are_read_with_their_head_and_body() {
        let (status, head, body) =
            read_head(&mut &b"HTTP/1.1 409 Conflict\r\nX-A: b\r\n\r\n{\"error\":\"the run has ended\"}"[..])
                .unwrap();
        assert_eq!(status, 409);
        assert_eq!(header_of(&head, "x-a").as_deref(), Some("b"));
        assert_eq!(error_of(&body), "the run has ended");
        assert!(read_head(&mut &b"HTTP/1.1 200"[..]).is_err());
    }

    #[test]
    fn events_are_counted_past_the_ones_kept() {
        let link = RobotLink::new(
            0,
            RobotSpec::parse("http://127.0.0.1:1#token-file=x").unwrap(),
            Arc::default(),
            Arc::default(),
        );
        {
            let mut inner = link.lock();
            for i in 0..MAX_EVENTS + 5 {
                inner.events.push(serde_json::json!(i));
                inner.event_count += 1;
                let excess = inner.events.len().saturating_sub(MAX_EVENTS);
                inner.events.drain(..excess);
            }
        }
        let (events, count) = link.events_since(MAX_EVENTS + 3);
        assert_eq!(count, MAX_EVENTS + 5);
        assert_eq!(
            events,
            [
                serde_json::json!(MAX_EVENTS + 3),
                serde_json::json!(MAX_EVENTS + 4)
            ]
        );
        let (events, _) = link.events_since(0);
        assert_eq!(events.len(), MAX_EVENTS);
    }
}
