/* test_plant_core.c: the emulator core (hil/plant/dbw_plant.c) fed with
 * frames encoded by the real codec (injected, no socket): the bad-frame
 * policy (one bad frame dropped and counted, the car keeps driving; a burst
 * disengages with E2E_ERROR, a second sender with SENDER_CONFLICT; nothing
 * rejected reaches the actuator), reports carry the state, runs are
 * deterministic for a seed, the open-loop vehicle turns as the bicycle model
 * says; and the scenario file's errors name file, line and key. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "can/dbw_can_auth.h"
#include "can/dbw_can_codec.h"
#include "plant/dbw_plant.h"
#include "plant/dbw_plant_plc.h"

static struct ctl_vehicle_params minibaja(void)
{
    struct ctl_vehicle_params v = {.mass_kg = 250,
                                   .yaw_inertia_kg_m2 = 100,
                                   .cg_to_front_m = 0.9,
                                   .cg_to_rear_m = 0.7,
                                   .cornering_front_n_rad = 12000,
                                   .cornering_rear_n_rad = 17902,
                                   .kin_length_m = 1.6,
                                   .tire_mu = 0.8,
                                   .steer_max_rad = 0.5,
                                   .steer_rate_max_rad_s = 0.4,
                                   .steer_lag_s = 0.25,
                                   .steer_delay_s = 0.04,
                                   .speed_max_m_s = 2.77,
                                   .accel_max_m_s2 = 1.0,
                                   .decel_max_m_s2 = 2.5,
                                   .jerk_max_m_s3 = 2.0,
                                   .drive_force_max_n = 800,
                                   .brake_force_max_n = 1800,
                                   .traction_lag_s = 0.3,
                                   .rolling_resist_n = 100};
    return v;
}

struct gw {
    struct dbw_can_tx tx;
    struct dbw_can_rx rx;         /* decodes the plant's reports */
    struct dbw_plant_truth truth; /* last truth row */
    struct minibaja_steering_report_t steer_rep;
    int have_steer_rep;
    int keep_tx;               /* leave frames queued (determinism test) */
    struct dbw_can_auth *auth; /* authenticated commands (gw_authenticate) */
};

static void gw_init(struct gw *g)
{
    memset(g, 0, sizeof *g);
    dbw_can_tx_init(&g->tx);
    dbw_can_rx_init(&g->rx);
}

static void gw_set(const struct dbw_can_msg_desc *d, void *m, const char *name, double v)
{
    int i = dbw_can_signal_index(d, name);
    assert_true(i >= 0);
    assert_status(d->signals[i].set(m, v), DBW_OK);
}

static struct can_frame gw_frame(struct gw *g, size_t idx, const char *n1, double v1,
                                 const char *n2, double v2)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(idx);
    if (g->auth && !d->secoc) {
        char twin[64];
        snprintf(twin, sizeof twin, "%s_AUTH", d->name);
        d = dbw_can_msg_by_name(twin);
        assert_non_null(d);
    }
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    if (n1)
        gw_set(d, &m, n1, v1);
    if (n2)
        gw_set(d, &m, n2, v2);
    struct can_frame f;
    assert_status(dbw_can_encode(d, &m, &g->tx, &f, NULL), DBW_OK);
    return f;
}

/* run one ms of the gateway's schedule at plant time t (ms): heartbeat every
 * 100 ms, system command (req) and steering + throttle/brake every 20 ms */
static void gw_ms(struct gw *g, struct dbw_plant *p, int t, int req, double angle, double thr,
                  int send_cmds)
{
    if (g->auth && t % 200 == 0) {
        uint32_t low = 0;
        assert_status(dbw_can_auth_next_epoch(g->auth, &low, NULL), DBW_OK);
        struct can_frame f = gw_frame(g, MINIBAJA_IDX_GW_AUTH_SYNC, "EPOCH", low, NULL, 0);
        dbw_plant_on_frame(p, &f);
    }
    if (t % 100 == 0) {
        struct can_frame f = gw_frame(g, MINIBAJA_IDX_GW_HEARTBEAT, "STATE", 2, "CONTROL_MODE", 2);
        dbw_plant_on_frame(p, &f);
    }
    if (t % 20 == 0) {
        struct can_frame f = gw_frame(g, MINIBAJA_IDX_GW_SYSTEM_CMD, "REQUEST", req, NULL, 0);
        dbw_plant_on_frame(p, &f);
        if (send_cmds) {
            f = gw_frame(g, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", angle, NULL, 0);
            dbw_plant_on_frame(p, &f);
            f = gw_frame(g, MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD, "THROTTLE", thr, "BRAKE", 0.0);
            dbw_plant_on_frame(p, &f);
        }
    }
    assert_status(dbw_plant_tick(p), DBW_OK);
    if (g->keep_tx)
        return;
    struct dbw_plant_tx tx;
    while (dbw_plant_tx_pop(p, &tx)) {
        dbw_can_any_msg m;
        if (tx.frame.can_id != MINIBAJA_STEERING_REPORT_FRAME_ID)
            continue;
        assert_int_equal(dbw_can_decode(&g->rx, &tx.frame, (dbw_time_ns)t * DBW_NS_PER_MS, &m,
                                        sizeof m, NULL, NULL),
                         DBW_OK);
        g->steer_rep = m.steering_report;
        g->have_steer_rep = 1;
    }
    struct dbw_plant_truth r;
    while (dbw_plant_truth_pop(p, &r))
        g->truth = r;
}

static struct dbw_plant *new_plant(uint64_t seed, struct dbw_plant_scenario *scn_out)
{
    struct ctl_vehicle_params v = minibaja();
    struct dbw_plant_scenario scn;
    dbw_plant_scn_defaults(&scn);
    scn.truth_rate_hz = 1000;
    if (scn_out)
        *scn_out = scn;
    struct dbw_plant *p = NULL;
    struct dbw_error err;
    assert_status_err(dbw_plant_create(&v, &scn, seed, &p, &err), DBW_OK, &err);
    return p;
}

static void engage(struct gw *g, struct dbw_plant *p, int *t, double angle)
{
    for (; *t < 100; (*t)++)
        gw_ms(g, p, *t, DBW_PLANT_REQ_DISABLE, angle, 0.0, 1);
    for (; *t < 200; (*t)++)
        gw_ms(g, p, *t, DBW_PLANT_REQ_ENABLE, angle, 0.0, 1);
}

static void frames_engage_and_report(void **state)
{
    (void)state;
    struct gw g;
    gw_init(&g);
    struct dbw_plant *p = new_plant(7, NULL);
    int t = 0;
    engage(&g, p, &t, 0.1);
    for (; t < 2000; t++)
        gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
    assert_true(g.have_steer_rep);
    assert_int_equal(g.steer_rep.enabled, 1);
    assert_int_equal(g.steer_rep.disengage_reason, 0);
    assert_int_equal(g.steer_rep.angle_cmd, 1000);
    struct dbw_plant_truth tr = g.truth;
    assert_true(tr.steer_enabled && tr.trac_enabled);
    assert_int_equal(tr.trac_mode, 2);
    assert_float_equal(tr.steer_rad, 0.1, 2e-3);
    dbw_plant_destroy(p);
}

enum bad { BAD_CRC, BAD_REPEAT, BAD_DLC, BAD_RANGE };

/* tick once without gateway frames and take the newest truth row */
static struct dbw_plant_truth tick_truth(struct gw *g, struct dbw_plant *p)
{
    assert_status(dbw_plant_tick(p), DBW_OK);
    struct dbw_plant_tx tx;
    while (dbw_plant_tx_pop(p, &tx)) {
    }
    struct dbw_plant_truth r;
    while (dbw_plant_truth_pop(p, &r))
        g->truth = r;
    return g->truth;
}

/* One bad steering frame (CRC, repeat, DLC, range) in a running stream: never
 * acted on, counted, FAULT_CMD_E2E reported, and the PLC stays engaged: the
 * car keeps driving on the next genuine frame. */
static void one_bad_frame_is_dropped_and_the_car_keeps_driving(void **state)
{
    (void)state;
    for (int kind = BAD_CRC; kind <= BAD_RANGE; kind++) {
        struct gw g;
        gw_init(&g);
        struct dbw_plant *p = new_plant(7, NULL);
        int t = 0;
        engage(&g, p, &t, 0.1);
        for (; t < 1510; t++)
            gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
        struct dbw_plant_truth before = g.truth;
        struct can_frame f = gw_frame(&g, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", -0.3, NULL, 0);
        if (kind == BAD_CRC) {
            f.data[f.can_dlc - 1] ^= 0x5a;
        } else if (kind == BAD_REPEAT) {
            dbw_plant_on_frame(p, &f); /* in sequence: accepted ... */
            before.steer_cmd_rad = -0.3;
        } else if (kind == BAD_DLC) {
            f.can_dlc = 5;
        } else {
            /* ANGLE raw beyond the DBC's 0.6 rad, CRC made valid by hand */
            int16_t raw = 7000;
            memcpy(f.data, &raw, 2);
            f.data[f.can_dlc - 1] = dbw_can_e2e_crc(f.can_id, f.data, (size_t)f.can_dlc - 1);
        }
        if (kind == BAD_REPEAT) {
            f.data[0] ^= 0x01; /* other content, the same counter (CRC fixed) */
            f.data[f.can_dlc - 1] = dbw_can_e2e_crc(f.can_id, f.data, (size_t)f.can_dlc - 1);
        }
        dbw_plant_on_frame(p, &f); /* ... and the repeat is rejected */
        struct dbw_plant_truth now = tick_truth(&g, p);
        t++;
        assert_float_equal(now.steer_cmd_rad, before.steer_cmd_rad, 1e-12); /* not acted on */
        assert_int_equal(now.steer_enabled, 1);
        for (int k = 0; k < 500; k++, t++)
            gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
        struct dbw_plant_stats st;
        dbw_plant_stats(p, &st);
        static const int want[] = {DBW_PLANT_REJ_CRC, DBW_PLANT_REJ_COUNTER, DBW_PLANT_REJ_DLC,
                                   DBW_PLANT_REJ_RANGE};
        assert_int_equal(st.rej_steer[want[kind]], 1);
        assert_int_equal(st.bursts_steer + st.conflicts_steer, 0);
        struct dbw_plant_truth after = g.truth;
        assert_int_equal(g.steer_rep.enabled, 1);
        assert_int_equal(g.steer_rep.fault_cmd_e2_e, 1);
        assert_int_equal(g.steer_rep.disengage_reason, DBW_PLANT_DIS_NONE);
        assert_int_equal(after.steer_enabled, 1);
        assert_int_equal(after.trac_enabled, 1);
        assert_float_equal(after.steer_cmd_rad, 0.1, 1e-12);
        assert_float_equal(after.steer_rad, 0.1, 2e-3);
        dbw_plant_destroy(p);
    }
}

/* A burst of invalid steering frames: 4 bad-CRC frames 1 ms apart between two
 * genuine ones disengage the steering PLC at the 4th with E2E_ERROR (not 100 ms
 * later on the watchdog); 3 do not. The traction PLC is not concerned. */
static void a_burst_of_invalid_frames_disengages_at_once_with_e2e_error(void **state)
{
    (void)state;
    for (int n = 3; n <= 4; n++) {
        struct gw g;
        gw_init(&g);
        struct dbw_plant *p = new_plant(7, NULL);
        int t = 0;
        engage(&g, p, &t, 0.1);
        for (; t < 1510; t++)
            gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
        struct can_frame f = gw_frame(&g, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", -0.3, NULL, 0);
        f.data[f.can_dlc - 1] ^= 0x5a;
        for (int k = 0; k < n; k++) {
            dbw_plant_on_frame(p, &f);
            struct dbw_plant_truth r = tick_truth(&g, p);
            t++;
            assert_int_equal(r.steer_enabled, k < 3);
        }
        assert_int_equal(g.truth.trac_enabled, 1);
        assert_int_equal(g.truth.steer_reason, n == 4 ? DBW_PLANT_DIS_E2E_ERROR : 0);
        struct dbw_plant_stats st;
        dbw_plant_stats(p, &st);
        assert_int_equal(st.bursts_steer, n == 4);
        assert_int_equal(st.rej_steer[DBW_PLANT_REJ_CRC], n);
        dbw_plant_destroy(p);
    }
}

/* The genuine stream itself goes bad (every steering frame corrupted): the
 * 4th corrupted frame, 80 ms after the last valid one, disengages with
 * E2E_ERROR before the 100 ms watchdog would. */
static void a_corrupted_stream_is_named_e2e_error_before_the_watchdog(void **state)
{
    (void)state;
    struct gw g;
    gw_init(&g);
    struct dbw_plant *p = new_plant(7, NULL);
    int t = 0;
    engage(&g, p, &t, 0.1);
    for (; t < 1500; t++)
        gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
    /* last valid steering command at t = 1480 */
    int off = -1;
    for (; t < 1700 && off < 0; t++) {
        if (t % 20 == 0) {
            struct can_frame f = gw_frame(&g, MINIBAJA_IDX_GW_SYSTEM_CMD, "REQUEST", 0, NULL, 0);
            dbw_plant_on_frame(p, &f);
            f = gw_frame(&g, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", 0.1, NULL, 0);
            f.data[1] ^= 0x20;
            dbw_plant_on_frame(p, &f);
            f = gw_frame(&g, MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD, "THROTTLE", 0.0, "BRAKE", 0.0);
            dbw_plant_on_frame(p, &f);
        }
        if (t % 100 == 0) {
            struct can_frame f =
                gw_frame(&g, MINIBAJA_IDX_GW_HEARTBEAT, "STATE", 2, "CONTROL_MODE", 2);
            dbw_plant_on_frame(p, &f);
        }
        struct dbw_plant_truth r = tick_truth(&g, p);
        if (!r.steer_enabled)
            off = t;
    }
    assert_int_equal(off, 1480 + 80);
    assert_int_equal(g.truth.steer_reason, DBW_PLANT_DIS_E2E_ERROR);
    dbw_plant_destroy(p);
}

/* A second sender on GW_STEERING_CMD (its own codec, own counter sequence,
 * valid CRC, 10 ms after each genuine frame): SENDER_CONFLICT within 140 ms,
 * for several phase offsets between the two counters. */
static void a_second_sender_on_the_steering_command_is_a_sender_conflict(void **state)
{
    (void)state;
    for (int off = 3; off < 16; off += 4) {
        struct gw g, g2;
        gw_init(&g);
        gw_init(&g2);
        g2.tx.msg[MINIBAJA_IDX_GW_STEERING_CMD].next_counter = (uint8_t)off;
        struct dbw_plant *p = new_plant(7, NULL);
        int t = 0;
        engage(&g, p, &t, 0.1);
        for (; t < 1500; t++)
            gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
        int off_at = -1;
        for (; t < 1800 && off_at < 0; t++) {
            if (t % 20 == 10) {
                struct can_frame f =
                    gw_frame(&g2, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", -0.2, NULL, 0);
                dbw_plant_on_frame(p, &f);
            }
            gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
            assert_float_equal(g.truth.steer_cmd_rad, 0.1, 1e-12); /* -0.2 never followed */
            if (!g.truth.steer_enabled)
                off_at = t;
        }
        assert_true(off_at >= 1510 && off_at <= 1510 + 60);
        assert_int_equal(g.truth.steer_reason, DBW_PLANT_DIS_SENDER_CONFLICT);
        struct dbw_plant_stats st;
        dbw_plant_stats(p, &st);
        assert_int_equal(st.conflicts_steer, 1);
        assert_int_equal(st.bursts_steer, 0);
        dbw_plant_destroy(p);
    }
}

/* A keyed plant (dbw_plant_set_auth) engages and steers on the authenticated
 * commands of a keyed gateway, and refuses the same commands unauthenticated:
 * it never engages, disengages with AUTH and counts them. */
static void a_keyed_plant_obeys_only_authenticated_commands(void **state)
{
    (void)state;
    char dir[] = "/tmp/test_plant_core.XXXXXX";
    assert_non_null(mkdtemp(dir));
    char key[64], gw_state[64], plc_state[64];
    snprintf(key, sizeof key, "%s/k", dir);
    snprintf(gw_state, sizeof gw_state, "%s/gw", dir);
    snprintf(plc_state, sizeof plc_state, "%s/plc", dir);
    FILE *f = fopen(key, "w");
    assert_non_null(f);
    fputs("00112233445566778899aabbccddeeff\n", f);
    fclose(f);
    assert_int_equal(chmod(key, 0600), 0);
    struct dbw_error err = {0};
    /* authenticated: engages and follows */
    struct dbw_can_auth auth;
    assert_status_err(dbw_can_auth_open_tx(&auth, key, gw_state, &err), DBW_OK, &err);
    struct gw g;
    gw_init(&g);
    dbw_can_tx_set_auth(&g.tx, dbw_can_auth_tag, &auth);
    g.auth = &auth;
    struct dbw_plant *p = new_plant(7, NULL);
    assert_status_err(dbw_plant_set_auth(p, key, plc_state, &err), DBW_OK, &err);
    int t = 0;
    engage(&g, p, &t, 0.1);
    for (; t < 2000; t++)
        gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.0, 1);
    assert_int_equal(g.steer_rep.enabled, 1);
    assert_float_equal(g.truth.steer_rad, 0.1, 2e-3);
    struct dbw_plant_stats st;
    dbw_plant_stats(p, &st);
    assert_true(st.keyed);
    assert_int_equal(st.auth_syncs_ok, 10);
    assert_int_equal(st.rej_steer[DBW_PLANT_REJ_AUTH], 0);
    dbw_plant_destroy(p);
    dbw_can_auth_close(&auth);
    /* the same commands unauthenticated, to a keyed plant: refused */
    gw_init(&g);
    p = new_plant(7, NULL);
    assert_status_err(dbw_plant_set_auth(p, key, plc_state, &err), DBW_OK, &err);
    t = 0;
    engage(&g, p, &t, 0.1);
    for (; t < 1000; t++)
        gw_ms(&g, p, t, DBW_PLANT_REQ_NONE, 0.1, 0.3, 1);
    assert_int_equal(g.steer_rep.enabled, 0);
    assert_int_equal(g.steer_rep.disengage_reason, DBW_PLANT_DIS_AUTH);
    assert_true(!g.truth.steer_enabled && !g.truth.trac_enabled);
    assert_float_equal(g.truth.speed_m_s, 0.0, 1e-9);
    dbw_plant_stats(p, &st);
    assert_true(st.rej_steer[DBW_PLANT_REJ_AUTH] > 100 && st.auths_steer > 0);
    dbw_plant_destroy(p);
    /* a bad key file: named, the plant stays unkeyed */
    assert_int_equal(chmod(key, 0644), 0);
    p = new_plant(7, NULL);
    assert_int_equal(dbw_plant_set_auth(p, key, NULL, &err), DBW_E_PERM);
    assert_non_null(strstr(err.msg, key));
    dbw_plant_stats(p, &st);
    assert_false(st.keyed);
    dbw_plant_destroy(p);
    char cmd[96];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

static void same_seed_same_run_other_seed_other_noise(void **state)
{
    (void)state;
    struct dbw_plant *a = new_plant(42, NULL), *b = new_plant(42, NULL), *c = new_plant(43, NULL);
    struct gw ga, gb, gc;
    gw_init(&ga);
    gw_init(&gb);
    gw_init(&gc);
    ga.keep_tx = gb.keep_tx = gc.keep_tx = 1;
    int ta = 0, tb = 0, tc = 0;
    engage(&ga, a, &ta, 0.2);
    engage(&gb, b, &tb, 0.2);
    engage(&gc, c, &tc, 0.2);
    unsigned long same_tx = 0, diff_gps = 0;
    for (int t = 200; t < 3000; t++) {
        gw_ms(&ga, a, t, 0, 0.2, 0.4, 1);
        gw_ms(&gb, b, t, 0, 0.2, 0.4, 1);
        gw_ms(&gc, c, t, 0, 0.2, 0.4, 1);
        struct dbw_plant_tx xa, xb, xc;
        while (dbw_plant_tx_pop(a, &xa)) {
            assert_true(dbw_plant_tx_pop(b, &xb));
            assert_memory_equal(&xa.frame, &xb.frame, sizeof xa.frame);
            same_tx++;
            assert_true(dbw_plant_tx_pop(c, &xc));
            if (xa.frame.can_id == MINIBAJA_GPS_LATITUDE_FRAME_ID &&
                memcmp(xa.frame.data, xc.frame.data, 4) != 0)
                diff_gps++;
        }
        struct dbw_plant_truth ra, rb;
        while (dbw_plant_truth_pop(a, &ra)) {
            assert_true(dbw_plant_truth_pop(b, &rb));
            assert_memory_equal(&ra, &rb, sizeof ra);
        }
        while (dbw_plant_truth_pop(c, &rb)) {
        }
    }
    assert_true(same_tx > 500);
    assert_true(diff_gps > 20); /* 28 fixes, noise 2 cm vs 1e-7 deg = 1.1 cm steps */
    dbw_plant_destroy(a);
    dbw_plant_destroy(b);
    dbw_plant_destroy(c);
}

/* Open loop, kinematic model: steady yaw rate = vf sin(delta) / L. */
static void open_loop_kinematic_turn(void **state)
{
    (void)state;
    struct ctl_vehicle_params v = minibaja();
    struct dbw_plant_scenario scn;
    dbw_plant_scn_defaults(&scn);
    scn.model = 0;
    scn.speed0_m_s = 0.0;
    struct dbw_plant *p = NULL;
    assert_status(dbw_plant_create(&v, &scn, 1, &p, NULL), DBW_OK);
    struct gw g;
    gw_init(&g);
    int t = 0;
    engage(&g, p, &t, 0.2);
    for (; t < 15000; t++)
        gw_ms(&g, p, t, 0, 0.2, 0.25, 1);
    struct ctl_plant_state s;
    dbw_plant_vehicle_state(p, &s);
    assert_true(s.speed_m_s > 0.5);
    assert_float_equal(s.steer_rad, 0.2, 1e-6);
    double want = s.vf_m_s * sin(0.2) / 1.6;
    assert_float_equal(s.yaw_rate_rad_s, want, 0.01 * fabs(want));
    dbw_plant_destroy(p);
}

static void scenario_errors_name_file_line_key(void **state)
{
    (void)state;
    char path[] = "/tmp/test_plant_scn_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    fprintf(f, "[initial]\nspeed_m_s = 1\n[event3]\ntype = obstacle\nx_m = 5 m\n");
    fclose(f);
    struct dbw_plant_scenario s;
    struct dbw_error err;
    assert_int_not_equal(dbw_plant_scn_load(path, &s, &err), DBW_OK);
    assert_non_null(strstr(err.msg, ":5:"));
    assert_non_null(strstr(err.msg, "x_m"));
    f = fopen(path, "w");
    fprintf(f, "[event2]\ntype = actuator_fault\nnode = steering\nkind = brake\n");
    fclose(f);
    assert_int_not_equal(dbw_plant_scn_load(path, &s, &err), DBW_OK);
    assert_non_null(strstr(err.msg, "[event2] kind"));
    f = fopen(path, "w");
    fprintf(f, "[event17]\ntype = obstacle\n");
    fclose(f);
    assert_int_not_equal(dbw_plant_scn_load(path, &s, &err), DBW_OK);
    assert_non_null(strstr(err.msg, "event17"));
    f = fopen(path, "w");
    fprintf(f, "[gps]\nnoise_m = 0.5\n[event1]\ntype = flood\nid = 0x123\nrate_hz = 2000\n");
    fclose(f);
    assert_status_err(dbw_plant_scn_load(path, &s, &err), DBW_OK, &err);
    assert_int_equal(s.ev[0].type, DBW_PLANT_EV_FLOOD);
    assert_int_equal(s.ev[0].id, 0x123);
    assert_float_equal(s.gps_noise_m, 0.5, 0);
    unlink(path);
}

/* Scenario events act on the nodes: obstacle distance, GPS dropout, override,
 * a one-shot CRC corruption, drops, a flood on the second port. */
static void events_take_effect(void **state)
{
    (void)state;
    struct ctl_vehicle_params v = minibaja();
    struct dbw_plant_scenario scn;
    dbw_plant_scn_defaults(&scn);
    scn.ev[0] = (struct dbw_plant_event){.type = DBW_PLANT_EV_OBSTACLE, .x_m = 8.0, .y_m = 0.5};
    scn.ev[1] =
        (struct dbw_plant_event){.type = DBW_PLANT_EV_GPS_DROPOUT, .at_s = 1.0, .duration_s = 0.5};
    scn.ev[2] = (struct dbw_plant_event){
        .type = DBW_PLANT_EV_OVERRIDE, .at_s = 1.5, .node = DBW_PLANT_NODE_STEERING};
    scn.ev[3] = (struct dbw_plant_event){
        .type = DBW_PLANT_EV_CORRUPT, .at_s = 0.5, .node = DBW_PLANT_NODE_COMPASS, .count = 1};
    scn.ev[4] = (struct dbw_plant_event){.type = DBW_PLANT_EV_DROP,
                                         .at_s = 0.0,
                                         .duration_s = 0.5,
                                         .node = DBW_PLANT_NODE_CRASH,
                                         .probability = 1.0};
    scn.ev[5] = (struct dbw_plant_event){
        .type = DBW_PLANT_EV_FLOOD, .at_s = 0.2, .duration_s = 0.1, .id = 0x055, .rate_hz = 4000};
    struct dbw_plant *p = NULL;
    assert_status(dbw_plant_create(&v, &scn, 3, &p, NULL), DBW_OK);
    struct gw g;
    gw_init(&g);
    g.keep_tx = 1;
    struct dbw_can_rx rx;
    dbw_can_rx_init(&rx);
    int flood = 0, crash_before = 0, crash_after = 0, compass_bad = 0, compass_ok = 0;
    int nofix_in = 0, fix_out = 0;
    double dist = -1.0;
    for (int t = 0; t < 2000; t++) {
        gw_ms(&g, p, t, t < 100 ? DBW_PLANT_REQ_DISABLE : DBW_PLANT_REQ_ENABLE, 0.0, 0.0, 1);
        struct dbw_plant_tx tx;
        while (dbw_plant_tx_pop(p, &tx)) {
            if (tx.port == 1) {
                assert_int_equal(tx.frame.can_id, 0x055);
                flood++;
                continue;
            }
            dbw_can_any_msg m;
            dbw_status_t st = dbw_can_decode(&rx, &tx.frame, (dbw_time_ns)t * DBW_NS_PER_MS, &m,
                                             sizeof m, NULL, NULL);
            if (tx.frame.can_id == MINIBAJA_COMPASS_HEADING_FRAME_ID)
                st == DBW_OK ? compass_ok++ : compass_bad++;
            if (st != DBW_OK)
                continue;
            if (tx.frame.can_id == MINIBAJA_CRASH_SENSOR_REPORT_FRAME_ID) {
                t < 500 ? crash_before++ : crash_after++;
                dist = minibaja_crash_sensor_report_distance_decode(m.crash_sensor_report.distance);
            }
            if (tx.frame.can_id == MINIBAJA_GPS_LATITUDE_FRAME_ID) {
                int q = m.gps_latitude.fix_quality;
                if (t > 1000 && t < 1500)
                    nofix_in += q == 0;
                else
                    fix_out += q == 4;
            }
        }
        struct dbw_plant_truth r;
        while (dbw_plant_truth_pop(p, &r))
            g.truth = r;
    }
    assert_int_equal(flood, 400);      /* 4000 /s for 0.1 s */
    assert_int_equal(crash_before, 0); /* dropped while the drop event is on */
    assert_true(crash_after > 50);
    assert_float_equal(dist, 8.0, 1e-3); /* along the heading (x), not the 8.02 m range */
    /* one-shot corruption: one CRC failure (the receiver then also rejects the
     * next frame as a skipped counter, its policy, and resynchronises) */
    assert_int_equal(
        dbw_can_rejects(&rx, dbw_can_msg_at(MINIBAJA_IDX_COMPASS_HEADING), DBW_CAN_REJ_CRC), 1);
    assert_true(compass_bad >= 1 && compass_bad <= 2);
    assert_true(compass_ok > 30);
    assert_int_equal(nofix_in, 5);
    assert_true(fix_out >= 14);
    assert_int_equal(g.truth.steer_enabled, 0);
    assert_int_equal(g.truth.steer_reason, DBW_PLANT_DIS_OVERRIDE);
    dbw_plant_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(frames_engage_and_report),
        cmocka_unit_test(one_bad_frame_is_dropped_and_the_car_keeps_driving),
        cmocka_unit_test(a_burst_of_invalid_frames_disengages_at_once_with_e2e_error),
        cmocka_unit_test(a_corrupted_stream_is_named_e2e_error_before_the_watchdog),
        cmocka_unit_test(a_second_sender_on_the_steering_command_is_a_sender_conflict),
        cmocka_unit_test(a_keyed_plant_obeys_only_authenticated_commands),
        cmocka_unit_test(same_seed_same_run_other_seed_other_noise),
        cmocka_unit_test(open_loop_kinematic_turn),
        cmocka_unit_test(scenario_errors_name_file_line_key),
        cmocka_unit_test(events_take_effect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
