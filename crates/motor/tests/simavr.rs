//! End to end: the real firmware image in simavr (`firmware/sim/harness.c`),
//! driven by the Rust driver over the harness's pseudo-terminal. Needs the
//! harness and the image built by `firmware/ci.sh` (or `make -C firmware
//! all`); without them every test here prints "skipped" and passes, unless
//! `WALKERTRACK_REQUIRE_SIMAVR=1` (as `firmware/ci.sh` sets) makes that a
//! failure. `WALKERTRACK_HARNESS` and `WALKERTRACK_FIRMWARE` override the
//! paths ([`motor::simavr::default_paths`]).

use motor::message::{encode_frame, Message};
use motor::{Faults, MonotonicClock, MotorBoard, MotorBoardConfig, MotorError, SimavrBoard, TimedTelemetry};
use robot::tick_delta;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// One simulated board at a time: two would compete for the CPU and fall
/// behind real time.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Starts the harness, or returns None (test skipped) if it is not built.
fn start() -> Option<SimavrBoard> {
    let (harness, elf) = motor::simavr::default_paths();
    if !harness.exists() || !elf.exists() {
        let required = std::env::var("WALKERTRACK_REQUIRE_SIMAVR").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "{} or {} missing: run firmware/ci.sh",
            harness.display(),
            elf.display()
        );
        eprintln!(
            "skipped: no simavr harness at {}; run firmware/ci.sh first",
            harness.display()
        );
        return None;
    }
    Some(SimavrBoard::start(&harness, &elf, 60).expect("the harness starts"))
}

fn connect(sim: &SimavrBoard) -> MotorBoard {
    let config = MotorBoardConfig {
        reply_timeout_s: 0.5,
        ..MotorBoardConfig::default()
    };
    MotorBoard::open(sim.path(), config, Arc::new(MonotonicClock::new()))
        .expect("handshake with the firmware")
}

/// Waits for the next telemetry message.
fn next(board: &mut MotorBoard) -> TimedTelemetry {
    let after = board.latest().map_or(f64::NEG_INFINITY, |t| t.arrival_s);
    board.wait_telemetry_after(after).expect("telemetry")
}

#[test]
fn a_commanded_speed_is_held() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let Some(sim) = start() else { return };
    let mut board = connect(&sim);
    // 0.1 m/s forward on the right (163.7 ticks/s), 0.06 m/s back on the left.
    let (right, left) = (board.m_s_to_tick_s(0.1), board.m_s_to_tick_s(-0.06));
    let mut samples = Vec::new();
    for k in 0..200 {
        if k % 5 == 0 {
            board.command_tick_s(right, left).unwrap();
        }
        samples.push(next(&mut board).telemetry);
    }
    // Settled after 0.8 s: compare the mean over the last 1.2 s.
    let (a, b) = (samples[80], samples[199]);
    let dt_s = f64::from(b.board_time_us.wrapping_sub(a.board_time_us)) * 1e-6;
    let right_got = tick_delta(a.counts.right, b.counts.right, 32) as f64 / dt_s;
    let left_got = tick_delta(a.counts.left, b.counts.left, 32) as f64 / dt_s;
    eprintln!(
        "simavr: held {right_got:.1} / {left_got:.1} ticks/s for {right:.1} / {left:.1} over {dt_s:.2} s \
         (errors {:+.2} % / {:+.2} %)",
        100.0 * (right_got / right - 1.0),
        100.0 * (left_got / left - 1.0)
    );
    // Tolerance: 2 %, or 2 ticks over the window, whichever is larger.
    for (got, want) in [(right_got, right), (left_got, left)] {
        assert!(
            (got - want).abs() <= (0.02 * want.abs()).max(2.0 / dt_s),
            "{got} for {want}"
        );
    }
    // The left motor is the weaker one: it needs more duty for its speed.
    assert!(b.left_duty_permille < 0 && b.right_duty_permille > 0);
    assert!(!b.faults.has(Faults::SATURATED) && !b.faults.has(Faults::WATCHDOG_STOP));
}

#[test]
fn the_motors_stop_250_ms_after_the_last_command() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let Some(sim) = start() else { return };
    let mut board = connect(&sim);
    let mut seq = 0;
    // Each command goes out just after a telemetry message arrived, so it
    // reaches the board early in a control period and the next telemetry
    // is the one that acknowledges it.
    for _ in 0..30 {
        next(&mut board);
        seq = board.command_tick_s(150.0, 150.0).unwrap();
    }
    // The first telemetry acknowledging the last command: within one
    // control period after the board applied it.
    let mut t = next(&mut board);
    while t.telemetry.ack_seq != seq {
        t = next(&mut board);
    }
    let acked_us = t.telemetry.board_time_us;
    while !t.telemetry.faults.has(Faults::WATCHDOG_STOP) {
        assert_ne!(
            t.telemetry.right_duty_permille, 0,
            "duty dropped before the watchdog fired"
        );
        t = next(&mut board);
    }
    let stop_ms = f64::from(t.telemetry.board_time_us - acked_us) * 1e-3;
    eprintln!(
        "simavr: motors stopped {stop_ms:.0} ms after the telemetry that acknowledged the last command"
    );
    assert_eq!(
        (t.telemetry.right_duty_permille, t.telemetry.left_duty_permille),
        (0, 0)
    );
    // Applied at r, acknowledged at the first control tick at or after r,
    // stopped at the first tick at or after r + 250: 250 ms apart (the
    // range allows for a command applied right at a tick).
    assert!((240.0..=260.0).contains(&stop_ms), "{stop_ms} ms");
    // And the wheels come to rest.
    for _ in 0..40 {
        next(&mut board);
    }
    let (a, b) = (next(&mut board).telemetry, next(&mut board).telemetry);
    assert_eq!(a.counts, b.counts);
}

#[test]
fn a_corrupted_frame_is_rejected_and_counted() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let Some(sim) = start() else { return };
    let mut board = connect(&sim);
    let before = next(&mut board).telemetry;
    let mut frame = encode_frame(
        77,
        &Message::SetSpeed {
            right_mtick_s: 300_000,
            left_mtick_s: 300_000,
        },
    );
    frame[3] ^= 0x20; // a data byte: the framing stays, the CRC breaks
    board.write_raw(&frame).unwrap();
    board.write_raw(&[0x42, 0x13, 0x37, 0x00]).unwrap(); // and garbage
    std::thread::sleep(Duration::from_millis(50));
    let after = next(&mut board).telemetry;
    assert_eq!(after.rx_crc_errors.wrapping_sub(before.rx_crc_errors), 1);
    assert_eq!(after.rx_dropped.wrapping_sub(before.rx_dropped), 1);
    assert_ne!(after.ack_seq, 77, "the corrupted command must not be applied");
    assert_eq!(after.right_duty_permille, 0);
    assert_eq!(board.stats().board_crc_failures, after.rx_crc_errors);
    assert!(board.ping().is_ok(), "the board still answers");
}

#[test]
fn the_handshake_refuses_a_version_it_does_not_speak() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let Some(sim) = start() else { return };
    let mut board = connect(&sim);
    match board.hello_with_version(2) {
        Err(MotorError::VersionRefused {
            host_version: 2,
            board_min: 1,
            board_max: 1,
            ..
        }) => {}
        other => panic!("expected a refusal, got {other:?}"),
    }
    // Version 1 still works, and so do commands.
    board.hello_with_version(1).expect("version 1 accepted");
    let seq = board.command_tick_s(50.0, 50.0).unwrap();
    let mut t = next(&mut board);
    for _ in 0..5 {
        if t.telemetry.ack_seq == seq {
            break;
        }
        t = next(&mut board);
    }
    assert_eq!(t.telemetry.ack_seq, seq);
}
