// ctl_speed.cpp: tau9, the ACC-style speed loop (jerk/acceleration-limited
// reference, feed-forward + PI with conditional integration, pedal split).
#include "control/ctl.h"

#include <cmath>

#include "control/ctl_internal.hpp"

using ctl_detail::clamp;
using ctl_detail::is_fin;

extern "C" void ctl_speed_params_default(struct ctl_speed_params *sp)
{
    sp->kp_1_s = 1.5;
    sp->ki_1_s2 = 0.5;
    sp->integ_max_m_s2 = 1.0;
    sp->coast_band_m_s2 = 0.05;
    sp->stop_margin_m = 1.0;
    sp->standstill_m_s = 0.05;
    sp->hold_brake = 0.3;
}

extern "C" dbw_status_t ctl_speed_init(struct ctl_speed *s, const struct ctl_vehicle_params *veh,
                                       const struct ctl_speed_params *prm, struct dbw_error *err)
{
    if (!s || !veh)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "speed loop: NULL argument");
    dbw_status_t st = ctl_vehicle_validate(veh, err);
    if (st != DBW_OK)
        return st;
    ctl_speed_params sp;
    ctl_speed_params_default(&sp);
    if (prm)
        sp = *prm;
    struct {
        const char *name;
        double v;
        double lo, hi;
    } chk[] = {
        {"kp_1_s", sp.kp_1_s, 0.0, 100.0},
        {"ki_1_s2", sp.ki_1_s2, 0.0, 100.0},
        {"integ_max_m_s2", sp.integ_max_m_s2, 0.0, 20.0},
        {"coast_band_m_s2", sp.coast_band_m_s2, 0.0, 5.0},
        {"stop_margin_m", sp.stop_margin_m, 0.0, 100.0},
        {"standstill_m_s", sp.standstill_m_s, 0.0, 2.0},
        {"hold_brake", sp.hold_brake, 0.0, 1.0},
    };
    for (const auto &c : chk)
        if (!is_fin(c.v) || c.v < c.lo || c.v > c.hi)
            return dbw_error_set(err, DBW_E_RANGE, "speed loop: %s = %g outside [%g, %g]", c.name,
                                 c.v, c.lo, c.hi);
    s->prm = sp;
    s->mass_kg = veh->mass_kg;
    s->accel_max_m_s2 = veh->accel_max_m_s2;
    s->decel_max_m_s2 = veh->decel_max_m_s2;
    s->jerk_max_m_s3 = veh->jerk_max_m_s3;
    s->speed_max_m_s = veh->speed_max_m_s;
    s->drive_force_max_n = veh->drive_force_max_n;
    s->brake_force_max_n = veh->brake_force_max_n;
    s->rolling_resist_n = veh->rolling_resist_n;
    s->traction_lag_s = veh->traction_lag_s;
    ctl_speed_reset(s, 0.0);
    return DBW_OK;
}

extern "C" void ctl_speed_reset(struct ctl_speed *s, double v_m_s)
{
    s->v_ref_m_s = is_fin(v_m_s) && v_m_s > 0.0 ? v_m_s : 0.0;
    s->a_ref_m_s2 = 0.0;
    s->integ_m_s2 = 0.0;
}

extern "C" dbw_status_t ctl_speed_step(struct ctl_speed *s, const struct ctl_speed_input *in,
                                       double dt_s, struct ctl_speed_output *out)
{
    if (!s || !in || !out)
        return DBW_E_INVALID_ARG;
    if (!is_fin(in->setpoint_m_s) || !is_fin(in->measured_m_s) || !is_fin(dt_s) || !(dt_s > 0.0) ||
        dt_s > 1.0 || std::isnan(in->obstacle_dist_m))
        return DBW_E_INVALID_ARG;
    const double jmax = s->jerk_max_m_s3, amax = s->accel_max_m_s2, dmax = s->decel_max_m_s2;
    const double v = in->measured_m_s;
    double v_ref = s->v_ref_m_s, a_ref = s->a_ref_m_s2;

    // 1. Reference: target speed, then an acceleration that reaches it without
    //    overshoot under the jerk limit (|a| <= sqrt(2 j |dv|)).
    double target = clamp(in->setpoint_m_s, 0.0, s->speed_max_m_s);
    if (in->obstacle)
        target = 0.0;
    const double dv = target - v_ref;
    // largest a whose jerk-limited ramp to 0 (steps of jmax dt) covers at most
    // |dv|: a^2 / (2 j) + a dt / 2 <= |dv|
    auto a_reach = [&](double adv) {
        return jmax * (-0.5 * dt_s + std::sqrt(0.25 * dt_s * dt_s + 2.0 * adv / jmax));
    };
    double a_des;
    if (dv >= 0.0)
        a_des = std::fmin(amax, a_reach(dv));
    else
        a_des = -std::fmin(dmax, a_reach(-dv));
    if (in->obstacle && std::isfinite(in->obstacle_dist_m) && in->obstacle_dist_m > 0.0) {
        // Known distance: the comfortable profile (|a| <= accel_max) unless
        // stopping stop_margin_m before the obstacle needs more; never more
        // than decel_max. need = v^2 / (2 room) plus the speed lost while
        // the braking ramps in at the jerk limit.
        const double room = std::fmax(in->obstacle_dist_m - s->prm.stop_margin_m, 0.01);
        const double ramp =
            v_ref * (std::fabs(a_ref) < dmax ? (dmax - std::fabs(a_ref)) / jmax : 0.0);
        const double need = v_ref * v_ref / (2.0 * std::fmax(room - 0.5 * ramp, 0.01));
        const double comfort = std::fmin(std::fmin(amax, dmax), -a_des);
        a_des = -std::fmin(dmax, std::fmax(comfort, need));
    } else if (in->obstacle) {
        a_des = v_ref > 0.0 ? -dmax : 0.0;
    }
    const double a_old = a_ref;
    const double da = clamp(a_des - a_ref, -jmax * dt_s, jmax * dt_s);
    const double a_new = clamp(a_ref + da, -dmax, amax);
    const double v_next = v_ref + a_new * dt_s;
    if ((v_ref - target) * (v_next - target) <= 0.0 && std::fabs(a_old) <= jmax * dt_s) {
        v_ref = target; // arrived: settle to a = 0 within one jerk-limited change
        a_ref = 0.0;
    } else {
        v_ref = v_next;
        a_ref = a_new;
    }
    if (v_ref <= 0.0) {
        // At standstill the deceleration ends (the car stops). On the normal
        // profile |a| is already within one jerk step here; an obstacle stop
        // brakes at up to decel_max until the reference reaches 0.
        v_ref = 0.0;
        if (a_ref < 0.0)
            a_ref = 0.0;
    }
    const double jerk_ref = (a_ref - a_old) / dt_s;

    // 2. Force: feed-forward (m a_ref + rolling) + PI on the speed error.
    const double m = s->mass_kg;
    const double err = v_ref - v;
    double integ = s->integ_m_s2;
    const bool stopped = v_ref <= 0.0 && target <= 0.0 && v < s->prm.standstill_m_s;
    double throttle = 0.0, brake = 0.0, force = 0.0;
    if (stopped) {
        integ = 0.0;
        brake = s->prm.hold_brake;
        force = -brake * s->brake_force_max_n;
    } else {
        const double roll = (v > s->prm.standstill_m_s || v_ref > 0.0) ? s->rolling_resist_n : 0.0;
        // feed-forward through the traction lag: F + lag F' for the lagged actuator
        const double a_ff = a_ref + s->traction_lag_s * jerk_ref;
        auto force_of = [&](double ig) { return m * (a_ff + s->prm.kp_1_s * err + ig) + roll; };
        // Force bounds: the actuators' maxima, and the ones that keep the
        // car's own acceleration within [-decel_max, accel_max] on flat
        // ground (drive - roll <= m accel_max, brake + roll <= m decel_max).
        const double f_hi = std::fmin(s->drive_force_max_n, m * amax + roll);
        const double f_lo = -std::fmin(s->brake_force_max_n, std::fmax(m * dmax - roll, 0.0));
        const double integ_try = clamp(integ + s->prm.ki_1_s2 * err * dt_s, -s->prm.integ_max_m_s2,
                                       s->prm.integ_max_m_s2);
        const double f_try = force_of(integ_try);
        // anti-windup: integrate only when the force that the error asks for
        // is not at its bound
        const bool sat_hi = f_try >= f_hi && err > 0.0;
        const bool sat_lo = f_try <= f_lo && err < 0.0;
        if (!sat_hi && !sat_lo)
            integ = integ_try;
        force = clamp(force_of(integ), f_lo, f_hi);
        if (force >= 0.0) {
            throttle = clamp(force / s->drive_force_max_n, 0.0, 1.0);
        } else if (-force / m > s->prm.coast_band_m_s2) {
            brake = clamp(-force / s->brake_force_max_n, 0.0, 1.0);
        }
    }
    if (!is_fin(throttle) || !is_fin(brake) || !is_fin(v_ref) || !is_fin(a_ref) || !is_fin(integ) ||
        !is_fin(force))
        return DBW_E_NUMERIC;
    s->v_ref_m_s = v_ref;
    s->a_ref_m_s2 = a_ref;
    s->integ_m_s2 = integ;
    out->throttle = throttle;
    out->brake = brake;
    out->v_ref_m_s = v_ref;
    out->a_ref_m_s2 = a_ref;
    out->force_cmd_n = force;
    return DBW_OK;
}
