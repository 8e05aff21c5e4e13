//! The lab's station (`walkertrack station --robot URL --robot URL ...`,
//! `docs/operator.md`): one page that shows several robots side by side,
//! each with its status and live image, and relays the operator's commands
//! to the robot chosen. The browser talks to this server only; this server
//! talks to each robot's own API as a client (`crate::robot_link`), with
//! that robot's token, which never reaches the browser.
//!
//! | route | what |
//! |---|---|
//! | `GET /` | the station's page (no token: it asks for one) |
//! | `GET /api/robots` | each robot: `name`, `url`, `link` (`connecting`, `up`, `down`, `refused`), `message`, its last `status`, `images`, `last_message_age_s` |
//! | `GET /api/live` | WebSocket: each robot's live images (a little-endian u32 robot index, then the robot's own message), each acknowledged by the viewer with `{"type":"ack"}` once drawn ([`IMAGES_IN_FLIGHT_PER_ROBOT`]), `{"type":"robots","robots":[...]}` as above when anything changes and every 0.5 s, `{"type":"event","robot":N,...}` |
//! | `POST /api/robots/N/arm`, `.../stop`, `.../estop`, `.../start-pixel` | relayed to robot `N` (from 0, in the order of `--robot`); its answer with `robot` added, or 502 when it is down or refused the token |
//!
//! Every route but the page needs the station's own token, checked and
//! its failures slowed down as a robot's are. Nothing waits on anything
//! else: each robot has its thread and one slot for its latest image;
//! each viewer takes the newest image of each robot when it has drawn the
//! ones before (its acknowledgements) and is dropped when a write waits [`crate::ws::WRITE_TIMEOUT`]; a
//! command waits only for its own robot.

use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

use crate::auth::{Throttle, Token};
use crate::http::{is_timeout, Request, Response, Stream};
use crate::robot_link::{Changes, RobotLink, RobotSpec, RobotView};
use crate::tls::TlsFiles;
use crate::{ws, LiveError};

/// The station's port when `--listen` gives none (a robot's is 8080, so
/// that both run on one laptop).
pub const DEFAULT_STATION_PORT: u16 = 8081;
/// The station's page.
const PAGE: &str = include_str!("station.html");
/// How long a viewer's session waits for news before reading what it sent.
const NEWS_WAIT: Duration = Duration::from_millis(40);
/// How long a read of a viewer's socket waits.
const READ_WAIT: Duration = Duration::from_millis(2);
/// Images a viewer may have unacknowledged, per robot: beyond, it gets no
/// more until it acknowledges one (`{"type":"ack"}`, once drawn). A
/// socket's buffers hold seconds of images; without this a browser that
/// draws slowly would be shown them late rather than fewer of them.
pub const IMAGES_IN_FLIGHT_PER_ROBOT: usize = 2;

/// How to serve the station.
#[derive(Debug, Clone)]
pub struct StationOptions {
    /// Where to listen.
    pub addr: SocketAddr,
    /// The token the station's page and API need.
    pub token: Token,
    /// TLS for the station's page, or plain HTTP.
    pub tls: Option<TlsFiles>,
    /// The robots, in the order of their indices.
    pub robots: Vec<RobotSpec>,
    /// Connections served at once (viewers included).
    pub max_connections: usize,
}

impl StationOptions {
    /// The station on `addr` with `token` over `robots`, the rest by default.
    pub fn new(addr: SocketAddr, token: Token, robots: Vec<RobotSpec>) -> Self {
        Self {
            addr,
            token,
            tls: None,
            robots,
            max_connections: 64,
        }
    }
}

struct Shared {
    token: Token,
    throttle: Throttle,
    robots: Vec<Arc<RobotLink>>,
    changes: Arc<Changes>,
    connections: AtomicUsize,
    max_connections: usize,
    shutdown: Arc<AtomicBool>,
    tls: Option<Arc<rustls::ServerConfig>>,
}

/// A running station; dropping it shuts it down.
pub struct Station {
    addr: SocketAddr,
    tls: bool,
    shared: Arc<Shared>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Station {
    /// Checks every robot's token file (each must hold a token), binds
    /// `options.addr` and starts a link to each robot.
    pub fn start(options: StationOptions) -> Result<Self, LiveError> {
        if options.robots.is_empty() {
            return Err(LiveError::Address {
                flag: "--robot".into(),
                text: String::new(),
                message: "name at least one robot".into(),
            });
        }
        for robot in &options.robots {
            Token::read(&robot.token_file)?;
        }
        let tls = options.tls.as_ref().map(crate::tls::server_config).transpose()?;
        let (listener, addr) = crate::server::listen(options.addr)?;
        let changes = Arc::new(Changes::default());
        let shutdown = Arc::new(AtomicBool::new(false));
        let robots: Vec<Arc<RobotLink>> = (0u32..)
            .zip(options.robots)
            .map(|(index, spec)| {
                Arc::new(RobotLink::new(
                    index,
                    spec,
                    Arc::clone(&changes),
                    Arc::clone(&shutdown),
                ))
            })
            .collect();
        let shared = Arc::new(Shared {
            token: options.token,
            throttle: Throttle::default(),
            robots,
            changes,
            connections: AtomicUsize::new(0),
            max_connections: options.max_connections,
            shutdown,
            tls,
        });
        let mut station = Self {
            addr,
            tls: options.tls.is_some(),
            shared,
            threads: Vec::new(),
        };
        // Dropped on failure, the station stops what it had started.
        let spawn_error = |source| LiveError::Bind {
            addr: addr.to_string(),
            source,
        };
        for robot in &station.shared.robots {
            let robot = Arc::clone(robot);
            let thread = std::thread::Builder::new()
                .name("station-robot".into())
                .spawn(move || robot.run())
                .map_err(spawn_error)?;
            station.threads.push(thread);
        }
        let accepting = Arc::clone(&station.shared);
        let acceptor = std::thread::Builder::new()
            .name("station-accept".into())
            .spawn(move || {
                let serving = Arc::clone(&accepting);
                crate::server::accept_each(
                    &listener,
                    &accepting.shutdown,
                    "station-connection",
                    move |tcp, peer| connection(tcp, peer, &serving),
                );
            })
            .map_err(spawn_error)?;
        station.threads.push(acceptor);
        Ok(station)
    }

    /// The address bound.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address.
    pub fn url(&self) -> String {
        let scheme = if self.tls { "https" } else { "http" };
        format!("{scheme}://{}/", self.addr)
    }

    /// What the station knows of each robot now.
    pub fn robots(&self) -> Vec<RobotView> {
        self.shared.robots.iter().map(|r| r.view()).collect()
    }
}

impl Drop for Station {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::SeqCst);
        self.shared.changes.bump();
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

fn connection(tcp: TcpStream, peer: SocketAddr, shared: &Shared) {
    let _slot = crate::server::Slot(&shared.connections);
    let busy = shared.connections.fetch_add(1, Ordering::SeqCst) >= shared.max_connections;
    let Some((mut stream, request)) = crate::server::first_request(tcp, shared.tls.as_ref(), busy) else {
        return;
    };
    if request.path == "/api/live" && ws::is_upgrade(&request) {
        let checked = crate::server::check_token(&request, peer.ip(), &shared.token, &shared.throttle)
            .and_then(|()| ws::handshake(&request));
        match checked {
            Ok(switch) => {
                if ws::write_switch(&switch, &mut stream).is_ok() {
                    session(stream, shared);
                }
            }
            Err(refusal) => {
                let _ = refusal.write_to(&mut stream);
            }
        }
        return;
    }
    let response = route(&request, peer, shared);
    let _ = response.write_to(&mut stream);
}

fn route(request: &Request, peer: SocketAddr, shared: &Shared) -> Response {
    let method = request.method.as_str();
    let path = request.path.as_str();
    if path == "/" || path == "/index.html" {
        return crate::server::page_response(method, PAGE);
    }
    if !path.starts_with("/api/") {
        return Response::error(404, &format!("nothing at {path}"));
    }
    if let Err(refusal) = crate::server::check_token(request, peer.ip(), &shared.token, &shared.throttle) {
        return refusal;
    }
    if path == "/api/robots" {
        if method != "GET" {
            return Response::error(405, "/api/robots is read with GET").with("Allow", "GET");
        }
        return Response::json(200, &robots_json(shared));
    }
    if path == "/api/live" {
        return Response::error(426, "/api/live is a WebSocket").with("Upgrade", "websocket");
    }
    let Some((index, command)) = path
        .strip_prefix("/api/robots/")
        .and_then(|rest| rest.split_once('/'))
    else {
        return Response::error(404, &format!("no such API: {path}"));
    };
    let Some(robot) = index.parse::<usize>().ok().and_then(|i| shared.robots.get(i)) else {
        return Response::error(
            404,
            &format!(
                "no robot {index}: the robots are 0 to {} (in the order of --robot)",
                shared.robots.len() - 1
            ),
        );
    };
    if !matches!(command, "arm" | "stop" | "estop" | "start-pixel") {
        return Response::error(
            404,
            &format!("no such command: {command} (arm, stop, estop, start-pixel)"),
        );
    }
    if method != "POST" {
        return Response::error(405, &format!("{path} is a command: POST it")).with("Allow", "POST");
    }
    // Checked here as the robot checks it, so a bad body never travels.
    let robot_path = format!("/api/{command}");
    if let Err(message) = crate::server::command_of(&robot_path, &request.body) {
        return Response::error(400, &message);
    }
    robot.post(command, &request.body)
}

fn robots_json(shared: &Shared) -> serde_json::Value {
    let robots: Vec<RobotView> = shared.robots.iter().map(|r| r.view()).collect();
    serde_json::json!({ "robots": robots })
}

/// One viewer of the station's page, until it goes, fails or the station
/// shuts down: see the module documentation for what it is sent.
fn session(stream: Stream, shared: &Shared) {
    let tcp = stream.tcp();
    if tcp.set_write_timeout(Some(ws::WRITE_TIMEOUT)).is_err()
        || tcp.set_read_timeout(Some(READ_WAIT)).is_err()
    {
        return;
    }
    let config = WebSocketConfig::default()
        .max_message_size(Some(ws::MAX_MESSAGE_BYTES))
        .max_frame_size(Some(ws::MAX_MESSAGE_BYTES));
    let mut socket = WebSocket::from_raw_socket(stream, Role::Server, Some(config));
    if serve(&mut socket, shared).is_ok() {
        ws::close(&mut socket, CloseCode::Away, "the station is shutting down");
    }
}

/// Why a session ended early: the viewer went, or was closed.
struct Ended;

fn serve(socket: &mut WebSocket<Stream>, shared: &Shared) -> Result<(), Ended> {
    let robots = &shared.robots;
    let mut seen_images = vec![0u64; robots.len()];
    let mut seen_events: Vec<usize> = robots.iter().map(|r| r.events_since(usize::MAX).1).collect();
    let mut seen_change = 0u64;
    let mut seen_status = u64::MAX;
    let mut last_robots: Option<Instant> = None;
    let mut bad = 0u32;
    let window = IMAGES_IN_FLIGHT_PER_ROBOT * robots.len();
    let mut in_flight = 0usize;
    // Which robot's image goes first this time round: each in turn, so
    // that a full window favours none.
    let mut first = 0usize;
    let send = |socket: &mut WebSocket<Stream>, message: Message| socket.send(message).map_err(|_| Ended);
    while !shared.shutdown.load(Ordering::SeqCst) {
        seen_change = shared.changes.wait(seen_change, NEWS_WAIT);
        let status: u64 = robots.iter().map(|r| r.status_seq()).sum();
        if last_robots.is_none_or(|t| t.elapsed() >= ws::STATUS_PERIOD) || status != seen_status {
            seen_status = status;
            let mut value = robots_json(shared);
            value["type"] = "robots".into();
            send(socket, Message::text(value.to_string()))?;
            last_robots = Some(Instant::now());
        }
        first = (first + 1) % robots.len();
        for index in (0..robots.len()).map(|k| (first + k) % robots.len()) {
            let robot = &robots[index];
            let (events, count) = robot.events_since(seen_events[index]);
            seen_events[index] = count;
            for mut event in events {
                if let Some(fields) = event.as_object_mut() {
                    fields.insert("robot".into(), index.into());
                    send(socket, Message::text(event.to_string()))?;
                }
            }
            if in_flight >= window {
                continue;
            }
            if let Some(image) = robot.image_after(seen_images[index]) {
                seen_images[index] = image.seq;
                in_flight += 1;
                send(socket, Message::Binary(image.message))?;
            }
        }
        match socket.read() {
            Ok(Message::Text(text)) => {
                let reply = match serde_json::from_str::<serde_json::Value>(&text) {
                    Ok(v) if v["type"] == "ack" => {
                        in_flight = in_flight.saturating_sub(1);
                        None
                    }
                    Ok(v) if v["type"] == "ping" => Some(serde_json::json!({"type": "pong"})),
                    _ => {
                        bad += 1;
                        Some(
                            serde_json::json!({"type": "error", "message": "only {\"type\":\"ack\"} and {\"type\":\"ping\"} are read here; commands go to POST /api/robots/N/..."}),
                        )
                    }
                };
                if let Some(reply) = reply {
                    send(socket, Message::text(reply.to_string()))?;
                }
            }
            Ok(Message::Binary(_)) => bad += 1,
            Ok(Message::Close(_)) => return Err(Ended),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if is_timeout(&e) => {}
            Err(_) => return Err(Ended),
        }
        if bad >= ws::MAX_BAD_MESSAGES {
            ws::close(
                socket,
                CloseCode::Policy,
                "too many messages this station does not read",
            );
            return Err(Ended);
        }
    }
    Ok(())
}
