/* tests/fuzz/fuzz_plant_scenario.c: dbw-plant's scenario file
 * (dbw_plant_scn_load, hil/plant/dbw_plant_scn.c) on any bytes, with the
 * oracles of fuzz_cfg_support.h; an accepted scenario then builds the
 * emulator with the shipped vehicle (dbw_plant_create, as dbw-plant does)
 * and runs it for 200 steps of 1 ms (events at t = 0 fire: floods,
 * corruption, faults), draining its transmit and truth queues. */
#include "config/dbw_cfg_vehicle.h"
#include "fuzz_cfg_support.h"
#include "plant/dbw_plant.h"
#include "plant/dbw_plant_scn.h"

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
        fprintf(stderr, "fuzz_plant_scenario: %s (run from the repository's top)\n", e.msg);
        exit(2);
    }
    return 0;
}

static dbw_status_t load(const char *path, void *out, struct dbw_error *err)
{
    return dbw_plant_scn_load(path, out, err);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct dbw_plant_scenario s;
    if (fuzz_cfg_load(load, data, size, &s, sizeof s) != DBW_OK)
        return 0;
    fuzz_cfg_roundtrip(dbw_plant_scn_schema(), load, &s, sizeof s);
    struct dbw_plant *p = NULL;
    struct dbw_error e = {DBW_OK, ""};
    dbw_status_t st = dbw_plant_create(&veh, &s, 1, &p, &e);
    if (st != DBW_OK) {
        FUZZ_CHECK(p == NULL && e.msg[0] != 0);
        return 0;
    }
    for (int i = 0; i < 200; i++) {
        if (dbw_plant_tick(p) != DBW_OK)
            break;
        struct dbw_plant_tx tx;
        while (dbw_plant_tx_pop(p, &tx))
            ;
        struct dbw_plant_truth tr;
        while (dbw_plant_truth_pop(p, &tr))
            ;
    }
    dbw_plant_destroy(p);
    return 0;
}
