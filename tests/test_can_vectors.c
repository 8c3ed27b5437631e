/* test_can_vectors.c: the bus contract's frames are the same bytes on every
 * target (issue 17): tests/vectors/can_frames.tsv was written once by the
 * x86-64 build (`make can-vectors`, i.e. this binary with --write FILE) and
 * is committed; on every target (x86-64, aarch64, big-endian 32-bit
 * PowerPC under qemu-user) these tests encode the file's raw values and
 * compare the frames byte for byte, and decode the file's frames and
 * compare the raw and physical values. Nothing is recomputed per target.
 *
 * Rows (tab-separated): message, id (hex), row index of that message,
 * raw values "SIG=raw,..." (COUNTER and CRC excluded: the E2E layer sets
 * them), dlc, frame bytes (hex), physical values "SIG=%.17g,..." (every
 * signal). Per message the rows are encoded in order from a fresh transmit
 * state, so row i carries alive counter i mod 16. Row values: every signal
 * at its raw minimum, at its raw maximum, at 0 (or its minimum), then
 * pseudo-random raws in range (splitmix64, fixed seed). */
#include <inttypes.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "dbw_test_assert.h"

#include "can/dbw_can_codec.h"
#include "can/dbw_can_e2e.h"

#define VECTORS_FILE "tests/vectors/can_frames.tsv"
#define ROWS_PER_MSG 8
#define MAX_ROWS 512
#define MAX_SIG 64

struct row {
    const struct dbw_can_msg_desc *d;
    int index;
    int64_t raw[MAX_SIG];
    int has_raw[MAX_SIG];
    double phys[MAX_SIG];
    int has_phys[MAX_SIG];
    uint8_t dlc;
    uint8_t data[8];
};

static struct row rows[MAX_ROWS];
static int n_rows;

static uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static int is_e2e_sig(const struct dbw_can_msg_desc *d, size_t j)
{
    return (int)j == d->counter_sig || (int)j == d->crc_sig;
}

/* Authenticated messages: the vectors pin their byte layout with FRESHNESS
 * and MAC as the row's raw values (dbw_can_auth_tag_as_given, and
 * dbw_can_auth_unverified to read them back); the MAC itself is
 * test_can_auth's (host builds: the cross builds have no libcrypto). */

/* Raw value of signal s in row kind k (see the header comment). */
static int64_t row_raw(const struct dbw_can_signal_desc *s, int k, uint64_t *rng)
{
    if (s->n_choices) {
        if (k == 0)
            return s->choices[0];
        if (k == 1)
            return s->choices[s->n_choices - 1];
        if (k == 2)
            return s->choices[0];
        return s->choices[splitmix64(rng) % s->n_choices];
    }
    if (k == 0)
        return s->raw_min;
    if (k == 1)
        return s->raw_max;
    if (k == 2)
        return (s->raw_min <= 0 && 0 <= s->raw_max) ? 0 : s->raw_min;
    uint64_t span = (uint64_t)(s->raw_max - s->raw_min) + 1u;
    return s->raw_min + (int64_t)(splitmix64(rng) % span);
}

static int write_vectors(const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 1;
    }
    fprintf(f,
            "# tests/vectors/can_frames.tsv: written by `make can-vectors` on x86-64 "
            "(build/tests/test_can_vectors --write); read by test_can_vectors on every target.\n");
    fprintf(f, "# message\tid\trow\traw\tdlc\tbytes\tphysical\n");
    for (size_t i = 0; i < dbw_can_msg_count(); i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
        struct dbw_can_tx tx;
        dbw_can_tx_init(&tx);
        dbw_can_tx_set_auth(&tx, dbw_can_auth_tag_as_given, NULL);
        uint64_t rng = 0x17u * 1000003u + d->id;
        for (int k = 0; k < ROWS_PER_MSG; k++) {
            dbw_can_any_msg m;
            memset(&m, 0, sizeof m);
            for (size_t j = 0; j < d->n_signals; j++)
                if (!is_e2e_sig(d, j))
                    d->signals[j].set_raw(&m, row_raw(&d->signals[j], k, &rng));
            struct can_frame fr;
            struct dbw_error e = {0};
            if (dbw_can_encode(d, &m, &tx, &fr, &e) != DBW_OK) {
                fprintf(stderr, "test_can_vectors: %s row %d: %s\n", d->name, k, e.msg);
                fclose(f);
                return 1;
            }
            /* the decoded struct holds COUNTER and CRC as sent */
            struct dbw_can_rx rx;
            dbw_can_rx_init(&rx);
            dbw_can_rx_set_auth(&rx, dbw_can_auth_unverified, NULL);
            dbw_can_any_msg out;
            if (dbw_can_decode(&rx, &fr, 0, &out, sizeof out, NULL, &e) != DBW_OK) {
                fprintf(stderr, "test_can_vectors: %s row %d decodes with: %s\n", d->name, k,
                        e.msg);
                fclose(f);
                return 1;
            }
            fprintf(f, "%s\t%03" PRIX32 "\t%d\t", d->name, d->id, k);
            int first = 1;
            for (size_t j = 0; j < d->n_signals; j++) {
                if (is_e2e_sig(d, j))
                    continue;
                fprintf(f, "%s%s=%" PRId64, first ? "" : ",", d->signals[j].name,
                        d->signals[j].get_raw(&m));
                first = 0;
            }
            fprintf(f, "\t%u\t", (unsigned)fr.can_dlc);
            for (int b = 0; b < fr.can_dlc; b++)
                fprintf(f, "%02X", fr.data[b]);
            fputc('\t', f);
            for (size_t j = 0; j < d->n_signals; j++)
                fprintf(f, "%s%s=%.17g", j ? "," : "", d->signals[j].name, d->signals[j].get(&out));
            fputc('\n', f);
        }
    }
    return fclose(f) ? 1 : 0;
}

/* parse "SIG=v,SIG=v" into the row (raw: integers, else doubles) */
static int parse_list(struct row *r, char *s, int raw)
{
    for (char *tok = strtok(s, ","); tok; tok = strtok(NULL, ",")) {
        char *eq = strchr(tok, '=');
        if (!eq)
            return -1;
        *eq = 0;
        int j = dbw_can_signal_index(r->d, tok);
        if (j < 0 || j >= MAX_SIG)
            return -1;
        char *end;
        if (raw) {
            r->raw[j] = strtoll(eq + 1, &end, 10);
            r->has_raw[j] = 1;
        } else {
            r->phys[j] = strtod(eq + 1, &end);
            r->has_phys[j] = 1;
        }
        if (*end)
            return -1;
    }
    return 0;
}

static int load(void **state)
{
    (void)state;
    FILE *f = fopen(VECTORS_FILE, "r");
    if (!f) {
        fprintf(stderr, "test_can_vectors: cannot open %s (run from the repository root)\n",
                VECTORS_FILE);
        return -1;
    }
    char line[2048];
    int ln = 0;
    n_rows = 0;
    while (fgets(line, sizeof line, f)) {
        ln++;
        if (line[0] == '#' || line[0] == '\n')
            continue;
        line[strcspn(line, "\n")] = 0;
        char *col[7];
        int nc = 0;
        for (char *p = line; nc < 7; nc++) {
            col[nc] = p;
            char *t = strchr(p, '\t');
            if (!t) {
                nc++;
                break;
            }
            *t = 0;
            p = t + 1;
        }
        if (nc != 7 || n_rows == MAX_ROWS) {
            fprintf(stderr, "%s:%d: expected 7 tab-separated columns\n", VECTORS_FILE, ln);
            fclose(f);
            return -1;
        }
        struct row *r = &rows[n_rows];
        memset(r, 0, sizeof *r);
        r->d = dbw_can_msg_by_name(col[0]);
        if (!r->d || r->d->id != (uint32_t)strtoul(col[1], NULL, 16)) {
            fprintf(stderr, "%s:%d: unknown message %s / id %s\n", VECTORS_FILE, ln, col[0],
                    col[1]);
            fclose(f);
            return -1;
        }
        r->index = atoi(col[2]);
        r->dlc = (uint8_t)atoi(col[4]);
        size_t nb = strlen(col[5]);
        if (nb != 2u * r->dlc || r->dlc > 8 || parse_list(r, col[3], 1) ||
            parse_list(r, col[6], 0)) {
            fprintf(stderr, "%s:%d: bad row\n", VECTORS_FILE, ln);
            fclose(f);
            return -1;
        }
        for (int b = 0; b < r->dlc; b++) {
            unsigned v;
            if (sscanf(col[5] + 2 * b, "%2X", &v) != 1) {
                fclose(f);
                return -1;
            }
            r->data[b] = (uint8_t)v;
        }
        n_rows++;
    }
    fclose(f);
    printf("# %d rows from %s\n", n_rows, VECTORS_FILE);
    return n_rows > 0 ? 0 : -1;
}

static void the_vectors_cover_every_message_of_the_contract(void **state)
{
    (void)state;
    size_t e2e = 0;
    for (size_t i = 0; i < dbw_can_msg_count(); i++) {
        const struct dbw_can_msg_desc *d = dbw_can_msg_at(i);
        int n = 0;
        for (int r = 0; r < n_rows; r++)
            n += rows[r].d == d;
        if (n != ROWS_PER_MSG)
            fail_msg("%s: %d rows in %s, expected %d", d->name, n, VECTORS_FILE, ROWS_PER_MSG);
        e2e += d->e2e;
    }
    assert_int_equal(n_rows, (int)(ROWS_PER_MSG * dbw_can_msg_count()));
    assert_true(e2e > 0);
}

/* encode each row's raw values: the same DLC and bytes as the x86-64 build */
static void every_row_encodes_to_the_committed_bytes(void **state)
{
    (void)state;
    static struct dbw_can_tx tx[DBW_CAN_N_MESSAGES];
    for (size_t i = 0; i < DBW_CAN_N_MESSAGES; i++) {
        dbw_can_tx_init(&tx[i]);
        dbw_can_tx_set_auth(&tx[i], dbw_can_auth_tag_as_given, NULL);
    }
    for (int k = 0; k < n_rows; k++) {
        const struct row *r = &rows[k];
        const struct dbw_can_msg_desc *d = r->d;
        dbw_can_any_msg m;
        memset(&m, 0, sizeof m);
        for (size_t j = 0; j < d->n_signals; j++) {
            if (is_e2e_sig(d, j))
                continue;
            if (!r->has_raw[j])
                fail_msg("%s row %d: no raw value of %s", d->name, r->index, d->signals[j].name);
            d->signals[j].set_raw(&m, r->raw[j]);
        }
        struct can_frame f;
        struct dbw_error e = {0};
        assert_status_err(dbw_can_encode(d, &m, &tx[d->index], &f, &e), DBW_OK, &e);
        assert_int_equal(f.can_id, d->id);
        assert_int_equal(f.can_dlc, r->dlc);
        for (int b = 0; b < r->dlc; b++)
            if (f.data[b] != r->data[b])
                fail_msg("%s row %d byte %d: 0x%02X here, 0x%02X in %s", d->name, r->index, b,
                         f.data[b], r->data[b], VECTORS_FILE);
    }
}

/* decode the committed frames in order (one receiver per message, frames
 * one cycle apart): every one is accepted, with the row's raw values and
 * bit-identical physical values */
static void every_committed_frame_decodes_to_its_values(void **state)
{
    (void)state;
    static struct dbw_can_rx rx;
    dbw_can_rx_init(&rx);
    dbw_can_rx_set_auth(&rx, dbw_can_auth_unverified, NULL);
    for (int k = 0; k < n_rows; k++) {
        const struct row *r = &rows[k];
        const struct dbw_can_msg_desc *d = r->d;
        struct can_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = d->id;
        f.can_dlc = r->dlc;
        memcpy(f.data, r->data, r->dlc);
        dbw_can_any_msg out;
        struct dbw_can_rx_info info;
        struct dbw_error e = {0};
        dbw_time_ns t = (dbw_time_ns)r->index * d->cycle_ms * 1000000;
        if (dbw_can_decode(&rx, &f, t, &out, sizeof out, &info, &e) != DBW_OK)
            fail_msg("%s row %d rejected: %s", d->name, r->index, e.msg);
        for (size_t j = 0; j < d->n_signals; j++) {
            if (r->has_raw[j])
                assert_int_equal(d->signals[j].get_raw(&out), r->raw[j]);
            if (!r->has_phys[j])
                fail_msg("%s row %d: no physical value of %s", d->name, r->index,
                         d->signals[j].name);
            double v = d->signals[j].get(&out);
            if (memcmp(&v, &r->phys[j], sizeof v) != 0)
                fail_msg("%s row %d %s: %.17g here, %.17g in %s", d->name, r->index,
                         d->signals[j].name, v, r->phys[j], VECTORS_FILE);
        }
        if (d->e2e)
            assert_int_equal(d->signals[d->counter_sig].get_raw(&out), r->index % 16);
    }
}

/* E2E on the committed frames: the CRC byte is the contract's CRC-8 of the
 * ID and the other bytes, and any single flipped bit is rejected as a CRC
 * error by a fresh receiver */
static void every_flipped_bit_of_a_committed_e2e_frame_is_a_crc_error(void **state)
{
    (void)state;
    int checked = 0;
    for (int k = 0; k < n_rows; k++) {
        const struct row *r = &rows[k];
        const struct dbw_can_msg_desc *d = r->d;
        if (!d->e2e)
            continue;
        assert_int_equal(dbw_can_e2e_crc(d->id, r->data, (size_t)r->dlc - 1), r->data[r->dlc - 1]);
        for (int bit = 0; bit < 8 * r->dlc; bit++) {
            uint8_t data[8];
            memcpy(data, r->data, r->dlc);
            data[bit / 8] ^= (uint8_t)(1u << (bit % 8));
            struct dbw_can_e2e_rx rx;
            dbw_can_e2e_rx_init(&rx);
            enum dbw_can_reject why = DBW_CAN_REJ_NONE;
            assert_status(dbw_can_e2e_check(d, &rx, data, r->dlc, 0, &why, NULL), DBW_E_CRC);
            assert_int_equal(why, DBW_CAN_REJ_CRC);
            checked++;
        }
    }
    assert_true(checked > 0);
}

int main(int argc, char **argv)
{
    if (argc == 3 && !strcmp(argv[1], "--write"))
        return write_vectors(argv[2]);
    if (argc != 1) {
        fprintf(stderr, "usage: test_can_vectors [--write FILE]\n");
        return 2;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_vectors_cover_every_message_of_the_contract),
        cmocka_unit_test(every_row_encodes_to_the_committed_bytes),
        cmocka_unit_test(every_committed_frame_decodes_to_its_values),
        cmocka_unit_test(every_flipped_bit_of_a_committed_e2e_frame_is_a_crc_error),
    };
    return cmocka_run_group_tests(tests, load, NULL);
}
