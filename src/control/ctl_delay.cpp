/* ctl_delay.cpp: the steering drive as the controllers model it (pure delay
 * of d samples, then a first-order lag), with a fixed ring of the commands
 * already sent but not yet acted on. Used by the LGPC's delay compensation
 * (Autoware's MPC does the same: input delay and steering lag in the
 * prediction model, state propagated through the buffered commands). */
#include <cmath>
#include <cstring>

#include "control/ctl.h"

extern "C" dbw_status_t ctl_steer_model_init(struct ctl_steer_model *m, double sample_s,
                                             double lag_s, double delay_s, double steer_rad,
                                             struct dbw_error *err)
{
    if (!m)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "steer model: NULL");
    if (!std::isfinite(sample_s) || !(sample_s > 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "steer model: sample_s = %g must be > 0", sample_s);
    if (!std::isfinite(lag_s) || lag_s < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "steer model: lag_s = %g must be >= 0", lag_s);
    if (!std::isfinite(delay_s) || delay_s < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "steer model: delay_s = %g must be >= 0", delay_s);
    if (!std::isfinite(steer_rad))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "steer model: steer_rad not finite");
    double dn = std::floor(delay_s / sample_s + 0.5);
    if (dn > CTL_DELAY_MAX)
        return dbw_error_set(err, DBW_E_RANGE,
                             "steer model: delay %g s = %.0f samples exceeds CTL_DELAY_MAX = %d",
                             delay_s, dn, CTL_DELAY_MAX);
    std::memset(m, 0, sizeof *m);
    m->delay_n = (int)dn;
    m->lag_a = lag_s > 0.0 ? std::exp(-sample_s / lag_s) : 0.0;
    m->steer_rad = steer_rad;
    m->head = 0;
    for (int i = 0; i < CTL_DELAY_MAX; i++)
        m->ring[i] = steer_rad;
    return DBW_OK;
}

extern "C" double ctl_steer_model_pending(const struct ctl_steer_model *m, int i, double u_hold)
{
    if (i < 0)
        i = 0;
    if (i >= m->delay_n)
        return u_hold;
    return m->ring[(m->head + i) % m->delay_n];
}

extern "C" double ctl_steer_model_push(struct ctl_steer_model *m, double u_rad)
{
    double acting = u_rad;
    if (m->delay_n > 0) {
        acting = m->ring[m->head];
        m->ring[m->head] = u_rad;
        m->head = (m->head + 1) % m->delay_n;
    }
    m->steer_rad = m->lag_a * m->steer_rad + (1.0 - m->lag_a) * acting;
    return m->steer_rad;
}
