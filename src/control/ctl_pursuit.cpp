// ctl_pursuit.cpp: the pure-pursuit baseline on the rear axle. See ctl.h
// "geometric baselines".
#include <cmath>

#include "control/ctl.h"
#include "control/ctl_internal.hpp"

using ctl_detail::clamp;
using ctl_detail::is_fin;
using ctl_detail::wrap_pi;

extern "C" {

void ctl_pursuit_config_default(ctl_pursuit_config *cfg, const ctl_vehicle_params *vp)
{
    if (!cfg)
        return;
    cfg->k_v_s = 0.1;
    cfg->ld0_m = 2.0;
    cfg->ld_min_m = 1.0;
    cfg->ld_max_m = 20.0;
    cfg->length_m = vp ? vp->kin_length_m : 1.5;
    cfg->steer_max_rad = vp ? vp->steer_max_rad : 0.5;
}

dbw_status_t ctl_pursuit_check(const ctl_pursuit_config *c, dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pure_pursuit: config NULL");
    if (!is_fin(c->k_v_s) || c->k_v_s < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pure_pursuit k_v_s = %g must be >= 0", c->k_v_s);
    if (!is_fin(c->ld0_m) || c->ld0_m <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pure_pursuit ld0_m = %g must be > 0", c->ld0_m);
    if (!is_fin(c->ld_min_m) || c->ld_min_m <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pure_pursuit ld_min_m = %g must be > 0",
                             c->ld_min_m);
    if (!is_fin(c->ld_max_m) || c->ld_max_m < c->ld_min_m)
        return dbw_error_set(err, DBW_E_RANGE,
                             "pure_pursuit ld_min_m = %g must be <= ld_max_m = %g", c->ld_min_m,
                             c->ld_max_m);
    if (!is_fin(c->length_m) || c->length_m <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pure_pursuit length_m = %g must be > 0",
                             c->length_m);
    if (!is_fin(c->steer_max_rad) || c->steer_max_rad <= 0.0 || c->steer_max_rad > 1.2)
        return dbw_error_set(err, DBW_E_RANGE,
                             "pure_pursuit steer_max_rad = %g must be in (0, 1.2]",
                             c->steer_max_rad);
    return DBW_OK;
}

dbw_status_t ctl_pursuit_step(const ctl_pursuit_config *c, const ctl_path *path,
                              ctl_path_tracker *tr, const ctl_pose *front, double v_m_s,
                              ctl_pursuit_output *out, dbw_error *err)
{
    if (!c || !path || !tr || !front || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pure_pursuit step: NULL argument");
    if (!is_fin(front->x_m) || !is_fin(front->y_m) || !is_fin(front->theta_rad) || !is_fin(v_m_s) ||
        v_m_s < 0.0)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "pure_pursuit step: non-finite pose or speed (or speed < 0)");
    const double L = c->length_m;
    const double ct = std::cos(front->theta_rad), st = std::sin(front->theta_rad);
    const double rx = front->x_m - L * ct, ry = front->y_m - L * st;
    ctl_path_tracker t = *tr; // committed only on success
    dbw_status_t s = ctl_path_project(path, &t, rx, ry, &out->rear);
    if (s != DBW_OK)
        return dbw_error_set(err, s, "pure_pursuit step: rear-axle projection failed");
    const double ld = clamp(c->k_v_s * v_m_s + c->ld0_m, c->ld_min_m, c->ld_max_m);
    ctl_path_point_at(path, out->rear.pt.s_m + ld, &out->goal);
    const double dx = out->goal.x_m - rx, dy = out->goal.y_m - ry;
    const double d = std::hypot(dx, dy);
    // goal direction in the body frame
    const double alpha = d > 1e-9 ? std::atan2(-st * dx + ct * dy, ct * dx + st * dy) : 0.0;
    const double delta = d > 1e-9 ? std::atan(2.0 * L * std::sin(alpha) / d) : 0.0;
    if (!is_fin(delta) || !is_fin(alpha))
        return dbw_error_set(err, DBW_E_NUMERIC, "pure_pursuit step: non-finite steering");
    out->lookahead_m = ld;
    out->alpha_rad = wrap_pi(alpha);
    out->chord_m = d;
    out->steer_unclamped_rad = delta;
    out->steer_rad = clamp(delta, -c->steer_max_rad, c->steer_max_rad);
    out->saturated = out->steer_rad != delta;
    out->flops = 40; // trig, hypot and the arithmetic above (projection excluded)
    *tr = t;
    return DBW_OK;
}

} // extern "C"
