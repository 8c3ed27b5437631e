/* test_gw_law.c: J2's double-buffered control law: a redesign running
 * concurrently with tau1's reads never yields a torn law, and a failed design
 * publishes nothing. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"
#include "gateway/dbw_gw_law.h"

static pthread_mutex_t mtx = PTHREAD_MUTEX_INITIALIZER;
static atomic_int lock_calls;

static dbw_status_t lock_cb(void *ctx, bool lock, struct dbw_error *err)
{
    (void)ctx;
    (void)err;
    atomic_fetch_add(&lock_calls, 1);
    return (lock ? pthread_mutex_lock(&mtx) : pthread_mutex_unlock(&mtx)) == 0 ? DBW_OK
                                                                               : DBW_E_INTERNAL;
}

struct fixture {
    struct ctl_vehicle_params vp;
    struct ctl_path *path;
    struct ctl_kin_stage *kin;
    struct dbw_gw_law law;
    atomic_int writer_done;
    long reads, copies, torn;
};

static void make(struct fixture *f)
{
    struct dbw_error e;
    memset(f, 0, sizeof *f);
    assert_status_err(dbw_cfg_vehicle_load("src/control/params/minibaja.ini", &f->vp, &e), DBW_OK,
                      &e);
    struct ctl_waypoint wp[3] = {{0, 0, 0}, {10, 0, 0}, {20, 2, 0}};
    assert_status_err(ctl_path_create(wp, 3, 0, NULL, &f->path, &e), DBW_OK, &e);
    struct ctl_loop_config lc;
    ctl_loop_config_default(&lc, &f->vp);
    assert_status_err(ctl_kin_stage_create(&lc, &f->vp, f->path, 1.0, &f->kin, &e), DBW_OK, &e);
    struct ctl_lgpc_config cfg;
    assert_status_err(ctl_kin_stage_lgpc_config(f->kin, &cfg, &e), DBW_OK, &e);
    assert_status_err(dbw_gw_law_init(&f->law, &cfg, 1.0, lock_cb, NULL, &e), DBW_OK, &e);
}

static void unmake(struct fixture *f)
{
    dbw_gw_law_destroy(&f->law);
    ctl_kin_stage_destroy(f->kin);
    ctl_path_destroy(f->path);
}

#define DESIGNS 150

static void *writer(void *arg)
{
    struct fixture *f = arg;
    struct dbw_error e;
    for (int i = 0; i < DESIGNS; i++) {
        double v = 0.3 + 0.02 * (i % 100); /* 0.3 .. 2.28 m/s: every law differs */
        if (dbw_gw_law_redesign(&f->law, v, &e) != DBW_OK)
            fail_msg("redesign %d: %s", i, e.msg);
    }
    atomic_store(&f->writer_done, 1);
    return NULL;
}

static void *reader(void *arg)
{
    struct fixture *f = arg;
    struct ctl_lgpc_law *mine = ctl_lgpc_law_create();
    uint64_t seen = 0;
    struct dbw_error e;
    while (!atomic_load(&f->writer_done) || f->reads < 10) {
        struct dbw_gw_law_slot stamp;
        /* as tau1: install into the stage when a new version is published */
        bool copied = false;
        if (dbw_gw_law_fetch(&f->law, f->kin, &seen, &copied, &stamp, &e) != DBW_OK)
            fail_msg("fetch: %s", e.msg);
        if (copied) {
            f->copies++;
            if (ctl_kin_stage_design_speed(f->kin) != stamp.speed_m_s)
                f->torn++;
        }
        /* and a raw copy checked against the stamp it was published with */
        assert_status_err(dbw_gw_law_copy_active(&f->law, mine, &stamp, &e), DBW_OK, &e);
        if (ctl_lgpc_law_speed(mine) != stamp.speed_m_s ||
            dbw_gw_law_checksum(mine) != stamp.checksum)
            f->torn++;
        f->reads++;
    }
    ctl_lgpc_law_destroy(mine);
    return NULL;
}

static void concurrent_redesign_never_tears(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    atomic_store(&lock_calls, 0);
    pthread_t w, r;
    assert_int_equal(pthread_create(&r, NULL, reader, &f), 0);
    assert_int_equal(pthread_create(&w, NULL, writer, &f), 0);
    pthread_join(w, NULL);
    pthread_join(r, NULL);
    print_message("# %ld reads, %ld installs of new laws, %d lock calls, %llu designs\n", f.reads,
                  f.copies, atomic_load(&lock_calls), (unsigned long long)f.law.designs);
    assert_int_equal(f.torn, 0);
    assert_int_equal(f.law.designs, DESIGNS);
    assert_int_equal(f.law.version, DESIGNS + 1);
    assert_true(f.copies >= 1);
    /* the stage ends with the last published law */
    uint64_t seen = 0;
    bool copied;
    struct dbw_gw_law_slot st;
    struct dbw_error e;
    assert_status_err(dbw_gw_law_fetch(&f.law, f.kin, &seen, &copied, &st, &e), DBW_OK, &e);
    assert_true(copied);
    assert_near_lt(ctl_kin_stage_design_speed(f.kin), (0.3 + 0.02 * ((DESIGNS - 1) % 100)), 1e-12);
    unmake(&f);
}

static void control_check_detects_a_torn_copy(void **state)
{
    (void)state;
    /* the invariant the reader checks is sensitive: a law of one speed with
     * the stamp of another fails it */
    struct fixture f;
    make(&f);
    struct dbw_error e;
    struct ctl_lgpc_law *a = ctl_lgpc_law_create();
    struct ctl_lgpc_config cfg;
    ctl_kin_stage_lgpc_config(f.kin, &cfg, &e);
    assert_status_err(ctl_lgpc_law_design(a, &cfg, 2.0, &e), DBW_OK, &e);
    struct dbw_gw_law_slot stamp;
    struct ctl_lgpc_law *b = ctl_lgpc_law_create();
    assert_status_err(dbw_gw_law_copy_active(&f.law, b, &stamp, &e), DBW_OK, &e);
    assert_true(dbw_gw_law_checksum(a) != stamp.checksum);
    assert_true(dbw_gw_law_checksum(b) == stamp.checksum);
    ctl_lgpc_law_destroy(a);
    ctl_lgpc_law_destroy(b);
    unmake(&f);
}

static void failed_design_publishes_nothing(void **state)
{
    (void)state;
    struct fixture f;
    make(&f);
    struct dbw_error e;
    uint64_t v0 = f.law.version;
    assert_int_not_equal(dbw_gw_law_redesign(&f.law, -1.0, &e), DBW_OK);
    assert_non_null(strstr(e.msg, "design speed"));
    assert_int_equal(f.law.version, v0);
    assert_int_equal(f.law.failures, 1);
    uint64_t seen = v0;
    bool copied = true;
    assert_status_err(dbw_gw_law_fetch(&f.law, f.kin, &seen, &copied, NULL, &e), DBW_OK, &e);
    assert_false(copied);
    unmake(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(concurrent_redesign_never_tears),
        cmocka_unit_test(control_check_detects_a_torn_copy),
        cmocka_unit_test(failed_design_publishes_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
