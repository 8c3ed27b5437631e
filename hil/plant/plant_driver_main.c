/* plant_driver_main.c: dbw-plant-driver, the gateway's side of the bus for
 * the emulator's HIL tests. A test peer, not a mock: it speaks the DBC over
 * the real vcan with the real codec (counter + CRC), sends a scripted command
 * sequence on a 1 ms timerfd, decodes every report the emulator sends and
 * prints key=value results for tests/hil/test_plant.sh.
 *
 *   dbw-plant-driver --can IFACE SCRIPT       run a script against a running dbw-plant
 *   dbw-plant-driver replay --vehicle FILE --truth FILE [--model dynamic|kinematic]
 *                                              offline: drive ctl_plant (dbw-sim's plant)
 *                                              with the inputs of a 1 kHz truth log
 *   dbw-plant-driver analyze-step --vehicle FILE --truth FILE
 *                                              offline: delay, rate, lag of the steering
 *                                              step and the steady turn of a `step` run
 * Scripts (t in ms since the driver started; heartbeat every 100 ms, system
 * command every 20 ms, steering and throttle/brake commands every 20 ms
 * unless said otherwise):
 *   watchdog      DISABLE < 100, ENABLE after; steering 0.1 rad until 1200 then
 *                 silent: reports when the PLC disengages and why
 *   crc|repeat|dlc|range   engaged at 0.1 rad; at 1200 one bad steering frame
 *                 asking for -0.3 rad: reports whether it moved anything and
 *                 whether the PLC stayed engaged (it must: one bad frame is
 *                 only counted)
 *   burst         engaged at 0.1 rad; at 1200 four bad-CRC steering frames back
 *                 to back (-0.3 rad): disengage (E2E_ERROR) and how soon
 *   second        engaged at 0.1 rad; from 1210 a second sender (own counter
 *                 sequence, valid CRC, -0.3 rad) every 20 ms between the
 *                 genuine frames: disengage (SENDER_CONFLICT) and how soon
 *   noedge        ENABLE from the start (never DISABLE) until 1000; then a
 *                 proper DISABLE -> ENABLE (control: it engages)
 *   fault         DISABLE -> ENABLE with fresh commands (the scenario holds a fault)
 *   stale         steering silent 300..1000, DISABLE -> ENABLE at 800 (stale);
 *                 steering again from 1000, DISABLE -> ENABLE at 1300 (control)
 *   step          speed mode 2 m/s (the scenario starts the car at 2 m/s); steering
 *                 0 then 0.3 rad at 600; until 2300
 *   attack        issue 16's probe, an attacker's laptop on the bus: DISABLE < 100,
 *                 ENABLE after, heartbeat ENGAGED, steering 0.3 rad, throttle 0.3,
 *                 unauthenticated frames with the right counter and CRC, until
 *                 3000; reports enabled_ever, max_speed and the last reason (a
 *                 keyed dbw-plant must not engage nor move)
 *   forge         the same commands as authenticated frames (GW_*_AUTH after a
 *                 GW_AUTH_SYNC every 200 ms) without the key: counting
 *                 freshness, random MACs (a forger)
 * t = 0 is the first report received from the emulator (it waits up to 20 s
 * for one), so no script races the emulator's start-up.
 * Every script also prints stall_ms, the longest gap between two of its 1 ms
 * timer wake-ups (a loaded VM deschedules it; the tests retry a disturbed run).
 * Exit status: 0 ran (results printed), 1 runtime failure, 2 bad usage. */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "can/dbw_can_codec.h"
#include "can/dbw_can_port.h"
#include "common/dbw_version.h"
#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"
#include "plant/dbw_plant_plc.h"

static dbw_time_ns mono_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (dbw_time_ns)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
}

enum script {
    S_WATCHDOG,
    S_CRC,
    S_REPEAT,
    S_DLC,
    S_RANGE,
    S_NOEDGE,
    S_FAULT,
    S_STALE,
    S_STEP,
    S_BURST,
    S_SECOND,
    S_ATTACK,
    S_FORGE
};
static const char *const script_names[] = {"watchdog", "crc",    "repeat", "dlc",  "range",
                                           "noedge",   "fault",  "stale",  "step", "burst",
                                           "second",   "attack", "forge"};

struct drv {
    enum script sc;
    struct dbw_can_port port;
    struct dbw_can_tx tx;
    struct dbw_can_tx tx2; /* the second sender (script second) */
    struct dbw_can_rx rx;
    dbw_time_ns t0;
    dbw_time_ns event_tx_ns; /* when the script's bad frame(s) went out */
    int e2e_bit_last;        /* FAULT_CMD_E2E of the last report */
    /* results */
    uint64_t reports, report_rejects, steer_reports;
    dbw_time_ns last_steer_tx_ns;
    int last_steer_sent;      /* any steering command sent */
    int engaged_seen;         /* ENABLED = 1 seen (before the event) */
    int enabled_before_event; /* enabled in the last report before the event */
    dbw_time_ns disengage_ns; /* first report with ENABLED = 0 after the event */
    int reason_after;
    int timeout_bit, e2e_bit, fault_sensor_bit, fault_any_bit;
    double angle_before_sum;
    int angle_before_n;
    double angle_ref;
    double max_dev_after;
    double angle_cmd_after;
    int enabled_after; /* last report */
    int enabled_ever_phase1, enabled_ever_phase2;
    double last_angle, last_speed;
    double max_speed;                    /* largest TRACTION_REPORT SPEED */
    int enabled_ever;                    /* any report ENABLED = 1 (either PLC) */
    int reason_last;                     /* DISENGAGE_REASON of the last steering report */
    uint64_t forge_rng;                  /* script forge: the forger's MACs */
    uint32_t forge_epoch;                /* script forge: its EPOCH values */
    uint8_t forge_n[DBW_CAN_N_MESSAGES]; /* script forge: frames per message since its sync */
    uint64_t send_fail;
    dbw_time_ns max_gap_ns;
};

static void set_sig(const struct dbw_can_msg_desc *d, void *m, const char *name, double v)
{
    int i = dbw_can_signal_index(d, name);
    if (i >= 0)
        (void)d->signals[i].set(m, v);
}

static int send_frame(struct drv *dv, const struct can_frame *f)
{
    if (dbw_can_port_send(&dv->port, f, NULL) != DBW_OK) {
        dv->send_fail++;
        return -1;
    }
    return 0;
}

/* script forge: the authenticated twin's FRESHNESS counts like a genuine
 * sender's (n = 1, 2, .. since the forger's last sync) and the MAC is random:
 * without the key a forger can do no better */
static dbw_status_t forge_tag(void *ctx, const struct dbw_can_msg_desc *d, const void *msg,
                              const uint8_t payload[4], uint32_t *fresh, uint32_t *mac,
                              struct dbw_error *err)
{
    (void)msg, (void)payload, (void)err;
    struct drv *dv = ctx;
    dv->forge_rng ^= dv->forge_rng << 13;
    dv->forge_rng ^= dv->forge_rng >> 7;
    dv->forge_rng ^= dv->forge_rng << 17;
    *fresh = d->secoc == 2 ? 0 : (uint32_t)(++dv->forge_n[d->index] & 15u);
    *mac = (uint32_t)(dv->forge_rng & 0xFFFFFFFu);
    return DBW_OK;
}

/* the authenticated twin of a command (script forge) */
static size_t twin(const struct drv *dv, size_t idx)
{
    if (dv->sc != S_FORGE)
        return idx;
    switch (idx) {
    case MINIBAJA_IDX_GW_SYSTEM_CMD: return MINIBAJA_IDX_GW_SYSTEM_CMD_AUTH;
    case MINIBAJA_IDX_GW_HEARTBEAT: return MINIBAJA_IDX_GW_HEARTBEAT_AUTH;
    case MINIBAJA_IDX_GW_STEERING_CMD: return MINIBAJA_IDX_GW_STEERING_CMD_AUTH;
    case MINIBAJA_IDX_GW_SPEED_CMD: return MINIBAJA_IDX_GW_SPEED_CMD_AUTH;
    case MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD: return MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD_AUTH;
    default: return idx;
    }
}

static int encode(struct drv *dv, size_t idx, const char *n1, double v1, const char *n2, double v2,
                  struct can_frame *f)
{
    const struct dbw_can_msg_desc *d = dbw_can_msg_at(twin(dv, idx));
    dbw_can_any_msg m;
    memset(&m, 0, sizeof m);
    if (n1)
        set_sig(d, &m, n1, v1);
    if (n2)
        set_sig(d, &m, n2, v2);
    struct dbw_error err;
    if (dbw_can_encode(d, &m, &dv->tx, f, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant-driver: encode %s: %s\n", d->name, err.msg);
        return -1;
    }
    return 0;
}

static int t_event(const struct drv *dv)
{
    switch (dv->sc) {
    case S_ATTACK:
    case S_FORGE: return 1000000; /* no event: every report counts as before it */
    case S_WATCHDOG:
    case S_CRC:
    case S_REPEAT:
    case S_DLC:
    case S_RANGE:
    case S_BURST:
    case S_SECOND: return 1200;
    case S_STEP: return 600;
    default: return 1000;
    }
}

static int t_end(const struct drv *dv)
{
    switch (dv->sc) {
    case S_ATTACK:
    case S_FORGE: return 3000;
    case S_STEP: return 2300;
    case S_NOEDGE:
    case S_STALE: return 1800;
    default: return 1800;
    }
}

/* What the gateway sends at ms t. */
static void schedule(struct drv *dv, int t)
{
    struct can_frame f;
    enum script sc = dv->sc;
    if (sc == S_FORGE && t % 200 == 0) {
        memset(dv->forge_n, 0, sizeof dv->forge_n);
        if (encode(dv, MINIBAJA_IDX_GW_AUTH_SYNC, "EPOCH", ++dv->forge_epoch, NULL, 0, &f) == 0)
            send_frame(dv, &f);
    }
    if (t % 100 == 0 && encode(dv, MINIBAJA_IDX_GW_HEARTBEAT, "STATE", 2, "CONTROL_MODE",
                               sc == S_STEP ? 1 : 2, &f) == 0)
        send_frame(dv, &f);
    if (sc == S_SECOND && t >= 1200 && t % 20 == 10) {
        /* a second sender on GW_STEERING_CMD: its own counter sequence, valid CRC */
        struct dbw_can_tx mine = dv->tx;
        dv->tx = dv->tx2;
        if (encode(dv, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", -0.3, NULL, 0, &f) == 0)
            send_frame(dv, &f);
        dv->tx2 = dv->tx;
        dv->tx = mine;
        if (t == 1210)
            dv->event_tx_ns = mono_now();
    }
    if (t % 20 != 0)
        return;
    int req;
    switch (sc) {
    case S_NOEDGE:
        req = t < 1000   ? DBW_PLANT_REQ_ENABLE
              : t < 1300 ? DBW_PLANT_REQ_DISABLE
                         : DBW_PLANT_REQ_ENABLE;
        break;
    case S_STALE:
        req = t < 800    ? DBW_PLANT_REQ_DISABLE
              : t < 1000 ? DBW_PLANT_REQ_ENABLE
              : t < 1300 ? DBW_PLANT_REQ_DISABLE
                         : DBW_PLANT_REQ_ENABLE;
        break;
    default: req = t < 100 ? DBW_PLANT_REQ_DISABLE : DBW_PLANT_REQ_ENABLE; break;
    }
    if (encode(dv, MINIBAJA_IDX_GW_SYSTEM_CMD, "REQUEST", req, "REASON", 1, &f) == 0)
        send_frame(dv, &f);
    int steer_on = 1;
    double angle = 0.1;
    if (sc == S_WATCHDOG && t >= 1200)
        steer_on = 0;
    if (sc == S_STALE && t >= 300 && t < 1000)
        steer_on = 0;
    if (sc == S_STEP || sc == S_ATTACK || sc == S_FORGE)
        angle = sc == S_STEP && t < 600 ? 0.0 : 0.3;
    if (sc == S_BURST && t == 1200) {
        /* 4 bad-CRC steering frames back to back (the strike limit) */
        for (int k = 0; k < 4; k++)
            if (encode(dv, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", -0.3, NULL, 0, &f) == 0) {
                f.data[f.can_dlc - 1] ^= 0x5a;
                send_frame(dv, &f);
            }
        dv->event_tx_ns = mono_now();
    }
    int bad = (sc == S_CRC || sc == S_REPEAT || sc == S_DLC || sc == S_RANGE) && t == 1200;
    if (bad)
        dv->event_tx_ns = mono_now();
    if (steer_on) {
        if (bad) {
            struct dbw_can_tx saved = dv->tx;
            if (sc == S_REPEAT) {
                /* the counter of the previous frame again */
                size_t i = MINIBAJA_IDX_GW_STEERING_CMD;
                dv->tx.msg[i].next_counter = (uint8_t)((dv->tx.msg[i].next_counter + 15) % 16);
            }
            if (encode(dv, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", sc == S_RANGE ? 0.6 : -0.3, NULL,
                       0, &f) == 0) {
                if (sc == S_CRC) {
                    f.data[f.can_dlc - 1] ^= 0x5a;
                } else if (sc == S_DLC) {
                    f.can_dlc = 5;
                } else if (sc == S_RANGE) {
                    int16_t raw = 7000; /* 0.7 rad, the DBC allows 0.6 */
                    memcpy(f.data, &raw, 2);
                    f.data[f.can_dlc - 1] =
                        dbw_can_e2e_crc(f.can_id, f.data, (size_t)f.can_dlc - 1);
                }
                send_frame(dv, &f);
            }
            if (sc == S_REPEAT)
                dv->tx = saved; /* the next good frame continues the sequence */
        } else if (encode(dv, MINIBAJA_IDX_GW_STEERING_CMD, "ANGLE", angle, NULL, 0, &f) == 0) {
            if (send_frame(dv, &f) == 0) {
                dv->last_steer_tx_ns = mono_now();
                dv->last_steer_sent = 1;
            }
        }
    }
    if (sc == S_STEP) {
        if (encode(dv, MINIBAJA_IDX_GW_SPEED_CMD, "SPEED", 2.0, NULL, 0, &f) == 0)
            send_frame(dv, &f);
    } else if (encode(dv, MINIBAJA_IDX_GW_THROTTLE_BRAKE_CMD, "THROTTLE",
                      sc == S_ATTACK || sc == S_FORGE ? 0.3 : 0.0, "BRAKE",
                      sc == S_ATTACK || sc == S_FORGE ? 0.0 : 0.2, &f) == 0) {
        send_frame(dv, &f);
    }
}

static void on_report(struct drv *dv, const struct can_frame *f, dbw_time_ns ts)
{
    dbw_can_any_msg m;
    struct dbw_can_rx_info info;
    dbw_status_t st = dbw_can_decode(&dv->rx, f, ts, &m, sizeof m, &info, NULL);
    dv->reports++;
    if (st != DBW_OK) {
        dv->report_rejects++;
        return;
    }
    if (info.desc->index == MINIBAJA_IDX_TRACTION_REPORT) {
        dv->last_speed = minibaja_traction_report_speed_decode(m.traction_report.speed);
        if (dv->last_speed > dv->max_speed)
            dv->max_speed = dv->last_speed;
        if (m.traction_report.enabled)
            dv->enabled_ever = 1;
        return;
    }
    if (info.desc->index != MINIBAJA_IDX_STEERING_REPORT)
        return;
    const struct minibaja_steering_report_t *r = &m.steering_report;
    dv->steer_reports++;
    int t = (int)((ts - dv->t0) / DBW_NS_PER_MS);
    double angle = minibaja_steering_report_angle_actual_decode(r->angle_actual);
    dv->last_angle = angle;
    dv->reason_last = r->disengage_reason;
    if (r->enabled)
        dv->enabled_ever = 1;
    int te = t_event(dv);
    if (r->fault_sensor || r->fault_drive || r->fault_power)
        dv->fault_any_bit = 1;
    if (r->fault_sensor)
        dv->fault_sensor_bit = 1;
    if (t < te) {
        if (r->enabled)
            dv->engaged_seen = 1, dv->enabled_ever_phase1 = 1;
        dv->enabled_before_event = r->enabled;
        if (t >= te - 100) {
            dv->angle_before_sum += angle;
            dv->angle_before_n++;
        }
        return;
    }
    if (r->enabled)
        dv->enabled_ever_phase2 = 1;
    if (dv->angle_before_n &&
        dv->max_dev_after < fabs(angle - dv->angle_before_sum / dv->angle_before_n))
        dv->max_dev_after = fabs(angle - dv->angle_before_sum / dv->angle_before_n);
    if (!r->enabled && dv->disengage_ns == 0) {
        dv->disengage_ns = ts;
        dv->reason_after = r->disengage_reason;
        dv->timeout_bit = r->fault_cmd_timeout;
        dv->e2e_bit = r->fault_cmd_e2_e;
    }
    dv->angle_cmd_after = minibaja_steering_report_angle_cmd_decode(r->angle_cmd);
    dv->enabled_after = r->enabled;
    dv->e2e_bit_last = r->fault_cmd_e2_e;
}

static int run_script(const char *ifname, enum script sc)
{
    struct drv dv;
    memset(&dv, 0, sizeof dv);
    dv.sc = sc;
    dbw_can_tx_init(&dv.tx);
    dbw_can_tx_init(&dv.tx2);
    dv.tx2.msg[MINIBAJA_IDX_GW_STEERING_CMD].next_counter =
        8; /* out of phase with the genuine one */
    dbw_can_rx_init(&dv.rx);
    dv.forge_rng = 0x9E3779B97F4A7C15u;
    dbw_can_tx_set_auth(&dv.tx, forge_tag, &dv);
    uint32_t ids[] = {MINIBAJA_STEERING_REPORT_FRAME_ID, MINIBAJA_TRACTION_REPORT_FRAME_ID};
    struct dbw_error err;
    if (dbw_can_port_open(&dv.port, ifname, ids, 2, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant-driver: %s\n", err.msg);
        return 2;
    }
    int tfd = timerfd_create(CLOCK_MONOTONIC, 0);
    if (tfd < 0) {
        fprintf(stderr, "dbw-plant-driver: timerfd: %s\n", strerror(errno));
        return 1;
    }
    /* wait for the emulator: its first report starts the script */
    dbw_time_ns wait_until = mono_now() + 20 * DBW_NS_PER_S;
    int up = 0;
    while (!up && mono_now() < wait_until) {
        struct can_frame f;
        dbw_time_ns ts;
        enum dbw_can_rx_kind kind;
        if (dbw_can_port_recv(&dv.port, &f, &ts, &kind, NULL) == DBW_OK) {
            up = kind == DBW_CAN_RX_DATA;
        } else {
            struct timespec nap = {0, 2000000};
            nanosleep(&nap, NULL);
        }
    }
    if (!up) {
        fprintf(stderr, "dbw-plant-driver: no report from the emulator on %s within 20 s\n",
                ifname);
        dbw_can_port_close(&dv.port);
        close(tfd);
        return 1;
    }
    dv.t0 = mono_now();
    /* 2 ms wake-ups (the schedule is per ms, caught up in order): half the
     * timer load of a 1 ms tick in an emulated VM */
    struct itimerspec its = {.it_interval = {0, 2000000}, .it_value = {0, 2000000}};
    timerfd_settime(tfd, 0, &its, NULL);
    int next = 0;
    int end = t_end(&dv);
    dbw_time_ns prev = dv.t0;
    while (next <= end) {
        uint64_t exp;
        if (read(tfd, &exp, sizeof exp) < 0 && errno != EINTR)
            break;
        dbw_time_ns wake = mono_now();
        if (wake - prev > dv.max_gap_ns)
            dv.max_gap_ns = wake - prev;
        prev = wake;
        int now_ms = (int)((mono_now() - dv.t0) / DBW_NS_PER_MS);
        /* catch up the schedule (each ms once, in order) */
        for (; next <= now_ms && next <= end; next++)
            schedule(&dv, next);
        for (;;) {
            struct can_frame f;
            dbw_time_ns ts;
            enum dbw_can_rx_kind kind;
            if (dbw_can_port_recv(&dv.port, &f, &ts, &kind, NULL) != DBW_OK)
                break;
            if (kind == DBW_CAN_RX_DATA)
                on_report(&dv, &f, ts);
        }
    }
    close(tfd);
    dbw_can_port_close(&dv.port);
    printf("script=%s\n", script_names[sc]);
    printf("reports=%" PRIu64 "\nsteer_reports=%" PRIu64 "\nreport_rejects=%" PRIu64
           "\nsend_fail=%" PRIu64 "\n",
           dv.reports, dv.steer_reports, dv.report_rejects, dv.send_fail);
    printf("enabled_before_event=%d\nengaged_seen=%d\n", dv.enabled_before_event, dv.engaged_seen);
    printf("enabled_phase1=%d\nenabled_phase2=%d\nenabled_last=%d\n", dv.enabled_ever_phase1,
           dv.enabled_ever_phase2, dv.enabled_after);
    if (dv.disengage_ns && dv.last_steer_sent)
        printf("disengage_after_last_cmd_ms=%.3f\n",
               (double)(dv.disengage_ns - dv.last_steer_tx_ns) / 1e6);
    if (dv.disengage_ns && dv.event_tx_ns)
        printf("disengage_after_event_ms=%.3f\n", (double)(dv.disengage_ns - dv.event_tx_ns) / 1e6);
    printf("e2e_bit_last=%d\n", dv.e2e_bit_last);
    printf("reason=%d\nreason_name=%s\ntimeout_bit=%d\ne2e_bit=%d\nfault_sensor_bit=%d\n",
           dv.reason_after, dbw_plant_disengage_name(dv.reason_after), dv.timeout_bit, dv.e2e_bit,
           dv.fault_sensor_bit);
    printf("angle_before=%.4f\nmax_dev_after=%.5f\nangle_cmd_after=%.4f\n",
           dv.angle_before_n ? dv.angle_before_sum / dv.angle_before_n : NAN, dv.max_dev_after,
           dv.angle_cmd_after);
    printf("last_angle=%.4f\nlast_speed=%.3f\n", dv.last_angle, dv.last_speed);
    printf("enabled_ever=%d\nmax_speed=%.3f\nreason_last=%d\nreason_last_name=%s\n",
           dv.enabled_ever, dv.max_speed, dv.reason_last, dbw_plant_disengage_name(dv.reason_last));
    printf("stall_ms=%.1f\n", (double)dv.max_gap_ns / 1e6);
    return 0;
}

/* ---- replay: the truth log's inputs through ctl_plant, offline ------------- */

#define NCOL 32

static int split(char *line, double *v, int max)
{
    int n = 0;
    char *s = line;
    while (n < max) {
        char *end;
        v[n++] = strtod(s, &end);
        if (*end != ',')
            break;
        s = end + 1;
    }
    return n;
}

static int replay(int argc, char **argv)
{
    const char *vehicle = NULL, *truth = NULL;
    int model = 1;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--vehicle"))
            vehicle = argv[i + 1];
        else if (!strcmp(argv[i], "--truth"))
            truth = argv[i + 1];
        else if (!strcmp(argv[i], "--model"))
            model = strcmp(argv[i + 1], "kinematic") != 0;
        else {
            fprintf(stderr, "dbw-plant-driver replay: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (!vehicle || !truth) {
        fprintf(stderr, "usage: dbw-plant-driver replay --vehicle FILE --truth FILE [--model M]\n");
        return 2;
    }
    struct ctl_vehicle_params veh;
    struct dbw_error err;
    if (dbw_cfg_vehicle_load(vehicle, &veh, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant-driver: %s\n", err.msg);
        return 2;
    }
    FILE *f = fopen(truth, "r");
    if (!f) {
        fprintf(stderr, "dbw-plant-driver: %s: %s\n", truth, strerror(errno));
        return 2;
    }
    char line[1024];
    if (!fgets(line, sizeof line, f)) {
        fprintf(stderr, "dbw-plant-driver: %s: empty\n", truth);
        return 2;
    }
    /* columns: t x y theta speed steer setpoint cmd beta yaw throttle brake ... */
    struct ctl_plant *pl = NULL;
    if (ctl_plant_create(&veh, model ? CTL_PLANT_DYNAMIC : CTL_PLANT_KINEMATIC, &pl, &err) !=
        DBW_OK) {
        fprintf(stderr, "dbw-plant-driver: %s\n", err.msg);
        return 1;
    }
    double v[NCOL];
    double prev_t = 0.0;
    long rows = 0, gaps = 0;
    double ex = 0, ey = 0, eth = 0, esp = 0, est = 0, ebeta = 0, eyaw = 0;
    while (fgets(line, sizeof line, f)) {
        if (split(line, v, NCOL) < 12)
            continue;
        if (rows == 0) {
            struct ctl_pose pose = {v[1], v[2], v[3]};
            ctl_plant_reset(pl, &pose, v[4]);
            prev_t = v[0];
            rows++;
            continue;
        }
        long steps = lround((v[0] - prev_t) * 1000.0);
        if (steps != 1)
            gaps++;
        for (long k = 0; k < steps; k++)
            ctl_plant_step(pl, v[6], v[10], v[11], 1e-3);
        prev_t = v[0];
        struct ctl_plant_state s;
        ctl_plant_state(pl, &s);
        ex = fmax(ex, fabs(s.x_m - v[1]));
        ey = fmax(ey, fabs(s.y_m - v[2]));
        eth = fmax(eth, fabs(s.theta_rad - v[3]));
        esp = fmax(esp, fabs(s.speed_m_s - v[4]));
        est = fmax(est, fabs(s.steer_rad - v[5]));
        ebeta = fmax(ebeta, fabs(s.beta_rad - v[8]));
        eyaw = fmax(eyaw, fabs(s.yaw_rate_rad_s - v[9]));
        rows++;
    }
    fclose(f);
    ctl_plant_destroy(pl);
    printf("rows=%ld\ngaps=%ld\n", rows, gaps);
    printf("max_err_x_m=%.3e\nmax_err_y_m=%.3e\nmax_err_theta_rad=%.3e\nmax_err_speed_m_s=%.3e\n"
           "max_err_steer_rad=%.3e\nmax_err_beta_rad=%.3e\nmax_err_yaw_rate_rad_s=%.3e\n",
           ex, ey, eth, esp, est, ebeta, eyaw);
    return 0;
}

/* ---- analyze-step: the steering step and the steady turn of a truth log ---- */

static int col_index(const char *header, const char *name)
{
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", header);
    int i = 0;
    for (char *tok = strtok(buf, ",\n"); tok; tok = strtok(NULL, ",\n"), i++)
        if (!strcmp(tok, name))
            return i;
    return -1;
}

static int analyze_step(int argc, char **argv)
{
    const char *vehicle = NULL, *truth = NULL;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--vehicle"))
            vehicle = argv[i + 1];
        else if (!strcmp(argv[i], "--truth"))
            truth = argv[i + 1];
    }
    if (!vehicle || !truth) {
        fprintf(stderr, "usage: dbw-plant-driver analyze-step --vehicle FILE --truth FILE\n");
        return 2;
    }
    struct ctl_vehicle_params veh;
    struct dbw_error err;
    if (dbw_cfg_vehicle_load(vehicle, &veh, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant-driver: %s\n", err.msg);
        return 2;
    }
    FILE *f = fopen(truth, "r");
    char line[1024];
    if (!f || !fgets(line, sizeof line, f)) {
        fprintf(stderr, "dbw-plant-driver: %s: cannot read\n", truth);
        return 2;
    }
    int ct = col_index(line, "t_s"), cs = col_index(line, "steer_rad"),
        cp = col_index(line, "steer_setpoint_rad"), cu = col_index(line, "speed_m_s"),
        cy = col_index(line, "yaw_rate_rad_s"), cb = col_index(line, "beta_rad"),
        ce = col_index(line, "steer_enabled"), cte = col_index(line, "trac_enabled"),
        ctr = col_index(line, "trac_reason");
    if (ct < 0 || cs < 0 || cp < 0 || cu < 0 || cy < 0 || cb < 0 || ce < 0 || cte < 0 || ctr < 0) {
        fprintf(stderr, "dbw-plant-driver: %s: missing columns\n", truth);
        return 2;
    }
    size_t cap = 1 << 15, n = 0;
    double *t = malloc(cap * sizeof *t), *st = malloc(cap * sizeof *st),
           *sp = malloc(cap * sizeof *sp);
    double v[NCOL];
    /* per row: both PLCs engaged, and the state for the steady turn */
    char *eng = malloc(cap);
    int last_trac_reason = 0;
    double *uu = malloc(cap * sizeof *uu), *yy = malloc(cap * sizeof *yy),
           *bb = malloc(cap * sizeof *bb);
    while (t && st && sp && eng && uu && yy && bb && fgets(line, sizeof line, f)) {
        if (split(line, v, NCOL) <= (cte > ce ? cte : ce))
            continue;

        if (n == cap) {
            cap *= 2;
            t = realloc(t, cap * sizeof *t);
            st = realloc(st, cap * sizeof *st);
            sp = realloc(sp, cap * sizeof *sp);
            eng = realloc(eng, cap);
            uu = realloc(uu, cap * sizeof *uu);
            yy = realloc(yy, cap * sizeof *yy);
            bb = realloc(bb, cap * sizeof *bb);
            if (!t || !st || !sp || !eng || !uu || !yy || !bb)
                break;
        }
        t[n] = v[ct];
        st[n] = v[cs];
        sp[n] = v[cp];
        eng[n] = v[ce] > 0.5 && v[cte] > 0.5;
        last_trac_reason = (int)v[ctr];
        uu[n] = v[cu];
        yy[n] = v[cy];
        bb[n] = v[cb];
        n++;
    }
    fclose(f);
    if (!t || !st || !sp || !eng || !uu || !yy || !bb) {
        fprintf(stderr, "dbw-plant-driver: out of memory\n");
        return 1;
    }
    /* the engaged interval: from the first row with both PLCs engaged to the
     * last (after the script ends the commands stop and both time out, which
     * is not part of the step); any disengaged row inside it is a failure */
    size_t e0 = 0, e1 = n;
    while (e0 < n && !eng[e0])
        e0++;
    while (e1 > e0 && !eng[e1 - 1])
        e1--;
    long disengaged_rows = 0;
    for (size_t i = e0; i < e1; i++)
        disengaged_rows += !eng[i];
    /* after the engaged run (the script stopped sending): the traction PLC's
     * stop. Deceleration from 20 ms differences of the speed. */
    double stop_decel = 0.0, stop_end_speed = e1 < n ? uu[n - 1] : NAN;
    double stop_s = e1 < n ? t[n - 1] - t[e1] : 0.0;
    for (size_t i = e1 + 20; i < n; i += 1)
        stop_decel = fmax(stop_decel, -(uu[i] - uu[i - 20]) / (t[i] - t[i - 20]));
    size_t n_all = n;
    n = e1; /* analyse the engaged run only */
    size_t k0 = 0;
    while (k0 < n && !(sp[k0] > 0.15))
        k0++;
    if (k0 + 2 >= n) {
        printf("error=the steering step never reached the drive (not engaged?)\n");
        return 0;
    }
    double t0 = t[k0] - 0.001; /* the setpoint acts from the step ending at t[k0] */
    size_t k1 = k0;
    while (k1 < n && !(st[k1] > 1e-6))
        k1++;
    double S = sp[k0];
    for (size_t i = k0; i < n; i++)
        if (sp[i] > S)
            S = sp[i]; /* the target, not a held value after a disengage */
    double rate = 0.0;
    for (size_t i = k0 + 1; i < n; i++)
        rate = fmax(rate, (st[i] - st[i - 1]) / (t[i] - t[i - 1]));
    /* exponential tail: once S - steer < rate_max * lag the drive is a pure lag */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    long m = 0;
    for (size_t i = k1; i < n; i++) {
        double e = S - st[i];
        if (e > 0.005 && e < 0.8 * veh.steer_rate_max_rad_s * veh.steer_lag_s) {
            double y = log(e);
            sx += t[i];
            sy += y;
            sxx += t[i] * t[i];
            sxy += t[i] * y;
            m++;
        }
    }
    double slope = m > 2 ? (m * sxy - sx * sy) / (m * sxx - sx * sx) : NAN;
    double L = veh.cg_to_front_m + veh.cg_to_rear_m;
    double K = veh.mass_kg / L *
               (veh.cg_to_rear_m / veh.cornering_front_n_rad -
                veh.cg_to_front_m / veh.cornering_rear_n_rad); /* understeer gradient */
    double d = st[n - 1];
    double u = uu[n - 1], yaw = yy[n - 1], beta = bb[n - 1];
    printf("disengaged_rows=%ld\n", disengaged_rows);
    printf("engaged_s=%.3f\n", t[n - 1] - t[e0]);
    printf("after_step_s=%.3f\n", t[n - 1] - t0);
    printf("delay_s=%.4f\n", k1 < n ? t[k1] - 0.001 - t0 : NAN);
    printf("rate_max_rad_s=%.5f\n", rate);
    printf("tau_s=%.5f\n", -1.0 / slope);
    printf("tail_points=%ld\n", m);
    printf("final_err_rad=%.2e\n", fabs(S - st[n - 1]));
    printf("steer_rad=%.5f\n", d);
    printf("speed_m_s=%.4f\n", u);
    printf("yaw_rate_rad_s=%.5f\n", yaw);
    printf("beta_rad=%.5f\n", beta);
    printf("yaw_kin_rad_s=%.5f\n", u * tan(d) / L);
    printf("yaw_linear_bicycle_rad_s=%.5f\n", u * d / (L + K * u * u));
    printf("understeer_gradient_rad_s2_m=%.6f\n", K);
    printf("radius_m=%.4f\n", yaw != 0.0 ? u / yaw : INFINITY);
    printf("stop_s=%.3f\nstop_reason=%d\nstop_decel_max_m_s2=%.4f\nstop_end_speed_m_s=%.4f\n",
           stop_s, n_all > e1 ? last_trac_reason : -1, stop_decel, stop_end_speed);
    free(t);
    free(st);
    free(sp);
    free(eng);
    free(uu);
    free(yy);
    free(bb);
    return 0;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-plant-driver"))
        return 0;
    if (argc >= 2 && !strcmp(argv[1], "replay"))
        return replay(argc, argv);
    if (argc >= 2 && !strcmp(argv[1], "analyze-step"))
        return analyze_step(argc, argv);
    if (argc != 4 || strcmp(argv[1], "--can")) {
        fprintf(stderr,
                "usage: dbw-plant-driver --can IFACE SCRIPT\n"
                "       dbw-plant-driver replay --vehicle FILE --truth FILE [--model M]\n"
                "scripts: watchdog crc repeat dlc range burst second noedge fault stale step\n");
        return 2;
    }
    for (size_t i = 0; i < sizeof script_names / sizeof script_names[0]; i++)
        if (!strcmp(argv[3], script_names[i]))
            return run_script(argv[2], (enum script)i);
    fprintf(stderr, "dbw-plant-driver: unknown script '%s'\n", argv[3]);
    return 2;
}
