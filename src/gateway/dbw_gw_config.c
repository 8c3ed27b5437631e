/* dbw_gw_config.c: the daemon's configuration schema (see dbw_gw_config.h). */
#include "gateway/dbw_gw_config.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "estimation/dbw_est_cfg.h"
#include "sched/dbw_sched.h"

typedef struct dbw_gw_config C;

static const struct dbw_cfg_enum_name ctl_names[] = {{"lgpc", CTL_LOOP_LGPC},
                                                     {"essp", CTL_LOOP_ESSP},
                                                     {NULL, 0}};
static const struct dbw_cfg_enum_name traction_names[] = {
    {"throttle_brake", DBW_GW_TRACTION_THROTTLE_BRAKE}, {"speed", DBW_GW_TRACTION_SPEED}, {NULL, 0}};
static const struct dbw_cfg_enum_name rt_names[] = {{"auto", DBW_SCHED_RT_AUTO},
                                                    {"off", DBW_SCHED_RT_OFF},
                                                    {"require", DBW_SCHED_RT_REQUIRE},
                                                    {NULL, 0}};
static const struct dbw_cfg_enum_name lost_names[] = {{"ignore", DBW_GW_LOST_IGNORE},
                                                      {"stop", DBW_GW_LOST_STOP},
                                                      {"estop", DBW_GW_LOST_ESTOP},
                                                      {NULL, 0}};

#define KD(f, s, k, lo, hi, def, doc) DBW_CFG_KEY_DOUBLE(C, f, s, k, lo, hi, def, doc)
#define KI(f, s, k, lo, hi, def, doc) DBW_CFG_KEY_INT(C, f, s, k, lo, hi, def, doc)
#define KB(f, s, k, def, doc) DBW_CFG_KEY_BOOL(C, f, s, k, def, doc)
#define KS(f, s, k, minlen, def, doc) DBW_CFG_KEY_STRING(C, f, s, k, minlen, def, doc)

static const struct dbw_cfg_key keys[] = {
    KS(can_interface, "can", "interface", 1, "can0", "SocketCAN interface of the vehicle bus"),
    KS(vehicle_file, "vehicle", "file", 1, NULL, "vehicle file (relative: to this file)"),
    KS(path_file, "path", "file", 0, "", "initial path CSV x,y[,speed] (\"\" = none)"),
    KB(autostart, "run", "autostart", "false", "start RUNNING after init with the configured path"),
    KD(speed_m_s, "run", "speed_m_s", 0.1, 5.0, "1", "speed setpoint, m/s"),
    KS(run_log, "run", "run_log", 0, "", "J5: run log CSV written when stopped (\"\" = none)"),
    KI(run_log_samples, "run", "run_log_samples", 16, 200000, "12000",
       "run log ring (one sample per tau1 period)"),
    DBW_CFG_KEY_ENUM(C, controller, "control", "controller", ctl_names, "lgpc", "lgpc | essp"),
    KB(cascade, "control", "cascade", "false", "tau8 dynamic beta/yaw-rate GPC drives the steering"),
    KB(constrained, "control", "constrained", "true", "exact QP each sample"),
    KB(delay_comp, "control", "delay_comp", "false", "steering delay/lag in the prediction (lgpc)"),
    DBW_CFG_KEY_ENUM(C, traction, "control", "traction", traction_names, "throttle_brake",
                     "throttle_brake (level-2 speed loop, GW_THROTTLE_BRAKE_CMD) | speed "
                     "(level-1 setpoint, GW_SPEED_CMD)"),
    KD(kin_sample_s, "control", "kin_sample_s", 0.01, 1.0, "0.1", "kinematic model sample T, s"),
    KD(dyn_sample_s, "control", "dyn_sample_s", 0, 1, "0",
       "dynamic GPC sample, s (0 = the tau8 period; else a whole multiple of it)"),
    KD(redesign_tol_m_s, "control", "redesign_tol_m_s", 1e-3, 10, "0.1",
       "J2 redesign when the speed moved more, m/s"),
    KD(speed_min_m_s, "control", "speed_min_m_s", 0.01, 5, "0.2", "below: steering held, m/s"),
    KI(n2_y, "control", "n2_y", 1, CTL_HORIZON_MAX, "30", "LGPC N2 of yL"),
    KI(n2_theta, "control", "n2_theta", 0, CTL_HORIZON_MAX, "30", "LGPC N2 of theta"),
    KI(nu, "control", "nu", 1, CTL_HORIZON_MAX, "30", "LGPC Nu"),
    KD(q_y, "control", "q_y", 0, 1e6, "1", "LGPC weight of yL"),
    KD(q_theta, "control", "q_theta", 0, 1e6, "1", "LGPC weight of theta"),
    KD(r, "control", "r", 1e-6, 1e6, "10", "LGPC weight of d_delta"),
    KD(ld0_m, "control", "ld0_m", 0.1, 50, "2.5", "lookahead Ld0, m"),
    KD(k_lat, "control", "k_lat", 0, 100, "2", "lookahead growth per m of lateral error"),
    KD(ld_min_m, "control", "ld_min_m", 0.1, 50, "2.5", "lookahead lower bound, m"),
    KD(ld_max_m, "control", "ld_max_m", 0.1, 50, "6", "lookahead upper bound, m"),
    KI(essp_n2, "control", "essp_n2", 1, CTL_HORIZON_MAX, "30", "E-SSPC N2"),
    KI(essp_nu, "control", "essp_nu", 1, CTL_HORIZON_MAX, "30", "E-SSPC Nu"),
    KD(essp_r, "control", "essp_r", 1e-6, 1e6, "10", "E-SSPC weight of the input"),
    DBW_EST_CFG_KEYS(C, est, "estimation"),
    KD(safe_default_s, "supervisor", "safe_default_s", 0.02, 5, "0.1",
       "J6: safe default commands + DISABLE before the ENABLE edge, s"),
    KD(enable_timeout_s, "supervisor", "enable_timeout_s", 0.05, 10, "0.5",
       "J6: both PLCs enabled within, s"),
    KD(stop_timeout_s, "supervisor", "stop_timeout_s", 0.5, 120, "20", "longest stop, s"),
    KD(standstill_m_s, "supervisor", "standstill_m_s", 0.001, 1, "0.05", "stopped below, m/s"),
    KD(horizon_timeout_s, "supervisor", "horizon_timeout_s", 0.02, 2, "0.15",
       "tau8 stops commanding when the kinematic horizon is older, s"),
    KD(estimate_timeout_s, "supervisor", "estimate_timeout_s", 0.02, 2, "0.1",
       "tau1 stops when the estimate is older, s"),
    KD(input_grace_s, "supervisor", "input_grace_s", 0, 1, "0",
       "added to every input timeout (DBC DbwTimeoutMs, estimate, horizon, commands): 0 on the "
       "vehicle; > 0 only on hosts without timing guarantees (the TCG VM of the HIL tests)"),
    KI(control_fail_limit, "supervisor", "control_fail_limit", 1, 1000, "10",
       "consecutive failed tau1 steps -> safe stop"),
    DBW_CFG_KEY_ENUM(C, rt, "schedule", "rt", rt_names, "auto",
                     "auto (RT or degraded with a reason) | off | require"),
    KI(cpu, "schedule", "cpu", -2, 1023, "-2", "CPU of the RT threads (-2 last, -1 no pinning)"),
    KI(hard_miss_limit, "schedule", "hard_miss_limit", 0, 1000, "3",
       "consecutive misses of a hard task -> safe stop (0 off)"),
    KB(dds_enabled, "dds", "enabled", "false",
       "operator console over DDS (the daemon's operator thread owns the bridge)"),
    KI(dds_domain, "dds", "domain", 0, 232, "0", "DDS domain id"),
    KS(dds_config, "dds", "config", 0, "", "Cyclone DDS config URI(s) or XML (\"\" = $CYCLONEDDS_URI)"),
    KB(dds_security, "dds", "security", "true",
       "DDS Security (false must be set explicitly: logged and published as a warning event)"),
    KS(dds_identity_ca, "dds", "identity_ca", 0, "", "identity CA certificate, PEM"),
    KS(dds_identity_cert, "dds", "identity_cert", 0, "", "the vehicle's identity certificate, PEM"),
    KS(dds_private_key, "dds", "private_key", 0, "", "the vehicle's private key, PEM"),
    KS(dds_permissions_ca, "dds", "permissions_ca", 0, "", "permissions CA certificate, PEM"),
    KS(dds_governance, "dds", "governance", 0, "", "signed governance document (S/MIME)"),
    KS(dds_permissions, "dds", "permissions", 0, "", "signed permissions document (S/MIME)"),
    DBW_CFG_KEY_ENUM(C, lost_console, "dds", "lost_console", lost_names, "stop",
                     "console liveliness lost while running: ignore | stop | estop"),
    KD(dds_lease_s, "dds", "lease", 0.1, 30, "1", "liveliness lease of consoles and vehicle, s"),
};

static dbw_status_t check(const void *p, struct dbw_error *err)
{
    const C *c = p;
    struct dbw_error e;
    if (dbw_est_config_check(&c->est, &e) != DBW_OK)
        return dbw_error_set(err, DBW_E_RANGE, "[estimation] %s", e.msg);
    if (c->ld_min_m > c->ld0_m || c->ld0_m > c->ld_max_m)
        return dbw_error_set(err, DBW_E_RANGE,
                             "[control] lookahead: need ld_min_m <= ld0_m <= ld_max_m (%g, %g, %g)",
                             c->ld_min_m, c->ld0_m, c->ld_max_m);
    if (c->nu > (c->n2_y > c->n2_theta ? c->n2_y : c->n2_theta))
        return dbw_error_set(err, DBW_E_RANGE, "[control] nu = %d exceeds max(n2_y, n2_theta)", c->nu);
    if (c->dds_enabled && c->dds_security) {
        const char *f[6] = {c->dds_identity_ca, c->dds_identity_cert, c->dds_private_key,
                            c->dds_permissions_ca, c->dds_governance, c->dds_permissions};
        const char *k[6] = {"identity_ca", "identity_cert", "private_key", "permissions_ca", "governance",
                            "permissions"};
        for (int i = 0; i < 6; i++)
            if (!f[i][0])
                return dbw_error_set(err, DBW_E_RANGE,
                                     "[dds] security = true needs %s (or set security = false explicitly)", k[i]);
    }
    if (c->autostart && !c->path_file[0])
        return dbw_error_set(err, DBW_E_RANGE, "[run] autostart = true needs [path] file");
    return DBW_OK;
}

static const struct dbw_cfg_schema schema = {
    "dbw-gatewayd config", keys, sizeof keys / sizeof keys[0], sizeof(C), check,
};

const struct dbw_cfg_schema *dbw_gw_config_schema(void) { return &schema; }

dbw_status_t dbw_gw_config_load(const char *path, C *c, struct dbw_error *err)
{
    C tmp;
    memset(&tmp, 0, sizeof tmp);
    dbw_est_config_default(&tmp.est);
    dbw_status_t st = dbw_cfg_load(path, &schema, &tmp, err);
    if (st != DBW_OK)
        return st;
    const char *slash = strrchr(path, '/');
    if (slash)
        snprintf(tmp.dir, sizeof tmp.dir, "%.*s", (int)(slash - path), path);
    else
        snprintf(tmp.dir, sizeof tmp.dir, ".");
    *c = tmp;
    return DBW_OK;
}

dbw_status_t dbw_gw_config_set(C *c, const char *assignment, struct dbw_error *err)
{
    return dbw_cfg_apply_set(assignment, &schema, c, err);
}

void dbw_gw_config_resolve(const C *c, const char *name, char *out, size_t cap)
{
    if (name[0] == '/' || !c->dir[0])
        snprintf(out, cap, "%s", name);
    else
        snprintf(out, cap, "%s/%s", c->dir, name);
}

void dbw_gw_config_loop(const C *c, const struct ctl_vehicle_params *vp, double kin_period_s,
                        double dyn_period_s, double speed_period_s, struct ctl_loop_config *lc)
{
    ctl_loop_config_default(lc, vp);
    lc->controller = (enum ctl_loop_controller)c->controller;
    lc->cascade = c->cascade;
    lc->constrained = c->constrained;
    lc->delay_comp = c->delay_comp;
    lc->kin_period_s = kin_period_s;
    lc->kin_sample_s = c->kin_sample_s;
    lc->dyn_period_s = dyn_period_s;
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
    lc->essp.n2 = c->essp_n2;
    lc->essp.nu = c->essp_nu;
    lc->essp.r = c->essp_r;
    lc->dyn_sample_s = c->dyn_sample_s;
    ctl_dyn_config_default(&lc->dyn, vp, c->dyn_sample_s > 0 ? c->dyn_sample_s : dyn_period_s);
}
