/*
 * test_host.c - host unit tests of the firmware's portable code: protocol
 * (against the shared vectors in vectors.txt, which the Rust tests also
 * check), PID, and the board logic (handshake, commands, watchdog, error
 * counters). Usage: test_host path/to/vectors.txt. Prints one line per
 * failure and ends with "N passed, N failed".
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../src/control.h"
#include "../src/pid.h"
#include "../src/protocol.h"

static int passed, failed;

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (cond) {                                                              \
            passed++;                                                            \
        } else {                                                                 \
            failed++;                                                            \
            printf("FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);               \
        }                                                                        \
    } while (0)

/* ---- shared vectors ---------------------------------------------------- */

static size_t from_hex(const char *hex, uint8_t *out, size_t cap)
{
    size_t n = 0;
    while (hex[0] && hex[1] && n < cap) {
        unsigned v;
        if (sscanf(hex, "%2x", &v) != 1)
            break;
        out[n++] = (uint8_t)v;
        hex += 2;
    }
    return n;
}

/* The body the C side builds for a named vector, from the field values the
 * vector documents. Returns the body length, or -1 for an unknown name. */
static int build_body(const char *name, uint8_t *type, uint8_t *seq, uint8_t *body)
{
    if (!strcmp(name, "hello")) {
        *type = MSG_HELLO, *seq = 0, body[0] = 1;
        return LEN_HELLO;
    }
    if (!strcmp(name, "hello_v2")) {
        *type = MSG_HELLO, *seq = 1, body[0] = 2;
        return LEN_HELLO;
    }
    if (!strcmp(name, "set_speed")) {
        *type = MSG_SET_SPEED, *seq = 2;
        put_u32(body, (uint32_t)163700);
        put_u32(body + 4, (uint32_t)-163700);
        return LEN_SET_SPEED;
    }
    if (!strcmp(name, "stop")) {
        *type = MSG_STOP, *seq = 3;
        return LEN_STOP;
    }
    if (!strcmp(name, "set_pid_default")) {
        pid_settings_t s;
        pid_default_settings(&s);
        *type = MSG_SET_PID, *seq = 4;
        pack_pid(&s, body);
        return LEN_SET_PID;
    }
    if (!strcmp(name, "ping")) {
        *type = MSG_PING, *seq = 5;
        put_u32(body, 0x12345678);
        return LEN_PING;
    }
    if (!strcmp(name, "hello_reply_accepted") || !strcmp(name, "hello_reply_refused")) {
        uint8_t refused = !strcmp(name, "hello_reply_refused");
        uint8_t b[LEN_HELLO_REPLY] = {refused, 1, 1, 10, 10};
        *type = MSG_HELLO_REPLY, *seq = refused;
        memcpy(body, b, sizeof b);
        return LEN_HELLO_REPLY;
    }
    if (!strcmp(name, "ack_ok")) {
        *type = MSG_ACK, *seq = 4, body[0] = ACK_OK;
        return LEN_ACK;
    }
    if (!strcmp(name, "pong")) {
        *type = MSG_PONG, *seq = 5;
        put_u32(body, 0x12345678);
        put_u32(body + 4, 1500000);
        return LEN_PONG;
    }
    if (!strcmp(name, "telemetry")) {
        telemetry_t t = {250000, 0x100, 0xFFFFFF00u, -350, 1000, FAULT_WATCHDOG_STOP | FAULT_SATURATED, 2, 1, 0};
        *type = MSG_TELEMETRY, *seq = 9;
        pack_telemetry(&t, body);
        return LEN_TELEMETRY;
    }
    return -1;
}

static void test_vectors(const char *path)
{
    FILE *f = fopen(path, "r");
    CHECK(f != NULL);
    if (!f)
        return;
    char line[512];
    int count = 0;
    while (fgets(line, sizeof line, f)) {
        char name[64], packet_hex[160], frame_hex[160];
        if (line[0] == '#' || sscanf(line, "%63s %159s %159s", name, packet_hex, frame_hex) != 3)
            continue;
        uint8_t want_packet[80], want_frame[80], body[PROTO_MAX_PACKET], frame[PROTO_MAX_FRAME];
        size_t packet_len = from_hex(packet_hex, want_packet, sizeof want_packet);
        size_t frame_len = from_hex(frame_hex, want_frame, sizeof want_frame);
        uint8_t type = 0, seq = 0;
        int body_len = build_body(name, &type, &seq, body);
        CHECK(body_len >= 0);
        if (body_len < 0) {
            printf("  unknown vector %s\n", name);
            continue;
        }
        /* Encoding: the C packers give the vector's bytes. */
        uint8_t n = proto_encode_frame(type, seq, body, (uint8_t)body_len, frame);
        CHECK(n == frame_len && memcmp(frame, want_frame, n) == 0);
        CHECK(packet_len == (size_t)body_len + 4);
        /* Decoding: the vector's frame gives the packet back. */
        proto_rx_t rx;
        proto_packet_t p;
        proto_rx_init(&rx);
        uint8_t result = RX_NONE;
        for (size_t i = 0; i < frame_len; i++)
            result = proto_rx_push(&rx, want_frame[i], &p);
        CHECK(result == RX_PACKET);
        CHECK(p.type == type && p.seq == seq && p.body_len == body_len);
        CHECK(memcmp(p.body, want_packet + 2, (size_t)body_len) == 0);
        count++;
    }
    fclose(f);
    CHECK(count == 11);
}

/* ---- protocol ----------------------------------------------------------- */

static uint32_t lcg_state = 12345;
static uint8_t lcg(void)
{
    lcg_state = lcg_state * 1103515245u + 12345u;
    return (uint8_t)(lcg_state >> 16);
}

static void test_crc_and_cobs(void)
{
    CHECK(crc16_ccitt((const uint8_t *)"123456789", 9) == 0x29B1);
    uint8_t in[200], enc[210], dec[210];
    for (int round = 0; round < 200; round++) {
        uint8_t len = (uint8_t)(1 + lcg() % 199);
        for (uint8_t i = 0; i < len; i++)
            in[i] = (lcg() & 3) ? lcg() : 0;
        uint8_t n = cobs_encode(in, len, enc);
        CHECK(enc[n - 1] == 0 && memchr(enc, 0, (size_t)(n - 1)) == NULL);
        CHECK(cobs_decode(enc, (uint8_t)(n - 1), dec) == len && memcmp(in, dec, len) == 0);
    }
    /* Truncated code byte. */
    uint8_t bad[] = {0x05, 1, 2};
    CHECK(cobs_decode(bad, 3, dec) < 0);
}

static void test_receiver_rejects(void)
{
    proto_rx_t rx;
    proto_packet_t p;
    proto_rx_init(&rx);
    uint8_t frame[PROTO_MAX_FRAME], body[4] = {1, 2, 3, 4};
    uint8_t n = proto_encode_frame(MSG_PING, 7, body, 4, frame);
    frame[3] ^= 0x40; /* a data byte, never to zero */
    uint8_t r = RX_NONE;
    for (uint8_t i = 0; i < n; i++)
        r = proto_rx_push(&rx, frame[i], &p);
    CHECK(r == RX_ERR_CRC);
    /* A too-long frame is dropped, and the next good one is found. */
    for (int i = 0; i < 100; i++)
        proto_rx_push(&rx, 0x11, &p);
    CHECK(proto_rx_push(&rx, 0, &p) == RX_ERR_FRAMING);
    n = proto_encode_frame(MSG_PING, 8, body, 4, frame);
    for (uint8_t i = 0; i < n; i++)
        r = proto_rx_push(&rx, frame[i], &p);
    CHECK(r == RX_PACKET && p.seq == 8);
    /* Good CRC, wrong length for the type. */
    n = proto_encode_frame(MSG_PING, 9, body, 3, frame);
    for (uint8_t i = 0; i < n; i++)
        r = proto_rx_push(&rx, frame[i], &p);
    CHECK(r == RX_ERR_LENGTH);
    /* Random bytes are never taken for a packet. */
    int accepted = 0;
    for (int i = 0; i < 100000; i++)
        accepted += proto_rx_push(&rx, lcg(), &p) == RX_PACKET;
    CHECK(accepted == 0);
}

/* ---- PID ---------------------------------------------------------------- */

/* The harness's motor: first-order, gain k ticks/s per permille, 50 ms. */
typedef struct {
    double speed, position, gain;
} motor_t;

static int32_t motor_step(motor_t *m, int16_t duty, double dt)
{
    double before = floor(m->position);
    for (int i = 0; i < 100; i++) {
        m->speed += (m->gain * duty - m->speed) * (dt / 100) / 0.05;
        m->position += m->speed * dt / 100;
    }
    return (int32_t)(floor(m->position) - before);
}

static void test_pid_holds_speed(void)
{
    pid_settings_t s;
    pid_default_settings(&s);
    /* A weaker motor than the feed-forward assumes: the integral makes up. */
    motor_t m = {0, 0, 0.7};
    pid_wheel_t w;
    pid_reset(&w);
    int32_t delta = 0;
    double start = 0;
    for (int k = 0; k < 300; k++) {
        int16_t duty = pid_update(&w, &s, 163.7f, delta, 0.01f);
        delta = motor_step(&m, duty, 0.01);
        if (k == 99)
            start = m.position;
    }
    double mean = (m.position - start) / 2.0; /* ticks/s over the last 2 s */
    CHECK(fabs(mean - 163.7) < 2.0);
    CHECK(!w.saturated);
}

static void test_pid_limits(void)
{
    pid_settings_t s;
    pid_default_settings(&s);
    s.max_duty_permille = 300;
    motor_t m = {0, 0, 0.818};
    pid_wheel_t w;
    pid_reset(&w);
    int32_t delta = 0;
    for (int k = 0; k < 100; k++) {
        int16_t duty = pid_update(&w, &s, 700.0f, delta, 0.01f);
        CHECK(duty <= 300 && duty >= -300);
        delta = motor_step(&m, duty, 0.01);
    }
    CHECK(w.saturated);
    /* Anti-windup: asking for less gets below the limit at once, not after
     * an integral that grew for a second unwinds. */
    int16_t duty = 0;
    for (int k = 0; k < 20; k++) {
        duty = pid_update(&w, &s, 100.0f, delta, 0.01f);
        delta = motor_step(&m, duty, 0.01);
    }
    CHECK(duty < 300 && !w.saturated);
    /* The ramp: one period moves the setpoint by at most max_accel * dt. */
    pid_reset(&w);
    pid_update(&w, &s, 800.0f, 0, 0.01f);
    CHECK(fabsf(w.target_tick_s - 40.0f) < 1e-3f);
    s.kp = NAN;
    CHECK(!pid_settings_valid(&s));
}

/* ---- board logic -------------------------------------------------------- */

static uint8_t sent[4096];
static size_t sent_len;

static void capture(const uint8_t *frame, uint8_t len)
{
    if (sent_len + len <= sizeof sent) {
        memcpy(sent + sent_len, frame, len);
        sent_len += len;
    }
}

static void feed(control_t *c, uint8_t type, uint8_t seq, const uint8_t *body, uint8_t len, uint32_t now_ms)
{
    uint8_t frame[PROTO_MAX_FRAME];
    uint8_t n = proto_encode_frame(type, seq, body, len, frame);
    for (uint8_t i = 0; i < n; i++)
        control_on_byte(c, frame[i], now_ms);
}

/* The last packet of a given type among the captured frames; 1 if found. */
static int last_sent(uint8_t type, proto_packet_t *out)
{
    proto_rx_t rx;
    proto_packet_t p;
    int found = 0;
    proto_rx_init(&rx);
    for (size_t i = 0; i < sent_len; i++)
        if (proto_rx_push(&rx, sent[i], &p) == RX_PACKET && p.type == type) {
            *out = p;
            found = 1;
        }
    return found;
}

static void test_control(void)
{
    control_t c;
    proto_packet_t p;
    int16_t duty[2];
    control_init(&c, capture, 0);
    sent_len = 0;

    /* Before the handshake: telemetry says NOT_CONNECTED, commands refused. */
    uint8_t speed[8];
    put_u32(speed, 200000);
    put_u32(speed + 4, (uint32_t)-100000);
    feed(&c, MSG_SET_SPEED, 1, speed, 8, 0);
    CHECK(last_sent(MSG_ACK, &p) && p.seq == 1 && p.body[0] == ACK_NOT_CONNECTED);
    control_tick(&c, 10000, 0, 0, duty);
    CHECK(last_sent(MSG_TELEMETRY, &p) && (p.body[16] & FAULT_NOT_CONNECTED) && duty[0] == 0);

    /* A version it does not speak is refused, and changes nothing. */
    uint8_t v2 = 2, v1 = 1;
    feed(&c, MSG_HELLO, 2, &v2, 1, 10);
    CHECK(last_sent(MSG_HELLO_REPLY, &p) && p.seq == 2 && p.body[0] == 1 && p.body[1] == 1 && p.body[2] == 1);
    CHECK(!c.connected);
    feed(&c, MSG_HELLO, 3, &v1, 1, 10);
    CHECK(last_sent(MSG_HELLO_REPLY, &p) && p.body[0] == 0 && c.connected);

    /* A speed command drives both wheels, in their directions. */
    feed(&c, MSG_SET_SPEED, 4, speed, 8, 20);
    control_tick(&c, 30000, 0, 0, duty);
    CHECK(duty[WHEEL_RIGHT] > 0 && duty[WHEEL_LEFT] < 0);
    CHECK(last_sent(MSG_TELEMETRY, &p) && p.body[17] == 4 && !(p.body[16] & FAULT_WATCHDOG_STOP));

    /* The watchdog: still driving 240 ms after the command, stopped at 250 ms. */
    control_tick(&c, 260000, 0, 0, duty);
    CHECK(duty[WHEEL_RIGHT] != 0);
    control_tick(&c, 270000, 0, 0, duty);
    CHECK(duty[WHEEL_RIGHT] == 0 && duty[WHEEL_LEFT] == 0);
    CHECK(last_sent(MSG_TELEMETRY, &p) && (p.body[16] & FAULT_WATCHDOG_STOP));

    /* Ping answers with the nonce and the board time. */
    uint8_t nonce[4] = {9, 8, 7, 6};
    feed(&c, MSG_PING, 5, nonce, 4, 300);
    CHECK(last_sent(MSG_PONG, &p) && p.seq == 5 && !memcmp(p.body, nonce, 4) && get_u32(p.body + 4) == 300000);

    /* SET_PID: invalid gains refused, valid ones taken. */
    pid_settings_t s;
    pid_default_settings(&s);
    s.max_duty_permille = 2000;
    uint8_t body[LEN_SET_PID];
    pack_pid(&s, body);
    feed(&c, MSG_SET_PID, 6, body, LEN_SET_PID, 300);
    CHECK(last_sent(MSG_ACK, &p) && p.seq == 6 && p.body[0] == ACK_OUT_OF_RANGE);
    s.max_duty_permille = 500;
    pack_pid(&s, body);
    feed(&c, MSG_SET_PID, 7, body, LEN_SET_PID, 300);
    CHECK(last_sent(MSG_ACK, &p) && p.seq == 7 && p.body[0] == ACK_OK && c.pid.max_duty_permille == 500);

    /* A corrupted frame is counted, garbage is dropped, both reported. */
    uint8_t frame[PROTO_MAX_FRAME];
    uint8_t n = proto_encode_frame(MSG_SET_SPEED, 8, speed, 8, frame);
    frame[4] ^= 0x01;
    if (frame[4] == 0)
        frame[4] = 0x80;
    for (uint8_t i = 0; i < n; i++)
        control_on_byte(&c, frame[i], 310);
    const uint8_t garbage[] = {0x30, 0xFF, 0x12, 0x00};
    for (size_t i = 0; i < sizeof garbage; i++)
        control_on_byte(&c, garbage[i], 310);
    control_tick(&c, 320000, 0, 0, duty);
    CHECK(last_sent(MSG_TELEMETRY, &p) && get_u16(p.body + 18) == 1 && get_u16(p.body + 20) == 1);
    CHECK(p.body[17] == 4); /* the corrupted command was not applied */
}

int main(int argc, char **argv)
{
    test_vectors(argc > 1 ? argv[1] : "test/vectors.txt");
    test_crc_and_cobs();
    test_receiver_rejects();
    test_pid_holds_speed();
    test_pid_limits();
    test_control();
    printf("firmware: %d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
