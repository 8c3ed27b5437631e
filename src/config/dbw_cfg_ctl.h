/* dbw_cfg_ctl.h: the controller keys, one table for every file that selects
 * and tunes the control library's loop (dbw-sim scenarios, dbw-gatewayd's
 * config). Adding a controller = its fields here, its sections in
 * DBW_CFG_CTL_KEYS, its check in dbw_cfg_ctl_check and its copy in
 * dbw_cfg_ctl_to_loop; both programs pick it up.
 *
 *   DBW_CFG_CTL_KEYS(T, m)
 * expands to the table entries for the struct dbw_cfg_ctl member m of the
 * caller's struct T (put it inside a struct dbw_cfg_key array; the caller may
 * add keys of its own to the same sections, e.g. dbw-sim's task periods or
 * the daemon's [control] traction), and call dbw_cfg_ctl_check(&cfg.m, err)
 * from the schema's check. Sections and keys (defaults = ctl_loop_config_default):
 *   [control]      controller (lgpc | essp | pure_pursuit | stanley | mpc)
 *                  cascade
 *                  constrained delay_comp kin_sample_s dyn_sample_s
 *                  redesign_tol_m_s speed_min_m_s
 *   [lookahead]    ld0_m k_lat ld_min_m ld_max_m         (LGPC / E-SSPC approach)
 *   [lgpc]         n2_y n2_theta nu q_y q_theta r qp_warm
 *   [essp]         n2 nu q_x q_y q_theta r
 *   [dynamic]      n2_beta n2_yaw nu grid_n q_beta q_yaw r speed_min_m_s speed_max_m_s
 *   [pure_pursuit] k_v ld0_m ld_min_m ld_max_m
 *   [stanley]      k k_heading v0_m_s
 *   [mpc]          n2 nu sample_s horizon_m q_y q_psi term_factor r_ff r_du
 *                  iterations drive_model rate_on_actual lat_accel_max_m_s2 */
#ifndef DBW_CFG_CTL_H
#define DBW_CFG_CTL_H

#include <stdbool.h>

#include "common/dbw_status.h"
#include "config/dbw_cfg.h"
#include "control/ctl.h"

#ifdef __cplusplus
extern "C" {
#endif

struct dbw_cfg_ctl {
    /* [control] */
    int controller; /* enum ctl_loop_controller */
    bool cascade, constrained, delay_comp;
    double kin_sample_s, dyn_sample_s, redesign_tol_m_s, speed_min_m_s;
    /* [lookahead] */
    double ld0_m, k_lat, ld_min_m, ld_max_m;
    /* [lgpc] */
    int n2_y, n2_theta, nu;
    double q_y, q_theta, r;
    int qp_warm; /* enum ctl_qp_warm */
    /* [essp] */
    int e_n2, e_nu;
    double e_q_x, e_q_y, e_q_theta, e_r;
    /* [dynamic] */
    int d_n2_beta, d_n2_yaw, d_nu, d_grid_n;
    double d_q_beta, d_q_yaw, d_r, d_speed_min_m_s, d_speed_max_m_s;
    /* [pure_pursuit] */
    double pp_k_v_s, pp_ld0_m, pp_ld_min_m, pp_ld_max_m;
    /* [stanley] */
    double st_k, st_k_heading, st_v0_m_s;
    /* [mpc] */
    int p_n2, p_nu, p_iterations;
    bool p_drive_model, p_rate_on_actual;
    double p_sample_s, p_horizon_m, p_q_y, p_q_psi, p_term_factor, p_r_ff, p_r_du,
        p_lat_accel_max_m_s2;
};

/* Names of the [control] controller key ({NULL, 0}-terminated). */
extern const struct dbw_cfg_enum_name dbw_cfg_ctl_names[];
/* Names of the [lgpc] qp_warm key (enum ctl_qp_warm; {NULL, 0}-terminated). */
extern const struct dbw_cfg_enum_name dbw_cfg_ctl_qp_warm_names[];

#define DBW_CFG_CTL_D_(T, m, f, sec, k, lo, hi, def, doc)                                          \
    DBW_CFG_KEY_DOUBLE(T, m.f, sec, k, lo, hi, def, doc)
#define DBW_CFG_CTL_I_(T, m, f, sec, k, lo, hi, def, doc)                                          \
    DBW_CFG_KEY_INT(T, m.f, sec, k, lo, hi, def, doc)

#define DBW_CFG_CTL_KEYS(T, m)                                                                     \
    DBW_CFG_KEY_ENUM(T, m.controller, "control", "controller", dbw_cfg_ctl_names, "lgpc",          \
                     "kinematic controller: lgpc | essp | pure_pursuit | stanley | mpc"),          \
        DBW_CFG_KEY_BOOL(T, m.cascade, "control", "cascade", "false",                              \
                         "dynamic beta/yaw-rate GPC (tau8) drives the steering"),                  \
        DBW_CFG_KEY_BOOL(T, m.constrained, "control", "constrained", "true",                       \
                         "exact QP with the steering limits (lgpc, essp)"),                        \
        DBW_CFG_KEY_BOOL(T, m.delay_comp, "control", "delay_comp", "false",                        \
                         "steering delay/lag compensation (lgpc only)"),                           \
        DBW_CFG_CTL_D_(T, m, kin_sample_s, "control", "kin_sample_s", 0.001, 1, "0.1",             \
                       "kinematic model sample T, s"),                                             \
        DBW_CFG_CTL_D_(T, m, dyn_sample_s, "control", "dyn_sample_s", 0, 1, "0",                   \
                       "dynamic GPC sample, a whole multiple of the tau8 period (0: = it), s"),    \
        DBW_CFG_CTL_D_(T, m, redesign_tol_m_s, "control", "redesign_tol_m_s", 1e-3, 10, "0.1",     \
                       "LGPC law redesign when the speed moved more, m/s"),                        \
        DBW_CFG_CTL_D_(T, m, speed_min_m_s, "control", "speed_min_m_s", 1e-3, 10, "0.2",           \
                       "below: kinematic command held, m/s"),                                      \
        DBW_CFG_CTL_D_(T, m, ld0_m, "lookahead", "ld0_m", 0, 1000, "2.5",                          \
                       "Ld = clamp(ld0 + k_lat |e|, min, max), m"),                                \
        DBW_CFG_CTL_D_(T, m, k_lat, "lookahead", "k_lat", 0, 100, "2.0",                           \
                       "lookahead growth per m of lateral error"),                                 \
        DBW_CFG_CTL_D_(T, m, ld_min_m, "lookahead", "ld_min_m", 0.01, 1000, "2.5", "m"),           \
        DBW_CFG_CTL_D_(T, m, ld_max_m, "lookahead", "ld_max_m", 0.01, 1000, "6.0", "m"),           \
        DBW_CFG_CTL_I_(T, m, n2_y, "lgpc", "n2_y", 1, CTL_HORIZON_MAX, "30", "N2yL"),              \
        DBW_CFG_CTL_I_(T, m, n2_theta, "lgpc", "n2_theta", 0, CTL_HORIZON_MAX, "30", "N2theta"),   \
        DBW_CFG_CTL_I_(T, m, nu, "lgpc", "nu", 1, CTL_HORIZON_MAX, "30", "Nu"),                    \
        DBW_CFG_CTL_D_(T, m, q_y, "lgpc", "q_y", 0, 1e6, "1", "Qb weight of yL"),                  \
        DBW_CFG_CTL_D_(T, m, q_theta, "lgpc", "q_theta", 0, 1e6, "1", "Qb weight of theta"),       \
        DBW_CFG_CTL_D_(T, m, r, "lgpc", "r", 1e-6, 1e8, "10", "Rb weight of d_delta^2"),           \
        DBW_CFG_KEY_ENUM(T, m.qp_warm, "lgpc", "qp_warm", dbw_cfg_ctl_qp_warm_names, "same",       \
                         "start of the constrained QP: same (previous active set) | shift | off"), \
        DBW_CFG_CTL_I_(T, m, e_n2, "essp", "n2", 1, CTL_HORIZON_MAX, "30", "E-SSPC N2"),           \
        DBW_CFG_CTL_I_(T, m, e_nu, "essp", "nu", 1, CTL_HORIZON_MAX, "30", "E-SSPC Nu"),           \
        DBW_CFG_CTL_D_(T, m, e_q_x, "essp", "q_x", 0, 1e6, "1", "Qa weight of x~"),                \
        DBW_CFG_CTL_D_(T, m, e_q_y, "essp", "q_y", 0, 1e6, "1", "Qa weight of y~"),                \
        DBW_CFG_CTL_D_(T, m, e_q_theta, "essp", "q_theta", 0, 1e6, "1", "Qa weight of theta~"),    \
        DBW_CFG_CTL_D_(T, m, e_r, "essp", "r", 1e-6, 1e8, "10", "Ra weight of u~^2"),              \
        DBW_CFG_CTL_I_(T, m, d_n2_beta, "dynamic", "n2_beta", 1, CTL_HORIZON_MAX, "10", "N2beta"), \
        DBW_CFG_CTL_I_(T, m, d_n2_yaw, "dynamic", "n2_yaw", 1, CTL_HORIZON_MAX, "10",              \
                       "N2 yaw rate"),                                                             \
        DBW_CFG_CTL_I_(T, m, d_nu, "dynamic", "nu", 1, CTL_HORIZON_MAX, "10", "Nu"),               \
        DBW_CFG_CTL_I_(T, m, d_grid_n, "dynamic", "grid_n", 1, CTL_DYN_GRID_MAX, "16",             \
                       "speed grid points"),                                                       \
        DBW_CFG_CTL_D_(T, m, d_q_beta, "dynamic", "q_beta", 0, 1e6, "1", "Q weight of beta"),      \
        DBW_CFG_CTL_D_(T, m, d_q_yaw, "dynamic", "q_yaw", 0, 1e6, "1", "Q weight of yaw rate"),    \
        DBW_CFG_CTL_D_(T, m, d_r, "dynamic", "r", 1e-6, 1e8, "0.5", "R weight"),                   \
        DBW_CFG_CTL_D_(T, m, d_speed_min_m_s, "dynamic", "speed_min_m_s", 0.1, 60, "3",            \
                       "grid bottom, m/s"),                                                        \
        DBW_CFG_CTL_D_(T, m, d_speed_max_m_s, "dynamic", "speed_max_m_s", -1, 60, "-1",            \
                       "grid top, m/s (< 0: the vehicle's top speed)"),                            \
        DBW_CFG_CTL_D_(T, m, pp_k_v_s, "pure_pursuit", "k_v", 0, 10, "0.1",                        \
                       "Ld = clamp(k_v v + ld0_m, ld_min_m, ld_max_m): growth per m/s, s"),        \
        DBW_CFG_CTL_D_(T, m, pp_ld0_m, "pure_pursuit", "ld0_m", 0.01, 100, "2.0",                  \
                       "lookahead at standstill, m"),                                              \
        DBW_CFG_CTL_D_(T, m, pp_ld_min_m, "pure_pursuit", "ld_min_m", 0.01, 100, "1.0", "m"),      \
        DBW_CFG_CTL_D_(T, m, pp_ld_max_m, "pure_pursuit", "ld_max_m", 0.01, 100, "20.0", "m"),     \
        DBW_CFG_CTL_D_(T, m, st_k, "stanley", "k", 1e-6, 100, "0.5",                               \
                       "cross-track gain of atan(k e / (v + v0)), 1/s"),                           \
        DBW_CFG_CTL_D_(T, m, st_k_heading, "stanley", "k_heading", 1e-6, 100, "1",                 \
                       "heading-error gain, -"),                                                   \
        DBW_CFG_CTL_D_(T, m, st_v0_m_s, "stanley", "v0_m_s", 0, 100, "0",                          \
                       "softening speed of the cross-track term, m/s"),                            \
        DBW_CFG_CTL_I_(T, m, p_n2, "mpc", "n2", 1, CTL_HORIZON_MAX, "50", "prediction steps"),     \
        DBW_CFG_CTL_I_(T, m, p_nu, "mpc", "nu", 1, CTL_HORIZON_MAX, "25",                          \
                       "free moves (u held after), <= n2"),                                        \
        DBW_CFG_CTL_D_(T, m, p_sample_s, "mpc", "sample_s", 0.001, 1, "0.1",                       \
                       "model sample T (minimum), >= the tau1 period, s"),                         \
        DBW_CFG_CTL_D_(T, m, p_horizon_m, "mpc", "horizon_m", 0, 1000, "0",                        \
                       "> 0: T stretched to max(sample_s, horizon_m / (n2 v)), m"),                \
        DBW_CFG_CTL_D_(T, m, p_q_y, "mpc", "q_y", 0, 1e6, "1", "weight of e_y^2, 1/m^2"),          \
        DBW_CFG_CTL_D_(T, m, p_q_psi, "mpc", "q_psi", 0, 1e6, "1.5",                               \
                       "weight of (e_psi + delta_ff)^2, 1/rad^2"),                                 \
        DBW_CFG_CTL_D_(T, m, p_term_factor, "mpc", "term_factor", 1, 1e6, "1",                     \
                       "last step's weights times this"),                                          \
        DBW_CFG_CTL_D_(T, m, p_r_ff, "mpc", "r_ff", 0, 1e8, "0.3", "weight of (u - delta_ff)^2"),  \
        DBW_CFG_CTL_D_(T, m, p_r_du, "mpc", "r_du", 1e-9, 1e8, "200",                              \
                       "weight of command increments^2"),                                          \
        DBW_CFG_CTL_I_(T, m, p_iterations, "mpc", "iterations", 1, 5, "1",                         \
                       "linearisations per sample"),                                               \
        DBW_CFG_KEY_BOOL(T, m.p_drive_model, "mpc", "drive_model", "true",                         \
                         "steering delay and lag in the model"),                                   \
        DBW_CFG_KEY_BOOL(T, m.p_rate_on_actual, "mpc", "rate_on_actual", "true",                   \
                         "rate limit on the modelled actual steering, not on the command"),        \
        DBW_CFG_CTL_D_(                                                                            \
            T, m, p_lat_accel_max_m_s2, "mpc", "lat_accel_max_m_s2", 0, 100, "5",                  \
            "|u| <= asin(a L / v^2): lateral acceleration bound of the plan (0: none), "           \
            "m/s^2")

/* Consistency across the keys (ranges are the table's): lookahead ld_min_m
 * <= ld_max_m and ld0_m <= ld_max_m, lgpc nu <= max(n2_y, n2_theta) and not
 * both weights 0, essp nu <= n2, delay_comp only with lgpc, the pure-pursuit
 * and Stanley configs (ctl_pursuit_check, ctl_stanley_check), mpc nu <= n2
 * (its sample against the tau1 period is checked by ctl_pmpc_create). DBW_E_RANGE
 * with "[section] key ..." reasons. Pure. */
dbw_status_t dbw_cfg_ctl_check(const struct dbw_cfg_ctl *c, struct dbw_error *err);

/* The loop configuration for vehicle vp with the task periods (kin = tau1,
 * dyn = tau8, speed = tau9): ctl_loop_config_default, then every key of c.
 * Pure. */
void dbw_cfg_ctl_to_loop(const struct dbw_cfg_ctl *c, const struct ctl_vehicle_params *vp,
                         double kin_period_s, double dyn_period_s, double speed_period_s,
                         struct ctl_loop_config *lc);

/* The config name of a controller ("lgpc", "essp", "pure_pursuit",
 * "stanley", "mpc"; "?" for another value). */
const char *dbw_cfg_ctl_name(int controller);

#ifdef __cplusplus
}
#endif

#endif
