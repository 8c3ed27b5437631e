// ctl_stanley.cpp: the Stanley baseline on the front axle. See ctl.h
// "geometric baselines".
#include <cmath>

#include "control/ctl.h"
#include "control/ctl_internal.hpp"

using ctl_detail::clamp;
using ctl_detail::is_fin;
using ctl_detail::wrap_pi;

extern "C" {

void ctl_stanley_config_default(ctl_stanley_config *cfg, const ctl_vehicle_params *vp)
{
    if (!cfg)
        return;
    cfg->k = 0.5;
    cfg->k_heading = 1.0;
    cfg->v0_m_s = 0.0;
    cfg->steer_max_rad = vp ? vp->steer_max_rad : 0.5;
}

dbw_status_t ctl_stanley_check(const ctl_stanley_config *c, dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "stanley: config NULL");
    if (!is_fin(c->k) || c->k <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "stanley k = %g must be > 0", c->k);
    if (!is_fin(c->k_heading) || c->k_heading <= 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "stanley k_heading = %g must be > 0", c->k_heading);
    if (!is_fin(c->v0_m_s) || c->v0_m_s < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "stanley v0_m_s = %g must be >= 0", c->v0_m_s);
    if (!is_fin(c->steer_max_rad) || c->steer_max_rad <= 0.0 || c->steer_max_rad > 1.2)
        return dbw_error_set(err, DBW_E_RANGE, "stanley steer_max_rad = %g must be in (0, 1.2]",
                             c->steer_max_rad);
    return DBW_OK;
}

dbw_status_t ctl_stanley_step(const ctl_stanley_config *c, const ctl_pose *front, double v_m_s,
                              const ctl_path_proj *proj, ctl_stanley_output *out, dbw_error *err)
{
    if (!c || !front || !proj || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "stanley step: NULL argument");
    if (!is_fin(front->theta_rad) || !is_fin(v_m_s) || v_m_s < 0.0 || !is_fin(proj->lateral_m) ||
        !is_fin(proj->pt.heading_rad))
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "stanley step: non-finite pose, projection or speed (or speed < 0)");
    const double he = wrap_pi(front->theta_rad - proj->pt.heading_rad);
    const double th = -c->k_heading * he;
    const double ce = -std::atan2(c->k * proj->lateral_m, v_m_s + c->v0_m_s);
    const double delta = th + ce;
    if (!is_fin(delta))
        return dbw_error_set(err, DBW_E_NUMERIC, "stanley step: non-finite steering");
    out->heading_term_rad = th;
    out->cross_term_rad = ce;
    out->steer_unclamped_rad = delta;
    out->steer_rad = clamp(delta, -c->steer_max_rad, c->steer_max_rad);
    out->saturated = out->steer_rad != delta;
    out->flops = 12;
    return DBW_OK;
}

} // extern "C"
