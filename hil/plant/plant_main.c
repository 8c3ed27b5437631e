/* plant_main.c: dbw-plant, the Mini-Baja's other bus nodes on SocketCAN.
 *
 *   dbw-plant --can IFACE --vehicle FILE --scenario FILE [--seed N]
 *             [--truth OUT.csv] [--duration S] [--dump-scenario]
 *             [--secoc-key FILE [--secoc-state FILE]] [--wake-ms N]
 *
 * --secoc-key keys the PLCs (issue 16, dbw_plant_set_auth): they obey only
 * the authenticated commands; --secoc-state keeps their last accepted epoch
 * across restarts (a PLC power cycle).
 *
 * One process, one epoll loop: a 1 ms timerfd on CLOCK_MONOTONIC drives the
 * emulator (dbw_plant_tick, always fixed 1 ms steps; when the loop is late it
 * catches up with several steps; --wake-ms N, 1 to 10, wakes it every N ms
 * instead: the same 1 ms physics steps, N at a time, and each frame still
 * acts at its kernel receive time, but the frames the steps produce leave up
 * to N - 1 ms late, in bursts; for a host that runs several plants, such as
 * the fleet test's TCG VM), the port's fd delivers the gateway's frames
 * (each applied after the steps up to its kernel receive time), a signalfd
 * ends the run cleanly on SIGINT/SIGTERM. Frames produced by a step are sent
 * right after it (non-blocking; a full kernel queue is counted, the frame
 * dropped). Truth rows never touch a file from the loop: the loop moves them
 * from the emulator's ring into a bounded single-producer single-consumer
 * ring (C11 atomics, no lock) that a writer thread drains every 20 ms into a
 * 1 MiB stdio buffer (flushed once per second); a full ring drops rows and
 * counts them (reported at exit), so a slow disk never stalls the 1 ms loop.
 * Exit status: 0 done, 1 runtime failure, 2 bad arguments / files / interface. */
#include <errno.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdatomic.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "can/dbw_can_port.h"
#include "common/dbw_version.h"
#include "config/dbw_cfg_vehicle.h"
#include "plant/dbw_plant.h"
#include "plant/dbw_plant_plc.h"

static void usage(FILE *f)
{
    fprintf(f, "usage: dbw-plant --can IFACE --vehicle FILE --scenario FILE [--seed N]\n"
               "                 [--truth OUT.csv] [--duration S] [--dump-scenario]\n"
               "                 [--secoc-key FILE [--secoc-state FILE]] [--wake-ms N]\n");
}

static dbw_time_ns mono_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (dbw_time_ns)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
}

#define TRUTH_Q 16384 /* rows: 16 s at 1 kHz */

struct truth_q {
    struct dbw_plant_truth rows[TRUTH_Q];
    _Atomic size_t head; /* written by the loop */
    _Atomic size_t tail; /* written by the writer thread */
    _Atomic int stop;
    uint64_t dropped; /* loop only */
    FILE *f;
    int write_error;
};

static void *truth_writer(void *arg)
{
    struct truth_q *q = arg;
    char line[512];
    dbw_time_ns last_flush = 0;
    for (;;) {
        int stopping = atomic_load_explicit(&q->stop, memory_order_acquire);
        size_t tail = atomic_load_explicit(&q->tail, memory_order_relaxed);
        size_t head = atomic_load_explicit(&q->head, memory_order_acquire);
        while (tail != head) {
            int n = dbw_plant_truth_format(&q->rows[tail % TRUTH_Q], line, sizeof line);
            if (fwrite(line, 1, (size_t)n, q->f) != (size_t)n)
                q->write_error = 1;
            tail++;
            atomic_store_explicit(&q->tail, tail, memory_order_release);
        }
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        dbw_time_ns now = (dbw_time_ns)ts.tv_sec * DBW_NS_PER_S + ts.tv_nsec;
        if (now - last_flush >= DBW_NS_PER_S) {
            fflush(q->f);
            last_flush = now;
        }
        if (stopping)
            break;
        struct timespec nap = {0, 20000000};
        nanosleep(&nap, NULL);
    }
    return NULL;
}

struct run {
    struct dbw_plant *plant;
    struct dbw_can_port port, flood;
    int have_flood;
    FILE *truth;
    char *truth_buf;
    struct truth_q *q;
    uint64_t tx_fail;
    uint64_t max_catchup;
    uint64_t late_wakeups;
    uint64_t wake_steps; /* steps per wake-up on time (--wake-ms) */
};

static void drain(struct run *r)
{
    struct dbw_plant_tx t;
    while (dbw_plant_tx_pop(r->plant, &t)) {
        struct dbw_can_port *port = (t.port == 1 && r->have_flood) ? &r->flood : &r->port;
        if (dbw_can_port_send(port, &t.frame, NULL) != DBW_OK)
            r->tx_fail++;
    }
    struct dbw_plant_truth row;
    while (dbw_plant_truth_pop(r->plant, &row)) {
        if (!r->q)
            continue;
        size_t head = atomic_load_explicit(&r->q->head, memory_order_relaxed);
        size_t tail = atomic_load_explicit(&r->q->tail, memory_order_acquire);
        if (head - tail >= TRUTH_Q) {
            r->q->dropped++;
            continue;
        }
        r->q->rows[head % TRUTH_Q] = row;
        atomic_store_explicit(&r->q->head, head + 1, memory_order_release);
    }
}

/* Run steps until plant time reaches target_ns (relative to the start). */
static int advance(struct run *r, dbw_time_ns target_ns, dbw_time_ns end_ns)
{
    uint64_t n = 0;
    while (dbw_plant_now(r->plant) + DBW_PLANT_STEP_NS <= target_ns &&
           dbw_plant_now(r->plant) < end_ns) {
        if (dbw_plant_tick(r->plant) != DBW_OK) {
            fprintf(stderr, "dbw-plant: the vehicle state became non-finite at t = %.3f s\n",
                    (double)dbw_plant_now(r->plant) * 1e-9);
            return -1;
        }
        drain(r);
        n++;
    }
    if (n > r->max_catchup)
        r->max_catchup = n;
    if (n > r->wake_steps)
        r->late_wakeups++;
    return 0;
}

/* Receive every queued frame (bounded per call), advancing the emulator to
 * each frame's receive time before applying it. */
static int rx_all(struct run *r, dbw_time_ns t0, dbw_time_ns end_ns)
{
    struct dbw_error err;
    for (int k = 0; k < 1024; k++) {
        struct can_frame f;
        dbw_time_ns ts;
        enum dbw_can_rx_kind kind;
        dbw_status_t st = dbw_can_port_recv(&r->port, &f, &ts, &kind, &err);
        if (st == DBW_E_AGAIN)
            return 0;
        if (st != DBW_OK) {
            fprintf(stderr, "dbw-plant: %s\n", err.msg);
            return 0;
        }
        if (kind != DBW_CAN_RX_DATA)
            continue;
        if (advance(r, ts - t0, end_ns) < 0)
            return -1;
        dbw_plant_on_frame(r->plant, &f);
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-plant"))
        return 0;
    const char *ifname = NULL, *vehicle = NULL, *scenario = NULL, *truth = NULL;
    uint64_t seed = 1;
    const char *secoc_key = NULL, *secoc_state = NULL;
    double duration_s = 0.0;
    long wake_ms = 1;
    int dump = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--dump-scenario")) {
            dump = 1;
            continue;
        }
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if (!v) {
            fprintf(stderr, "dbw-plant: %s needs a value\n", a);
            usage(stderr);
            return 2;
        }
        if (!strcmp(a, "--can"))
            ifname = v;
        else if (!strcmp(a, "--vehicle"))
            vehicle = v;
        else if (!strcmp(a, "--scenario"))
            scenario = v;
        else if (!strcmp(a, "--truth"))
            truth = v;
        else if (!strcmp(a, "--secoc-key"))
            secoc_key = v;
        else if (!strcmp(a, "--secoc-state"))
            secoc_state = v;
        else if (!strcmp(a, "--seed")) {
            char *end;
            errno = 0;
            seed = strtoull(v, &end, 0);
            if (errno || *end || !*v) {
                fprintf(stderr, "dbw-plant: --seed '%s': not an unsigned integer\n", v);
                return 2;
            }
        } else if (!strcmp(a, "--wake-ms")) {
            char *end;
            errno = 0;
            wake_ms = strtol(v, &end, 10);
            if (errno || *end || !*v || wake_ms < 1 || wake_ms > 10) {
                fprintf(stderr,
                        "dbw-plant: --wake-ms '%s': must be a whole number of milliseconds in "
                        "[1, 10]\n",
                        v);
                return 2;
            }
        } else if (!strcmp(a, "--duration")) {
            char *end;
            duration_s = strtod(v, &end);
            if (*end || !*v || !(duration_s > 0.0) || duration_s > 1e6) {
                fprintf(stderr,
                        "dbw-plant: --duration '%s': must be a number of seconds in (0, 1e6]\n", v);
                return 2;
            }
        } else {
            fprintf(stderr, "dbw-plant: unknown option %s\n", a);
            usage(stderr);
            return 2;
        }
        i++;
    }
    struct dbw_error err = {0};
    struct dbw_plant_scenario scn;
    dbw_plant_scn_defaults(&scn);
    if (scenario && dbw_plant_scn_load(scenario, &scn, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant: %s\n", err.msg);
        return 2;
    }
    if (dump) {
        return dbw_cfg_dump(stdout, dbw_plant_scn_schema(), &scn) == DBW_OK ? 0 : 1;
    }
    if (!ifname || !vehicle || !scenario) {
        fprintf(stderr, "dbw-plant: --can, --vehicle and --scenario are required\n");
        usage(stderr);
        return 2;
    }
    struct ctl_vehicle_params veh;
    if (dbw_cfg_vehicle_load(vehicle, &veh, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant: %s\n", err.msg);
        return 2;
    }
    struct run r;
    memset(&r, 0, sizeof r);
    r.port.fd = r.flood.fd = -1;
    r.wake_steps = (uint64_t)wake_ms; /* a 1 ms step (DBW_PLANT_STEP_NS) per ms */
    if (dbw_plant_create(&veh, &scn, seed, &r.plant, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant: %s\n", err.msg);
        return 2;
    }
    if (secoc_state && !secoc_key) {
        fprintf(stderr, "dbw-plant: --secoc-state needs --secoc-key\n");
        dbw_plant_destroy(r.plant);
        return 2;
    }
    if (secoc_key && dbw_plant_set_auth(r.plant, secoc_key, secoc_state, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant: --secoc-key: %s\n", err.msg);
        dbw_plant_destroy(r.plant);
        return 2;
    }
    uint32_t ids[16];
    size_t n_ids = dbw_plant_rx_ids(ids, 16);
    if (dbw_can_port_open(&r.port, ifname, ids, n_ids, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant: %s\n", err.msg);
        dbw_plant_destroy(r.plant);
        return 2;
    }
    /* room for a second of traffic while the loop is descheduled (the
     * default ~200 frames overflow in a stall and show as skipped counters);
     * SO_RCVBUFFORCE needs CAP_NET_ADMIN, plain SO_RCVBUF is capped by rmem_max */
    int rcvbuf = 4 << 20;
    if (setsockopt(dbw_can_port_fd(&r.port), SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf) <
        0)
        (void)setsockopt(dbw_can_port_fd(&r.port), SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    for (int i = 0; i < DBW_PLANT_EVENTS_MAX; i++)
        if (scn.ev[i].type == DBW_PLANT_EV_FLOOD)
            r.have_flood = 1;
    if (r.have_flood && dbw_can_port_open(&r.flood, ifname, NULL, 0, &err) != DBW_OK) {
        fprintf(stderr, "dbw-plant: flood sender: %s\n", err.msg);
        return 2;
    }
    if (truth) {
        r.truth = fopen(truth, "w");
        if (!r.truth) {
            fprintf(stderr, "dbw-plant: --truth %s: %s\n", truth, strerror(errno));
            return 2;
        }
        r.truth_buf = malloc(1 << 20);
        if (r.truth_buf)
            setvbuf(r.truth, r.truth_buf, _IOFBF, 1 << 20);
        fprintf(r.truth, "%s\n", dbw_plant_truth_header());
        r.q = calloc(1, sizeof *r.q);
        if (!r.q) {
            fprintf(stderr, "dbw-plant: out of memory\n");
            return 1;
        }
        r.q->f = r.truth;
    }
    pthread_t writer;
    int have_writer = 0;
    if (r.q) {
        /* the writer inherits a mask with SIGINT/SIGTERM blocked (set below
         * before the thread starts), so the signalfd alone receives them */
        sigset_t all;
        sigemptyset(&all);
        sigaddset(&all, SIGINT);
        sigaddset(&all, SIGTERM);
        sigprocmask(SIG_BLOCK, &all, NULL);
        if (pthread_create(&writer, NULL, truth_writer, r.q) != 0) {
            fprintf(stderr, "dbw-plant: cannot start the truth writer thread\n");
            return 1;
        }
        have_writer = 1;
    }

    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigprocmask(SIG_BLOCK, &mask, NULL);
    int sfd = signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC);
    int tfd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    int ep = epoll_create1(EPOLL_CLOEXEC);
    if (sfd < 0 || tfd < 0 || ep < 0) {
        fprintf(stderr, "dbw-plant: signalfd/timerfd/epoll: %s\n", strerror(errno));
        return 1;
    }
    dbw_time_ns t0 = mono_now();
    struct itimerspec its = {.it_interval = {0, wake_ms * DBW_NS_PER_MS},
                             .it_value = {(time_t)((t0 + DBW_NS_PER_MS) / DBW_NS_PER_S),
                                          (long)((t0 + DBW_NS_PER_MS) % DBW_NS_PER_S)}};
    timerfd_settime(tfd, TFD_TIMER_ABSTIME, &its, NULL);
    struct epoll_event ev = {.events = EPOLLIN};
    ev.data.fd = tfd;
    epoll_ctl(ep, EPOLL_CTL_ADD, tfd, &ev);
    ev.data.fd = dbw_can_port_fd(&r.port);
    epoll_ctl(ep, EPOLL_CTL_ADD, ev.data.fd, &ev);
    ev.data.fd = sfd;
    epoll_ctl(ep, EPOLL_CTL_ADD, sfd, &ev);
    if (r.have_flood) {
        /* the flood sender only transmits; drop whatever vcan echoes to it */
        ev.data.fd = dbw_can_port_fd(&r.flood);
        epoll_ctl(ep, EPOLL_CTL_ADD, ev.data.fd, &ev);
    }
    dbw_time_ns end_ns = duration_s > 0 ? (dbw_time_ns)(duration_s * 1e9) : INT64_MAX;
    fprintf(stderr, "dbw-plant: running on %s (seed %" PRIu64 ", scenario %s, wake every %ld ms)\n",
            ifname, seed, scenario, wake_ms);
    int rc = 0, stop = 0;
    while (!stop && dbw_plant_now(r.plant) < end_ns) {
        struct epoll_event evs[8];
        int n = epoll_wait(ep, evs, 8, 100);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            fprintf(stderr, "dbw-plant: epoll_wait: %s\n", strerror(errno));
            rc = 1;
            break;
        }
        for (int i = 0; i < n && !stop; i++) {
            int fd = evs[i].data.fd;
            if (fd == sfd) {
                stop = 1;
            } else if (fd == tfd) {
                uint64_t exp;
                while (read(tfd, &exp, sizeof exp) > 0) {
                }
            } else if (fd == dbw_can_port_fd(&r.port)) {
                /* drained below, on every wake-up */
            } else if (r.have_flood && fd == dbw_can_port_fd(&r.flood)) {
                struct can_frame f;
                dbw_time_ns ts;
                enum dbw_can_rx_kind kind;
                while (dbw_can_port_recv(&r.flood, &f, &ts, &kind, NULL) == DBW_OK) {
                }
            }
        }
        /* frames first, each after the steps up to its kernel receive time,
         * then the steps up to now: after a stall of this process the frames
         * queued meanwhile still act at the times they arrived */
        if (!stop && rx_all(&r, t0, end_ns) < 0)
            rc = 1, stop = 1;
        if (!stop && advance(&r, mono_now() - t0, end_ns) < 0)
            rc = 1, stop = 1;
    }
    drain(&r);
    struct dbw_plant_stats st;
    dbw_plant_stats(r.plant, &st);
    fprintf(stderr,
            "dbw-plant: t = %.3f s, %" PRIu64 " steps (largest catch-up %" PRIu64
            ", late wake-ups %" PRIu64 "), rx %" PRIu64 ", tx %" PRIu64 " (failed %" PRIu64
            ", dropped by events %" PRIu64 ", corrupted by events %" PRIu64 ", flood %" PRIu64
            ")\n",
            (double)dbw_plant_now(r.plant) * 1e-9, st.ticks, r.max_catchup, r.late_wakeups,
            st.frames_rx, st.tx_queued, r.tx_fail, st.tx_dropped_event, st.tx_corrupted_event,
            st.flood_queued);
    fprintf(stderr,
            "dbw-plant: port %s: rx %" PRIu64 ", kernel rx drops %" PRIu64 ", tx %" PRIu64
            ", tx queue full %" PRIu64 ", bus state %s\n",
            ifname, r.port.stats.rx_frames, r.port.stats.rx_dropped_kernel, r.port.stats.tx_frames,
            r.port.stats.tx_nobufs, dbw_can_bus_state_name(r.port.bus_state));
    fprintf(stderr,
            "dbw-plant: steering engaged %u, rejected crc %u counter %u dlc %u range %u, refused "
            "no_edge %u override %u fault %u heartbeat %u stale_cmd %u\n",
            st.engaged_steer, st.rej_steer[0], st.rej_steer[1], st.rej_steer[2], st.rej_steer[3],
            st.refused_steer[1], st.refused_steer[2], st.refused_steer[3], st.refused_steer[4],
            st.refused_steer[5]);
    fprintf(stderr,
            "dbw-plant: traction engaged %u, rejected crc %u counter %u dlc %u range %u, refused "
            "no_edge %u override %u fault %u heartbeat %u stale_cmd %u conflict %u\n",
            st.engaged_trac, st.rej_trac[0], st.rej_trac[1], st.rej_trac[2], st.rej_trac[3],
            st.refused_trac[1], st.refused_trac[2], st.refused_trac[3], st.refused_trac[4],
            st.refused_trac[5], st.refused_trac[6]);
    fprintf(stderr,
            "dbw-plant: e2e alarms: steering burst %u sender_conflict %u, traction burst %u "
            "sender_conflict %u\n",
            st.bursts_steer, st.conflicts_steer, st.bursts_trac, st.conflicts_trac);
    if (st.keyed)
        fprintf(stderr,
                "dbw-plant: authentication: syncs accepted %u rejected %u, dropped before a sync "
                "%u, rejected auth steering %u traction %u, auth alarms steering %u traction %u, "
                "syncs at or below the stored epoch %u\n",
                st.auth_syncs_ok, st.auth_syncs_rejected, st.auth_unsynced,
                st.rej_steer[DBW_PLANT_REJ_AUTH], st.rej_trac[DBW_PLANT_REJ_AUTH], st.auths_steer,
                st.auths_trac, st.auth_syncs_early);
    if (have_writer) {
        atomic_store_explicit(&r.q->stop, 1, memory_order_release);
        pthread_join(writer, NULL);
        if (r.q->dropped)
            fprintf(stderr, "dbw-plant: truth log: %" PRIu64 " rows dropped (writer too slow)\n",
                    r.q->dropped);
        if (r.q->write_error)
            rc = 1;
    }
    if (r.truth) {
        if (fclose(r.truth) != 0) {
            fprintf(stderr, "dbw-plant: --truth %s: %s\n", truth, strerror(errno));
            rc = 1;
        }
    }
    free(r.truth_buf);
    free(r.q);
    dbw_can_port_close(&r.port);
    dbw_can_port_close(&r.flood);
    dbw_plant_destroy(r.plant);
    close(tfd);
    close(sfd);
    close(ep);
    return rc;
}
