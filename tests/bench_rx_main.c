/* bench_rx_main.c: dbw-bench-rx, the gateway's per-frame CAN receive path on
 * a fixed mix of valid frames, for an instruction count under callgrind
 * (tools/bench-rx.sh; not a test: nothing here is timed or asserted but the
 * frames' acceptance).
 *
 *   dbw-bench-rx [--reps N] [--decode typed|table] [--vehicle FILE]
 *
 * The mix: 1.6 s of what the gateway receives, the seven messages its CAN
 * filter passes (dbw_gw_start: STEERING_REPORT, TRACTION_REPORT,
 * WHEEL_SPEED_REPORT, CRASH_SENSOR_REPORT, COMPASS_HEADING, GPS_LATITUDE,
 * GPS_LONGITUDE), each at its DBC cycle time (GenMsgCycleTime of the
 * descriptor table: 10, 20, 20, 20, 50, 100, 100 ms): 160 + 80 + 80 + 80 + 32
 * + 16 + 16 = 464 frames in 10 ms slots, in ID order within a slot (bus
 * arbitration), 250 us apart. Every message appears a multiple of 16 times,
 * so its 4-bit alive counter ends where it began and the stretch repeats
 * seamlessly. GPS_VELOCITY, whose receiver the DBC also names as GATEWAY, is
 * not in the daemon's filter (the kernel drops it) and is not in the mix.
 * The frames are built as the senders build them (hil/plant: each signal set
 * through the descriptor table, then dbw_can_encode with one transmit state:
 * alive counter and CRC-8) before any is fed, with plausible values that
 * vary frame to frame; the GPS halves of one fix share their counter.
 *
 * The stretch is fed --reps times (default 100), the receive times advancing
 * 1.6 s a repetition, through one function that callgrind's --toggle-collect
 * names (tools/bench-rx.sh):
 *   --decode typed (default): dbw_gw_canrx_frame, the daemon's canrx per
 *       frame (dbw_can_decode: E2E and range checks; the generated typed
 *       decode of the signals the gateway reads; the sensor mailbox writes,
 *       GPS pairing), on a gateway made by dbw_gw_create as tests/test_gw.c
 *       makes one (no threads, no CAN socket; --vehicle, default
 *       src/control/params/minibaja.ini from the working directory);
 *   --decode table: bench_rx_table_frame, the generic descriptor-table path
 *       on its own receive state: the same dbw_can_decode, then every signal
 *       of the message (COUNTER and CRC too) read through the table's get()
 *       function pointers, as a logger walking the table reads them; no
 *       mailbox is written.
 * Prints one line (frames fed, frames rejected; typed: GPS fixes paired).
 * Exits 1 when a frame was rejected or (typed) a GPS fix was not paired: the
 * count would then not be the one of the valid mix. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "can/dbw_can_codec.h"
#include "common/dbw_version.h"
#include "gateway/dbw_gw_config.h"
#include "gateway/dbw_gw_internal.h"

#define SLOT_NS (10 * DBW_NS_PER_MS)
#define FRAME_GAP_NS 250000 /* 250 us */
#define STRETCH_MS 1600
#define MIX_MAX 1024

/* the IDs dbw_gw_start's CAN filter passes, in ID order */
static const size_t rx_msgs[] = {MINIBAJA_IDX_STEERING_REPORT,    MINIBAJA_IDX_TRACTION_REPORT,
                                 MINIBAJA_IDX_WHEEL_SPEED_REPORT, MINIBAJA_IDX_CRASH_SENSOR_REPORT,
                                 MINIBAJA_IDX_COMPASS_HEADING,    MINIBAJA_IDX_GPS_LATITUDE,
                                 MINIBAJA_IDX_GPS_LONGITUDE};
#define N_RX (sizeof rx_msgs / sizeof rx_msgs[0])

/* One signal's value in the k-th frame of its message out of n: base +
 * amp * sin(2 pi k / n) (amp 0: a constant). */
struct sig_val {
    size_t msg;
    const char *name;
    double base, amp;
};
static const struct sig_val vals[] = {
    {MINIBAJA_IDX_STEERING_REPORT, "ANGLE_ACTUAL", 0.0, 0.3},
    {MINIBAJA_IDX_STEERING_REPORT, "ANGLE_CMD", 0.0, 0.35},
    {MINIBAJA_IDX_STEERING_REPORT, "ENABLED", 1, 0},
    {MINIBAJA_IDX_TRACTION_REPORT, "MODE", 2, 0}, /* THROTTLE_BRAKE */
    {MINIBAJA_IDX_TRACTION_REPORT, "ENABLED", 1, 0},
    {MINIBAJA_IDX_TRACTION_REPORT, "THROTTLE_ACTUAL", 0.2, 0.1},
    {MINIBAJA_IDX_TRACTION_REPORT, "SPEED", 1.5, 0.5},
    {MINIBAJA_IDX_WHEEL_SPEED_REPORT, "REAR_LEFT", 1.5, 0.5},
    {MINIBAJA_IDX_WHEEL_SPEED_REPORT, "REAR_RIGHT", 1.52, 0.5},
    {MINIBAJA_IDX_CRASH_SENSOR_REPORT, "DISTANCE", 12.0, 4.0},
    {MINIBAJA_IDX_COMPASS_HEADING, "HEADING", 90.0, 20.0},
    {MINIBAJA_IDX_GPS_LATITUDE, "LATITUDE", -30.0725, 0.0001},
    {MINIBAJA_IDX_GPS_LATITUDE, "FIX_QUALITY", 1, 0}, /* GPS */
    {MINIBAJA_IDX_GPS_LATITUDE, "SATELLITES", 9, 0},
    {MINIBAJA_IDX_GPS_LATITUDE, "HDOP", 0.9, 0},
    {MINIBAJA_IDX_GPS_LONGITUDE, "LONGITUDE", -51.12, 0.0001},
    {MINIBAJA_IDX_GPS_LONGITUDE, "ALTITUDE", 10.0, 0},
};

struct mix {
    struct can_frame fr[MIX_MAX];
    dbw_time_ns t[MIX_MAX]; /* receive time within the stretch */
    size_t n;
    unsigned per_msg[N_RX];
};

/* The stretch of frames (see the top); 0, or -1 with the reason on stderr. */
static int build_mix(struct mix *x)
{
    struct dbw_can_tx tx;
    dbw_can_tx_init(&tx);
    memset(x, 0, sizeof *x);
    unsigned total[N_RX];
    for (size_t j = 0; j < N_RX; j++) {
        uint32_t c = dbw_can_msg_at(rx_msgs[j])->cycle_ms;
        total[j] = STRETCH_MS / c;
        if (c % 10 || STRETCH_MS % c || total[j] % 16) {
            fprintf(stderr, "dbw-bench-rx: %s: a cycle of %u ms does not fit the mix\n",
                    dbw_can_msg_at(rx_msgs[j])->name, (unsigned)c);
            return -1;
        }
    }
    for (unsigned s = 0; s < STRETCH_MS / 10; s++) {
        unsigned in_slot = 0;
        for (size_t j = 0; j < N_RX; j++) {
            const struct dbw_can_msg_desc *d = dbw_can_msg_at(rx_msgs[j]);
            if ((s * 10) % d->cycle_ms)
                continue;
            unsigned k = x->per_msg[j]++;
            dbw_can_any_msg m;
            memset(&m, 0, sizeof m);
            for (size_t v = 0; v < sizeof vals / sizeof vals[0]; v++) {
                if (vals[v].msg != rx_msgs[j])
                    continue;
                int i = dbw_can_signal_index(d, vals[v].name);
                double val = vals[v].base + vals[v].amp * sin(2.0 * M_PI * k / total[j]);
                if (i < 0 || d->signals[i].set(&m, val) != DBW_OK) {
                    fprintf(stderr, "dbw-bench-rx: %s.%s = %g: not a signal value\n", d->name,
                            vals[v].name, val);
                    return -1;
                }
            }
            struct dbw_error e;
            if (x->n == MIX_MAX || dbw_can_encode(d, &m, &tx, &x->fr[x->n], &e) != DBW_OK) {
                fprintf(stderr, "dbw-bench-rx: %s: %s\n", d->name,
                        x->n == MIX_MAX ? "more frames than MIX_MAX" : e.msg);
                return -1;
            }
            x->t[x->n++] = (dbw_time_ns)s * SLOT_NS + (dbw_time_ns)in_slot++ * FRAME_GAP_NS;
        }
    }
    return 0;
}

/* A gateway created without start, from a config naming vehicle (absolute). */
static struct dbw_gw *make_gateway(const char *vehicle)
{
    char dir[] = "/tmp/dbw-bench-rx.XXXXXX", ini[64];
    if (!mkdtemp(dir)) {
        perror("dbw-bench-rx: mkdtemp");
        return NULL;
    }
    snprintf(ini, sizeof ini, "%s/gw.ini", dir);
    FILE *f = fopen(ini, "w");
    if (!f) {
        perror(ini);
        return NULL;
    }
    fprintf(f,
            "[can]\ninterface = vcan0\n[vehicle]\nfile = %s\n"
            "[estimation]\ndatum_lat_deg = -30.0725\ndatum_lon_deg = -51.12\nperiod_s = 0.02\n",
            vehicle);
    int bad = fclose(f) != 0;
    struct dbw_gw_config c;
    struct dbw_error e;
    struct dbw_gw *g = NULL;
    if (!bad && dbw_gw_config_load(ini, &c, &e) != DBW_OK)
        fprintf(stderr, "dbw-bench-rx: %s\n", e.msg), bad = 1;
    if (!bad && dbw_gw_create(&g, &c, &e) != DBW_OK)
        fprintf(stderr, "dbw-bench-rx: %s\n", e.msg), g = NULL;
    unlink(ini);
    rmdir(dir);
    return g;
}

/* The peer (--decode table): decode, then every signal through the table. */
static double table_sum;
static void bench_rx_table_frame(struct dbw_can_rx *rx, const struct can_frame *fr, dbw_time_ns t)
{
    dbw_can_any_msg m;
    struct dbw_can_rx_info info;
    if (dbw_can_decode(rx, fr, t, &m, sizeof m, &info, NULL) != DBW_OK)
        return;
    double s = 0.0;
    for (size_t i = 0; i < info.desc->n_signals; i++)
        s += info.desc->signals[i].get(&m);
    table_sum += s;
}

/* Called through pointers: the measured functions stay out of line, under
 * their own names, whatever the compiler inlines. */
static void (*volatile typed_fn)(struct dbw_gw *, const struct can_frame *,
                                 dbw_time_ns) = dbw_gw_canrx_frame;
static void (*volatile table_fn)(struct dbw_can_rx *, const struct can_frame *,
                                 dbw_time_ns) = bench_rx_table_frame;

static void usage(FILE *f)
{
    fprintf(f, "usage: dbw-bench-rx [--reps N] [--decode typed|table] [--vehicle FILE]\n"
               "  feeds a fixed mix of 464 valid received CAN frames (1.6 s of the seven\n"
               "  messages the gateway receives, at their DBC cycle times) N times (default\n"
               "  100) through dbw_gw_canrx_frame (typed, the daemon's receive path) or\n"
               "  bench_rx_table_frame (table: dbw_can_decode, then every signal through the\n"
               "  descriptor table); count instructions with valgrind --tool=callgrind\n"
               "  --toggle-collect=FUNCTION (tools/bench-rx.sh)\n"
               "  --vehicle FILE  the vehicle file of the gateway's config (default\n"
               "                  src/control/params/minibaja.ini, from the working directory)\n");
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-bench-rx"))
        return 0;
    long reps = 100;
    int table = 0;
    const char *vehicle = "src/control/params/minibaja.ini";
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(argv[i], "--reps") && i + 1 < argc) {
            reps = strtol(argv[++i], NULL, 10);
        } else if (!strcmp(argv[i], "--decode") && i + 1 < argc &&
                   (!strcmp(argv[i + 1], "typed") || !strcmp(argv[i + 1], "table"))) {
            table = !strcmp(argv[++i], "table");
        } else if (!strcmp(argv[i], "--vehicle") && i + 1 < argc) {
            vehicle = argv[++i];
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (reps < 1 || reps > 1000000) {
        usage(stderr);
        return 2;
    }
    char vpath[4096];
    if (!realpath(vehicle, vpath)) {
        fprintf(stderr,
                "dbw-bench-rx: vehicle file %s: not found (run from the repository or "
                "pass --vehicle)\n",
                vehicle);
        return 2;
    }
    static struct mix x;
    if (build_mix(&x))
        return 1;
    struct dbw_gw *g = table ? NULL : make_gateway(vpath);
    if (!table && !g)
        return 1;
    struct dbw_can_rx trx;
    dbw_can_rx_init(&trx);
    for (long r = 0; r < reps; r++) {
        dbw_time_ns t0 = (dbw_time_ns)(r + 1) * STRETCH_MS * DBW_NS_PER_MS;
        for (size_t i = 0; i < x.n; i++) {
            if (table)
                table_fn(&trx, &x.fr[i], t0 + x.t[i]);
            else
                typed_fn(g, &x.fr[i], t0 + x.t[i]);
        }
    }
    unsigned long long frames = (unsigned long long)reps * x.n, rejected = 0;
    const struct dbw_can_rx *rx = table ? &trx : &g->rx;
    for (size_t j = 0; j < N_RX; j++)
        for (int r = DBW_CAN_REJ_NONE + 1; r < DBW_CAN_REJ_COUNT; r++)
            rejected += dbw_can_rejects(rx, dbw_can_msg_at(rx_msgs[j]), (enum dbw_can_reject)r);
    rejected += rx->unknown_id;
    int rc = rejected != 0;
    printf("dbw-bench-rx: decode %s: %llu frames (%ld x a mix of %zu:", table ? "table" : "typed",
           frames, reps, x.n);
    for (size_t j = 0; j < N_RX; j++)
        printf(" %s %u", dbw_can_msg_at(rx_msgs[j])->name, x.per_msg[j]);
    printf("), %llu rejected", rejected);
    if (table) {
        printf(", signal sum %.6g\n", table_sum);
    } else {
        struct dbw_est_gps_fix fx;
        uint32_t fixes = 0;
        (void)dbw_mbox_latest_read(&g->mb_gps, &fx, NULL, &fixes);
        unsigned long long want = (unsigned long long)reps * x.per_msg[N_RX - 1];
        printf(", %u GPS fixes paired (of %llu)\n", fixes, want);
        rc |= fixes != want;
        dbw_gw_destroy(g);
    }
    return rc;
}
