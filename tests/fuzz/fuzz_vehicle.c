/* tests/fuzz/fuzz_vehicle.c: the vehicle file (dbw_cfg_vehicle_load,
 * src/config/dbw_cfg_vehicle.c, whose whole-struct check is
 * ctl_vehicle_validate) on any bytes, with the oracles of
 * fuzz_cfg_support.h; an accepted vehicle must also pass
 * ctl_vehicle_validate again (the loader ran it on the scratch copy). */
#include "config/dbw_cfg_vehicle.h"
#include "fuzz_cfg_support.h"

static dbw_status_t load(const char *path, void *out, struct dbw_error *err)
{
    return dbw_cfg_vehicle_load(path, out, err);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct ctl_vehicle_params v;
    if (fuzz_cfg_load(load, data, size, &v, sizeof v) != DBW_OK)
        return 0;
    struct dbw_error e;
    FUZZ_CHECK(ctl_vehicle_validate(&v, &e) == DBW_OK);
    fuzz_cfg_roundtrip(dbw_cfg_vehicle_schema(), load, &v, sizeof v);
    return 0;
}
