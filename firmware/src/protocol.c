/*
 * protocol.c - CRC, COBS and message layouts of protocol version 1 (see
 * protocol.h). No allocation, no floating point except the bit copies of
 * the PID gains, buffers sized by PROTO_MAX_PACKET.
 */
#include "protocol.h"

#include <string.h>

uint16_t crc16_ccitt(const uint8_t *data, uint8_t len)
{
    uint16_t crc = 0xFFFF;
    for (uint8_t i = 0; i < len; i++) {
        crc ^= (uint16_t)data[i] << 8;
        for (uint8_t bit = 0; bit < 8; bit++)
            crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    }
    return crc;
}

uint8_t cobs_encode(const uint8_t *in, uint8_t len, uint8_t *out)
{
    uint8_t code_at = 0; /* where the current block's code byte goes */
    uint8_t n = 1;       /* bytes written so far */
    uint8_t code = 1;
    for (uint8_t i = 0; i < len; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = n++;
            code = 1;
        } else {
            out[n++] = in[i];
            code++;
            /* A full block closes; the next opens only if more bytes follow,
             * which keeps the encoding canonical (same as the Rust side). */
            if (code == 0xFF && i + 1 < len) {
                out[code_at] = code;
                code_at = n++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    out[n++] = 0x00;
    return n;
}

int16_t cobs_decode(const uint8_t *in, uint8_t len, uint8_t *out)
{
    uint8_t i = 0;
    int16_t n = 0;
    while (i < len) {
        uint8_t code = in[i];
        if (code == 0 || (uint16_t)i + code > len)
            return -1;
        for (uint8_t k = 1; k < code; k++) {
            if (in[i + k] == 0)
                return -1;
            out[n++] = in[i + k];
        }
        i = (uint8_t)(i + code);
        if (code != 0xFF && i < len)
            out[n++] = 0;
    }
    return n;
}

int8_t proto_body_len(uint8_t type)
{
    switch (type) {
    case MSG_HELLO: return LEN_HELLO;
    case MSG_SET_SPEED: return LEN_SET_SPEED;
    case MSG_STOP: return LEN_STOP;
    case MSG_SET_PID: return LEN_SET_PID;
    case MSG_PING: return LEN_PING;
    case MSG_HELLO_REPLY: return LEN_HELLO_REPLY;
    case MSG_ACK: return LEN_ACK;
    case MSG_PONG: return LEN_PONG;
    case MSG_TELEMETRY: return LEN_TELEMETRY;
    default: return -1;
    }
}

uint8_t proto_encode_frame(uint8_t type, uint8_t seq, const uint8_t *body, uint8_t body_len, uint8_t *out)
{
    uint8_t packet[PROTO_MAX_PACKET];
    if (body_len > PROTO_MAX_PACKET - 4)
        body_len = PROTO_MAX_PACKET - 4; /* callers pass fixed layouts; never overrun */
    packet[0] = type;
    packet[1] = seq;
    memcpy(packet + 2, body, body_len);
    put_u16(packet + 2 + body_len, crc16_ccitt(packet, (uint8_t)(2 + body_len)));
    return cobs_encode(packet, (uint8_t)(4 + body_len), out);
}

void proto_rx_init(proto_rx_t *rx)
{
    rx->len = 0;
    rx->overflowed = 0;
}

uint8_t proto_rx_push(proto_rx_t *rx, uint8_t byte, proto_packet_t *out)
{
    if (byte != 0) {
        if (rx->len < PROTO_MAX_ENCODED)
            rx->buf[rx->len++] = byte;
        else
            rx->overflowed = 1; /* keep discarding until the delimiter */
        return RX_NONE;
    }
    uint8_t len = rx->len, overflowed = rx->overflowed;
    proto_rx_init(rx);
    if (overflowed)
        return RX_ERR_FRAMING;
    if (len == 0)
        return RX_NONE; /* empty frame: a flush, not an error */
    uint8_t packet[PROTO_MAX_ENCODED];
    int16_t n = cobs_decode(rx->buf, len, packet);
    if (n < 4)
        return RX_ERR_FRAMING; /* malformed, or shorter than header and CRC */
    uint8_t data_len = (uint8_t)(n - 2);
    if (crc16_ccitt(packet, data_len) != get_u16(packet + data_len))
        return RX_ERR_CRC;
    int8_t want = proto_body_len(packet[0]);
    if (want < 0)
        return RX_ERR_TYPE;
    if (want != data_len - 2)
        return RX_ERR_LENGTH;
    out->type = packet[0];
    out->seq = packet[1];
    out->body_len = (uint8_t)want;
    memcpy(out->body, packet + 2, (uint8_t)want);
    return RX_PACKET;
}

void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

void put_u32(uint8_t *p, uint32_t v)
{
    for (uint8_t i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Floats travel as IEEE 754 binary32 bit patterns, little-endian: the bits
 * go through a u32 so the byte order is explicit whatever the host's. */
float get_f32(const uint8_t *p)
{
    uint32_t bits = get_u32(p);
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

void put_f32(uint8_t *p, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    put_u32(p, bits);
}

void pack_telemetry(const telemetry_t *t, uint8_t body[LEN_TELEMETRY])
{
    put_u32(body + 0, t->board_time_us);
    put_u32(body + 4, t->right_count);
    put_u32(body + 8, t->left_count);
    put_u16(body + 12, (uint16_t)t->right_duty_permille);
    put_u16(body + 14, (uint16_t)t->left_duty_permille);
    body[16] = t->faults;
    body[17] = t->ack_seq;
    put_u16(body + 18, t->rx_crc_errors);
    put_u16(body + 20, t->rx_dropped);
}

void unpack_pid(const uint8_t body[LEN_SET_PID], pid_settings_t *p)
{
    p->kp = get_f32(body + 0);
    p->ki = get_f32(body + 4);
    p->kd = get_f32(body + 8);
    p->kff = get_f32(body + 12);
    p->max_duty_permille = get_u16(body + 16);
    p->max_speed_tick_s = get_u16(body + 18);
    p->max_accel_tick_s2 = get_u16(body + 20);
}

void pack_pid(const pid_settings_t *p, uint8_t body[LEN_SET_PID])
{
    put_f32(body + 0, p->kp);
    put_f32(body + 4, p->ki);
    put_f32(body + 8, p->kd);
    put_f32(body + 12, p->kff);
    put_u16(body + 16, p->max_duty_permille);
    put_u16(body + 18, p->max_speed_tick_s);
    put_u16(body + 20, p->max_accel_tick_s2);
}
