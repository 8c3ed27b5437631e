/* dbw_est_cfg.c: the [estimation] schema. See dbw_est_cfg.h. */
#include "estimation/dbw_est_cfg.h"

#include <stddef.h>

struct est_file {
    struct dbw_est_config est;
};

static const struct dbw_cfg_key est_keys[] = {
    DBW_EST_CFG_KEYS(struct est_file, est, "estimation"),
};

static dbw_status_t est_check(const void *cfg, struct dbw_error *err)
{
    return dbw_est_config_check(&((const struct est_file *)cfg)->est, err);
}

static const struct dbw_cfg_schema est_schema = {
    .name = "estimation config",
    .keys = est_keys,
    .n_keys = sizeof est_keys / sizeof est_keys[0],
    .struct_size = sizeof(struct est_file),
    .check = est_check,
};

const struct dbw_cfg_schema *dbw_est_cfg_schema(void)
{
    return &est_schema;
}
