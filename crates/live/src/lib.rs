//! The operator's station: a run seen and commanded live over the network
//! (`walkertrack robot --serve`, `walkertrack simulate --serve`;
//! `docs/operator.md`).
//!
//! The loop's side of the link is `experiment::live`; this crate is the
//! other end, which the loop does not depend on: an HTTP/1.1 server on std
//! threads (`server`, `http`), the bearer token and the slowing down of
//! failures (`auth`), the WebSocket of the live images and status (`ws`,
//! the protocol by `tungstenite`), the hub that makes one live image for
//! all viewers (`hub`), optional TLS (`tls`, rustls), and the page, one
//! self-contained HTML file embedded in the binary (`page.html`), and the
//! same run's recording channels over the Foxglove WebSocket protocol
//! (`foxglove`, `--foxglove`). The lab's station over several robots
//! (`walkertrack station`) is `station`, a client of each robot's API
//! (`robot_link`) with a page of its own (`station.html`).

pub mod auth;
pub mod drive;
mod error;
pub mod foxglove;
pub mod http;
pub mod hub;
pub mod robot_link;
pub mod server;
pub mod station;
pub mod tls;
pub mod ws;

pub use auth::Token;
pub use error::LiveError;
pub use hub::{HubOptions, Status};
pub use server::{parse_addr, parse_addr_with, LiveServer, ServeOptions, DEFAULT_PORT};
pub use station::{Station, StationOptions, DEFAULT_STATION_PORT};
pub use tls::TlsFiles;
