/* bench_auth_main.c: dbw-bench-auth, the cost of the authenticated command
 * frames (issue 16) against the unauthenticated ones, per frame, on the
 * sender's side (the gateway's cantx: dbw_can_encode) and the receiver's (a
 * PLC: dbw_can_decode), for an instruction count under callgrind
 * (tools/bench-auth.sh) and a wall-clock median (not a test: nothing is
 * asserted but the frames' acceptance).
 *
 *   dbw-bench-auth [--reps N] [--mode plain|auth] [--side tx|rx] [--key FILE]
 *
 * The mix: 1 s of what cantx sends in the HIL configuration (throttle and
 * brake): every 20 ms GW_SYSTEM_CMD, GW_STEERING_CMD, GW_THROTTLE_BRAKE_CMD,
 * every 100 ms GW_HEARTBEAT, and in auth mode their _AUTH twins with a
 * GW_AUTH_SYNC every 200 ms before the cycle's frames (as cantx does): 160
 * frames plain, 165 authenticated, 50 cantx cycles. The values vary frame to
 * frame.
 *   --side tx: each repetition encodes the second's frames again, in order,
 *     through bench_auth_tx (callgrind's --toggle-collect names it), with
 *     one transmit state (a new epoch per sync, the key from --key, default
 *     hil/security/secoc-test.key copied to a 0600 temporary file);
 *   --side rx: the frames are encoded once per repetition outside the
 *     measured function, then each is decoded by bench_auth_rx on a keyed
 *     receive state (auth) or a plain one (plain).
 * Prints one line: frames per repetition, frames fed, rejections, and the
 * median wall-clock time per frame and per cantx cycle (ns) over the
 * repetitions. Exits 1 when a frame was refused or rejected. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "can/dbw_can_auth.h"
#include "can/dbw_can_codec.h"
#include "common/dbw_version.h"

#define MIX_MAX 256
#define CYCLES 50

struct item {
    size_t idx; /* message */
    double a, b;
};

struct bench {
    int auth;
    struct item it[MIX_MAX];
    size_t n;
    struct dbw_can_auth tx_auth, rx_auth;
    struct dbw_can_tx tx;
    struct dbw_can_rx rx;
    struct can_frame fr[MIX_MAX];
    uint64_t rejected;
};

static size_t twin(int auth, size_t idx)
{
    if (!auth)
        return idx;
    switch (idx) {
    case MINIBAJA_IDX_GW_SYSTEM_CMD: return MINIBAJA_IDX_GW_SYSTEM_CMD_AUTH;
    case MINIBAJA_IDX_GW_HEARTBEAT: return MINIBAJA_IDX_GW_HEARTBEAT_AUTH;
    case MINIBAJA_IDX_GW_STEERING_CMD: return MINIBAJA_IDX_GW_STEERING_CMD_AUTH;
    case MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD: return MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD_AUTH;
    default: return idx;
    }
}

static void build_mix(struct bench *b)
{
    b->n = 0;
    for (int c = 0; c < CYCLES; c++) {
        double s = (double)c / CYCLES;
        if (b->auth && c % 10 == 0)
            b->it[b->n++] = (struct item){MINIBAJA_IDX_GW_AUTH_SYNC, 0, 0};
        b->it[b->n++] = (struct item){twin(b->auth, MINIBAJA_IDX_GW_SYSTEM_CMD), 0, 0};
        b->it[b->n++] =
            (struct item){twin(b->auth, MINIBAJA_IDX_GW_STEERING_CMD), 0.5 * s - 0.25, 0.4};
        b->it[b->n++] =
            (struct item){twin(b->auth, MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD), 0.3 * s, 0.1 * s};
        if (c % 5 == 0)
            b->it[b->n++] = (struct item){twin(b->auth, MINIBAJA_IDX_GW_HEARTBEAT), 2, 2};
    }
}

/* the message of item k, values set through the descriptor table */
static void fill(struct bench *b, size_t k, dbw_can_any_msg *m)
{
    const struct item *it = &b->it[k];
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(it->idx);
    memset(m, 0, sizeof *m);
    if (d->secoc == 2)
        return; /* its EPOCH is the sender's work: bench_auth_tx */
    /* every command of the mix has its two values in its first two signals
     * (SYSTEM: REQUEST 0, REASON 0) */
    (void)d->signals[0].set(m, it->a);
    (void)d->signals[1].set(m, it->b);
}

/* the measured sender work: encode the second's frames */
__attribute__((noinline)) static int bench_auth_tx(struct bench *b, dbw_can_any_msg *msgs)
{
    int bad = 0;
    for (size_t k = 0; k < b->n; k++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(b->it[k].idx);
        if (d->secoc == 2) { /* a new epoch and its sync, as cantx's auth_sync */
            uint32_t low = 0;
            bad += dbw_can_auth_next_epoch(&b->tx_auth, &low, NULL) != DBW_OK;
            d->signals[0].set_raw(&msgs[k], low);
        }
        bad += dbw_can_encode(d, &msgs[k], &b->tx, &b->fr[k], NULL) != DBW_OK;
    }
    return bad;
}

/* the measured receiver work: decode the second's frames */
__attribute__((noinline)) static void bench_auth_rx(struct bench *b, dbw_time_ns t0)
{
    dbw_can_any_msg out;
    for (size_t k = 0; k < b->n; k++)
        if (dbw_can_decode(&b->rx, &b->fr[k], t0 + (dbw_time_ns)k * 6000000, &out, sizeof out, NULL,
                           NULL) != DBW_OK)
            b->rejected++;
}

static int cmp_i64(const void *x, const void *y)
{
    int64_t a = *(const int64_t *)x, c = *(const int64_t *)y;
    return (a > c) - (a < c);
}

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-bench-auth"))
        return 0;
    int reps = 200, rx_side = 0, auth = 0;
    const char *key_src = "hil/security/secoc-test.key";
    for (int i = 1; i < argc; i++) {
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(argv[i], "--reps") && v) {
            reps = atoi(v);
            i++;
        } else if (!strcmp(argv[i], "--mode") && v) {
            auth = !strcmp(v, "auth");
            if (!auth && strcmp(v, "plain")) {
                fprintf(stderr, "dbw-bench-auth: --mode plain|auth, not %s\n", v);
                return 2;
            }
            i++;
        } else if (!strcmp(argv[i], "--side") && v) {
            rx_side = !strcmp(v, "rx");
            if (!rx_side && strcmp(v, "tx")) {
                fprintf(stderr, "dbw-bench-auth: --side tx|rx, not %s\n", v);
                return 2;
            }
            i++;
        } else if (!strcmp(argv[i], "--key") && v) {
            key_src = v;
            i++;
        } else {
            fprintf(stderr, "usage: dbw-bench-auth [--reps N] [--mode plain|auth] [--side tx|rx] "
                            "[--key FILE]\n");
            return 2;
        }
    }
    if (reps < 1 || reps > 1000000) {
        fprintf(stderr, "dbw-bench-auth: --reps %d: 1 .. 1000000\n", reps);
        return 2;
    }
    struct bench *b = calloc(1, sizeof *b);
    if (!b)
        return 1;
    b->auth = auth;
    /* the key as a 0600 file and a throwaway freshness state */
    char dir[] = "/tmp/dbw-bench-auth.XXXXXX", key[64], st[64], cmd[256];
    if (!mkdtemp(dir))
        return 1;
    snprintf(key, sizeof key, "%s/k", dir);
    snprintf(st, sizeof st, "%s/s", dir);
    snprintf(cmd, sizeof cmd, "install -m 0600 '%s' '%s'", key_src, key);
    struct dbw_error e = {0};
    if (system(cmd) != 0 || dbw_can_auth_open_tx(&b->tx_auth, key, st, &e) != DBW_OK ||
        dbw_can_auth_open_rx(&b->rx_auth, key, NULL, &e) != DBW_OK) {
        fprintf(stderr, "dbw-bench-auth: key %s: %s\n", key_src, e.msg);
        return 1;
    }
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        return 1;
    dbw_can_tx_init(&b->tx);
    dbw_can_rx_init(&b->rx);
    if (b->auth) {
        dbw_can_tx_set_auth(&b->tx, dbw_can_auth_tag, &b->tx_auth);
        dbw_can_rx_set_auth(&b->rx, dbw_can_auth_check, &b->rx_auth);
    }
    build_mix(b);
    static dbw_can_any_msg msgs[MIX_MAX];
    int64_t *t = calloc((size_t)reps, sizeof *t);
    if (!t)
        return 1;
    int bad = 0;
    for (int r = 0; r < reps; r++) {
        for (size_t k = 0; k < b->n; k++)
            fill(b, k, &msgs[k]);
        int64_t t0 = now_ns();
        if (!rx_side) {
            bad += bench_auth_tx(b, msgs);
            t[r] = now_ns() - t0;
        } else {
            bad += bench_auth_tx(b, msgs);
            t0 = now_ns();
            bench_auth_rx(b, (dbw_time_ns)r * 1000000000);
            t[r] = now_ns() - t0;
        }
    }
    qsort(t, (size_t)reps, sizeof *t, cmp_i64);
    double med = (double)t[reps / 2];
    printf("dbw-bench-auth: %s %s: %zu frames per second of traffic (%d cantx cycles), %d "
           "repetitions, %zu frames fed, %d refused, %llu rejected; median %.0f ns per frame, "
           "%.0f ns per cantx cycle\n",
           b->auth ? "auth" : "plain", rx_side ? "rx" : "tx", b->n, CYCLES, reps,
           b->n * (size_t)reps, bad, (unsigned long long)b->rejected, med / (double)b->n,
           med / CYCLES);
    int rc = bad || b->rejected ? 1 : 0;
    dbw_can_auth_close(&b->tx_auth);
    dbw_can_auth_close(&b->rx_auth);
    free(t);
    free(b);
    return rc;
}
