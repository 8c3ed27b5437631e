/* canprobe_main.c: dbw-canprobe, a bus test peer speaking the contract.
 *
 *   dbw-canprobe send --can IF [--rounds N] [--seed S] [--gap-us U] [--only NAME] [--bad-crc]
 *       encode every message of the contract (counter + CRC) with
 *       pseudo-random in-range values, send it, print one JSON line per
 *       frame: {"id":..,"name":..,"values":{SIGNAL: physical,...}};
 *       --bad-crc flips the CRC byte of every E2E frame after encoding
 *   dbw-canprobe recv --can IF [--ids all|NAME,NAME...] [--count N] [--timeout-ms T]
 *       receive and decode (E2E + range checks) the listed messages; one JSON
 *       line per delivered or rejected frame, then a summary line
 *   dbw-canprobe raw --can IF --id HEX --data HEX
 *       send one raw frame (foreign IDs, corrupted payloads)
 *
 * Authenticated messages (DbwSecOC, dbw_can_auth.h): the probe has no key.
 * send gives them the random FRESHNESS and MAC of the other signals (what a
 * forger without the key sends: a keyed PLC rejects them); recv decodes
 * them without verifying the MAC or the freshness (as candump + cantools
 * do), never as proof that a frame is authentic.
 *
 * Exit status: 0 done, 1 recv timeout before --count frames, 2 bad usage or
 * interface problem (the message names it). Used by tests/hil/test_can_vcan.sh. */
#include <errno.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "can/dbw_can_codec.h"
#include "can/dbw_can_port.h"
#include "common/dbw_version.h"

static _Noreturn void usage(void)
{
    fprintf(stderr, "usage: dbw-canprobe send|recv|raw --can IF [options] (see %s)\n", __FILE__);
    exit(2);
}

static uint64_t rng_next(uint64_t *s)
{
    /* xorshift64* */
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * UINT64_C(2685821657736338717);
}

static dbw_time_ns now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (dbw_time_ns)t.tv_sec * DBW_NS_PER_S + t.tv_nsec;
}

static void print_values(const struct dbw_can_msg_desc *d, const void *msg)
{
    printf("\"values\":{");
    for (size_t i = 0; i < d->n_signals; i++)
        printf("%s\"%s\":%.17g", i ? "," : "", d->signals[i].name, d->signals[i].get(msg));
    printf("}");
}

/* Fill every signal but COUNTER and CRC with a random raw value in range
 * (a value-table entry for enums). */
static void fill_random(const struct dbw_can_msg_desc *d, void *msg, uint64_t *rng)
{
    memset(msg, 0, d->struct_size);
    for (size_t i = 0; i < d->n_signals; i++) {
        if ((int)i == d->counter_sig || (int)i == d->crc_sig)
            continue;
        const struct dbw_can_signal_desc *s = &d->signals[i];
        int64_t raw;
        if (s->n_choices) {
            raw = s->choices[rng_next(rng) % s->n_choices];
        } else {
            uint64_t span = (uint64_t)(s->raw_max - s->raw_min) + 1;
            raw = s->raw_min + (int64_t)(span ? rng_next(rng) % span : rng_next(rng));
            /* exercise the limits too */
            uint64_t pick = rng_next(rng) % 8;
            if (pick == 0)
                raw = s->raw_min;
            else if (pick == 1)
                raw = s->raw_max;
        }
        s->set_raw(msg, raw);
    }
}

static int parse_ids(const char *list, uint32_t *ids, size_t *n)
{
    *n = 0;
    if (!strcmp(list, "all")) {
        for (size_t i = 0; i < dbw_can_msg_count(); i++)
            ids[(*n)++] = dbw_can_msg_at(i)->id;
        return 0;
    }
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", list);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_by_name(tok);
        if (!d) {
            fprintf(stderr, "dbw-canprobe: no message named '%s' in the contract\n", tok);
            return -1;
        }
        if (*n >= DBW_CAN_PORT_MAX_IDS)
            return -1;
        ids[(*n)++] = d->id;
    }
    return 0;
}

static int do_send(struct dbw_can_port *port, int rounds, uint64_t seed, long gap_us,
                   const char *only, int bad_crc)
{
    struct dbw_can_tx tx;
    dbw_can_tx_init(&tx);
    dbw_can_tx_set_auth(&tx, dbw_can_auth_tag_as_given, NULL);
    uint64_t rng = seed ? seed : 0x9E3779B97F4A7C15u;
    dbw_can_any_msg msg;
    struct dbw_error err;
    int failures = 0;
    for (int r = 0; r < rounds; r++) {
        for (size_t i = 0; i < dbw_can_msg_count(); i++) {
            const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
            if (only && strcmp(only, d->name))
                continue;
            fill_random(d, &msg, &rng);
            struct can_frame f;
            if (dbw_can_encode(d, &msg, &tx, &f, &err) != DBW_OK) {
                fprintf(stderr, "dbw-canprobe: encode %s: %s\n", d->name, err.msg);
                failures++;
                continue;
            }
            /* the counter and CRC the encoder set, for the report */
            d->unpack(&msg, f.data, f.can_dlc);
            if (bad_crc && d->e2e)
                f.data[f.can_dlc - 1] ^= 0xFF;
            dbw_status_t st;
            int tries = 0;
            while ((st = dbw_can_port_send(port, &f, &err)) == DBW_E_NOBUFS && tries++ < 100)
                usleep(1000); /* a test peer may wait; the daemon never does */
            if (st != DBW_OK) {
                fprintf(stderr, "dbw-canprobe: send %s: %s\n", d->name, err.msg);
                failures++;
                continue;
            }
            printf("{\"id\":%u,\"name\":\"%s\",", (unsigned)d->id, d->name);
            print_values(d, &msg);
            printf("}\n");
            if (gap_us > 0)
                usleep((useconds_t)gap_us);
        }
    }
    fflush(stdout);
    return failures ? 1 : 0;
}

static int do_recv(struct dbw_can_port *port, long count, long timeout_ms)
{
    struct dbw_can_rx rx;
    dbw_can_rx_init(&rx);
    dbw_can_rx_set_auth(&rx, dbw_can_auth_unverified, NULL);
    long delivered = 0, rejected = 0;
    dbw_time_ns deadline = now_ns() + timeout_ms * DBW_NS_PER_MS;
    struct pollfd pfd = {.fd = dbw_can_port_fd(port), .events = POLLIN};
    printf("{\"ready\":true}\n");
    fflush(stdout);
    while (count <= 0 || delivered + rejected < count) {
        dbw_time_ns left = deadline - now_ns();
        if (left <= 0)
            break;
        if (poll(&pfd, 1, (int)(left / DBW_NS_PER_MS) + 1) <= 0)
            continue;
        for (;;) {
            struct can_frame f;
            dbw_time_ns t;
            enum dbw_can_rx_kind kind;
            struct dbw_error err;
            dbw_status_t st = dbw_can_port_recv(port, &f, &t, &kind, &err);
            if (st == DBW_E_AGAIN)
                break;
            if (st != DBW_OK) {
                fprintf(stderr, "dbw-canprobe: %s\n", err.msg);
                return 2;
            }
            if (kind == DBW_CAN_RX_ERROR) {
                printf("{\"bus_state\":\"%s\"}\n", dbw_can_bus_state_name(port->bus_state));
                continue;
            }
            dbw_can_any_msg msg;
            struct dbw_can_rx_info info;
            st = dbw_can_decode(&rx, &f, t, &msg, sizeof msg, &info, &err);
            if (st == DBW_OK) {
                delivered++;
                printf("{\"id\":%u,\"name\":\"%s\",", (unsigned)info.desc->id, info.desc->name);
                print_values(info.desc, &msg);
                printf("}\n");
            } else {
                rejected++;
                printf("{\"id\":%u,\"reject\":\"%s\",\"status\":\"%s\"}\n",
                       (unsigned)(f.can_id & CAN_EFF_MASK), dbw_can_reject_name(info.reject),
                       dbw_status_name(st));
            }
        }
    }
    printf("{\"delivered\":%ld,\"rejected\":%ld,\"rx_frames\":%llu}\n", delivered, rejected,
           (unsigned long long)port->stats.rx_frames);
    fflush(stdout);
    return (count <= 0 || delivered + rejected >= count) ? 0 : 1;
}

static int do_raw(struct dbw_can_port *port, const char *id_s, const char *data_s)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    char *end;
    unsigned long id = strtoul(id_s, &end, 16);
    if (*end || id > CAN_SFF_MASK) {
        fprintf(stderr, "dbw-canprobe: --id '%s' is not an 11-bit hex ID\n", id_s);
        return 2;
    }
    size_t len = strlen(data_s);
    if (len % 2 || len > 16) {
        fprintf(stderr, "dbw-canprobe: --data '%s' must be 0..8 bytes of hex\n", data_s);
        return 2;
    }
    f.can_id = (canid_t)id;
    f.can_dlc = (uint8_t)(len / 2);
    for (size_t i = 0; i < len / 2; i++) {
        char b[3] = {data_s[2 * i], data_s[2 * i + 1], 0};
        f.data[i] = (uint8_t)strtoul(b, &end, 16);
        if (*end) {
            fprintf(stderr, "dbw-canprobe: --data '%s' is not hex\n", data_s);
            return 2;
        }
    }
    struct dbw_error err;
    if (dbw_can_port_send(port, &f, &err) != DBW_OK) {
        fprintf(stderr, "dbw-canprobe: %s\n", err.msg);
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-canprobe"))
        return 0;
    if (argc < 2)
        usage();
    const char *mode = argv[1];
    const char *ifname = NULL, *ids_s = "all", *only = NULL, *id_s = NULL, *data_s = NULL;
    int rounds = 1;
    uint64_t seed = 1;
    long gap_us = 200, count = 0, timeout_ms = 5000;
    int bad_crc = 0;
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--bad-crc")) {
            bad_crc = 1;
            continue;
        }
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!v)
            usage();
        if (!strcmp(a, "--can"))
            ifname = v;
        else if (!strcmp(a, "--rounds"))
            rounds = atoi(v);
        else if (!strcmp(a, "--seed"))
            seed = strtoull(v, NULL, 0);
        else if (!strcmp(a, "--gap-us"))
            gap_us = atol(v);
        else if (!strcmp(a, "--only"))
            only = v;
        else if (!strcmp(a, "--ids"))
            ids_s = v;
        else if (!strcmp(a, "--count"))
            count = atol(v);
        else if (!strcmp(a, "--timeout-ms"))
            timeout_ms = atol(v);
        else if (!strcmp(a, "--id"))
            id_s = v;
        else if (!strcmp(a, "--data"))
            data_s = v;
        else
            usage();
        i++;
    }
    if (!ifname)
        usage();

    uint32_t ids[DBW_CAN_PORT_MAX_IDS];
    size_t n_ids = 0;
    if (!strcmp(mode, "recv") && parse_ids(ids_s, ids, &n_ids) != 0)
        return 2;
    struct dbw_can_port port;
    struct dbw_error err;
    if (dbw_can_port_open(&port, ifname, ids, n_ids, &err) != DBW_OK) {
        fprintf(stderr, "dbw-canprobe: %s\n", err.msg);
        return 2;
    }
    int rc = 2;
    if (!strcmp(mode, "send"))
        rc = do_send(&port, rounds, seed, gap_us, only, bad_crc);
    else if (!strcmp(mode, "recv"))
        rc = do_recv(&port, count, timeout_ms);
    else if (!strcmp(mode, "raw") && id_s && data_s)
        rc = do_raw(&port, id_s, data_s);
    else
        usage();
    dbw_can_port_close(&port);
    return rc;
}
