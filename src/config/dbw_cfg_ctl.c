/* dbw_cfg_ctl.c: the controller keys' check and copy. See dbw_cfg_ctl.h. */
#include "config/dbw_cfg_ctl.h"

#include <stddef.h>

const struct dbw_cfg_enum_name dbw_cfg_ctl_names[] = {
    {"lgpc", CTL_LOOP_LGPC},       {"essp", CTL_LOOP_ESSP}, {"pure_pursuit", CTL_LOOP_PURE_PURSUIT},
    {"stanley", CTL_LOOP_STANLEY}, {"mpc", CTL_LOOP_MPC},   {NULL, 0},
};

const struct dbw_cfg_enum_name dbw_cfg_ctl_qp_warm_names[] = {
    {"same", CTL_QP_WARM_SAME},
    {"shift", CTL_QP_WARM_SHIFT},
    {"off", CTL_QP_WARM_OFF},
    {NULL, 0},
};

const char *dbw_cfg_ctl_name(int controller)
{
    for (const struct dbw_cfg_enum_name *n = dbw_cfg_ctl_names; n->name; n++)
        if (n->value == controller)
            return n->name;
    return "?";
}

static void pursuit_of(const struct dbw_cfg_ctl *c, const struct ctl_vehicle_params *vp,
                       struct ctl_pursuit_config *p)
{
    ctl_pursuit_config_default(p, vp);
    p->k_v_s = c->pp_k_v_s;
    p->ld0_m = c->pp_ld0_m;
    p->ld_min_m = c->pp_ld_min_m;
    p->ld_max_m = c->pp_ld_max_m;
}

static void stanley_of(const struct dbw_cfg_ctl *c, const struct ctl_vehicle_params *vp,
                       struct ctl_stanley_config *s)
{
    ctl_stanley_config_default(s, vp);
    s->k = c->st_k;
    s->k_heading = c->st_k_heading;
    s->v0_m_s = c->st_v0_m_s;
}

dbw_status_t dbw_cfg_ctl_check(const struct dbw_cfg_ctl *c, struct dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "controller keys: NULL");
    if (c->ld_min_m > c->ld_max_m)
        return dbw_error_set(err, DBW_E_RANGE, "[lookahead] ld_min_m = %g must be <= ld_max_m = %g",
                             c->ld_min_m, c->ld_max_m);
    if (c->ld0_m > c->ld_max_m)
        return dbw_error_set(err, DBW_E_RANGE, "[lookahead] ld0_m = %g must be <= ld_max_m = %g",
                             c->ld0_m, c->ld_max_m);
    int n2max = c->n2_y > c->n2_theta ? c->n2_y : c->n2_theta;
    if (c->nu > n2max)
        return dbw_error_set(err, DBW_E_RANGE, "[lgpc] nu = %d must be <= max(n2_y, n2_theta) = %d",
                             c->nu, n2max);
    if (c->q_y == 0 && c->q_theta == 0)
        return dbw_error_set(err, DBW_E_RANGE, "[lgpc] q_y and q_theta are both 0");
    if (c->e_nu > c->e_n2)
        return dbw_error_set(err, DBW_E_RANGE, "[essp] nu = %d must be <= n2 = %d", c->e_nu,
                             c->e_n2);
    if (c->delay_comp && c->controller != CTL_LOOP_LGPC)
        return dbw_error_set(err, DBW_E_RANGE,
                             "[control] delay_comp = true needs controller = lgpc (%s has no "
                             "steering-drive model)",
                             dbw_cfg_ctl_name(c->controller));
    if (c->pp_ld_min_m > c->pp_ld_max_m)
        return dbw_error_set(err, DBW_E_RANGE,
                             "[pure_pursuit] ld_min_m = %g must be <= ld_max_m = %g",
                             c->pp_ld_min_m, c->pp_ld_max_m);
    /* the library's own checks (the table's ranges already cover them) */
    struct dbw_error e;
    struct ctl_pursuit_config p;
    pursuit_of(c, NULL, &p);
    if (ctl_pursuit_check(&p, &e) != DBW_OK)
        return dbw_error_set(err, DBW_E_RANGE, "[pure_pursuit] %s", e.msg);
    struct ctl_stanley_config s;
    stanley_of(c, NULL, &s);
    if (ctl_stanley_check(&s, &e) != DBW_OK)
        return dbw_error_set(err, DBW_E_RANGE, "[stanley] %s", e.msg);
    if (c->p_nu > c->p_n2)
        return dbw_error_set(err, DBW_E_RANGE, "[mpc] nu = %d must be <= n2 = %d", c->p_nu,
                             c->p_n2);
    return DBW_OK;
}

void dbw_cfg_ctl_to_loop(const struct dbw_cfg_ctl *c, const struct ctl_vehicle_params *vp,
                         double kin_period_s, double dyn_period_s, double speed_period_s,
                         struct ctl_loop_config *lc)
{
    ctl_loop_config_default(lc, vp);
    lc->controller = (enum ctl_loop_controller)c->controller;
    lc->cascade = c->cascade;
    lc->constrained = c->constrained;
    lc->delay_comp = c->delay_comp;
    lc->kin_period_s = kin_period_s;
    lc->kin_sample_s = c->kin_sample_s;
    lc->dyn_period_s = dyn_period_s;
    lc->dyn_sample_s = c->dyn_sample_s;
    lc->speed_period_s = speed_period_s;
    lc->redesign_tol_m_s = c->redesign_tol_m_s;
    lc->speed_min_m_s = c->speed_min_m_s;
    lc->lookahead.ld0_m = c->ld0_m;
    lc->lookahead.k_lat = c->k_lat;
    lc->lookahead.ld_min_m = c->ld_min_m;
    lc->lookahead.ld_max_m = c->ld_max_m;
    lc->lgpc.n2_y = c->n2_y;
    lc->lgpc.n2_theta = c->n2_theta;
    lc->lgpc.nu = c->nu;
    lc->lgpc.q_y = c->q_y;
    lc->lgpc.q_theta = c->q_theta;
    lc->lgpc.r = c->r;
    lc->lgpc.qp_warm = (enum ctl_qp_warm)c->qp_warm;
    lc->essp.n2 = c->e_n2;
    lc->essp.nu = c->e_nu;
    lc->essp.q_x = c->e_q_x;
    lc->essp.q_y = c->e_q_y;
    lc->essp.q_theta = c->e_q_theta;
    lc->essp.r = c->e_r;
    pursuit_of(c, vp, &lc->pursuit);
    stanley_of(c, vp, &lc->stanley);
    lc->pmpc.n2 = c->p_n2;
    lc->pmpc.nu = c->p_nu;
    lc->pmpc.sample_s = c->p_sample_s;
    lc->pmpc.horizon_m = c->p_horizon_m;
    lc->pmpc.q_y = c->p_q_y;
    lc->pmpc.q_psi = c->p_q_psi;
    lc->pmpc.term_factor = c->p_term_factor;
    lc->pmpc.r_ff = c->p_r_ff;
    lc->pmpc.r_du = c->p_r_du;
    lc->pmpc.iterations = c->p_iterations;
    lc->pmpc.drive_model = c->p_drive_model;
    lc->pmpc.rate_on_actual = c->p_rate_on_actual;
    lc->pmpc.lat_accel_max_m_s2 = c->p_lat_accel_max_m_s2;
    ctl_dyn_config_default(&lc->dyn, vp, c->dyn_sample_s > 0 ? c->dyn_sample_s : dyn_period_s);
    lc->dyn.n2_beta = c->d_n2_beta;
    lc->dyn.n2_yaw = c->d_n2_yaw;
    lc->dyn.nu = c->d_nu;
    lc->dyn.grid_n = c->d_grid_n;
    lc->dyn.q_beta = c->d_q_beta;
    lc->dyn.q_yaw = c->d_q_yaw;
    lc->dyn.r = c->d_r;
    lc->dyn.speed_min_m_s = c->d_speed_min_m_s;
    lc->dyn.speed_max_m_s = c->d_speed_max_m_s > 0 ? c->d_speed_max_m_s : vp->speed_max_m_s;
}
