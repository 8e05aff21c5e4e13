/*
 * main.c - the ATmega328P motor board (Arduino Uno or Nano at 16 MHz): the
 * hardware around control.c.
 *
 * Pins (Arduino names in brackets):
 *   PD2 (D2, INT0)  right encoder A     PD4 (D4)  right encoder B
 *   PD3 (D3, INT1)  left encoder A      PD7 (D7)  left encoder B
 *   PB1 (D9, OC1A)  right PWM           PB0 (D8)  right direction
 *   PB2 (D10, OC1B) left PWM            PB4 (D12) left direction
 *   PD0/PD1         UART to the Raspberry Pi, 115200 8N1
 *
 * Timer1: fast PWM, TOP = ICR1 = 999, no prescaler: 16 kHz, and a duty in
 * permille is the compare value itself. Timer2: CTC at 1 kHz, the board clock
 * (milliseconds) and every CONTROL_PERIOD_MS the control tick, which latches
 * both encoder counts. Encoders: an interrupt on every edge of A; the wheel
 * turned forward when A differs from B after the edge (one tick per edge,
 * 360 per revolution). The hardware watchdog (500 ms) resets a hung
 * firmware; the 250 ms command watchdog is control.c's.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "control.h"

#define BAUD_UBRR 16 /* U2X: 16 MHz / (8 * 17) = 117647 baud, +2.1 %, the Arduino value */

/* Ring buffers between the UART interrupts and the main loop; sizes are
 * powers of two so the indices wrap with a mask. */
#define RX_SIZE 64
#define TX_SIZE 128
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail, rx_overflow;
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;

static volatile uint32_t right_count, left_count; /* wrapping encoder counters */
static volatile uint32_t board_ms;
static volatile uint8_t control_due;
static volatile uint32_t latched_right, latched_left, latched_ms;

static control_t control;

ISR(INT0_vect)
{
    uint8_t pins = PIND;
    if (!(pins & _BV(PD2)) != !(pins & _BV(PD4)))
        right_count++;
    else
        right_count--;
}

ISR(INT1_vect)
{
    uint8_t pins = PIND;
    if (!(pins & _BV(PD3)) != !(pins & _BV(PD7)))
        left_count++;
    else
        left_count--;
}

ISR(TIMER2_COMPA_vect)
{
    static uint8_t sub_ms;
    board_ms++;
    if (++sub_ms == CONTROL_PERIOD_MS) {
        sub_ms = 0;
        /* Interrupts do not nest here, so the encoder ISRs cannot change the
         * counts while they are copied. */
        latched_right = right_count;
        latched_left = left_count;
        latched_ms = board_ms;
        control_due = 1;
    }
}

ISR(USART_RX_vect)
{
    uint8_t byte = UDR0;
    uint8_t next = (rx_head + 1) & (RX_SIZE - 1);
    if (next == rx_tail) {
        rx_overflow = 1; /* the byte is lost; the frame it was in fails */
        return;
    }
    rx_buf[rx_head] = byte;
    rx_head = next;
}

ISR(USART_UDRE_vect)
{
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (tx_tail + 1) & (TX_SIZE - 1);
}

/* Queues a whole frame, or drops it whole if the queue lacks room: a half
 * frame would only cost the host a framing error on top of the loss. */
static void uart_send(const uint8_t *frame, uint8_t len)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        uint8_t used = (tx_head - tx_tail) & (TX_SIZE - 1);
        if ((uint8_t)(TX_SIZE - 1 - used) < len)
            return;
        for (uint8_t i = 0; i < len; i++) {
            tx_buf[tx_head] = frame[i];
            tx_head = (tx_head + 1) & (TX_SIZE - 1);
        }
        UCSR0B |= _BV(UDRIE0);
    }
}

static void set_motor(uint8_t wheel, int16_t duty_permille)
{
    uint8_t reverse = duty_permille < 0;
    uint16_t magnitude = (uint16_t)(reverse ? -duty_permille : duty_permille);
    if (magnitude > 1000)
        magnitude = 1000;
    if (wheel == WHEEL_RIGHT) {
        if (reverse)
            PORTB |= _BV(PB0);
        else
            PORTB &= (uint8_t)~_BV(PB0);
        OCR1A = magnitude;
    } else {
        if (reverse)
            PORTB |= _BV(PB4);
        else
            PORTB &= (uint8_t)~_BV(PB4);
        OCR1B = magnitude;
    }
}

static void hardware_init(void)
{
    /* Outputs: PWM and direction pins; inputs with pull-ups: encoders. */
    DDRB = _BV(PB0) | _BV(PB1) | _BV(PB2) | _BV(PB4);
    DDRD = 0;
    PORTD = _BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD7);

    /* Timer1: fast PWM mode 14 (TOP = ICR1), non-inverting on OC1A/OC1B. */
    ICR1 = 999;
    OCR1A = 0;
    OCR1B = 0;
    TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(WGM11);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS10);

    /* Timer2: CTC, 16 MHz / 64 / 250 = 1 kHz. */
    OCR2A = 249;
    TCCR2A = _BV(WGM21);
    TCCR2B = _BV(CS22);
    TIMSK2 = _BV(OCIE2A);

    /* INT0 and INT1 on any edge. */
    EICRA = _BV(ISC00) | _BV(ISC10);
    EIMSK = _BV(INT0) | _BV(INT1);

    UBRR0 = BAUD_UBRR;
    UCSR0A = _BV(U2X0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

int main(void)
{
    /* Why the last reset happened, then clear it (MCUSR must be cleared for
     * the watchdog to let go after a watchdog reset). */
    uint8_t cause = MCUSR;
    MCUSR = 0;
    wdt_disable();
    uint8_t reset_faults = 0;
    if (cause & _BV(WDRF))
        reset_faults |= FAULT_RESET_BY_WATCHDOG;
    if (cause & _BV(BORF))
        reset_faults |= FAULT_RESET_BY_BROWNOUT;

    hardware_init();
    control_init(&control, uart_send, reset_faults);
    wdt_enable(WDTO_500MS);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();

    for (;;) {
        wdt_reset();
        while (rx_tail != rx_head) {
            uint8_t byte = rx_buf[rx_tail];
            rx_tail = (rx_tail + 1) & (RX_SIZE - 1);
            uint32_t now_ms;
            ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { now_ms = board_ms; }
            control_on_byte(&control, byte, now_ms);
        }
        if (rx_overflow) {
            rx_overflow = 0;
            control_rx_overflow(&control);
        }
        if (control_due) {
            uint32_t r, l, ms;
            ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
            {
                control_due = 0;
                r = latched_right;
                l = latched_left;
                ms = latched_ms;
            }
            int16_t duty[2];
            control_tick(&control, ms * 1000UL, r, l, duty);
            set_motor(WHEEL_RIGHT, duty[WHEEL_RIGHT]);
            set_motor(WHEEL_LEFT, duty[WHEEL_LEFT]);
        }
        /* Sleep until the next interrupt, unless work arrived meanwhile:
         * interrupts stay off between the check and the sleep instruction
         * (sei takes effect after the next instruction). */
        cli();
        if (rx_tail == rx_head && !control_due) {
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
