/* tests/fuzz/fuzz_cfg_support.h: the oracles shared by the INI loader
 * targets (fuzz_gw_config, fuzz_vehicle, fuzz_sim_scenario,
 * fuzz_plant_scenario). Each target loads the input with its module's own
 * loader (the memfd route of fuzz_support.h) and checks:
 *   - a refusal names the file (err.msg starts with its name), carries the
 *     returned status and leaves the caller's struct untouched (nothing
 *     half-applied);
 *   - an accepted file, printed by dbw_cfg_dump (what --dump / --check-config
 *     print), is accepted again by the same loader and gives back the same
 *     value for every key of the schema. */
#ifndef DBW_FUZZ_CFG_SUPPORT_H
#define DBW_FUZZ_CFG_SUPPORT_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/dbw_cfg.h"
#include "fuzz_support.h"

typedef dbw_status_t (*fuzz_load_fn)(const char *path, void *out, struct dbw_error *err);

/* Load data with load into out (size bytes, filled with a pattern first).
 * Returns the loader's status after checking the refusal oracles. */
static inline dbw_status_t fuzz_cfg_load(fuzz_load_fn load, const uint8_t *data, size_t n,
                                         void *out, size_t size)
{
    static struct fuzz_file f;
    const char *path = fuzz_file_set(&f, data, n);
    memset(out, 0x5A, size);
    unsigned char *before = malloc(size);
    FUZZ_CHECK(before != NULL);
    memcpy(before, out, size);
    struct dbw_error err = {DBW_OK, ""};
    dbw_status_t st = load(path, out, &err);
    if (st != DBW_OK) {
        FUZZ_CHECK(err.status == st);
        FUZZ_CHECK(strncmp(err.msg, path, strlen(path)) == 0);
        FUZZ_CHECK(memcmp(out, before, size) == 0);
    }
    free(before);
    return st;
}

/* loaded (from fuzz_cfg_load, accepted): dump, reload, compare key by key. */
static inline void fuzz_cfg_roundtrip(const struct dbw_cfg_schema *s, fuzz_load_fn load,
                                      const void *loaded, size_t size)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    FUZZ_CHECK(m != NULL);
    FUZZ_CHECK(dbw_cfg_dump(m, s, loaded) == DBW_OK);
    FUZZ_CHECK(fclose(m) == 0);
    static struct fuzz_file f2;
    const char *path = fuzz_file_set(&f2, (const uint8_t *)buf, len);
    void *again = calloc(1, size);
    FUZZ_CHECK(again != NULL);
    struct dbw_error err = {DBW_OK, ""};
    dbw_status_t st = load(path, again, &err);
    if (st != DBW_OK) {
        fprintf(stderr, "the dump of an accepted file is refused: %s\n---- dump:\n%s----\n",
                err.msg, buf);
        abort();
    }
    for (size_t i = 0; i < s->n_keys; i++) {
        const struct dbw_cfg_key *k = &s->keys[i];
        const char *a = (const char *)loaded + k->offset, *b = (const char *)again + k->offset;
        int same = k->type == DBW_CFG_STRING ? strcmp(a, b) == 0 : memcmp(a, b, k->size) == 0;
        if (!same) {
            fprintf(stderr, "[%s] %s differs after dump and reload\n---- dump:\n%s----\n",
                    k->section, k->key, buf);
            abort();
        }
    }
    free(again);
    free(buf);
}

#endif
