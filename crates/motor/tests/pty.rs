//! The driver against the in-process emulated board over a pseudo-terminal:
//! handshake and version refusal, round trips, unit conversion, garbage and
//! corruption in both directions, the board's watchdog, and board loss.

use hal::{Drive, HalError};
use motor::message::{encode_frame, Message};
use motor::{EmulatorConfig, Faults, MonotonicClock, MotorBoard, MotorBoardConfig, MotorError, PtyBoard};
use robot::{tick_delta, WheelSpeeds};
use std::sync::Arc;
use std::time::Duration;

fn start(config: EmulatorConfig) -> (PtyBoard, Result<MotorBoard, MotorError>) {
    let pty = PtyBoard::start(config).expect("a pseudo-terminal");
    let board = MotorBoard::open(
        pty.path(),
        MotorBoardConfig::default(),
        Arc::new(MonotonicClock::new()),
    );
    (pty, board)
}

fn wait_s(s: f64) {
    std::thread::sleep(Duration::from_secs_f64(s));
}

#[test]
fn handshake_ping_and_telemetry() {
    let (_pty, board) = start(EmulatorConfig::default());
    let mut board = board.expect("handshake");
    let hello = board.hello().expect("hello reply");
    assert_eq!(
        (hello.version_min, hello.version_max, hello.telemetry_period_ms),
        (1, 1, 10)
    );
    let rtt_s = board.ping().expect("pong");
    assert!(rtt_s > 0.0);
    let first = board.read_encoders().expect("telemetry");
    let later = board
        .wait_telemetry_after(first.time_s + 0.05)
        .expect("more telemetry");
    assert!(later.host_time_s > first.time_s);
}

#[test]
fn commands_are_applied_in_ticks_and_acknowledged() {
    let (_pty, board) = start(EmulatorConfig::default());
    let mut board = board.expect("handshake");
    let before = board.read_encoders().unwrap();
    // 0.1 m/s on a 0.035 m wheel with 360 ticks per turn: 163.7 ticks/s.
    let speeds = WheelSpeeds {
        right_m_s: 0.1,
        left_m_s: -0.1,
    };
    for _ in 0..10 {
        board.command(speeds).unwrap();
        wait_s(0.05);
    }
    let after = board.read_encoders().unwrap();
    let dt_s = after.time_s - before.time_s;
    let right = tick_delta(before.counts.right, after.counts.right, MotorBoard::COUNTER_BITS) as f64;
    let left = tick_delta(before.counts.left, after.counts.left, MotorBoard::COUNTER_BITS) as f64;
    // The emulated wheel lags by 30 ms, so the mean is a little under the target.
    assert!(
        right / dt_s > 120.0 && right / dt_s < 170.0,
        "right {} ticks/s",
        right / dt_s
    );
    assert!(
        left / dt_s < -120.0 && left / dt_s > -170.0,
        "left {} ticks/s",
        left / dt_s
    );
    let seq = board.command_tick_s(10.0, 10.0).unwrap();
    let mut acked = false;
    for _ in 0..20 {
        let t = board
            .wait_telemetry_after(board.latest().unwrap().arrival_s)
            .unwrap();
        if t.telemetry.ack_seq == seq {
            acked = true;
            break;
        }
    }
    assert!(acked, "telemetry never acknowledged command {seq}");
    assert!(matches!(
        board.command_tick_s(f64::NAN, 0.0),
        Err(MotorError::InvalidParameter { .. })
    ));
}

#[test]
fn the_board_refuses_a_version_it_does_not_speak() {
    let (_pty, board) = start(EmulatorConfig::default());
    let mut board = board.expect("handshake");
    match board.hello_with_version(9) {
        Err(MotorError::VersionRefused {
            host_version: 9,
            board_min: 1,
            board_max: 1,
            ..
        }) => {}
        other => panic!("expected a refusal, got {other:?}"),
    }
    // A board of a newer protocol refuses this driver at open, and says why.
    let (_pty, board) = start(EmulatorConfig {
        version_min: 2,
        version_max: 3,
        ..EmulatorConfig::default()
    });
    let e = board.err().expect("refused");
    assert!(
        matches!(e, MotorError::VersionRefused { host_version: 1, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("flash the firmware"), "{e}");
}

#[test]
fn resynchronises_after_garbage_and_counts_corruption() {
    let (pty, board) = start(EmulatorConfig::default());
    let mut board = board.expect("handshake");
    board.read_encoders().unwrap();
    let before = board.stats();
    pty.emulator.control().corrupt_next = 3;
    wait_s(0.1);
    let stats = board.stats();
    assert_eq!(stats.crc_failures - before.crc_failures, 3, "{stats:?}");
    assert_eq!(stats.telemetry_lost - before.telemetry_lost, 3, "{stats:?}");
    // Garbage: a broken code byte ending at a stray delimiter, then 40
    // bytes with no delimiter, which swallow the next frame into one too
    // long for any message.
    let mut garbage = vec![0x17, 0xFF, 0x42, 0x00];
    garbage.extend([0x33; 40]);
    pty.emulator.control().garbage = garbage;
    wait_s(0.1);
    let t0 = board.latest().unwrap().arrival_s;
    let after = board.wait_telemetry_after(t0).expect("telemetry flows again");
    assert!(!after.telemetry.faults.has(Faults::NOT_CONNECTED));
    let stats = board.stats();
    assert_eq!(stats.framing_errors - before.framing_errors, 2, "{stats:?}");

    // The other direction: garbage and a corrupted frame from the host.
    let mut bad = encode_frame(200, &Message::Ping { nonce: 1 });
    bad[2] ^= 0x04;
    board.write_raw(&[0x55, 0x66, 0x00]).unwrap();
    board.write_raw(&bad).unwrap();
    assert!(board.ping().is_ok(), "the board still answers");
    wait_s(0.05);
    let stats = board.stats();
    assert_eq!(
        (stats.board_crc_failures, stats.board_dropped),
        (1, 1),
        "{stats:?}"
    );
    assert_eq!(pty.emulator.control().rx_crc_errors, 1);
}

#[test]
fn the_board_stops_when_commands_stop() {
    let (_pty, board) = start(EmulatorConfig::default());
    let mut board = board.expect("handshake");
    board.command_tick_s(200.0, 200.0).unwrap();
    wait_s(0.1);
    let running = board.latest().unwrap().telemetry;
    assert!(!running.faults.has(Faults::WATCHDOG_STOP));
    wait_s(0.35);
    let stopped = board.latest().unwrap().telemetry;
    assert!(stopped.faults.has(Faults::WATCHDOG_STOP));
    assert_eq!(stopped.right_duty_permille, 0);
}

#[test]
fn a_silent_board_is_declared_lost_and_can_be_reconnected() {
    let (pty, board) = start(EmulatorConfig::default());
    let mut board = board.expect("handshake");
    board.read_encoders().unwrap();
    pty.emulator.control().silent = true;
    wait_s(0.4);
    let e = board.read_encoders().unwrap_err();
    match &e {
        HalError::Device { device, message } => {
            assert_eq!(device, pty.path());
            assert!(message.contains("board lost"), "{message}");
        }
        other => panic!("expected a device error, got {other:?}"),
    }
    assert!(board.command(WheelSpeeds::ZERO).is_err(), "lost stays lost");
    assert!(board.lost().is_some());
    pty.emulator.control().silent = false;
    board.reconnect().expect("back");
    assert!(board.read_encoders().is_ok());
}

#[test]
fn nothing_on_the_line_is_no_reply() {
    let pty = PtyBoard::start(EmulatorConfig::default()).unwrap();
    pty.emulator.control().silent = true;
    let config = MotorBoardConfig {
        reply_timeout_s: 0.05,
        handshake_attempts: 2,
        ..MotorBoardConfig::default()
    };
    let e = MotorBoard::open(pty.path(), config, Arc::new(MonotonicClock::new()))
        .err()
        .unwrap();
    assert!(matches!(e, MotorError::NoReply { request: "HELLO", .. }), "{e}");
    let e = MotorBoard::open(
        "/dev/nonexistent-walkertrack",
        MotorBoardConfig::default(),
        Arc::new(MonotonicClock::new()),
    )
    .err()
    .unwrap();
    assert!(matches!(e, MotorError::Open { .. }), "{e}");
}
