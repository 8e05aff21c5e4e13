//! `walkertrack station --robot URL#token-file=FILE ...`: the lab's one
//! page over several robots (`live::Station`, `docs/operator.md`), each
//! robot's status and live image side by side and its buttons relayed to
//! it. Each robot's token is read from its file, never from the command
//! line; the station's own token is read from `--token-file` or made, and
//! printed once. Serves until Ctrl-C or SIGTERM.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use signal_hook::consts::{SIGINT, SIGTERM};

#[derive(clap::Args)]
pub struct Args {
    /// A robot to show, as its station's address with the file that holds
    /// its token: http://HOST:PORT#token-file=FILE (the token of the
    /// robot's --token-file). Once per robot, in the order of the page.
    #[arg(long = "robot", value_name = "URL#token-file=FILE", required = true)]
    robots: Vec<String>,
    /// Where the station serves its page: PORT, HOST or HOST:PORT (alone:
    /// 127.0.0.1:8081, this machine only; 0.0.0.0:8081 for every network).
    #[arg(long, value_name = "ADDR")]
    listen: Option<String>,
    /// The station's own token, for its page: read from FILE, or made and
    /// written there (mode 0600). Without it, a token for this session only.
    #[arg(long, value_name = "FILE")]
    token_file: Option<PathBuf>,
    /// Serve the station's page over TLS with this certificate chain (PEM); needs --tls-key.
    #[arg(long, value_name = "FILE", requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// The TLS certificate's private key (PEM); needs --tls-cert.
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    tls_key: Option<PathBuf>,
    /// Print {"url", "robots"} as JSON on standard output once serving (the token is not in it).
    #[arg(long)]
    json: bool,
    /// Say nothing on standard error but the token when it is new, and errors.
    #[arg(long, short = 'q')]
    quiet: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let robots = args
        .robots
        .iter()
        .map(|text| live::robot_link::RobotSpec::parse(text))
        .collect::<Result<Vec<_>, _>>()?;
    let addr = live::parse_addr_with(
        args.listen.as_deref().unwrap_or_default(),
        "--listen",
        live::DEFAULT_STATION_PORT,
    )?;
    let (token, made) = match &args.token_file {
        Some(path) => live::Token::from_file(path)?,
        None => (live::Token::generate()?, true),
    };
    let mut options = live::StationOptions::new(addr, token.clone(), robots);
    options.tls = match (&args.tls_cert, &args.tls_key) {
        (Some(cert), Some(key)) => Some(live::TlsFiles {
            cert: cert.clone(),
            key: key.clone(),
        }),
        _ => None,
    };
    // Ctrl-C and SIGTERM end the station (the robots' runs go on): a flag
    // polled here, with nothing of a run's to finish first.
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
    }
    let station = live::Station::start(options).context("cannot start the station")?;
    let url = station.url();
    // A new token is said even with --quiet: nobody could open the page without it.
    if !args.quiet || made {
        let whence = crate::serve::token_whence(args.token_file.as_deref(), made, "this session");
        eprintln!("walkertrack: the station: {url}");
        eprintln!("walkertrack: token{whence}: {}", token.reveal());
        eprintln!("walkertrack: open {url}#token={}", token.reveal());
    }
    if !args.quiet {
        for (index, robot) in station.robots().iter().enumerate() {
            eprintln!("walkertrack: robot {index}: {}", robot.url);
        }
        if addr.ip().is_unspecified() && args.tls_cert.is_none() {
            eprintln!(
                "walkertrack: serving every network in the clear: anyone on it sees the station's token when it is used (--tls-cert, --tls-key)"
            );
        }
    }
    if args.json {
        let robots: Vec<_> = station.robots().into_iter().map(|r| r.url).collect();
        let summary = serde_json::json!({ "url": url, "robots": robots });
        crate::output::print_stdout(&format!("{summary}\n"))?;
    }
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(100));
    }
    if !args.quiet {
        eprintln!("walkertrack: the station stops; the robots go on with their runs");
    }
    drop(station);
    Ok(())
}
