/*
 * pid.h - the speed controller of one wheel, portable C99 (host-tested).
 *
 * Units: speeds in encoder ticks per second, duty in signed permille of full
 * PWM. Every control period dt (10 ms) with the ticks counted in it:
 *
 *   target   += clamp(wanted - target, -max_accel*dt, +max_accel*dt)   (ramp)
 *   measured  = delta_ticks / dt
 *   e         = target - measured
 *   position error p += e * dt            (ticks; exact, not quantised)
 *   duty      = kff*target + kp*e + ki*p - kd*(measured - previous)/dt
 *
 * clamped to +-max_duty. While clamped, p is not allowed to grow further
 * (conditional integration, the anti-windup). The integral of the speed error
 * is the position error in ticks, so a held speed has no long-term error:
 * every tick lost is made up. kp is small because one tick per period reads as
 * 100 ticks/s: the feed-forward and the integral do most of the work.
 */
#ifndef WALKERTRACK_PID_H
#define WALKERTRACK_PID_H

#include <stdint.h>

#include "protocol.h"

/* Power-on settings, tuned on the simulated motor (about 818 ticks/s at full
 * duty, 50 ms time constant); crates/motor's PidSettings::default matches. */
#define PID_DEFAULT_KP 0.2f
#define PID_DEFAULT_KI 20.0f
#define PID_DEFAULT_KD 0.0f
#define PID_DEFAULT_KFF 1.2f
#define PID_DEFAULT_MAX_DUTY 1000
#define PID_DEFAULT_MAX_SPEED 800
#define PID_DEFAULT_MAX_ACCEL 4000

typedef struct {
    float target_tick_s;   /* ramped setpoint */
    float position_error;  /* ticks */
    float previous_tick_s; /* last measured speed, for the derivative */
    int16_t duty_permille;
    uint8_t saturated;
} pid_wheel_t;

void pid_default_settings(pid_settings_t *s);
/* 1 if the settings are usable: finite gains, max duty at most 1000. */
uint8_t pid_settings_valid(const pid_settings_t *s);
/* Back to rest: setpoint, integral and duty zero. */
void pid_reset(pid_wheel_t *w);
/* One control period; returns the new duty, permille. */
int16_t pid_update(pid_wheel_t *w, const pid_settings_t *s, float wanted_tick_s, int32_t delta_ticks, float dt_s);

#endif
