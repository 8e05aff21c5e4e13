/* control.c - the board's logic (see control.h). */
#include "control.h"

#include <string.h>

void control_init(control_t *c, send_fn send, uint8_t reset_faults)
{
    memset(c, 0, sizeof *c);
    c->send = send;
    proto_rx_init(&c->rx);
    pid_default_settings(&c->pid);
    pid_reset(&c->wheel[WHEEL_RIGHT]);
    pid_reset(&c->wheel[WHEEL_LEFT]);
    c->reset_faults = reset_faults;
}

static void reply(control_t *c, uint8_t type, uint8_t seq, const uint8_t *body, uint8_t len)
{
    uint8_t frame[PROTO_MAX_FRAME];
    c->send(frame, proto_encode_frame(type, seq, body, len, frame));
}

static void ack(control_t *c, uint8_t seq, uint8_t status)
{
    reply(c, MSG_ACK, seq, &status, 1);
}

static void stop_wheels(control_t *c)
{
    for (uint8_t i = 0; i < 2; i++) {
        c->wanted_tick_s[i] = 0.0f;
        pid_reset(&c->wheel[i]);
    }
}

static void on_packet(control_t *c, const proto_packet_t *p, uint32_t now_ms)
{
    const uint8_t *b = p->body;
    switch (p->type) {
    case MSG_HELLO: {
        uint8_t accepted = b[0] == PROTO_VERSION;
        uint8_t body[LEN_HELLO_REPLY] = {accepted ? 0 : 1, PROTO_VERSION, PROTO_VERSION, TELEMETRY_PERIOD_MS,
                                         CONTROL_PERIOD_MS};
        /* A refused HELLO leaves the board as it was. */
        if (accepted)
            c->connected = 1;
        reply(c, MSG_HELLO_REPLY, p->seq, body, sizeof body);
        return;
    }
    case MSG_PING: {
        uint8_t body[LEN_PONG];
        memcpy(body, b, 4);
        put_u32(body + 4, now_ms * 1000UL);
        reply(c, MSG_PONG, p->seq, body, sizeof body);
        return;
    }
    default:
        break;
    }
    if (!c->connected) {
        ack(c, p->seq, ACK_NOT_CONNECTED);
        return;
    }
    switch (p->type) {
    case MSG_SET_SPEED:
        c->wanted_tick_s[WHEEL_RIGHT] = (float)(int32_t)get_u32(b) * 0.001f;
        c->wanted_tick_s[WHEEL_LEFT] = (float)(int32_t)get_u32(b + 4) * 0.001f;
        c->last_speed_ms = now_ms;
        c->have_command = 1;
        c->ack_seq = p->seq;
        break;
    case MSG_STOP:
        stop_wheels(c);
        c->have_command = 0;
        c->ack_seq = p->seq;
        break;
    case MSG_SET_PID: {
        pid_settings_t s;
        unpack_pid(b, &s);
        if (pid_settings_valid(&s)) {
            c->pid = s;
            ack(c, p->seq, ACK_OK);
        } else {
            ack(c, p->seq, ACK_OUT_OF_RANGE);
        }
        break;
    }
    default:
        /* A board-to-host type sent to the board. */
        ack(c, p->seq, ACK_UNKNOWN_TYPE);
        break;
    }
}

void control_on_byte(control_t *c, uint8_t byte, uint32_t now_ms)
{
    proto_packet_t p;
    switch (proto_rx_push(&c->rx, byte, &p)) {
    case RX_PACKET:
        on_packet(c, &p, now_ms);
        break;
    case RX_ERR_CRC:
        c->rx_crc_errors++;
        break;
    case RX_ERR_FRAMING:
    case RX_ERR_TYPE:
    case RX_ERR_LENGTH:
        c->rx_dropped++;
        break;
    default:
        break;
    }
}

void control_rx_overflow(control_t *c)
{
    c->latched_faults |= FAULT_RX_OVERFLOW;
    c->rx_dropped++;
}

void control_tick(control_t *c, uint32_t now_us, uint32_t right_count, uint32_t left_count, int16_t duty[2])
{
    uint32_t now_ms = now_us / 1000UL;
    uint32_t counts[2] = {right_count, left_count};
    uint8_t faults = c->reset_faults | c->latched_faults;
    c->latched_faults = 0;

    /* The command watchdog: unsigned subtraction is wrap-safe. */
    if (c->have_command && (uint32_t)(now_ms - c->last_speed_ms) >= WATCHDOG_MS) {
        c->have_command = 0;
        stop_wheels(c);
    }
    if (!c->have_command)
        faults |= FAULT_WATCHDOG_STOP;
    if (!c->connected)
        faults |= FAULT_NOT_CONNECTED;

    for (uint8_t i = 0; i < 2; i++) {
        /* Differences of the wrapping counters, reinterpreted as signed. */
        int32_t delta = c->have_previous ? (int32_t)(counts[i] - c->previous_count[i]) : 0;
        c->previous_count[i] = counts[i];
        if (c->have_command)
            duty[i] = pid_update(&c->wheel[i], &c->pid, c->wanted_tick_s[i], delta, CONTROL_PERIOD_MS * 0.001f);
        else
            duty[i] = 0;
        if (c->wheel[i].saturated && c->have_command)
            faults |= FAULT_SATURATED;
    }
    c->have_previous = 1;

    telemetry_t t = {
        .board_time_us = now_us,
        .right_count = right_count,
        .left_count = left_count,
        .right_duty_permille = duty[WHEEL_RIGHT],
        .left_duty_permille = duty[WHEEL_LEFT],
        .faults = faults,
        .ack_seq = c->ack_seq,
        .rx_crc_errors = c->rx_crc_errors,
        .rx_dropped = c->rx_dropped,
    };
    uint8_t body[LEN_TELEMETRY];
    pack_telemetry(&t, body);
    reply(c, MSG_TELEMETRY, c->telemetry_seq++, body, sizeof body);
}
