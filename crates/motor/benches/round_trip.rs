//! Round trips over a pseudo-terminal at 115200 baud: against the in-process
//! emulated board (always) and against the firmware in simavr (when
//! `firmware/ci.sh` has built the harness).
//!
//! - `ping`: PING written until its PONG is decoded.
//! - `command_to_telemetry`: SET_SPEED written until the first telemetry that
//!   acknowledges it (includes the wait for the board's next 10 ms control tick).
//! - `next_telemetry`: the interval between telemetry messages; 1 / mean is
//!   the sustained telemetry rate.

use divan::Bencher;
use motor::{EmulatorConfig, MonotonicClock, MotorBoard, MotorBoardConfig, PtyBoard, SimavrBoard};
use std::sync::Arc;

fn main() {
    divan::main();
}

/// A board to bench against, kept alive with the driver.
enum Rig {
    Emulated(PtyBoard),
    Simavr(SimavrBoard),
}

impl Rig {
    fn path(&self) -> &str {
        match self {
            Rig::Emulated(b) => b.path(),
            Rig::Simavr(b) => b.path(),
        }
    }
}

fn rig(simavr: bool) -> Option<(Rig, MotorBoard)> {
    let rig = if simavr {
        let (harness, elf) = motor::simavr::default_paths();
        if !harness.exists() || !elf.exists() {
            eprintln!("skipped: no simavr harness; run firmware/ci.sh first");
            return None;
        }
        Rig::Simavr(SimavrBoard::start(&harness, &elf, 120).ok()?)
    } else {
        Rig::Emulated(PtyBoard::start(EmulatorConfig::default()).ok()?)
    };
    let board = MotorBoard::open(
        rig.path(),
        MotorBoardConfig::default(),
        Arc::new(MonotonicClock::new()),
    )
    .ok()?;
    Some((rig, board))
}

const BOARDS: [bool; 2] = [false, true];

#[divan::bench(args = BOARDS, sample_count = 200, sample_size = 1)]
fn ping(bencher: Bencher, simavr: bool) {
    let Some((_rig, mut board)) = rig(simavr) else {
        return;
    };
    bencher.bench_local(|| board.ping().expect("pong"));
}

#[divan::bench(args = BOARDS, sample_count = 100, sample_size = 1)]
fn command_to_telemetry(bencher: Bencher, simavr: bool) {
    let Some((_rig, mut board)) = rig(simavr) else {
        return;
    };
    bencher.bench_local(|| {
        let seq = board.command_tick_s(20.0, 20.0).expect("command");
        loop {
            let after = board.latest().map_or(f64::NEG_INFINITY, |t| t.arrival_s);
            if board
                .wait_telemetry_after(after)
                .expect("telemetry")
                .telemetry
                .ack_seq
                == seq
            {
                break;
            }
        }
    });
}

#[divan::bench(args = BOARDS, sample_count = 200, sample_size = 1)]
fn next_telemetry(bencher: Bencher, simavr: bool) {
    let Some((_rig, mut board)) = rig(simavr) else {
        return;
    };
    bencher.bench_local(|| {
        let after = board.latest().map_or(f64::NEG_INFINITY, |t| t.arrival_s);
        board.wait_telemetry_after(after).expect("telemetry")
    });
}
