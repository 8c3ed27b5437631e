/* dbw_gw_config.c: the daemon's configuration schema (see dbw_gw_config.h). */
#include "gateway/dbw_gw_config.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "estimation/dbw_est_cfg.h"
#include "operator/dbw_op_validate.h"
#include "sched/dbw_sched.h"

typedef struct dbw_gw_config C;

static const struct dbw_cfg_enum_name traction_names[] = {
    {"throttle_brake", DBW_GW_TRACTION_THROTTLE_BRAKE},
    {"speed", DBW_GW_TRACTION_SPEED},
    {NULL, 0}};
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
    DBW_CFG_CTL_KEYS(C, ctl),
    DBW_CFG_KEY_ENUM(C, traction, "control", "traction", traction_names, "throttle_brake",
                     "throttle_brake (level-2 speed loop, GW_THROTTLE_BRAKE_CMD) | speed "
                     "(level-1 setpoint, GW_SPEED_CMD)"),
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
    KS(dds_vehicle, "dds", "vehicle", 0, "",
       "this vehicle's name on a fleet's domain (topics rt/NAME/dbw/...; a letter, then letters, "
       "digits, single underscores; \"\" = the one vehicle of the domain, rt/dbw/...)"),
    KS(dds_config, "dds", "config", 0, "",
       "Cyclone DDS config URI(s) or XML (\"\" = $CYCLONEDDS_URI)"),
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
    KS(secoc_key, "secoc", "key", 0, "",
       "per-vehicle CAN key file (32 hex digits, mode 0600/0400) or cred:NAME; \"\" = the "
       "unauthenticated commands"),
    KS(secoc_state, "secoc", "state", 0, "",
       "freshness state file (the next epoch; a block is written at every start)"),
};

static dbw_status_t check(const void *p, struct dbw_error *err)
{
    const C *c = p;
    struct dbw_error e;
    if (dbw_est_config_check(&c->est, &e) != DBW_OK)
        return dbw_error_set(err, DBW_E_RANGE, "[estimation] %s", e.msg);
    dbw_status_t cst = dbw_cfg_ctl_check(&c->ctl, err);
    if (cst != DBW_OK)
        return cst;
    struct dbw_error ve = {0};
    if (dbw_op_validate_vehicle_name(c->dds_vehicle, &ve) != DBW_OK)
        return dbw_error_set(err, DBW_E_RANGE, "[dds] vehicle: %s", ve.msg);
    if (c->dds_enabled && c->dds_security) {
        const char *f[6] = {c->dds_identity_ca,    c->dds_identity_cert, c->dds_private_key,
                            c->dds_permissions_ca, c->dds_governance,    c->dds_permissions};
        const char *k[6] = {"identity_ca",    "identity_cert", "private_key",
                            "permissions_ca", "governance",    "permissions"};
        for (int i = 0; i < 6; i++)
            if (!f[i][0])
                return dbw_error_set(
                    err, DBW_E_RANGE,
                    "[dds] security = true needs %s (the DDS identity: the unit loads it "
                    "from /etc/dbw/dds with LoadCredential=, named cred:NAME here; "
                    "README \"DDS credentials\")",
                    k[i]);
    }
    if (c->secoc_key[0] && !c->secoc_state[0])
        return dbw_error_set(err, DBW_E_RANGE,
                             "[secoc] key needs [secoc] state (the freshness state file, e.g. "
                             "/var/lib/dbw/secoc-epoch: README \"Message authentication\")");
    if (c->autostart && !c->path_file[0])
        return dbw_error_set(err, DBW_E_RANGE, "[run] autostart = true needs [path] file");
    return DBW_OK;
}

static const struct dbw_cfg_schema schema = {
    "dbw-gatewayd config", keys, sizeof keys / sizeof keys[0], sizeof(C), check,
};

const struct dbw_cfg_schema *dbw_gw_config_schema(void)
{
    return &schema;
}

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

dbw_status_t dbw_gw_config_resolve_cred(const C *c, const char *key, const char *value,
                                        const char *cred_dir, char *out, size_t cap,
                                        struct dbw_error *err)
{
    static const char pfx[] = "cred:";
    char where[64]; /* "[dds] identity_ca", or the key as given when it names its section */
    snprintf(where, sizeof where, "%s%s", key[0] == '[' ? "" : "[dds] ", key);
    out[0] = '\0';
    if (strncmp(value, pfx, sizeof pfx - 1) != 0) {
        dbw_gw_config_resolve(c, value, out, cap);
        return DBW_OK;
    }
    const char *name = value + sizeof pfx - 1;
    if (!name[0] || strchr(name, '/'))
        return dbw_error_set(err, DBW_E_RANGE,
                             "%s = %s: a credential name is one file name, without '/'", where,
                             value);
    if (!cred_dir || !cred_dir[0])
        return dbw_error_set(
            err, DBW_E_RANGE,
            "%s = %s: $CREDENTIALS_DIRECTORY is not set (a cred: name is a systemd "
            "credential: dbw-gatewayd.service loads it with LoadCredential=%s:FILE; outside "
            "systemd name the file itself)",
            where, value, name);
    if (cred_dir[0] != '/')
        return dbw_error_set(err, DBW_E_RANGE,
                             "%s = %s: $CREDENTIALS_DIRECTORY = %s is not an absolute path", where,
                             value, cred_dir);
    int n = snprintf(out, cap, "%s/%s", cred_dir, name);
    if (n < 0 || (size_t)n >= cap) {
        out[0] = '\0';
        return dbw_error_set(err, DBW_E_RANGE,
                             "%s = %s: $CREDENTIALS_DIRECTORY/%s is longer than %zu bytes", where,
                             value, name, cap - 1);
    }
    return DBW_OK;
}

void dbw_gw_config_loop(const C *c, const struct ctl_vehicle_params *vp, double kin_period_s,
                        double dyn_period_s, double speed_period_s, struct ctl_loop_config *lc)
{
    dbw_cfg_ctl_to_loop(&c->ctl, vp, kin_period_s, dyn_period_s, speed_period_s, lc);
}
