//! The shared protocol vectors (`firmware/test/vectors.txt`, also checked by
//! the firmware's host tests): each named message, built from the field
//! values `docs/motor-protocol.md` gives, encodes to the listed packet and
//! frame, and the frame decodes back to the message.

use motor::message::{encode_frame, encode_packet, AckStatus, HelloReply, Message, MessageReceiver};
use motor::{Faults, PidSettings, Telemetry};
use robot::EncoderCounts;

const VECTORS: &str = include_str!("../../../firmware/test/vectors.txt");

fn message(name: &str) -> (u8, Message) {
    let reply = |accepted| HelloReply {
        accepted,
        version_min: 1,
        version_max: 1,
        telemetry_period_ms: 10,
        control_period_ms: 10,
    };
    match name {
        "hello" => (0, Message::Hello { version: 1 }),
        "hello_v2" => (1, Message::Hello { version: 2 }),
        "set_speed" => (
            2,
            Message::SetSpeed {
                right_mtick_s: 163_700,
                left_mtick_s: -163_700,
            },
        ),
        "stop" => (3, Message::Stop),
        "set_pid_default" => (4, Message::SetPid(PidSettings::default())),
        "ping" => (5, Message::Ping { nonce: 0x1234_5678 }),
        "hello_reply_accepted" => (0, Message::HelloReply(reply(true))),
        "hello_reply_refused" => (1, Message::HelloReply(reply(false))),
        "ack_ok" => (
            4,
            Message::Ack {
                status: AckStatus::Ok,
            },
        ),
        "pong" => (
            5,
            Message::Pong {
                nonce: 0x1234_5678,
                board_time_us: 1_500_000,
            },
        ),
        "telemetry" => (
            9,
            Message::Telemetry(Telemetry {
                board_time_us: 250_000,
                counts: EncoderCounts {
                    right: 0x100,
                    left: 0xFFFF_FF00,
                },
                right_duty_permille: -350,
                left_duty_permille: 1000,
                faults: Faults(Faults::WATCHDOG_STOP | Faults::SATURATED),
                ack_seq: 2,
                rx_crc_errors: 1,
                rx_dropped: 0,
            }),
        ),
        other => panic!("vector {other} has no message here: add it"),
    }
}

fn hex(text: &str) -> Vec<u8> {
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).expect("hex"))
        .collect()
}

#[test]
fn every_vector_matches_both_ways() {
    let mut count = 0;
    for line in VECTORS
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let [name, packet, frame] = fields[..] else {
            panic!("bad line {line}")
        };
        let (seq, m) = message(name);
        assert_eq!(encode_packet(seq, &m), hex(packet), "{name}: packet");
        assert_eq!(encode_frame(seq, &m), hex(frame), "{name}: frame");
        let mut rx = MessageReceiver::default();
        let got: Vec<_> = hex(frame).into_iter().filter_map(|b| rx.push(b)).collect();
        assert_eq!(got.len(), 1, "{name}");
        let received = got[0].expect("decodes");
        assert_eq!((received.seq, received.message), (seq, m), "{name}: decode");
        count += 1;
    }
    assert_eq!(count, 11);
}
