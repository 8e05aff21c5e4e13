//! The keyboard as a drive's manual input (`walkertrack drive manual` in a
//! terminal): the terminal put in raw mode (no line buffering, no echo;
//! Ctrl-C still interrupts), its bytes read as keys, each key turned into
//! a `DriveCommand` sent to the drive loop.
//!
//! Up / `w` forward, down / `s` backwards (the drive's speed), left / `a`
//! and right / `d` turn in place (its turn rate), space stops, `q` quits.
//! A key gives one command, which the drive holds for its watchdog (0.5 s):
//! the terminal's key repeat, while a key is held, keeps it driving, and
//! the robot stops when the keys stop coming.

use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;

use experiment::drive::DriveCommand;

/// A key the drive knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// Up arrow or `w`.
    Forward,
    /// Down arrow or `s`.
    Back,
    /// Left arrow or `a`.
    Left,
    /// Right arrow or `d`.
    Right,
    /// Space.
    Stop,
    /// `q`.
    Quit,
}

/// The keys in a terminal's bytes (arrows as `ESC [ A`..`D`, the letters
/// either case); other bytes are skipped. Ends with the bytes.
pub struct Keys<R> {
    reader: R,
}

impl<R: Read> Keys<R> {
    /// The keys of `reader`.
    pub fn new(reader: R) -> Self {
        Self { reader }
    }

    /// The next byte, as soon as it comes (a key must act when pressed,
    /// not when a buffer fills); `None` at the end or on an error.
    fn byte(&mut self) -> Option<u8> {
        let mut byte = [0u8];
        self.reader.read_exact(&mut byte).ok()?;
        Some(byte[0])
    }
}

impl<R: Read> Iterator for Keys<R> {
    type Item = Key;

    fn next(&mut self) -> Option<Key> {
        loop {
            let key = match self.byte()? {
                0x1b => {
                    if self.byte()? != b'[' {
                        continue;
                    }
                    match self.byte()? {
                        b'A' => Key::Forward,
                        b'B' => Key::Back,
                        b'C' => Key::Right,
                        b'D' => Key::Left,
                        _ => continue,
                    }
                }
                b'w' | b'W' => Key::Forward,
                b's' | b'S' => Key::Back,
                b'a' | b'A' => Key::Left,
                b'd' | b'D' => Key::Right,
                b' ' => Key::Stop,
                b'q' | b'Q' => Key::Quit,
                _ => continue,
            };
            return Some(key);
        }
    }
}

/// What the keys command: the speed and turn rate of a key, m/s and rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyMap {
    /// Forward (and backwards) speed, m/s.
    pub speed_m_s: f64,
    /// Turn rate in place, rad/s.
    pub turn_rad_s: f64,
}

impl KeyMap {
    /// The command of `key` (`None` for `q`).
    pub fn command(&self, key: Key) -> Option<DriveCommand> {
        let (forward_m_s, turn_rad_s) = match key {
            Key::Forward => (self.speed_m_s, 0.0),
            Key::Back => (-self.speed_m_s, 0.0),
            Key::Left => (0.0, self.turn_rad_s),
            Key::Right => (0.0, -self.turn_rad_s),
            Key::Stop => (0.0, 0.0),
            Key::Quit => return None,
        };
        Some(DriveCommand {
            forward_m_s,
            turn_rad_s,
        })
    }
}

/// Sends each of `keys`' commands to `send` until `q` (which sets `quit`),
/// the keys' end or the drive's (the channel closed).
pub fn pump(keys: impl Iterator<Item = Key>, map: KeyMap, send: Sender<DriveCommand>, quit: &AtomicBool) {
    for key in keys {
        match map.command(key) {
            Some(command) => {
                if send.send(command).is_err() {
                    return;
                }
            }
            None => {
                quit.store(true, Ordering::SeqCst);
                return;
            }
        }
    }
}

/// The terminal on standard input in raw mode while this lives (echo and
/// line buffering off, signals kept: Ctrl-C still stops the drive); its
/// mode is restored on drop.
pub struct RawTerminal {
    saved: libc::termios,
}

impl RawTerminal {
    /// Standard input's terminal made raw, or `None` when standard input
    /// is not a terminal.
    pub fn new() -> Option<Self> {
        // SAFETY: tcgetattr and tcsetattr only read and write the termios
        // structure given, which lives on this stack; fd 0 is standard input.
        unsafe {
            if libc::isatty(0) != 1 {
                return None;
            }
            let mut saved: libc::termios = std::mem::zeroed();
            if libc::tcgetattr(0, &mut saved) != 0 {
                return None;
            }
            let mut raw = saved;
            raw.c_lflag &= !(libc::ICANON | libc::ECHO);
            raw.c_cc[libc::VMIN] = 1;
            raw.c_cc[libc::VTIME] = 0;
            if libc::tcsetattr(0, libc::TCSANOW, &raw) != 0 {
                return None;
            }
            Some(Self { saved })
        }
    }
}

impl Drop for RawTerminal {
    fn drop(&mut self) {
        // SAFETY: as in `new`: the saved structure, on fd 0.
        unsafe {
            libc::tcsetattr(0, libc::TCSANOW, &self.saved);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::mpsc::channel;

    use experiment::drive::{ManualInput, ManualPoll};

    use super::*;

    #[test]
    fn a_terminals_bytes_are_read_as_keys() {
        let keys: Vec<Key> = Keys::new(&b"\x1b[Aw\x1b[B S\x1b[Cd\x1b[Da x\x1bOq"[..]).collect();
        use Key::*;
        assert_eq!(
            keys,
            [Forward, Forward, Back, Stop, Back, Right, Right, Left, Left, Stop, Quit]
        );
    }

    #[test]
    fn keys_drive_through_the_input_and_q_ends_it() {
        let map = KeyMap {
            speed_m_s: 0.05,
            turn_rad_s: 0.4,
        };
        let (send, mut receive) = channel();
        let quit = AtomicBool::new(false);
        pump(Keys::new(&b"\x1b[D"[..]), map, send, &quit);
        // One key, one command; then the keys ended: the input closes.
        assert_eq!(
            receive.poll(0.0),
            ManualPoll::Command(DriveCommand {
                forward_m_s: 0.0,
                turn_rad_s: 0.4
            })
        );
        assert_eq!(receive.poll(0.1), ManualPoll::Closed);
        assert!(!quit.load(Ordering::SeqCst));

        let (send, mut receive) = channel();
        pump(Keys::new(&b"ww q w"[..]), map, send, &quit);
        // Polled once: the latest of what came, the stop; nothing after q.
        assert_eq!(receive.poll(0.0), ManualPoll::Command(DriveCommand::STOP));
        assert!(quit.load(Ordering::SeqCst));
    }
}
