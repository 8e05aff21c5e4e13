//! Who may drive the robot: the bearer token (read from a file, or made and
//! written to one with mode 0600), its comparison in constant time, and the
//! slowing down of an address that keeps failing.
//!
//! An address gets [`FREE_FAILURES`] failures; each one beyond locks it
//! out for twice as long as the last (1 s, 2 s, 4 s, ... up to
//! [`MAX_LOCKOUT`]), during which its requests are answered 429 without
//! the token being looked at. A success clears its record; a record
//! untouched for [`FORGET_AFTER`] is forgotten.

use std::collections::HashMap;
use std::io::Write;
use std::net::IpAddr;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::LiveError;

/// Failures an address may make before it is slowed down.
pub const FREE_FAILURES: u32 = 5;
/// The longest lockout.
pub const MAX_LOCKOUT: Duration = Duration::from_secs(60);
/// A failure record this old is forgotten.
pub const FORGET_AFTER: Duration = Duration::from_secs(600);
/// Addresses remembered at most (the oldest forgotten first).
const MAX_ADDRESSES: usize = 4096;
/// Random bytes in a made token (hex-encoded: twice as many characters).
const TOKEN_BYTES: usize = 32;
/// A token read from a file must be at least this long.
const MIN_TOKEN_CHARS: usize = 16;

/// `bytes` random bytes from the system, in hexadecimal.
pub fn random_hex(bytes: usize) -> Result<String, LiveError> {
    let mut random = vec![0u8; bytes];
    getrandom::fill(&mut random).map_err(|e| LiveError::Random(e.to_string()))?;
    Ok(random.iter().map(|b| format!("{b:02x}")).collect())
}

/// The token every request but the page's must carry.
#[derive(Clone)]
pub struct Token(String);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(..)")
    }
}

impl Token {
    /// A new random token.
    pub fn generate() -> Result<Self, LiveError> {
        random_hex(TOKEN_BYTES).map(Self)
    }

    /// The token of `text` (what a file holds, surrounding white space trimmed).
    pub fn parse(text: &str) -> Result<Self, String> {
        let token = text.trim();
        if token.len() < MIN_TOKEN_CHARS {
            return Err(format!(
                "the token is {} characters; at least {MIN_TOKEN_CHARS} are needed",
                token.len()
            ));
        }
        // The characters a header and a WebSocket subprotocol may carry.
        if let Some(c) = token
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || "-._~".contains(*c)))
        {
            return Err(format!(
                "the token holds {c:?}: only letters, digits and - . _ ~ may be used"
            ));
        }
        Ok(Self(token.to_string()))
    }

    /// The token in `path`, which must exist (a robot's token, as the
    /// station holds it): refused naming the file when it cannot be read
    /// or holds no token.
    pub fn read(path: &Path) -> Result<Self, LiveError> {
        let text = std::fs::read_to_string(path).map_err(|source| LiveError::Io {
            path: path.to_path_buf(),
            action: "reading the token",
            source,
        })?;
        Self::parse(&text).map_err(|message| LiveError::File {
            path: path.to_path_buf(),
            message,
        })
    }

    /// The token in `path`, or, where there is no such file, a new one
    /// written there (mode 0600); `true` when it was made.
    pub fn from_file(path: &Path) -> Result<(Self, bool), LiveError> {
        match std::fs::read_to_string(path) {
            Ok(text) => {
                let token = Self::parse(&text).map_err(|message| LiveError::File {
                    path: path.to_path_buf(),
                    message,
                })?;
                Ok((token, false))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let token = Self::generate()?;
                let io = |source| LiveError::Io {
                    path: path.to_path_buf(),
                    action: "writing the new token",
                    source,
                };
                let mut options = std::fs::OpenOptions::new();
                options.write(true).create_new(true);
                #[cfg(unix)]
                std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
                let mut file = options.open(path).map_err(io)?;
                writeln!(file, "{}", token.0).map_err(io)?;
                file.sync_all().map_err(io)?;
                Ok((token, true))
            }
            Err(source) => Err(LiveError::Io {
                path: path.to_path_buf(),
                action: "reading the token",
                source,
            }),
        }
    }

    /// The token's text, to print once for the operator.
    pub fn reveal(&self) -> &str {
        &self.0
    }

    /// Whether `given` is the token, in time that does not depend on
    /// where they differ.
    pub fn matches(&self, given: &str) -> bool {
        constant_time_eq(self.0.as_bytes(), given.as_bytes())
    }
}

/// `a == b` in time independent of the bytes (only of the lengths).
pub fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let difference = a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y));
    std::hint::black_box(difference) == 0
}

#[derive(Debug, Clone, Copy)]
struct Failures {
    count: u32,
    last: Instant,
    locked_until: Option<Instant>,
}

/// The failures of each address; see the module documentation.
#[derive(Debug, Default)]
pub struct Throttle {
    by_address: Mutex<HashMap<IpAddr, Failures>>,
}

impl Throttle {
    /// How long `address` must still wait, if it is locked out.
    pub fn locked(&self, address: IpAddr) -> Option<Duration> {
        let map = self.by_address.lock().unwrap_or_else(|p| p.into_inner());
        let until = map.get(&address)?.locked_until?;
        until
            .checked_duration_since(Instant::now())
            .filter(|d| !d.is_zero())
    }

    /// Notes a failure of `address`.
    pub fn failed(&self, address: IpAddr) {
        let now = Instant::now();
        let mut map = self.by_address.lock().unwrap_or_else(|p| p.into_inner());
        if map.len() >= MAX_ADDRESSES && !map.contains_key(&address) {
            map.retain(|_, f| now.duration_since(f.last) < FORGET_AFTER);
            if map.len() >= MAX_ADDRESSES {
                if let Some(oldest) = map.iter().min_by_key(|(_, f)| f.last).map(|(a, _)| *a) {
                    map.remove(&oldest);
                }
            }
        }
        let entry = map.entry(address).or_insert(Failures {
            count: 0,
            last: now,
            locked_until: None,
        });
        if now.duration_since(entry.last) >= FORGET_AFTER {
            entry.count = 0;
        }
        entry.count += 1;
        entry.last = now;
        if entry.count > FREE_FAILURES {
            let doublings = (entry.count - FREE_FAILURES - 1).min(16);
            let lockout = Duration::from_secs(1 << doublings).min(MAX_LOCKOUT);
            entry.locked_until = Some(now + lockout);
        }
    }

    /// Clears the record of `address` after a success.
    pub fn succeeded(&self, address: IpAddr) {
        let mut map = self.by_address.lock().unwrap_or_else(|p| p.into_inner());
        map.remove(&address);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_compare_whole() {
        let token = Token::parse("0123456789abcdef0123").unwrap();
        assert!(token.matches("0123456789abcdef0123"));
        assert!(!token.matches("0123456789abcdef0124"));
        assert!(!token.matches("0123456789abcdef012"));
        assert!(!token.matches(""));
    }

    #[test]
    fn short_or_odd_tokens_are_refused() {
        assert!(Token::parse("short").unwrap_err().contains("at least 16"));
        assert!(Token::parse("0123456789abcdef 0123").unwrap_err().contains("' '"));
    }

    #[test]
    fn a_made_token_is_written_private_and_read_back() {
        let dir = std::env::temp_dir().join(format!("walkertrack-live-token-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("token");
        let (made, new) = Token::from_file(&path).unwrap();
        assert!(new);
        assert_eq!(made.reveal().len(), 2 * TOKEN_BYTES);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
        }
        let (read, new) = Token::from_file(&path).unwrap();
        assert!(!new);
        assert!(read.matches(made.reveal()));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failures_beyond_the_free_ones_lock_an_address_out() {
        let throttle = Throttle::default();
        let address: IpAddr = "127.0.0.9".parse().unwrap();
        for _ in 0..FREE_FAILURES {
            throttle.failed(address);
            assert_eq!(throttle.locked(address), None);
        }
        throttle.failed(address);
        let wait = throttle.locked(address).expect("locked out");
        assert!(wait <= Duration::from_secs(1));
        let other: IpAddr = "127.0.0.10".parse().unwrap();
        assert_eq!(throttle.locked(other), None);
        throttle.succeeded(address);
        assert_eq!(throttle.locked(address), None);
    }
}
