/* pid.c - one wheel's speed controller; the formulas are in pid.h. */
#include "pid.h"

void pid_default_settings(pid_settings_t *s)
{
    s->kp = PID_DEFAULT_KP;
    s->ki = PID_DEFAULT_KI;
    s->kd = PID_DEFAULT_KD;
    s->kff = PID_DEFAULT_KFF;
    s->max_duty_permille = PID_DEFAULT_MAX_DUTY;
    s->max_speed_tick_s = PID_DEFAULT_MAX_SPEED;
    s->max_accel_tick_s2 = PID_DEFAULT_MAX_ACCEL;
}

/* x - x is 0 for every finite x and NaN for NaN and the infinities; avoids
 * needing isfinite() from a libm that avr-libc and glibc spell differently. */
static uint8_t is_finite(float x)
{
    return (x - x) == 0.0f;
}

uint8_t pid_settings_valid(const pid_settings_t *s)
{
    return is_finite(s->kp) && is_finite(s->ki) && is_finite(s->kd) && is_finite(s->kff) && s->max_duty_permille <= 1000;
}

void pid_reset(pid_wheel_t *w)
{
    w->target_tick_s = 0.0f;
    w->position_error = 0.0f;
    w->previous_tick_s = 0.0f;
    w->duty_permille = 0;
    w->saturated = 0;
}

static float clampf(float x, float lo, float hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

int16_t pid_update(pid_wheel_t *w, const pid_settings_t *s, float wanted_tick_s, int32_t delta_ticks, float dt_s)
{
    float max_speed = (float)s->max_speed_tick_s;
    float step = (float)s->max_accel_tick_s2 * dt_s;
    float wanted = clampf(wanted_tick_s, -max_speed, max_speed);
    w->target_tick_s += clampf(wanted - w->target_tick_s, -step, step);

    float measured = (float)delta_ticks / dt_s;
    float e = w->target_tick_s - measured;
    float p = w->position_error + e * dt_s;
    float out = s->kff * w->target_tick_s + s->kp * e + s->ki * p - s->kd * (measured - w->previous_tick_s) / dt_s;
    w->previous_tick_s = measured;

    float limit = (float)s->max_duty_permille;
    w->saturated = out > limit || out < -limit;
    /* Integrate only where it cannot wind up: unsaturated, or the error
     * pulls the output back from the limit. */
    if (!w->saturated || (out > 0) != (e > 0))
        w->position_error = p;
    out = clampf(out, -limit, limit);
    w->duty_permille = (int16_t)(out + (out >= 0 ? 0.5f : -0.5f));
    return w->duty_permille;
}
