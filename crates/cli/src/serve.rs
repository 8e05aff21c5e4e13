//! `--serve` and its flags, shared by `simulate` and `robot`: the
//! operator's station (`walkertrack-live`, `docs/operator.md`) started
//! beside the run, its token read or made, its address and token printed
//! once, and with `--foxglove` the same run over the Foxglove WebSocket
//! protocol; after the run it stays up `--linger` seconds so that its
//! viewers see how the run ended.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use experiment::live::LiveLink;

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Serve the operator's station while the run goes on, on ADDR: PORT,
    /// HOST or HOST:PORT (alone: 127.0.0.1:8080, this machine only;
    /// 0.0.0.0:8080 for every network). See docs/operator.md.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "")]
    pub serve: Option<String>,
    /// The station's token: read from FILE, or made and written there
    /// (mode 0600) when there is none. Without it, a token for this run only.
    #[arg(long, value_name = "FILE", requires = "serve")]
    pub token_file: Option<PathBuf>,
    /// Serve over TLS with this certificate chain (PEM); needs --tls-key.
    #[arg(long, value_name = "FILE", requires_all = ["serve", "tls_key"])]
    pub tls_cert: Option<PathBuf>,
    /// The TLS certificate's private key (PEM); needs --tls-cert.
    #[arg(long, value_name = "FILE", requires_all = ["serve", "tls_cert"])]
    pub tls_key: Option<PathBuf>,
    /// Serve the run's recording channels live over the Foxglove WebSocket
    /// protocol too, on ADDR (alone: 127.0.0.1:8765), for Foxglove or
    /// Lichtblick: open ws://ADDR/?token=TOKEN. Under --serve's token and TLS.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "", requires = "serve")]
    pub foxglove: Option<String>,
    /// Seconds the station stays up after the run has ended.
    #[arg(long, value_name = "S", default_value_t = 5.0, requires = "serve")]
    pub linger: f64,
}

/// A station serving a run.
pub struct Station {
    server: live::LiveServer,
    linger: Duration,
}

impl ServeArgs {
    /// The link and the station serving it, when `--serve` was given.
    /// `out` is the run's folder (its free space and recording shown).
    pub fn start(&self, out: &Path) -> anyhow::Result<Option<(LiveLink, Station)>> {
        self.start_with_drive(out, None)
    }

    /// As [`ServeArgs::start`], the page's drive commands (`POST
    /// /api/drive`) sent to `drive` when there is one.
    pub fn start_with_drive(
        &self,
        out: &Path,
        drive: Option<std::sync::mpsc::Sender<experiment::drive::DriveCommand>>,
    ) -> anyhow::Result<Option<(LiveLink, Station)>> {
        let Some(addr) = &self.serve else {
            return Ok(None);
        };
        anyhow::ensure!(
            self.linger.is_finite() && (0.0..=3600.0).contains(&self.linger),
            "--linger must be between 0 and 3600 seconds, not {}",
            self.linger
        );
        let addr = live::parse_addr(addr)?;
        let (token, made) = match &self.token_file {
            Some(path) => live::Token::from_file(path)?,
            None => (live::Token::generate()?, true),
        };
        let mut options = live::ServeOptions::new(addr, token.clone());
        options.tls = match (&self.tls_cert, &self.tls_key) {
            (Some(cert), Some(key)) => Some(live::TlsFiles {
                cert: cert.clone(),
                key: key.clone(),
            }),
            _ => None,
        };
        options.foxglove = self
            .foxglove
            .as_deref()
            .map(|text| live::parse_addr_with(text, "--foxglove", live::foxglove::DEFAULT_PORT))
            .transpose()?;
        options.drive = drive;
        options.hub.out_dir = Some(out.to_path_buf());
        options.hub.recording = Some(out.join(experiment::RECORDING_FILE));
        let (link, end) = experiment::live::link();
        let server = live::LiveServer::start(options, end).context("cannot start the operator's station")?;
        let url = server.url();
        let whence = token_whence(self.token_file.as_deref(), made, "this run");
        eprintln!("walkertrack: the operator's station: {url}");
        eprintln!("walkertrack: token{whence}: {}", token.reveal());
        eprintln!("walkertrack: open {url}#token={}", token.reveal());
        if let Some(foxglove) = server.foxglove_url() {
            eprintln!(
                "walkertrack: Foxglove: open connection {foxglove}?token={}",
                token.reveal()
            );
        }
        let everywhere = addr.ip().is_unspecified() || foxglove_everywhere(&server);
        if everywhere && self.tls_cert.is_none() {
            eprintln!(
                "walkertrack: serving every network in the clear: anyone on it sees the token when it is used (--tls-cert, --tls-key)"
            );
        }
        Ok(Some((
            link,
            Station {
                server,
                linger: Duration::from_secs_f64(self.linger),
            },
        )))
    }
}

/// Where the token printed came from, for `for_what` (`this run`) when no
/// file keeps it (`walkertrack station` says its own too).
pub fn token_whence(token_file: Option<&Path>, made: bool, for_what: &str) -> String {
    match (token_file, made) {
        (Some(path), true) => format!(" (new, written to {})", path.display()),
        (Some(path), false) => format!(" (from {})", path.display()),
        (None, _) => format!(" (for {for_what} only; --token-file FILE keeps one)"),
    }
}

/// Whether the Foxglove address listens on every network.
fn foxglove_everywhere(server: &live::LiveServer) -> bool {
    server.foxglove_addr().is_some_and(|a| a.ip().is_unspecified())
}

impl Station {
    /// Keeps serving `--linger` seconds (the run has ended), then stops.
    pub fn finish(self) {
        if !self.linger.is_zero() {
            eprintln!(
                "walkertrack: the station stays up {:.0} s more ({} viewers)",
                self.linger.as_secs_f64(),
                self.server.hub().viewers()
            );
            std::thread::sleep(self.linger);
        }
        drop(self.server);
    }
}
