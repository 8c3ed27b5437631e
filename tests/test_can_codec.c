/* test_can_codec.c: the generated table against the contract, round trips of
 * every signal at its limits, every rejection path, freshness. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "can/dbw_can_codec.h"

#define MS DBW_NS_PER_MS

/* Raw value of an Intel signal read straight from the frame bytes: an
 * extraction independent of the cantools-generated unpack. */
static int64_t raw_from_bytes(const uint8_t *d, const struct dbw_can_signal_desc *s)
{
    uint64_t v = 0;
    for (unsigned i = 0; i < s->length; i++) {
        unsigned pos = s->start_bit + i;
        v |= (uint64_t)((d[pos / 8] >> (pos % 8)) & 1u) << i;
    }
    if (s->is_signed && (v >> (s->length - 1)) & 1u)
        return (int64_t)(v | ~((UINT64_C(1) << s->length) - 1));
    return (int64_t)v;
}

/* Every signal at a valid value: its first value-table entry, else 0 when
 * the range holds it, else its raw minimum. */
static void fill_valid(const struct dbw_can_msg_desc *d, void *msg)
{
    memset(msg, 0, d->struct_size);
    for (size_t i = 0; i < d->n_signals; i++) {
        const struct dbw_can_signal_desc *s = &d->signals[i];
        int64_t raw = s->n_choices                           ? s->choices[0]
                      : (s->raw_min <= 0 && 0 <= s->raw_max) ? 0
                                                             : s->raw_min;
        s->set_raw(msg, raw);
    }
}

static const struct dbw_can_msg_desc *idx(int i)
{
    return &minibaja_table[i];
}

static void table_lists_every_message_sorted_and_found_by_id_and_name(void **state)
{
    (void)state;
    assert_int_equal(dbw_can_msg_count(), 21);
    for (size_t i = 0; i < dbw_can_msg_count(); i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
        assert_non_null(d);
        assert_int_equal(d->index, i);
        assert_true(d->id <= 0x7FF);
        if (i > 0)
            assert_true(dbw_can_msg_at(i - 1)->id < d->id);
        assert_ptr_equal(dbw_can_msg_by_id(d->id), d);
        assert_ptr_equal(dbw_can_msg_by_name(d->name), d);
        assert_true(d->struct_size > 0 && d->struct_size <= sizeof(dbw_can_any_msg));
        for (size_t k = 0; k < d->n_signals; k++)
            assert_int_equal(dbw_can_signal_index(d, d->signals[k].name), (int)k);
    }
    assert_null(dbw_can_msg_at(21));
    assert_null(dbw_can_msg_by_id(0x555));
    assert_null(dbw_can_msg_by_id(0));
    assert_null(dbw_can_msg_by_name("NO_SUCH_MSG"));
    assert_null(dbw_can_msg_by_name(NULL));
    assert_int_equal(dbw_can_signal_index(idx(MINIBAJA_IDX_GW_STEERING_CMD), "NOPE"), -1);
    assert_ptr_equal(dbw_can_msg_by_name("GW_STEERING_CMD"), dbw_can_msg_by_id(0x100));
}

/* The contract: rates, timeouts, priority bands, E2E placement. */
static void table_carries_the_contract_rates_timeouts_and_bands(void **state)
{
    (void)state;
    static const struct {
        const char *name;
        uint32_t lo, hi, cycle, timeout;
    } c[] = {
        {"GW_SYSTEM_CMD", 0x010, 0x0FF, 20, 100},
        {"GW_HEARTBEAT", 0x010, 0x0FF, 100, 300},
        {"GW_STEERING_CMD", 0x100, 0x1FF, 20, 100},
        {"GW_SPEED_CMD", 0x100, 0x1FF, 20, 100},
        {"GW_THROTTLE_BRAKE_CMD", 0x100, 0x1FF, 20, 100},
        {"STEERING_REPORT", 0x200, 0x2FF, 10, 50},
        {"TRACTION_REPORT", 0x200, 0x2FF, 20, 100},
        {"WHEEL_SPEED_REPORT", 0x200, 0x2FF, 20, 100},
        {"CRASH_SENSOR_REPORT", 0x300, 0x3FF, 20, 100},
        {"COMPASS_HEADING", 0x300, 0x3FF, 50, 175},
        {"GPS_LATITUDE", 0x300, 0x3FF, 100, 350},
        {"GPS_LONGITUDE", 0x300, 0x3FF, 100, 350},
        {"GPS_VELOCITY", 0x300, 0x3FF, 100, 350},
        {"GW_FAULT", 0x700, 0x7FF, 100, 300},
        {"GW_CAN_DIAG", 0x700, 0x7FF, 1000, 3500},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_by_name(c[i].name);
        assert_non_null(d);
        assert_in_range(d->id, c[i].lo, c[i].hi);
        assert_int_equal(d->cycle_ms, c[i].cycle);
        assert_int_equal(d->timeout_ms, c[i].timeout);
        assert_int_equal(d->e2e, strcmp(c[i].name, "GW_CAN_DIAG") != 0);
        if (d->e2e) {
            const struct dbw_can_signal_desc *k = &d->signals[d->crc_sig];
            const struct dbw_can_signal_desc *n = &d->signals[d->counter_sig];
            assert_int_equal(k->start_bit, (d->dlc - 1) * 8);
            assert_int_equal(k->length, 8);
            assert_int_equal(n->length, 4);
        }
    }
    /* GPS at 10 Hz with a timeout of 3.5 periods */
    assert_int_equal(dbw_can_msg_by_name("GPS_LATITUDE")->timeout_ms * 2,
                     dbw_can_msg_by_name("GPS_LATITUDE")->cycle_ms * 7);
    /* lat/lon resolution 1e-7 deg, heading 0.01 deg */
    const struct dbw_can_msg_desc *lat = dbw_can_msg_by_name("GPS_LATITUDE");
    assert_true(lat->signals[dbw_can_signal_index(lat, "LATITUDE")].scale <= 1e-7);
    const struct dbw_can_msg_desc *hd = dbw_can_msg_by_name("COMPASS_HEADING");
    assert_true(hd->signals[dbw_can_signal_index(hd, "HEADING")].scale <= 0.01);
    assert_string_equal(dbw_can_msg_by_name("STEERING_REPORT")->sender, "STEERING_PLC");
}

/* Encode with value v in signal k, decode, compare. */
static void round_trip_one(const struct dbw_can_msg_desc *d, size_t k, double v,
                           struct dbw_can_tx *tx, struct dbw_can_rx *rx, dbw_time_ns *t)
{
    const struct dbw_can_signal_desc *s = &d->signals[k];
    dbw_can_any_msg in, out;
    struct dbw_error e;
    fill_valid(d, &in);
    assert_status(s->set(&in, v), DBW_OK);
    struct can_frame f;
    dbw_status_t st = dbw_can_encode(d, &in, tx, &f, &e);
    if (st != DBW_OK)
        print_error("%s.%s = %g: %s\n", d->name, s->name, v, e.msg);
    assert_status(st, DBW_OK);
    assert_int_equal(f.can_id, d->id);
    assert_int_equal(f.len, d->dlc);
    /* the bytes hold the rounded raw value where the DBC says */
    assert_int_equal(raw_from_bytes(f.data, s), s->get_raw(&in));
    memset(&out, 0x5A, sizeof out);
    *t += (dbw_time_ns)d->cycle_ms * MS;
    st = dbw_can_decode(rx, &f, *t, &out, sizeof out, NULL, &e);
    if (st != DBW_OK)
        print_error("%s.%s = %g: %s\n", d->name, s->name, v, e.msg);
    assert_status(st, DBW_OK);
    double got = s->get(&out);
    if (!(fabs(got - v) <= 0.5 * s->scale * (1 + 1e-9) + 1e-12))
        print_error("%s.%s: sent %.10g got %.10g (LSB %g)\n", d->name, s->name, v, got, s->scale);
    assert_near(got, v, 0.5 * s->scale * (1 + 1e-9) + 1e-12);
    for (size_t j = 0; j < d->n_signals; j++)
        if ((int)j != d->counter_sig && (int)j != d->crc_sig)
            assert_int_equal(d->signals[j].get_raw(&out), d->signals[j].get_raw(&in));
}

static void every_signal_round_trips_at_min_mid_and_max_within_half_an_lsb(void **state)
{
    (void)state;
    struct dbw_can_tx tx;
    struct dbw_can_rx rx;
    dbw_can_tx_init(&tx);
    dbw_can_rx_init(&rx);
    dbw_time_ns t = 0;
    int checked = 0;
    for (size_t i = 0; i < dbw_can_msg_count(); i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
        if (d->secoc)
            continue; /* needs a key: test_can_auth round-trips them */
        for (size_t k = 0; k < d->n_signals; k++) {
            if ((int)k == d->counter_sig || (int)k == d->crc_sig)
                continue;
            const struct dbw_can_signal_desc *s = &d->signals[k];
            double vals[4];
            size_t nv = 0;
            if (s->n_choices) {
                vals[nv++] = (double)s->choices[0] * s->scale + s->offset;
                vals[nv++] = (double)s->choices[s->n_choices / 2] * s->scale + s->offset;
                vals[nv++] = (double)s->choices[s->n_choices - 1] * s->scale + s->offset;
            } else {
                vals[nv++] = s->min;
                vals[nv++] = (s->min + s->max) / 2;
                vals[nv++] = s->max;
                vals[nv++] = s->min + (s->max - s->min) * 0.3183098861837907; /* off the grid */
            }
            for (size_t n = 0; n < nv; n++) {
                round_trip_one(d, k, vals[n], &tx, &rx, &t);
                checked++;
            }
        }
    }
    assert_true(checked > 100);
    /* every frame was accepted: no rejection of any kind */
    for (size_t i = 0; i < dbw_can_msg_count(); i++)
        for (int r = 0; r < DBW_CAN_REJ_COUNT; r++)
            assert_int_equal(rx.msg[i].rejected[r], 0);
}

static void raw_limits_agree_with_the_physical_range(void **state)
{
    (void)state;
    for (size_t i = 0; i < dbw_can_msg_count(); i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
        for (size_t k = 0; k < d->n_signals; k++) {
            const struct dbw_can_signal_desc *s = &d->signals[k];
            assert_near_lt((double)s->raw_min * s->scale + s->offset, s->min,
                           1e-6 * s->scale + 1e-12);
            assert_near_lt((double)s->raw_max * s->scale + s->offset, s->max,
                           1e-6 * s->scale + 1e-12);
            assert_true(s->raw_min < s->raw_max);
        }
    }
}

static void signal_set_rejects_nan_and_values_beyond_half_an_lsb(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = idx(MINIBAJA_IDX_GW_STEERING_CMD);
    const struct dbw_can_signal_desc *a = &d->signals[dbw_can_signal_index(d, "ANGLE")];
    struct minibaja_gw_steering_cmd_t m;
    fill_valid(d, &m);
    assert_status(a->set(&m, 0.25), DBW_OK);
    assert_int_equal(m.angle, 2500);
    assert_status(a->set(&m, NAN), DBW_E_RANGE);
    assert_status(a->set(&m, 0.6 + 2 * a->scale), DBW_E_RANGE);
    assert_status(a->set(&m, -1e9), DBW_E_RANGE);
    assert_status(a->set(&m, INFINITY), DBW_E_RANGE);
    assert_int_equal(m.angle, 2500); /* untouched by every rejection */
    assert_status(a->set(&m, 0.6 + 0.4 * a->scale), DBW_OK);
    assert_int_equal(m.angle, 6000);
    assert_status(a->set(&m, -0.12344), DBW_OK); /* rounds to nearest */
    assert_int_equal(m.angle, -1234);
    assert_status(a->set(&m, -0.12346), DBW_OK);
    assert_int_equal(m.angle, -1235);
    /* an 8-bit field at its top: 255.4 rounds to 255, 255.6 is refused */
    const struct dbw_can_msg_desc *g = idx(MINIBAJA_IDX_GW_CAN_DIAG);
    const struct dbw_can_signal_desc *r = &g->signals[dbw_can_signal_index(g, "REJ_CRC")];
    struct minibaja_gw_can_diag_t diag;
    fill_valid(g, &diag);
    assert_status(r->set(&diag, 255.4), DBW_OK);
    assert_int_equal(diag.rej_crc, 255);
    assert_status(r->set(&diag, 255.6), DBW_E_RANGE);
    assert_int_equal(diag.rej_crc, 255);
}

static void encode_rejects_an_out_of_range_signal_and_touches_nothing(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = idx(MINIBAJA_IDX_GW_STEERING_CMD);
    struct minibaja_gw_steering_cmd_t m;
    struct dbw_can_tx tx;
    struct dbw_error e;
    dbw_can_tx_init(&tx);
    fill_valid(d, &m);
    m.angle = 6001; /* 0.6001 rad > 0.6 */
    struct can_frame f, before;
    memset(&f, 0xA5, sizeof f);
    before = f;
    assert_status_err(dbw_can_encode(d, &m, &tx, &f, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "ANGLE"));
    assert_non_null(strstr(e.msg, "GW_STEERING_CMD"));
    /* the reason gives the physical value (raw 6001 * 0.0001) and the DBC range */
    assert_non_null(strstr(e.msg, "0.6001 rad outside [-0.6, 0.6]"));
    assert_memory_equal(&f, &before, sizeof f);
    assert_int_equal(tx.msg[d->index].next_counter, 0);
    m.angle = 6000;
    assert_status_err(dbw_can_encode(d, &m, &tx, &f, &e), DBW_OK, &e);
    assert_int_equal(tx.msg[d->index].next_counter, 1);
    /* a descriptor that is not from the table is refused */
    struct dbw_can_msg_desc copy = *d;
    assert_status(dbw_can_encode(&copy, &m, &tx, &f, NULL), DBW_E_INVALID_ARG);
    assert_status(dbw_can_encode(d, NULL, &tx, &f, NULL), DBW_E_INVALID_ARG);
}

/* The value-table check, on a copy of STEERING_REPORT whose DISENGAGE_REASON
 * table leaves out raw 4 (the shipped DBC has no gaps in its tables, so only a
 * hand-made descriptor reaches this branch): 4 is refused as not in the table
 * (with bad_signal NULL too, as dbw_can_encode calls it), 3 and 5 pass. */
static void range_check_refuses_a_raw_value_missing_from_the_value_table(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = idx(MINIBAJA_IDX_STEERING_REPORT);
    int k = dbw_can_signal_index(d, "DISENGAGE_REASON");
    assert_true(k >= 0);
    struct dbw_can_signal_desc sig[32];
    assert_true(d->n_signals <= 32);
    memcpy(sig, d->signals, d->n_signals * sizeof sig[0]);
    static const int64_t gap[] = {0, 1, 2, 3, 5, 6, 7, 8, 9};
    sig[k].choices = gap;
    sig[k].n_choices = 9;
    struct dbw_can_msg_desc copy = *d;
    copy.signals = sig;
    struct minibaja_steering_report_t m;
    fill_valid(d, &m);
    struct dbw_error e;
    int bad = 99;
    m.disengage_reason = 3;
    assert_status_err(dbw_can_check_ranges(&copy, &m, &bad, &e), DBW_OK, &e);
    assert_int_equal(bad, -1);
    m.disengage_reason = 4;
    assert_status_err(dbw_can_check_ranges(&copy, &m, &bad, &e), DBW_E_RANGE, &e);
    assert_int_equal(bad, k);
    assert_non_null(strstr(e.msg, "DISENGAGE_REASON: raw 4 is not in its value table"));
    assert_status_err(dbw_can_check_ranges(&copy, &m, NULL, &e), DBW_E_RANGE, &e);
    m.disengage_reason = 5;
    assert_status(dbw_can_check_ranges(&copy, &m, NULL, NULL), DBW_OK);
    /* the shipped descriptor accepts 4 */
    m.disengage_reason = 4;
    assert_status(dbw_can_check_ranges(d, &m, &bad, NULL), DBW_OK);
}

static void counters_advance_per_message_and_wrap(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *s = idx(MINIBAJA_IDX_GW_STEERING_CMD);
    const struct dbw_can_msg_desc *v = idx(MINIBAJA_IDX_GW_SPEED_CMD);
    struct dbw_can_tx tx;
    struct dbw_can_rx rx;
    dbw_can_tx_init(&tx);
    dbw_can_rx_init(&rx);
    dbw_can_any_msg ms, mv, out;
    fill_valid(s, &ms);
    fill_valid(v, &mv);
    struct can_frame f;
    for (int i = 0; i < 40; i++) {
        assert_status(dbw_can_encode(s, &ms, &tx, &f, NULL), DBW_OK);
        assert_int_equal(dbw_can_e2e_counter_of(s, f.data), i % 16);
        assert_status(dbw_can_decode(&rx, &f, i * 20 * MS, &out, sizeof out, NULL, NULL), DBW_OK);
        if (i % 2 == 0) {
            assert_status(dbw_can_encode(v, &mv, &tx, &f, NULL), DBW_OK);
            assert_int_equal(dbw_can_e2e_counter_of(v, f.data), (i / 2) % 16);
        }
    }
    assert_int_equal(rx.msg[s->index].accepted, 40);
}

/* A frame of desc from msg with counter c and a valid CRC, bypassing the
 * transmit-side range check (to build out-of-range frames). */
static struct can_frame raw_frame(const struct dbw_can_msg_desc *d, const void *msg, uint8_t c)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = d->id;
    f.len = d->dlc;
    assert_int_equal(d->pack(f.data, msg, sizeof f.data), d->dlc);
    struct dbw_can_e2e_tx tx = {.next_counter = c};
    assert_status(dbw_can_e2e_protect(d, &tx, f.data, d->dlc, NULL), DBW_OK);
    return f;
}

struct reject_case {
    const char *what;
    dbw_status_t status;
    enum dbw_can_reject why;
};

static void assert_rejected(struct dbw_can_rx *rx, const struct can_frame *f, dbw_time_ns t,
                            const struct reject_case *c)
{
    dbw_can_any_msg out, before;
    memset(&out, 0x5A, sizeof out);
    before = out;
    struct dbw_can_rx_info info;
    struct dbw_error e;
    const struct dbw_can_msg_desc *d = dbw_can_msg_by_id(f->can_id & CAN_SFF_MASK);
    uint32_t n_before = d && !(f->can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG))
                            ? rx->msg[d->index].rejected[c->why]
                            : rx->unknown_id;
    uint32_t acc_before = d ? rx->msg[d->index].accepted : 0;
    dbw_status_t st = dbw_can_decode(rx, f, t, &out, sizeof out, &info, &e);
    if (st != c->status)
        print_error("%s: got %s (%s)\n", c->what, dbw_status_name(st), e.msg);
    assert_int_equal(st, c->status);
    assert_int_equal(info.reject, c->why);
    assert_true(strlen(e.msg) > 0);
    assert_memory_equal(&out, &before, sizeof out);
    uint32_t n_after = d && !(f->can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG))
                           ? rx->msg[d->index].rejected[c->why]
                           : rx->unknown_id;
    assert_int_equal(n_after, n_before + 1);
    if (d)
        assert_int_equal(rx->msg[d->index].accepted, acc_before);
}

static void every_rejection_has_its_code_counts_and_leaves_the_struct(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = idx(MINIBAJA_IDX_STEERING_REPORT);
    struct dbw_can_rx rx;
    dbw_can_rx_init(&rx);
    struct minibaja_steering_report_t m;
    fill_valid(d, &m);
    m.angle_actual = 1000;
    dbw_can_any_msg out;

    struct can_frame ok = raw_frame(d, &m, 5);
    assert_status(dbw_can_decode(&rx, &ok, 0, &out, sizeof out, NULL, NULL), DBW_OK);
    assert_int_equal(out.steering_report.angle_actual, 1000);

    struct can_frame f = raw_frame(d, &m, 6);
    f.can_id = 0x555;
    assert_rejected(&rx, &f, 10 * MS,
                    &(struct reject_case){"unknown id", DBW_E_UNKNOWN_ID, DBW_CAN_REJ_UNKNOWN_ID});
    f.can_id = d->id | CAN_EFF_FLAG;
    assert_rejected(&rx, &f, 10 * MS,
                    &(struct reject_case){"extended", DBW_E_UNKNOWN_ID, DBW_CAN_REJ_UNKNOWN_ID});
    f.can_id = d->id | CAN_RTR_FLAG;
    assert_rejected(&rx, &f, 10 * MS,
                    &(struct reject_case){"remote", DBW_E_UNKNOWN_ID, DBW_CAN_REJ_UNKNOWN_ID});
    /* an error frame whose class bits equal a contract ID is not that message */
    f = raw_frame(d, &m, 6);
    f.can_id = d->id | CAN_ERR_FLAG;
    assert_rejected(&rx, &f, 10 * MS,
                    &(struct reject_case){"error frame", DBW_E_UNKNOWN_ID, DBW_CAN_REJ_UNKNOWN_ID});
    assert_int_equal(dbw_can_rejects(&rx, NULL, DBW_CAN_REJ_UNKNOWN_ID), 4);
    assert_int_equal(rx.msg[d->index].accepted, 1);

    f = raw_frame(d, &m, 6);
    f.len = 7;
    assert_rejected(&rx, &f, 10 * MS, &(struct reject_case){"short", DBW_E_DLC, DBW_CAN_REJ_DLC});
    f.len = 15;
    assert_rejected(&rx, &f, 10 * MS, &(struct reject_case){"long", DBW_E_DLC, DBW_CAN_REJ_DLC});

    f = raw_frame(d, &m, 6);
    f.data[0] ^= 0x01;
    assert_rejected(&rx, &f, 10 * MS, &(struct reject_case){"crc", DBW_E_CRC, DBW_CAN_REJ_CRC});

    f = raw_frame(d, &m, 5);
    assert_rejected(&rx, &f, 10 * MS,
                    &(struct reject_case){"repeat", DBW_E_COUNTER, DBW_CAN_REJ_COUNTER_REPEATED});

    f = raw_frame(d, &m, 8);
    assert_rejected(&rx, &f, 20 * MS,
                    &(struct reject_case){"skip", DBW_E_COUNTER, DBW_CAN_REJ_COUNTER_SKIPPED});

    /* in sequence again after the skip (resynchronised to 8) */
    f = raw_frame(d, &m, 9);
    assert_status(dbw_can_decode(&rx, &f, 30 * MS, &out, sizeof out, NULL, NULL), DBW_OK);

    /* authentic and in sequence, but ANGLE_ACTUAL 0.75 rad > 0.7 */
    m.angle_actual = 7500;
    f = raw_frame(d, &m, 10);
    struct dbw_can_rx_info info;
    assert_rejected(&rx, &f, 40 * MS,
                    &(struct reject_case){"range", DBW_E_RANGE, DBW_CAN_REJ_RANGE});
    memset(&out, 0, sizeof out);
    assert_status(dbw_can_decode(&rx, &f, 40 * MS, &out, sizeof out, &info, NULL), DBW_E_COUNTER);
    /* the range rejection still advanced the counter: 11 is in sequence */
    m.angle_actual = 1000;
    f = raw_frame(d, &m, 11);
    assert_status(dbw_can_decode(&rx, &f, 50 * MS, &out, sizeof out, &info, NULL), DBW_OK);
    assert_ptr_equal(info.desc, d);
    assert_int_equal(info.reject, DBW_CAN_REJ_NONE);

    /* an enum past its value table (DISENGAGE_REASON 12 > 11) */
    m.disengage_reason = 12;
    f = raw_frame(d, &m, 12);
    assert_status(dbw_can_decode(&rx, &f, 60 * MS, &out, sizeof out, &info, NULL), DBW_E_RANGE);
    assert_int_equal(info.signal, dbw_can_signal_index(d, "DISENGAGE_REASON"));

    assert_int_equal(dbw_can_rejects(&rx, d, DBW_CAN_REJ_DLC), 2);
    assert_int_equal(dbw_can_rejects(&rx, d, DBW_CAN_REJ_CRC), 1);
    assert_int_equal(dbw_can_rejects(&rx, d, DBW_CAN_REJ_COUNTER_REPEATED), 2);
    assert_int_equal(dbw_can_rejects(&rx, d, DBW_CAN_REJ_COUNTER_SKIPPED), 1);
    assert_int_equal(dbw_can_rejects(&rx, d, DBW_CAN_REJ_RANGE), 2);
    assert_int_equal(rx.msg[d->index].accepted, 3);
    /* nothing was counted against any other message */
    for (size_t i = 0; i < dbw_can_msg_count(); i++)
        if (i != d->index)
            for (int r = 0; r < DBW_CAN_REJ_COUNT; r++)
                assert_int_equal(rx.msg[i].rejected[r], 0);
}

static void decode_refuses_a_too_small_buffer_without_counting(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = idx(MINIBAJA_IDX_GPS_LATITUDE);
    struct dbw_can_rx rx;
    struct dbw_can_tx tx;
    dbw_can_rx_init(&rx);
    dbw_can_tx_init(&tx);
    dbw_can_any_msg in;
    fill_valid(d, &in);
    struct can_frame f;
    assert_status(dbw_can_encode(d, &in, &tx, &f, NULL), DBW_OK);
    uint8_t small[2] = {0x11, 0x22};
    assert_status(dbw_can_decode(&rx, &f, 0, small, sizeof small, NULL, NULL), DBW_E_INVALID_ARG);
    assert_int_equal(small[0], 0x11);
    for (int r = 0; r < DBW_CAN_REJ_COUNT; r++)
        assert_int_equal(rx.msg[d->index].rejected[r], 0);
    assert_status(dbw_can_decode(NULL, &f, 0, &in, sizeof in, NULL, NULL), DBW_E_INVALID_ARG);
}

static void freshness_follows_the_dbc_timeout_of_delivered_frames(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = idx(MINIBAJA_IDX_GPS_VELOCITY); /* 350 ms */
    struct dbw_can_rx rx;
    struct dbw_can_tx tx;
    dbw_can_rx_init(&rx);
    dbw_can_tx_init(&tx);
    dbw_can_any_msg m, out;
    fill_valid(d, &m);
    dbw_time_ns when = -1;
    assert_false(dbw_can_fresh(&rx, d, 0));
    assert_false(dbw_can_last_valid(&rx, d, &when));
    struct can_frame f;
    assert_status(dbw_can_encode(d, &m, &tx, &f, NULL), DBW_OK);
    dbw_time_ns t0 = 5 * DBW_NS_PER_S;
    assert_status(dbw_can_decode(&rx, &f, t0, &out, sizeof out, NULL, NULL), DBW_OK);
    assert_true(dbw_can_last_valid(&rx, d, &when));
    assert_int_equal(when, t0);
    assert_true(dbw_can_fresh(&rx, d, t0));
    assert_true(dbw_can_fresh(&rx, d, t0 - MS)); /* delivery stamped after t */
    assert_true(dbw_can_fresh(&rx, d, t0 + 350 * MS));
    assert_false(dbw_can_fresh(&rx, d, t0 + 350 * MS + 1));
    /* a rejected frame (repeat) does not refresh */
    assert_status(dbw_can_decode(&rx, &f, t0 + 300 * MS, &out, sizeof out, NULL, NULL),
                  DBW_E_COUNTER);
    assert_false(dbw_can_fresh(&rx, d, t0 + 351 * MS));
    /* other messages stay stale */
    assert_false(dbw_can_fresh(&rx, idx(MINIBAJA_IDX_GPS_LATITUDE), t0));
}

/* decode reports the receiver's alarm in info: BURST on the 4th invalid
 * STEERING_REPORT in a row (range rejections count), none before; a valid
 * frame after it reports none. */
static void decode_reports_the_burst_alarm_in_info(void **state)
{
    (void)state;
    const struct dbw_can_msg_desc *d = &minibaja_table[MINIBAJA_IDX_STEERING_REPORT];
    struct dbw_can_rx rx;
    dbw_can_rx_init(&rx);
    struct minibaja_steering_report_t m;
    memset(&m, 0, sizeof m);
    dbw_can_any_msg out;
    struct dbw_can_rx_info info;
    struct can_frame f = raw_frame(d, &m, 0);
    assert_status(dbw_can_decode(&rx, &f, 0, &out, sizeof out, &info, NULL), DBW_OK);
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
    for (int k = 1; k <= 4; k++) {
        m.angle_actual = 7500; /* 0.75 rad > 0.7: a range rejection */
        f = raw_frame(d, &m, (uint8_t)k);
        assert_status(dbw_can_decode(&rx, &f, k * 10 * MS, &out, sizeof out, &info, NULL),
                      DBW_E_RANGE);
        assert_int_equal(info.alarm, k < 4 ? DBW_CAN_E2E_ALARM_NONE : DBW_CAN_E2E_ALARM_BURST);
    }
    m.angle_actual = 0;
    f = raw_frame(d, &m, 5);
    assert_status(dbw_can_decode(&rx, &f, 50 * MS, &out, sizeof out, &info, NULL), DBW_OK);
    assert_int_equal(info.alarm, DBW_CAN_E2E_ALARM_NONE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(decode_reports_the_burst_alarm_in_info),
        cmocka_unit_test(table_lists_every_message_sorted_and_found_by_id_and_name),
        cmocka_unit_test(table_carries_the_contract_rates_timeouts_and_bands),
        cmocka_unit_test(every_signal_round_trips_at_min_mid_and_max_within_half_an_lsb),
        cmocka_unit_test(raw_limits_agree_with_the_physical_range),
        cmocka_unit_test(signal_set_rejects_nan_and_values_beyond_half_an_lsb),
        cmocka_unit_test(encode_rejects_an_out_of_range_signal_and_touches_nothing),
        cmocka_unit_test(range_check_refuses_a_raw_value_missing_from_the_value_table),
        cmocka_unit_test(counters_advance_per_message_and_wrap),
        cmocka_unit_test(every_rejection_has_its_code_counts_and_leaves_the_struct),
        cmocka_unit_test(decode_refuses_a_too_small_buffer_without_counting),
        cmocka_unit_test(freshness_follows_the_dbc_timeout_of_delivered_frames),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
