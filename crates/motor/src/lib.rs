//! The link to the robot's motor board (an ATmega328P driving both wheels,
//! `firmware/`): protocol version 1 (`docs/motor-protocol.md`), the driver
//! behind [`hal::Drive`], and an in-process emulated board for tests.
//!
//! Layers, bottom up: [`crc`] (CRC-16/CCITT-FALSE), [`cobs`] (framing and
//! resynchronisation), [`message`] (the messages and their byte layouts),
//! [`link`] (the host's accounting: counters, loss, the board clock),
//! [`driver`] ([`MotorBoard`] over a serial port), [`emulator`] (a board in a
//! thread on a pseudo-terminal), [`simavr`] (the firmware itself in simavr,
//! on a pseudo-terminal).

pub mod clock;
pub mod cobs;
pub mod crc;
pub mod driver;
pub mod emulator;
pub mod error;
pub mod link;
pub mod message;
pub mod simavr;

pub use clock::MonotonicClock;
pub use driver::{MotorBoard, MotorBoardConfig};
pub use emulator::{BoardEmulator, EmulatorConfig, EmulatorControl, PtyBoard};
pub use error::MotorError;
pub use link::{LinkParams, LinkStats, TimedTelemetry};
pub use message::{Faults, Message, PidSettings, Telemetry, PROTOCOL_VERSION};
pub use simavr::SimavrBoard;
