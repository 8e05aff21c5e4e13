//! The server: the listening socket, a thread per connection (at most
//! [`ServeOptions::max_connections`]; beyond, 503), and the routes of the
//! API (`docs/operator.md`).
//!
//! | route | what |
//! |---|---|
//! | `GET /` | the operator's page (no token: it asks for one) |
//! | `GET /api/status` | the status (JSON) |
//! | `GET /api/path` | the robot's and the walker's paths so far, metres |
//! | `GET /api/events` | the run's events so far |
//! | `GET /api/live` | the WebSocket (`ws`) |
//! | `POST /api/arm`, `/api/stop`, `/api/estop` | commands; body empty or `{}` |
//! | `POST /api/start-pixel` | `{"u": .., "v": ..}`, pixels of the frame |
//! | `GET /drive`, `POST /api/drive` | a drive's page and its commands (`crate::drive`) |
//!
//! Every route but the page needs the token; a command is answered once
//! the loop has taken it (200 with what it did, 409 with why not), or 202
//! if the loop has not within [`REPLY_WAIT`].
//!
//! With [`ServeOptions::foxglove`], a second address serves the same run
//! over the Foxglove WebSocket protocol (`crate::foxglove`), under the same
//! token, TLS and connection limit.

use std::net::{IpAddr, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use experiment::live::{Command, LiveEnd, Request as LoopRequest, SendError};
use serde::Deserialize;

use crate::auth::{Throttle, Token};
use crate::http::{read_request, Request, Response, Stream, REQUEST_TIMEOUT};
use crate::hub::{Hub, HubOptions};
use crate::tls::TlsFiles;
use crate::{ws, LiveError};

/// The port when an address gives none.
pub const DEFAULT_PORT: u16 = 8080;
/// How long a command's answer is waited for.
pub const REPLY_WAIT: Duration = Duration::from_secs(2);
/// The operator's page.
const PAGE: &str = include_str!("page.html");
/// What the page may load: itself only.
const PAGE_POLICY: &str = "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; \
     img-src 'self' blob: data:; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// How to serve.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Where to listen (see [`parse_addr`]).
    pub addr: SocketAddr,
    /// The token requests must carry.
    pub token: Token,
    /// TLS, or plain HTTP.
    pub tls: Option<TlsFiles>,
    /// The hub's settings.
    pub hub: HubOptions,
    /// Connections served at once (viewers and Foxglove clients included).
    pub max_connections: usize,
    /// Where to serve the Foxglove WebSocket protocol too, if anywhere.
    pub foxglove: Option<SocketAddr>,
    /// Where `POST /api/drive`'s commands go, in a drive (`crate::drive`).
    pub drive: Option<mpsc::Sender<experiment::drive::DriveCommand>>,
}

impl ServeOptions {
    /// Serving on `addr` with `token`, the rest by default.
    pub fn new(addr: SocketAddr, token: Token) -> Self {
        Self {
            addr,
            token,
            tls: None,
            hub: HubOptions::default(),
            max_connections: 64,
            foxglove: None,
            drive: None,
        }
    }
}

/// The address of `--serve`: `PORT` or `HOST` or `HOST:PORT`; an empty
/// one is 127.0.0.1:8080, and without a host it is 127.0.0.1 (the robot
/// alone): another interface must be named (`0.0.0.0:8080` for all).
pub fn parse_addr(text: &str) -> Result<SocketAddr, LiveError> {
    parse_addr_with(text, "--serve", DEFAULT_PORT)
}

/// An address as [`parse_addr`] reads it, for `flag`, `port` when it gives none.
pub fn parse_addr_with(text: &str, flag: &str, port: u16) -> Result<SocketAddr, LiveError> {
    let text = text.trim();
    let refuse = |message: String| LiveError::Address {
        flag: flag.to_string(),
        text: text.to_string(),
        message,
    };
    if text.is_empty() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    if let Ok(port) = text.trim_start_matches(':').parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    if let Ok(addr) = text.parse::<SocketAddr>() {
        return Ok(addr);
    }
    if let Ok(ip) = text.trim_matches(['[', ']']).parse::<IpAddr>() {
        return Ok(SocketAddr::new(ip, port));
    }
    let with_port = if text.contains(':') {
        text.to_string()
    } else {
        format!("{text}:{port}")
    };
    with_port
        .to_socket_addrs()
        .map_err(|e| refuse(format!("not an address ({e}); write PORT, HOST or HOST:PORT")))?
        .next()
        .ok_or_else(|| refuse("names no address".into()))
}

struct Shared {
    token: Token,
    throttle: Throttle,
    hub: Arc<Hub>,
    end: Arc<LiveEnd>,
    connections: AtomicUsize,
    max_connections: usize,
    shutdown: AtomicBool,
    tls: Option<Arc<rustls::ServerConfig>>,
    /// Names this server's life to Foxglove clients (`serverInfo`'s `sessionId`).
    session_id: String,
    drive: Option<crate::drive::DriveInput>,
}

/// Which of the server's addresses a connection came to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Door {
    /// The station: the page, the API, `/api/live`.
    Station,
    /// The Foxglove WebSocket protocol.
    Foxglove,
}

/// A running server; dropping it shuts it down.
pub struct LiveServer {
    addr: SocketAddr,
    foxglove: Option<SocketAddr>,
    tls: bool,
    shared: Arc<Shared>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl LiveServer {
    /// Binds `options.addr` and serves the run at the other end of `end`.
    pub fn start(options: ServeOptions, end: LiveEnd) -> Result<Self, LiveError> {
        let tls = options.tls.as_ref().map(crate::tls::server_config).transpose()?;
        let (listener, addr) = listen(options.addr)?;
        let foxglove = options.foxglove.map(listen).transpose()?;
        let end = Arc::new(end);
        let (hub, hub_thread) = crate::hub::start(Arc::clone(&end), options.hub.clone());
        let shared = Arc::new(Shared {
            token: options.token,
            throttle: Throttle::default(),
            hub,
            end,
            connections: AtomicUsize::new(0),
            max_connections: options.max_connections,
            shutdown: AtomicBool::new(false),
            tls,
            session_id: crate::auth::random_hex(8)?,
            drive: options.drive.map(crate::drive::DriveInput::new),
        });
        let foxglove_addr = foxglove.as_ref().map(|(_, addr)| *addr);
        let mut server = Self {
            addr,
            foxglove: foxglove_addr,
            tls: options.tls.is_some(),
            shared,
            threads: vec![hub_thread],
        };
        // Dropped on failure, the server shuts down what it had started.
        let doors = std::iter::once((listener, addr, Door::Station))
            .chain(foxglove.map(|(listener, addr)| (listener, addr, Door::Foxglove)));
        for (listener, addr, door) in doors {
            let accepting = Arc::clone(&server.shared);
            let acceptor = std::thread::Builder::new()
                .name("live-accept".into())
                .spawn(move || accept(&listener, &accepting, door))
                .map_err(|source| LiveError::Bind {
                    addr: addr.to_string(),
                    source,
                })?;
            server.threads.push(acceptor);
        }
        Ok(server)
    }

    /// The Foxglove address bound, if serving it.
    pub fn foxglove_addr(&self) -> Option<SocketAddr> {
        self.foxglove
    }

    /// The address Foxglove opens (`ws://` or `wss://`), if serving it.
    pub fn foxglove_url(&self) -> Option<String> {
        let scheme = if self.tls { "wss" } else { "ws" };
        self.foxglove.map(|addr| format!("{scheme}://{addr}/"))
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

    /// The hub: status, paths, events, viewers.
    pub fn hub(&self) -> &Hub {
        &self.shared.hub
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::SeqCst);
        self.shared.hub.shut_down();
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

/// A listener on `addr`, polled (so that shutting down needs no
/// connection to wake it), and the address it got.
pub(crate) fn listen(addr: SocketAddr) -> Result<(TcpListener, SocketAddr), LiveError> {
    let refuse = |source| LiveError::Bind {
        addr: addr.to_string(),
        source,
    };
    let listener = TcpListener::bind(addr).map_err(refuse)?;
    let bound = listener.local_addr().map_err(refuse)?;
    listener.set_nonblocking(true).map_err(refuse)?;
    Ok((listener, bound))
}

fn accept(listener: &TcpListener, shared: &Arc<Shared>, door: Door) {
    let serving = Arc::clone(shared);
    accept_each(
        listener,
        &shared.shutdown,
        "live-connection",
        move |stream, peer| connection(stream, peer, &serving, door),
    );
}

/// Takes each connection to `listener` (polled) into a thread of its own
/// named `thread_name`, where `serve` answers it, until `shutdown` (the
/// lab's station's connections too: `crate::station`).
pub(crate) fn accept_each(
    listener: &TcpListener,
    shutdown: &AtomicBool,
    thread_name: &str,
    serve: impl Fn(TcpStream, SocketAddr) + Clone + Send + 'static,
) {
    while !shutdown.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, peer)) => {
                let serve = serve.clone();
                let spawned = std::thread::Builder::new()
                    .name(thread_name.into())
                    .spawn(move || serve(stream, peer));
                // Out of threads: the connection is dropped, the server goes on.
                drop(spawned);
            }
            // Nothing waiting (or a connection that failed as it came):
            // look again shortly.
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// Counts a connection while it lives.
pub(crate) struct Slot<'a>(pub(crate) &'a AtomicUsize);

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// A new connection's first steps (the lab's station's too): blocking with
/// [`REQUEST_TIMEOUT`], TLS where `tls` is given, 503 when `busy`, then its
/// request read, a malformed one answered with why. The stream and the
/// request, or `None` where the connection ended there.
pub(crate) fn first_request(
    tcp: TcpStream,
    tls: Option<&Arc<rustls::ServerConfig>>,
    busy: bool,
) -> Option<(Stream, Request)> {
    if tcp.set_nonblocking(false).is_err()
        || tcp.set_read_timeout(Some(REQUEST_TIMEOUT)).is_err()
        || tcp.set_write_timeout(Some(REQUEST_TIMEOUT)).is_err()
    {
        return None;
    }
    let _ = tcp.set_nodelay(true);
    let mut stream = match tls {
        Some(config) => match rustls::ServerConnection::new(Arc::clone(config)) {
            Ok(tls) => Stream::Tls(Box::new(rustls::StreamOwned::new(tls, tcp))),
            Err(_) => return None,
        },
        None => Stream::Plain(tcp),
    };
    if busy {
        let _ = Response::error(503, "too many connections; try again shortly")
            .with("Retry-After", "2")
            .write_to(&mut stream);
        return None;
    }
    match read_request(&mut stream) {
        Ok(Some(request)) => Some((stream, request)),
        Ok(None) => None,
        Err(refusal) => {
            let _ = Response::error(refusal.status, &refusal.message).write_to(&mut stream);
            None
        }
    }
}

fn connection(tcp: TcpStream, peer: SocketAddr, shared: &Shared, door: Door) {
    let _slot = Slot(&shared.connections);
    let busy = shared.connections.fetch_add(1, Ordering::SeqCst) >= shared.max_connections;
    let Some((mut stream, request)) = first_request(tcp, shared.tls.as_ref(), busy) else {
        return;
    };
    if door == Door::Foxglove {
        foxglove(stream, &request, peer, shared);
        return;
    }
    if request.path == "/api/live" && ws::is_upgrade(&request) {
        match authorise(&request, peer.ip(), shared).and_then(|()| ws::handshake(&request)) {
            Ok(switch) => {
                if ws::write_switch(&switch, &mut stream).is_ok() {
                    ws::session(stream, &shared.hub);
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

/// A connection to the Foxglove address: the upgrade to
/// `foxglove.websocket.v1` with the token (in the query too), then the
/// session; anything else refused with why.
fn foxglove(mut stream: Stream, request: &Request, peer: SocketAddr, shared: &Shared) {
    let switch = if ws::is_upgrade(request) {
        authorise(request, peer.ip(), shared)
            .and_then(|()| ws::handshake_with(request, crate::foxglove::SUBPROTOCOL, true))
    } else {
        Err(Response::error(
            426,
            "this is the Foxglove WebSocket server (foxglove.websocket.v1): open ws://HOST:PORT/?token=TOKEN in Foxglove",
        )
        .with("Upgrade", "websocket"))
    };
    match switch {
        Ok(switch) => {
            if ws::write_switch(&switch, &mut stream).is_ok() {
                crate::foxglove::session(stream, &shared.hub, &shared.session_id);
            }
        }
        Err(refusal) => {
            let _ = refusal.write_to(&mut stream);
        }
    }
}

/// Whether `request` carries the token (`Authorization: Bearer`, a
/// WebSocket's subprotocol, or, for the Foxglove address, whose clients
/// can set neither, the query's `token`); the refusal (401, or 429 for an
/// address locked out) otherwise.
fn authorise(request: &Request, ip: IpAddr, shared: &Shared) -> Result<(), Response> {
    check_token(request, ip, &shared.token, &shared.throttle)
}

/// [`authorise`] against `token`, failures counted in `throttle` (the
/// station's page checks its own token so: `crate::station`).
pub(crate) fn check_token(
    request: &Request,
    ip: IpAddr,
    token: &Token,
    throttle: &Throttle,
) -> Result<(), Response> {
    if let Some(wait) = throttle.locked(ip) {
        let seconds = wait.as_secs_f64().ceil().max(1.0) as u64;
        return Err(Response::error(
            429,
            &format!("too many failed attempts from {ip}: wait {seconds} s"),
        )
        .with("Retry-After", seconds.to_string()));
    }
    let bearer = request.header("authorization").and_then(|value| {
        let (scheme, token) = value.split_once(' ')?;
        scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
    });
    let given = bearer
        .or_else(|| ws::is_upgrade(request).then(|| ws::token_of(request)).flatten())
        .or_else(|| {
            (ws::is_upgrade(request) && request.path != "/api/live")
                .then(|| request.query_value("token"))
                .flatten()
        });
    match given {
        Some(given) if token.matches(given) => {
            throttle.succeeded(ip);
            Ok(())
        }
        given => {
            throttle.failed(ip);
            let message = if given.is_some() {
                "wrong token"
            } else {
                "a token is needed: Authorization: Bearer TOKEN"
            };
            Err(Response::error(401, message).with("WWW-Authenticate", "Bearer realm=\"walkertrack\""))
        }
    }
}

fn route(request: &Request, peer: SocketAddr, shared: &Shared) -> Response {
    let method = request.method.as_str();
    let path = request.path.as_str();
    if path == "/" || path == "/index.html" {
        return page_response(method, PAGE);
    }
    if path == "/drive" && shared.drive.is_some() {
        return crate::drive::page(method);
    }
    if !path.starts_with("/api/") {
        return Response::error(404, &format!("nothing at {path}"));
    }
    if let Err(refusal) = authorise(request, peer.ip(), shared) {
        return refusal;
    }
    let hub = &shared.hub;
    let get = |value: serde_json::Value| {
        if method == "GET" {
            Response::json(200, &value)
        } else {
            Response::error(405, &format!("{path} is read with GET")).with("Allow", "GET")
        }
    };
    match path {
        "/api/status" => get(serde_json::to_value(hub.status().0).unwrap_or_default()),
        "/api/path" => get(serde_json::to_value(hub.paths()).unwrap_or_default()),
        "/api/events" => get(serde_json::to_value(hub.events()).unwrap_or_default()),
        "/api/drive" => crate::drive::route(method, &request.body, shared.drive.as_ref()),
        "/api/live" => Response::error(426, "/api/live is a WebSocket").with("Upgrade", "websocket"),
        "/api/arm" | "/api/stop" | "/api/estop" | "/api/start-pixel" => {
            if method != "POST" {
                return Response::error(405, &format!("{path} is a command: POST it")).with("Allow", "POST");
            }
            match command_of(path, &request.body) {
                Ok(command) => send(command, &format!("{} (POST {path})", peer.ip()), &shared.end),
                Err(message) => Response::error(400, &message),
            }
        }
        _ => Response::error(404, &format!("no such API: {path}")),
    }
}

/// The answer to `method` on a self-contained `page` (this one's, the lab
/// station's): GET or HEAD, loading nothing from elsewhere.
pub(crate) fn page_response(method: &str, page: &'static str) -> Response {
    if method != "GET" && method != "HEAD" {
        return Response::error(405, "the page is read with GET").with("Allow", "GET");
    }
    Response {
        status: 200,
        headers: vec![
            ("Content-Type", "text/html; charset=utf-8".into()),
            ("Content-Security-Policy", PAGE_POLICY.into()),
            ("Referrer-Policy", "no-referrer".into()),
        ],
        body: page.as_bytes().to_vec(),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFields {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Pixel {
    u: f64,
    v: f64,
}

/// The command a route and its body ask for, or why the body is refused.
pub(crate) fn command_of(path: &str, body: &[u8]) -> Result<Command, String> {
    let blank = body.iter().all(u8::is_ascii_whitespace);
    let refused = |e: serde_json::Error| format!("the body of {path}: {e}");
    let simple = |command: Command| {
        if !blank {
            serde_json::from_slice::<NoFields>(body).map_err(refused)?;
        }
        Ok(command)
    };
    match path {
        "/api/arm" => simple(Command::Arm),
        "/api/stop" => simple(Command::Stop),
        "/api/estop" => simple(Command::Estop),
        _ => {
            if blank {
                return Err(format!("{path} needs a body: {{\"u\": COLUMN, \"v\": ROW}}"));
            }
            let pixel: Pixel = serde_json::from_slice(body).map_err(refused)?;
            Ok(Command::StartPixel {
                u_px: pixel.u,
                v_px: pixel.v,
            })
        }
    }
}

/// Queues `command` for the loop and waits for its answer.
fn send(command: Command, source: &str, end: &LiveEnd) -> Response {
    let (reply, answer) = mpsc::sync_channel(1);
    let request = LoopRequest {
        command,
        source: format!("operator {source}"),
        received: Instant::now(),
        reply: Some(reply),
    };
    match end.send(request) {
        Err(SendError::Full) => {
            return Response::error(503, "the loop has not yet read the commands before this one")
                .with("Retry-After", "1")
        }
        Err(SendError::Ended) => return Response::error(409, "the run has ended"),
        Ok(()) => {}
    }
    match answer.recv_timeout(REPLY_WAIT) {
        Ok(Ok(message)) => Response::json(
            200,
            &serde_json::json!({ "command": command.name(), "message": message }),
        ),
        Ok(Err(message)) => Response::error(409, &message),
        Err(_) => Response::json(
            202,
            &serde_json::json!({ "command": command.name(), "message": "queued; the loop has not answered yet" }),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_default_to_the_loopback_and_8080() {
        assert_eq!(parse_addr("").unwrap().to_string(), "127.0.0.1:8080");
        assert_eq!(parse_addr("9000").unwrap().to_string(), "127.0.0.1:9000");
        assert_eq!(parse_addr(":9000").unwrap().to_string(), "127.0.0.1:9000");
        assert_eq!(parse_addr("0.0.0.0").unwrap().to_string(), "0.0.0.0:8080");
        assert_eq!(parse_addr("0.0.0.0:81").unwrap().to_string(), "0.0.0.0:81");
        assert_eq!(parse_addr("[::1]").unwrap().to_string(), "[::1]:8080");
        assert!(parse_addr("no such host name.invalid:x").is_err());
    }

    #[test]
    fn bodies_are_checked() {
        assert_eq!(command_of("/api/arm", b""), Ok(Command::Arm));
        assert_eq!(command_of("/api/estop", b" {} "), Ok(Command::Estop));
        assert!(command_of("/api/stop", b"{\"now\":true}")
            .unwrap_err()
            .contains("unknown field"));
        assert!(command_of("/api/arm", b"{").is_err());
        assert_eq!(
            command_of("/api/start-pixel", br#"{"u": 10.5, "v": 20}"#),
            Ok(Command::StartPixel {
                u_px: 10.5,
                v_px: 20.0
            })
        );
        assert!(command_of("/api/start-pixel", br#"{"u": 1, "v": 2, "w": 3}"#)
            .unwrap_err()
            .contains("unknown field"));
        assert!(command_of("/api/start-pixel", br#"{"u": 1}"#)
            .unwrap_err()
            .contains("missing field"));
        assert!(command_of("/api/start-pixel", b"")
            .unwrap_err()
            .contains("needs a body"));
    }
}
