/* dbw_gw_config.h: the configuration file of dbw-gatewayd (INI via dbw_cfg).
 *
 * Sections (every key, its range and default: `dbw-gatewayd --config F
 * --check-config` prints them; README "dbw-gatewayd"):
 *   [can]         interface
 *   [vehicle]     file (the vehicle file, required)
 *   [path]        file (CSV x,y[,speed]; optional initial path, "" = none)
 *   [run]         autostart speed_m_s run_log run_log_samples
 *   [control]     DBW_CFG_CTL_KEYS (config/dbw_cfg_ctl.h: controller cascade
 *                 constrained delay_comp kin_sample_s dyn_sample_s redesign_tol_m_s
 *                 speed_min_m_s) and the daemon's own traction
 *   [lookahead] [lgpc] [essp] [dynamic] [pure_pursuit] [stanley]
 *                 DBW_CFG_CTL_KEYS, the same sections and keys as dbw-sim's
 *                 scenarios (the task periods come from the task table)
 *   [estimation]  DBW_EST_CFG_KEYS (estimation/dbw_est_cfg.h)
 *   [supervisor]  safe_default_s enable_timeout_s stop_timeout_s standstill_m_s
 *                 horizon_timeout_s estimate_timeout_s input_grace_s control_fail_limit
 *   [schedule]    rt (auto|off|require) cpu hard_miss_limit
 *   [dds]         enabled domain config security identity_ca identity_cert private_key
 *                 permissions_ca governance permissions lost_console (ignore|stop|estop) lease
 * Relative file names are resolved against the config file's directory. A [dds]
 * file value "cred:NAME" names the systemd credential NAME (the unit's
 * LoadCredential=NAME:/etc/dbw/dds/...): the file $CREDENTIALS_DIRECTORY/NAME.
 * Unknown sections/keys, bad or out-of-range values: FILE:LINE reasons. */
#ifndef DBW_GW_CONFIG_H
#define DBW_GW_CONFIG_H

#include <stdbool.h>

#include "common/dbw_status.h"
#include "config/dbw_cfg.h"
#include "config/dbw_cfg_ctl.h"
#include "control/ctl.h"
#include "estimation/dbw_est.h"

#define DBW_GW_FILE_MAX 256

enum dbw_gw_traction { DBW_GW_TRACTION_THROTTLE_BRAKE = 0, DBW_GW_TRACTION_SPEED = 1 };
/* = enum dbw_op_lost_policy (operator/dbw_op_bridge.h) */
enum dbw_gw_lost_console { DBW_GW_LOST_IGNORE = 0, DBW_GW_LOST_STOP = 1, DBW_GW_LOST_ESTOP = 2 };

struct dbw_gw_config {
    char can_interface[16];
    char vehicle_file[DBW_GW_FILE_MAX];
    char path_file[DBW_GW_FILE_MAX];
    bool autostart;
    double speed_m_s;
    char run_log[DBW_GW_FILE_MAX];
    int run_log_samples;
    /* [control] [lookahead] [lgpc] [essp] [dynamic] [pure_pursuit] [stanley]:
     * the controller keys shared with dbw-sim (config/dbw_cfg_ctl.h) */
    struct dbw_cfg_ctl ctl;
    int traction; /* [control] traction: enum dbw_gw_traction */
    struct dbw_est_config est;
    double safe_default_s, enable_timeout_s, stop_timeout_s, standstill_m_s;
    double horizon_timeout_s, estimate_timeout_s, input_grace_s;
    int control_fail_limit;
    int rt; /* enum dbw_sched_rt */
    int cpu;
    int hard_miss_limit;
    bool dds_enabled;
    int dds_domain;
    char dds_vehicle[32]; /* DBW_OP_VEHICLE_LEN */
    char dds_config[1024];
    bool dds_security;
    char dds_identity_ca[DBW_GW_FILE_MAX], dds_identity_cert[DBW_GW_FILE_MAX],
        dds_private_key[DBW_GW_FILE_MAX];
    char dds_permissions_ca[DBW_GW_FILE_MAX], dds_governance[DBW_GW_FILE_MAX],
        dds_permissions[DBW_GW_FILE_MAX];
    int lost_console; /* enum dbw_gw_lost_console */
    double dds_lease_s;
    /* [secoc] (issue 16): authenticated commands; key "" = off */
    char secoc_key[DBW_GW_FILE_MAX], secoc_state[DBW_GW_FILE_MAX];
    /* not a key: set by --check-config, whose dbw_gw_create validates the key
     * and the freshness state without writing the state */
    bool check_only;
    /* not in the file: the directory of the file (for relative names) */
    char dir[DBW_GW_FILE_MAX];
};

const struct dbw_cfg_schema *dbw_gw_config_schema(void);

/* Defaults, then the file at path (dbw_cfg_load: FILE:LINE reasons). */
dbw_status_t dbw_gw_config_load(const char *path, struct dbw_gw_config *c, struct dbw_error *err);
/* --set section.key=value on a loaded config. */
dbw_status_t dbw_gw_config_set(struct dbw_gw_config *c, const char *assignment,
                               struct dbw_error *err);
/* name resolved against c->dir when relative (out gets cap bytes). */
void dbw_gw_config_resolve(const struct dbw_gw_config *c, const char *name, char *out, size_t cap);
/* A [dds] credential file value of key `key`: "cred:NAME" -> cred_dir/NAME
 * (cred_dir: $CREDENTIALS_DIRECTORY as systemd sets it; NULL or "" = unset);
 * anything else as dbw_gw_config_resolve. DBW_E_RANGE naming the key and the
 * value when NAME is empty or holds '/', when cred_dir is unset or relative,
 * or when the result does not fit in cap bytes; out is then "". */
dbw_status_t dbw_gw_config_resolve_cred(const struct dbw_gw_config *c, const char *key,
                                        const char *value, const char *cred_dir, char *out,
                                        size_t cap, struct dbw_error *err);
/* The loop configuration for vehicle vp with the task periods of the table
 * (kin_period_s = tau1's, dyn = tau8's, speed = tau9's). */
void dbw_gw_config_loop(const struct dbw_gw_config *c, const struct ctl_vehicle_params *vp,
                        double kin_period_s, double dyn_period_s, double speed_period_s,
                        struct ctl_loop_config *lc);

#endif
