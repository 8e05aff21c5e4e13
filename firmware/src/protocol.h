/*
 * protocol.h - the motor board protocol, version 1: CRC-16/CCITT-FALSE, COBS
 * framing and the byte layouts of every message. Portable C99: the firmware
 * and the host unit tests compile the same file. docs/motor-protocol.md is
 * the reference; crates/motor/src/message.rs is the host's side of it.
 *
 * Packet: type (u8) | seq (u8) | body | crc16 (u16 LE), the CRC over type,
 * seq and body. Wire frame: COBS(packet) followed by one 0x00.
 */
#ifndef WALKERTRACK_PROTOCOL_H
#define WALKERTRACK_PROTOCOL_H

#include <stdint.h>

#define PROTO_VERSION 1

/* Longest packet (header, body, CRC) and longest encoded frame without its
 * delimiter, bytes. */
#define PROTO_MAX_PACKET 32
#define PROTO_MAX_ENCODED (PROTO_MAX_PACKET + 1)
/* Longest encoded frame with its delimiter: the size of a send buffer. */
#define PROTO_MAX_FRAME (PROTO_MAX_ENCODED + 1)

/* Message type codes: host to board below 0x80, board to host above. */
enum {
    MSG_HELLO = 0x01,
    MSG_SET_SPEED = 0x02,
    MSG_STOP = 0x03,
    MSG_SET_PID = 0x04,
    MSG_PING = 0x05,
    MSG_HELLO_REPLY = 0x81,
    MSG_ACK = 0x82,
    MSG_PONG = 0x83,
    MSG_TELEMETRY = 0x84
};

/* Body lengths, bytes. */
enum {
    LEN_HELLO = 1,
    LEN_SET_SPEED = 8,
    LEN_STOP = 0,
    LEN_SET_PID = 22,
    LEN_PING = 4,
    LEN_HELLO_REPLY = 5,
    LEN_ACK = 1,
    LEN_PONG = 8,
    LEN_TELEMETRY = 22
};

/* ACK status codes. */
enum {
    ACK_OK = 0,
    ACK_NOT_CONNECTED = 1,
    ACK_BAD_LENGTH = 2,
    ACK_OUT_OF_RANGE = 3,
    ACK_UNKNOWN_TYPE = 4
};

/* Fault bits of the telemetry message. */
enum {
    FAULT_WATCHDOG_STOP = 1 << 0,
    FAULT_NOT_CONNECTED = 1 << 1,
    FAULT_RX_OVERFLOW = 1 << 2,
    FAULT_SATURATED = 1 << 3,
    FAULT_RESET_BY_WATCHDOG = 1 << 4,
    FAULT_RESET_BY_BROWNOUT = 1 << 5
};

/* Controller gains and limits (SET_PID); units in pid.h. */
typedef struct {
    float kp, ki, kd, kff;
    uint16_t max_duty_permille;
    uint16_t max_speed_tick_s;
    uint16_t max_accel_tick_s2;
} pid_settings_t;

typedef struct {
    uint32_t board_time_us;
    uint32_t right_count, left_count;
    int16_t right_duty_permille, left_duty_permille;
    uint8_t faults;
    uint8_t ack_seq;
    uint16_t rx_crc_errors, rx_dropped;
} telemetry_t;

/* A received packet: type, seq and body (CRC already checked and removed). */
typedef struct {
    uint8_t type;
    uint8_t seq;
    uint8_t body_len;
    uint8_t body[PROTO_MAX_PACKET];
} proto_packet_t;

/* Results of proto_rx_push. */
enum {
    RX_NONE = 0,      /* frame still open, or an empty frame skipped */
    RX_PACKET = 1,    /* a valid packet is in *out */
    RX_ERR_FRAMING,   /* broken COBS or too long: dropped */
    RX_ERR_CRC,       /* checksum mismatch: dropped */
    RX_ERR_TYPE,      /* good CRC, unknown type */
    RX_ERR_LENGTH     /* good CRC, body length does not match the type */
};

/* Streaming receiver: encoded bytes until a 0x00, then decode. */
typedef struct {
    uint8_t buf[PROTO_MAX_ENCODED];
    uint8_t len;
    uint8_t overflowed;
} proto_rx_t;

uint16_t crc16_ccitt(const uint8_t *data, uint8_t len);

/* COBS-encodes len bytes into out and appends the 0x00 delimiter; out needs
 * len + 2 bytes for len < 254. Returns the bytes written. */
uint8_t cobs_encode(const uint8_t *in, uint8_t len, uint8_t *out);
/* Decodes one frame without its delimiter; returns the decoded length, or
 * -1 if the frame is malformed. out needs len bytes. */
int16_t cobs_decode(const uint8_t *in, uint8_t len, uint8_t *out);

/* Body length of a message type, or -1 if the type is unknown. */
int8_t proto_body_len(uint8_t type);

/* Builds the wire frame of (type, seq, body) into out (PROTO_MAX_FRAME
 * bytes); returns its length. */
uint8_t proto_encode_frame(uint8_t type, uint8_t seq, const uint8_t *body, uint8_t body_len, uint8_t *out);

void proto_rx_init(proto_rx_t *rx);
/* Feeds one byte; returns an RX_ code, and fills *out on RX_PACKET. */
uint8_t proto_rx_push(proto_rx_t *rx, uint8_t byte, proto_packet_t *out);

/* Little-endian field access. */
void put_u16(uint8_t *p, uint16_t v);
void put_u32(uint8_t *p, uint32_t v);
uint16_t get_u16(const uint8_t *p);
uint32_t get_u32(const uint8_t *p);
float get_f32(const uint8_t *p);
void put_f32(uint8_t *p, float v);

/* Message bodies. */
void pack_telemetry(const telemetry_t *t, uint8_t body[LEN_TELEMETRY]);
void unpack_pid(const uint8_t body[LEN_SET_PID], pid_settings_t *p);
void pack_pid(const pid_settings_t *p, uint8_t body[LEN_SET_PID]);

#endif
