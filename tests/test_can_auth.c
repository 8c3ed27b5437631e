/* test_can_auth.c: the authenticated command frames (src/can/dbw_can_auth)
 * through the codec: round trip of every authenticated message, the
 * freshness sync, replay and forgery rejected and a burst of them raising
 * the AUTH alarm, restarts of the sender and power cycles of the receiver
 * never accepting an old frame, a keyed receiver refusing the
 * unauthenticated twins, the state file's errors, no allocation per frame. */
#include <inttypes.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "ctl_alloc_count.h"
#include "dbw_test_assert.h"
#include "dbw_test_tmpdir.h"

#include "can/dbw_can_auth.h"
#include "can/dbw_can_codec.h"

#define MS 1000000LL

static char dir[64];
static char key_path[128], key2_path[128], tx_state[128], rx_state[128];

static void write_file(const char *path, const char *text, mode_t mode)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    assert_int_equal(fclose(f), 0);
    assert_int_equal(chmod(path, mode), 0);
}

static int setup(void **state)
{
    (void)state;
    if (dbw_test_tmpdir_make(dir, sizeof dir, "test_can_auth"))
        return -1;
    snprintf(key_path, sizeof key_path, "%s/secoc.key", dir);
    snprintf(key2_path, sizeof key2_path, "%s/other.key", dir);
    snprintf(tx_state, sizeof tx_state, "%s/gw-epoch", dir);
    snprintf(rx_state, sizeof rx_state, "%s/plc-epoch", dir);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return dbw_test_tmpdir_remove(dir);
}

/* each test: fresh key files and no state */
static int fresh(void **state)
{
    (void)state;
    write_file(key_path, "000102030405060708090a0b0c0d0e0f\n", 0600);
    write_file(key2_path, "0f0e0d0c0b0a09080706050403020100\n", 0600);
    remove(tx_state);
    remove(rx_state);
    return 0;
}

struct node {
    struct dbw_can_auth auth;
    struct dbw_can_tx tx;
    struct dbw_can_rx rx;
};

static void open_gw(struct node *n, const char *key)
{
    struct dbw_error e = {0};
    assert_status_err(dbw_can_auth_open_tx(&n->auth, key, tx_state, &e), DBW_OK, &e);
    dbw_can_tx_init(&n->tx);
    dbw_can_tx_set_auth(&n->tx, dbw_can_auth_tag, &n->auth);
}

static void open_plc(struct node *n, const char *key, const char *state)
{
    struct dbw_error e = {0};
    assert_status_err(dbw_can_auth_open_rx(&n->auth, key, state, &e), DBW_OK, &e);
    dbw_can_rx_init(&n->rx);
    dbw_can_rx_set_auth(&n->rx, dbw_can_auth_check, &n->auth);
}

static const struct dbw_can_msg_desc *by(const char *name)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_by_name(name);
    assert_non_null(d);
    return d;
}

/* the gateway's sync frame of a new epoch */
static struct can_frame sync_frame(struct node *gw)
{
    const struct dbw_can_msg_desc *d = by("GW_AUTH_SYNC");
    uint32_t low = 0;
    struct dbw_error e = {0};
    assert_status_err(dbw_can_auth_next_epoch(&gw->auth, &low, &e), DBW_OK, &e);
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    d->signals[dbw_can_signal_index(d, "EPOCH")].set_raw(&m, low);
    struct can_frame f;
    assert_status_err(dbw_can_encode(d, &m, &gw->tx, &f, &e), DBW_OK, &e);
    return f;
}

static struct can_frame steer_frame(struct node *gw, double angle_rad)
{
    const struct dbw_can_msg_desc *d = by("GW_STEERING_CMD_AUTH");
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    assert_status(d->signals[dbw_can_signal_index(d, "ANGLE")].set(&m, angle_rad), DBW_OK);
    struct can_frame f;
    struct dbw_error e = {0};
    assert_status_err(dbw_can_encode(d, &m, &gw->tx, &f, &e), DBW_OK, &e);
    return f;
}

static dbw_status_t rx_frame(struct node *plc, const struct can_frame *f, dbw_time_ns t,
                             struct dbw_can_rx_info *info, struct dbw_error *e)
{
    dbw_can_any_msg out;
    return dbw_can_decode(&plc->rx, f, t, &out, sizeof out, info, e);
}

/* a keyed gateway and a keyed PLC (no state file) after the gateway's first
 * sync, accepted at t = 0 */
static void synced_pair(struct node *gw, struct node *plc)
{
    open_gw(gw, key_path);
    open_plc(plc, key_path, NULL);
    struct can_frame s = sync_frame(gw);
    struct dbw_error e = {0};
    assert_status_err(rx_frame(plc, &s, 0, NULL, &e), DBW_OK, &e);
}

static void every_authenticated_message_round_trips_after_a_sync(void **state)
{
    (void)state;
    struct node gw, plc;
    synced_pair(&gw, &plc);
    struct dbw_error e = {0};
    int checked = 0;
    for (size_t i = 0; i < dbw_can_msg_count(); i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
        if (d->secoc != 1)
            continue;
        for (int k = 0; k < 3; k++) {
            dbw_can_any_msg in, out;
            memset(&in, 0, sizeof in);
            for (size_t j = 0; j < d->n_signals; j++)
                if ((int)j != d->fresh_sig && (int)j != d->mac_sig)
                    d->signals[j].set_raw(&in, k == 2 ? d->signals[j].raw_max
                                                      : d->signals[j].raw_min + k);
            struct can_frame f;
            assert_status_err(dbw_can_encode(d, &in, &gw.tx, &f, &e), DBW_OK, &e);
            assert_int_equal(f.len, 8);
            assert_status_err(
                dbw_can_decode(&plc.rx, &f, (k + 1) * 20 * MS, &out, sizeof out, NULL, &e), DBW_OK,
                &e);
            for (size_t j = 0; j < d->n_signals; j++)
                if ((int)j != d->mac_sig)
                    assert_int_equal(d->signals[j].get_raw(&out),
                                     (int)j == d->fresh_sig ? k + 1 : d->signals[j].get_raw(&in));
            checked++;
        }
    }
    assert_int_equal(checked, 15);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static void frames_before_the_first_sync_are_dropped_without_a_strike(void **state)
{
    (void)state;
    struct node gw, plc;
    open_gw(&gw, key_path);
    open_plc(&plc, key_path, NULL);
    struct can_frame s = sync_frame(&gw);
    struct dbw_can_rx_info info;
    struct dbw_error e = {0};
    for (int k = 0; k < 8; k++) {
        struct can_frame f = steer_frame(&gw, 0.1);
        assert_status(rx_frame(&plc, &f, k * 20 * MS, &info, &e), DBW_E_AUTH);
        assert_int_equal(info.reject, DBW_CAN_REJ_AUTH_UNSYNCED);
        assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
    }
    assert_non_null(strstr(e.msg, "no freshness sync"));
    assert_int_equal(plc.auth.unsynced, 8);
    /* the late sync of this epoch: the next frame (n = 9) is accepted */
    assert_status_err(rx_frame(&plc, &s, 200 * MS, NULL, &e), DBW_OK, &e);
    struct can_frame f = steer_frame(&gw, 0.1);
    assert_status_err(rx_frame(&plc, &f, 220 * MS, &info, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static void replayed_and_forged_frames_are_rejected_and_a_burst_raises_auth(void **state)
{
    (void)state;
    struct node gw, plc;
    synced_pair(&gw, &plc);
    struct dbw_error e = {0};
    struct dbw_can_rx_info info;
    struct can_frame a = steer_frame(&gw, 0.3);
    assert_status_err(rx_frame(&plc, &a, 20 * MS, NULL, &e), DBW_OK, &e);
    /* the same frame again: authentic, not fresh */
    assert_status(rx_frame(&plc, &a, 25 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.reject, DBW_CAN_REJ_AUTH);
    assert_non_null(strstr(e.msg, "replay"));
    /* one bit of the angle changed: the MAC no longer matches */
    struct can_frame b = steer_frame(&gw, 0.3);
    b.data[0] ^= 0x01;
    assert_status(rx_frame(&plc, &b, 40 * MS, &info, &e), DBW_E_AUTH);
    assert_non_null(strstr(e.msg, "MAC"));
    /* a frame made with another key */
    struct node evil;
    char saved[128];
    snprintf(saved, sizeof saved, "%s", tx_state);
    snprintf(tx_state, sizeof tx_state, "%s/evil-epoch", dir);
    open_gw(&evil, key2_path);
    snprintf(tx_state, sizeof tx_state, "%s", saved);
    (void)sync_frame(&evil);
    struct can_frame c = steer_frame(&evil, 0.6);
    assert_status(rx_frame(&plc, &c, 45 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
    /* the fourth strike raises AUTH, not BURST */
    assert_status(rx_frame(&plc, &a, 50 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_AUTH);
    const struct dbw_can_msg_desc *d = by("GW_STEERING_CMD_AUTH");
    assert_int_equal(dbw_can_rejects(&plc.rx, d, DBW_CAN_REJ_AUTH), 4);
    assert_int_equal(dbw_can_auth_count(&plc.auth, d, DBW_CAN_SECOC_REPLAY), 2);
    assert_int_equal(dbw_can_auth_count(&plc.auth, d, DBW_CAN_SECOC_BAD_MAC), 1);
    /* the other key's first frame (n = 1) reads as 16 steps ahead: outside the window */
    assert_int_equal(dbw_can_auth_count(&plc.auth, d, DBW_CAN_SECOC_OUT_OF_WINDOW), 1);
    /* the genuine stream goes on: b's freshness value was never used */
    struct can_frame g = steer_frame(&gw, 0.2);
    assert_status_err(rx_frame(&plc, &g, 60 * MS, NULL, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&evil.auth);
    dbw_can_auth_close(&plc.auth);
}

static void a_forger_between_genuine_frames_meets_the_unforgiven_budget(void **state)
{
    (void)state;
    struct node gw, plc;
    synced_pair(&gw, &plc);
    struct dbw_error e = {0};
    struct dbw_can_rx_info info;
    dbw_time_ns t = 0;
    /* one guess after each genuine frame: the strike score never passes 1, and
     * 3 guesses 5 s apart stay within the budget (3 per 10 s) */
    for (int k = 0; k < 3; k++) {
        struct can_frame g = steer_frame(&gw, 0.1);
        assert_status_err(rx_frame(&plc, &g, t += 5000 * MS, &info, &e), DBW_OK, &e);
        struct can_frame f = g;
        f.data[7] ^= 0x80; /* a guessed MAC */
        assert_status(rx_frame(&plc, &f, t += 1 * MS, &info, &e), DBW_E_AUTH);
        assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
    }
    /* a 4th just over 10 s after the first: still within the budget */
    struct can_frame g = steer_frame(&gw, 0.1);
    assert_status_err(rx_frame(&plc, &g, t += 20 * MS, &info, &e), DBW_OK, &e);
    struct can_frame f = g;
    f.data[6] ^= 0x01;
    assert_status(rx_frame(&plc, &f, t += 1 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
    /* a 5th 20 ms later: 4 failures within 10 s raise AUTH, though the genuine
     * frames in between forgave every strike */
    g = steer_frame(&gw, 0.1);
    assert_status_err(rx_frame(&plc, &g, t += 20 * MS, &info, &e), DBW_OK, &e);
    f = g;
    f.data[5] ^= 0x10;
    assert_status(rx_frame(&plc, &f, t += 1 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_AUTH);
    assert_true(plc.rx.msg[by("GW_STEERING_CMD_AUTH")->index].strikes <= 1);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static void a_lost_sync_costs_nothing_and_a_lost_run_of_frames_heals_at_the_next(void **state)
{
    (void)state;
    struct node gw, plc;
    synced_pair(&gw, &plc);
    struct dbw_error e = {0};
    dbw_time_ns t = 0;
    struct can_frame s;
    for (int k = 0; k < 10; k++) {
        struct can_frame f = steer_frame(&gw, 0.0);
        assert_status_err(rx_frame(&plc, &f, t += 20 * MS, NULL, &e), DBW_OK, &e);
    }
    (void)sync_frame(&gw); /* lost */
    for (int k = 0; k < 10; k++) {
        struct can_frame f = steer_frame(&gw, 0.0);
        assert_status_err(rx_frame(&plc, &f, t += 20 * MS, NULL, &e), DBW_OK, &e);
    }
    /* 16 frames lost in a row (two epochs' worth) and no sync seen: out of window */
    (void)sync_frame(&gw);
    for (int k = 0; k < 10; k++)
        (void)steer_frame(&gw, 0.0);
    (void)sync_frame(&gw);
    for (int k = 0; k < 6; k++)
        (void)steer_frame(&gw, 0.0);
    struct can_frame f = steer_frame(&gw, 0.0);
    struct dbw_can_rx_info info;
    assert_status(rx_frame(&plc, &f, t += 20 * MS, &info, &e), DBW_E_AUTH);
    /* the next sync brings it back */
    s = sync_frame(&gw);
    assert_status_err(rx_frame(&plc, &s, t += 1 * MS, NULL, &e), DBW_OK, &e);
    f = steer_frame(&gw, 0.0);
    assert_status_err(rx_frame(&plc, &f, t += 20 * MS, NULL, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static void a_restarted_gateway_never_repeats_a_freshness_value(void **state)
{
    (void)state;
    struct node gw, plc;
    open_gw(&gw, key_path);
    uint64_t first = gw.auth.epoch + 1;
    open_plc(&plc, key_path, rx_state);
    struct dbw_error e = {0};
    struct can_frame s1 = sync_frame(&gw);
    assert_int_equal(gw.auth.epoch, first);
    assert_status_err(rx_frame(&plc, &s1, 0, NULL, &e), DBW_OK, &e);
    struct can_frame old[3];
    for (int k = 0; k < 3; k++) {
        old[k] = steer_frame(&gw, 0.4);
        assert_status_err(rx_frame(&plc, &old[k], (k + 1) * 20 * MS, NULL, &e), DBW_OK, &e);
    }
    dbw_can_auth_close(&gw.auth);
    /* the restart starts a block above everything the first run could use */
    open_gw(&gw, key_path);
    assert_int_equal(gw.auth.epoch + 1, first + DBW_CAN_AUTH_EPOCH_BLOCK);
    struct can_frame s2 = sync_frame(&gw);
    assert_status_err(rx_frame(&plc, &s2, 100 * MS, NULL, &e), DBW_OK, &e);
    /* the first run's frames and sync are refused now */
    struct dbw_can_rx_info info;
    for (int k = 0; k < 3; k++)
        assert_status(rx_frame(&plc, &old[k], 110 * MS, &info, &e), DBW_E_AUTH);
    assert_status(rx_frame(&plc, &s1, 111 * MS, &info, &e), DBW_E_AUTH);
    struct can_frame f = steer_frame(&gw, 0.4);
    assert_status_err(rx_frame(&plc, &f, 120 * MS, NULL, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static void a_plc_asleep_through_many_gateway_starts_still_follows(void **state)
{
    (void)state;
    struct node gw, plc;
    open_plc(&plc, key_path, rx_state);
    struct dbw_error e = {0};
    open_gw(&gw, key_path);
    struct can_frame s = sync_frame(&gw);
    assert_status_err(rx_frame(&plc, &s, 0, NULL, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    /* 200 starts the PLC never sees (each takes a block), then one it does */
    for (int k = 0; k < 200; k++) {
        open_gw(&gw, key_path);
        dbw_can_auth_close(&gw.auth);
    }
    open_gw(&gw, key_path);
    s = sync_frame(&gw);
    assert_true(gw.auth.epoch - plc.auth.epoch > 200 * DBW_CAN_AUTH_EPOCH_BLOCK);
    assert_status_err(rx_frame(&plc, &s, 100 * MS, NULL, &e), DBW_OK, &e);
    assert_int_equal(plc.auth.epoch, gw.auth.epoch);
    struct can_frame f = steer_frame(&gw, 0.2);
    assert_status_err(rx_frame(&plc, &f, 120 * MS, NULL, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static uint64_t stored_epoch(const char *path)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    unsigned long long v = 0;
    assert_int_equal(fscanf(f, "dbw-auth-epoch %llu", &v), 1);
    fclose(f);
    return v;
}

static void a_plc_persists_its_epoch_ahead_once_per_16_syncs(void **state)
{
    (void)state;
    struct node gw, plc;
    open_gw(&gw, key_path);
    open_plc(&plc, key_path, rx_state);
    struct dbw_error e = {0};
    struct can_frame s = sync_frame(&gw);
    uint64_t e1 = gw.auth.epoch;
    assert_status_err(rx_frame(&plc, &s, 0, NULL, &e), DBW_OK, &e);
    assert_int_equal(stored_epoch(rx_state), e1 + DBW_CAN_AUTH_RX_AHEAD);
    for (int k = 1; k < DBW_CAN_AUTH_RX_AHEAD; k++) {
        s = sync_frame(&gw);
        assert_status_err(rx_frame(&plc, &s, k * 200 * MS, NULL, &e), DBW_OK, &e);
        assert_int_equal(stored_epoch(rx_state), e1 + DBW_CAN_AUTH_RX_AHEAD); /* not rewritten */
    }
    s = sync_frame(&gw); /* reaches the stored epoch: the next block */
    assert_status_err(rx_frame(&plc, &s, 4000 * MS, NULL, &e), DBW_OK, &e);
    assert_int_equal(stored_epoch(rx_state), e1 + 2 * DBW_CAN_AUTH_RX_AHEAD);
    assert_int_equal(plc.auth.state_write_errors, 0);
    dbw_can_auth_close(&plc.auth);
    /* a state that cannot be written (its folder is gone): the sync is not
     * taken, nothing newer is obeyed, no strike */
    char lost[160];
    snprintf(lost, sizeof lost, "%s/gone/plc-epoch", dir);
    open_plc(&plc, key_path, lost);
    s = sync_frame(&gw);
    struct dbw_can_rx_info info;
    assert_status(rx_frame(&plc, &s, 5000 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.reject, DBW_CAN_REJ_AUTH_UNSYNCED);
    assert_non_null(strstr(e.msg, "cannot be kept"));
    assert_int_equal(plc.auth.state_write_errors, 1);
    assert_false(plc.auth.synced);
    struct can_frame f = steer_frame(&gw, 0.1);
    assert_status(rx_frame(&plc, &f, 5020 * MS, &info, &e), DBW_E_AUTH);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

static void a_power_cycled_plc_refuses_a_replayed_drive(void **state)
{
    (void)state;
    struct node gw, plc;
    open_gw(&gw, key_path);
    open_plc(&plc, key_path, rx_state);
    struct dbw_error e = {0};
    struct can_frame s = sync_frame(&gw);
    assert_status_err(rx_frame(&plc, &s, 0, NULL, &e), DBW_OK, &e);
    struct can_frame cap[5];
    for (int k = 0; k < 5; k++) {
        cap[k] = steer_frame(&gw, 0.5);
        assert_status_err(rx_frame(&plc, &cap[k], (k + 1) * 20 * MS, NULL, &e), DBW_OK, &e);
    }
    dbw_can_auth_close(&plc.auth);
    /* power cycle: the stored epoch (persisted 16 ahead) comes back, the captured
     * sync and drive do not pass */
    open_plc(&plc, key_path, rx_state);
    assert_int_equal(plc.auth.epoch, gw.auth.epoch + DBW_CAN_AUTH_RX_AHEAD);
    struct dbw_can_rx_info info;
    assert_status(rx_frame(&plc, &s, 200 * MS, &info, &e), DBW_E_AUTH);
    assert_int_equal(info.reject, DBW_CAN_REJ_AUTH);
    for (int k = 0; k < 5; k++) {
        assert_status(rx_frame(&plc, &cap[k], (k + 11) * 20 * MS, &info, &e), DBW_E_AUTH);
        assert_int_equal(info.reject, DBW_CAN_REJ_AUTH_UNSYNCED);
    }
    /* without a state file the same replay would pass: the documented limit */
    struct node forgetful;
    open_plc(&forgetful, key_path, NULL);
    assert_status_err(rx_frame(&forgetful, &s, 0, NULL, &e), DBW_OK, &e);
    assert_status_err(rx_frame(&forgetful, &cap[0], 20 * MS, NULL, &e), DBW_OK, &e);
    /* the gateway's next 16 syncs are not above the stored epoch: dropped
     * without a strike; the 17th brings the power-cycled PLC back */
    struct can_frame s2;
    for (int k = 0; k < DBW_CAN_AUTH_RX_AHEAD; k++) {
        s2 = sync_frame(&gw);
        assert_status(rx_frame(&plc, &s2, (k + 20) * 20 * MS, &info, &e), DBW_E_AUTH);
        assert_int_equal(info.reject, DBW_CAN_REJ_AUTH_UNSYNCED);
        assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
    }
    assert_int_equal(plc.auth.syncs_early, DBW_CAN_AUTH_RX_AHEAD);
    s2 = sync_frame(&gw);
    assert_status_err(rx_frame(&plc, &s2, 400 * MS, NULL, &e), DBW_OK, &e);
    struct can_frame f = steer_frame(&gw, 0.5);
    assert_status_err(rx_frame(&plc, &f, 420 * MS, NULL, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
    dbw_can_auth_close(&forgetful.auth);
}

static void a_keyed_plc_refuses_the_unauthenticated_twin(void **state)
{
    (void)state;
    struct node plc;
    open_plc(&plc, key_path, NULL);
    const struct dbw_can_msg_desc *d = by("GW_STEERING_CMD");
    struct dbw_error e = {0};
    assert_status_err(dbw_can_rx_refuse(&plc.rx, d, &e), DBW_OK, &e);
    struct dbw_can_tx plain;
    dbw_can_tx_init(&plain);
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    struct can_frame f;
    struct dbw_can_rx_info info;
    for (int k = 0; k < 4; k++) {
        assert_status(dbw_can_encode(d, &m, &plain, &f, NULL), DBW_OK);
        assert_status(rx_frame(&plc, &f, k * 20 * MS, &info, &e), DBW_E_AUTH);
    }
    assert_non_null(strstr(e.msg, "GW_STEERING_CMD_AUTH"));
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_AUTH);
    /* without a key: nothing authenticated is made or accepted */
    const struct dbw_can_msg_desc *a = by("GW_STEERING_CMD_AUTH");
    assert_status(dbw_can_encode(a, &m, &plain, &f, &e), DBW_E_STATE);
    assert_non_null(strstr(e.msg, "no key"));
    struct dbw_can_rx bare;
    dbw_can_rx_init(&bare);
    f.can_id = a->id;
    f.len = 8;
    dbw_can_any_msg out;
    assert_status(dbw_can_decode(&bare, &f, 0, &out, sizeof out, &info, &e), DBW_E_AUTH);
    assert_non_null(strstr(e.msg, "no key"));
    dbw_can_auth_close(&plc.auth);
}

static void an_epoch_carries_at_most_fifteen_frames_per_message(void **state)
{
    (void)state;
    struct node gw;
    open_gw(&gw, key_path);
    const struct dbw_can_msg_desc *d = by("GW_STEERING_CMD_AUTH");
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    struct can_frame f;
    struct dbw_error e = {0};
    assert_status(dbw_can_encode(d, &m, &gw.tx, &f, &e), DBW_E_STATE); /* no epoch yet */
    (void)sync_frame(&gw);
    for (int k = 0; k < DBW_CAN_AUTH_FRAMES_PER_EPOCH; k++)
        assert_status_err(dbw_can_encode(d, &m, &gw.tx, &f, &e), DBW_OK, &e);
    assert_status(dbw_can_encode(d, &m, &gw.tx, &f, &e), DBW_E_STATE);
    assert_non_null(strstr(e.msg, "GW_AUTH_SYNC"));
    (void)sync_frame(&gw);
    assert_status_err(dbw_can_encode(d, &m, &gw.tx, &f, &e), DBW_OK, &e);
    dbw_can_auth_close(&gw.auth);
}

static void bad_state_and_key_files_are_named(void **state)
{
    (void)state;
    struct dbw_can_auth a;
    struct dbw_error e = {0};
    write_file(tx_state, "epoch 12\n", 0600);
    assert_status(dbw_can_auth_open_tx(&a, key_path, tx_state, &e), DBW_E_PARSE);
    assert_non_null(strstr(e.msg, tx_state));
    write_file(tx_state, "dbw-auth-epoch 1152921504606846975\n", 0600);
    assert_status(dbw_can_auth_open_tx(&a, key_path, tx_state, &e), DBW_E_RANGE);
    write_file(tx_state, "dbw-auth-epoch 576460752286646272\n", 0600);
    assert_status(dbw_can_auth_open_tx(&a, key_path, tx_state, &e), DBW_E_RANGE);
    assert_non_null(strstr(e.msg, "spent"));
    assert_status(dbw_can_auth_open_tx(&a, key_path, NULL, &e), DBW_E_INVALID_ARG);
    write_file(key_path, "000102030405060708090a0b0c0d0e0f\n", 0644);
    remove(tx_state);
    assert_status(dbw_can_auth_open_tx(&a, key_path, tx_state, &e), DBW_E_PERM);
    assert_non_null(strstr(e.msg, key_path));
    assert_status(dbw_can_auth_open_rx(&a, "/nonexistent/secoc.key", NULL, &e), DBW_E_IO);
    assert_non_null(strstr(e.msg, "/nonexistent/secoc.key"));
    /* a good state file: the next start's first epoch is written before use */
    write_file(key_path, "000102030405060708090a0b0c0d0e0f\n", 0400);
    write_file(tx_state, "dbw-auth-epoch 77\n", 0600);
    assert_status_err(dbw_can_auth_open_tx(&a, key_path, tx_state, &e), DBW_OK, &e);
    assert_int_equal(a.epoch, 76);
    FILE *f = fopen(tx_state, "r");
    char line[64] = {0};
    assert_non_null(fgets(line, sizeof line, f));
    fclose(f);
    char want[64];
    snprintf(want, sizeof want, "dbw-auth-epoch %" PRIu64 "\n", 77 + DBW_CAN_AUTH_EPOCH_BLOCK);
    assert_string_equal(line, want);
    dbw_can_auth_close(&a);
}

static void tagging_and_checking_allocate_nothing(void **state)
{
    (void)state;
    struct node gw, plc;
    synced_pair(&gw, &plc);
    struct dbw_error e = {0};
    struct can_frame f = steer_frame(&gw, 0.1);
    assert_status_err(rx_frame(&plc, &f, 20 * MS, NULL, &e), DBW_OK, &e);
    long before = ctl_alloc_count();
    for (int k = 0; k < 10; k++) {
        f = steer_frame(&gw, 0.1);
        assert_status(rx_frame(&plc, &f, (k + 2) * 20 * MS, NULL, &e), DBW_OK);
        f.data[1] ^= 0x40;
        assert_status(rx_frame(&plc, &f, (k + 2) * 20 * MS + 1, NULL, &e), DBW_E_AUTH);
    }
    assert_int_equal(ctl_alloc_count() - before, 0);
    dbw_can_auth_close(&gw.auth);
    dbw_can_auth_close(&plc.auth);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(every_authenticated_message_round_trips_after_a_sync, fresh),
        cmocka_unit_test_setup(frames_before_the_first_sync_are_dropped_without_a_strike, fresh),
        cmocka_unit_test_setup(replayed_and_forged_frames_are_rejected_and_a_burst_raises_auth,
                               fresh),
        cmocka_unit_test_setup(a_forger_between_genuine_frames_meets_the_unforgiven_budget, fresh),
        cmocka_unit_test_setup(a_lost_sync_costs_nothing_and_a_lost_run_of_frames_heals_at_the_next,
                               fresh),
        cmocka_unit_test_setup(a_restarted_gateway_never_repeats_a_freshness_value, fresh),
        cmocka_unit_test_setup(a_plc_asleep_through_many_gateway_starts_still_follows, fresh),
        cmocka_unit_test_setup(a_plc_persists_its_epoch_ahead_once_per_16_syncs, fresh),
        cmocka_unit_test_setup(a_power_cycled_plc_refuses_a_replayed_drive, fresh),
        cmocka_unit_test_setup(a_keyed_plc_refuses_the_unauthenticated_twin, fresh),
        cmocka_unit_test_setup(an_epoch_carries_at_most_fifteen_frames_per_message, fresh),
        cmocka_unit_test_setup(bad_state_and_key_files_are_named, fresh),
        cmocka_unit_test_setup(tagging_and_checking_allocate_nothing, fresh),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
