/* tests/fuzz/fuzz_gw_config.c: dbw-gatewayd's configuration file
 * (dbw_gw_config_load, src/gateway/dbw_gw_config.c) on any bytes, with the
 * oracles of fuzz_cfg_support.h; an accepted file also goes through
 * dbw_gw_config_loop (the loop configuration the daemon builds from it) with
 * the shipped vehicle file. */
#include "config/dbw_cfg_vehicle.h"
#include "fuzz_cfg_support.h"
#include "gateway/dbw_gw_config.h"

#ifndef DBW_FUZZ_VEHICLE
#define DBW_FUZZ_VEHICLE "src/control/params/minibaja.ini"
#endif

static struct ctl_vehicle_params veh;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    struct dbw_error e;
    if (dbw_cfg_vehicle_load(DBW_FUZZ_VEHICLE, &veh, &e) != DBW_OK) {
        fprintf(stderr, "fuzz_gw_config: %s (run from the repository's top)\n", e.msg);
        exit(2);
    }
    return 0;
}

static dbw_status_t load(const char *path, void *out, struct dbw_error *err)
{
    return dbw_gw_config_load(path, out, err);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct dbw_gw_config c;
    if (fuzz_cfg_load(load, data, size, &c, sizeof c) != DBW_OK)
        return 0;
    fuzz_cfg_roundtrip(dbw_gw_config_schema(), load, &c, sizeof c);
    struct ctl_loop_config lc;
    dbw_gw_config_loop(&c, &veh, 0.05, 0.01, 0.02, &lc);
    return 0;
}
