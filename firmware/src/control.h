/*
 * control.h - the board's logic, free of hardware so that the host tests run
 * it: the handshake, the commands, the command watchdog, both wheels' PIDs
 * and the telemetry. main.c feeds it received bytes and the encoder counts
 * latched every control period, and applies the duties it returns.
 */
#ifndef WALKERTRACK_CONTROL_H
#define WALKERTRACK_CONTROL_H

#include <stdint.h>

#include "pid.h"
#include "protocol.h"

#define CONTROL_PERIOD_MS 10
#define TELEMETRY_PERIOD_MS 10
/* Motors stop when no SET_SPEED has come for this long. */
#define WATCHDOG_MS 250

enum { WHEEL_RIGHT = 0, WHEEL_LEFT = 1 };

/* Sends one whole frame; the firmware queues it for the UART. */
typedef void (*send_fn)(const uint8_t *frame, uint8_t len);

typedef struct {
    send_fn send;
    proto_rx_t rx;
    pid_settings_t pid;
    pid_wheel_t wheel[2];
    float wanted_tick_s[2];
    uint32_t last_speed_ms;   /* board ms of the last SET_SPEED */
    uint8_t have_command;     /* a SET_SPEED arrived and the watchdog has not fired */
    uint8_t connected;        /* a HELLO with our version was accepted */
    uint8_t ack_seq;          /* seq of the last SET_SPEED or STOP applied */
    uint8_t telemetry_seq;
    uint8_t latched_faults;   /* reported once, then cleared (RX_OVERFLOW) */
    uint8_t reset_faults;     /* why the board last reset, reported always */
    uint16_t rx_crc_errors, rx_dropped;
    uint32_t previous_count[2];
    uint8_t have_previous;
} control_t;

void control_init(control_t *c, send_fn send, uint8_t reset_faults);
/* One received byte at board time now_ms. */
void control_on_byte(control_t *c, uint8_t byte, uint32_t now_ms);
/* The receive buffer overflowed (bytes were lost before reaching us). */
void control_rx_overflow(control_t *c);
/* One control period: counts latched at now_us; writes the duties to apply
 * and sends the telemetry. */
void control_tick(control_t *c, uint32_t now_us, uint32_t right_count, uint32_t left_count, int16_t duty[2]);

#endif
