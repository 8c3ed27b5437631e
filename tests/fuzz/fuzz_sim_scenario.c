/* tests/fuzz/fuzz_sim_scenario.c: dbw-sim's scenario file
 * (dbw_sim_scenario_load, src/sim/dbw_sim.c) on any bytes, with the oracles
 * of fuzz_cfg_support.h; an accepted scenario with a generated path
 * (rounded_rect, s_path) also has its path generated and written as
 * `dbw-sim --dump-path` does (dbw_sim_path_write), which must either work or
 * refuse with a reason. Not run: the closed loop (dbw_sim_run, ~50 ms and
 * more per input; its inputs are the vehicle file and the path, fuzzed by
 * fuzz_vehicle and fuzz_path) and type = csv (the file it names is read by
 * the path CSV parser of fuzz_path; relative names would resolve into
 * /proc/self/fd here). */
#include <math.h>

#include "fuzz_cfg_support.h"
#include "sim/dbw_sim.h"

static dbw_status_t load(const char *path, void *out, struct dbw_error *err)
{
    return dbw_sim_scenario_load(path, out, err);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct dbw_sim_scenario sc;
    if (fuzz_cfg_load(load, data, size, &sc, sizeof sc) != DBW_OK)
        return 0;
    fuzz_cfg_roundtrip(dbw_sim_schema(), load, &sc, sizeof sc);
    if (sc.path_type == DBW_SIM_PATH_CSV)
        return 0;
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    FUZZ_CHECK(m != NULL);
    struct dbw_error e = {DBW_OK, ""};
    dbw_status_t st = dbw_sim_path_write(&sc, m, &e);
    FUZZ_CHECK(fclose(m) == 0);
    if (st != DBW_OK)
        FUZZ_CHECK(e.status == st && e.msg[0] != 0);
    else
        FUZZ_CHECK(len > 0);
    free(buf);
    return 0;
}
