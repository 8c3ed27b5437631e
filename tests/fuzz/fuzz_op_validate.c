/* tests/fuzz/fuzz_op_validate.c: the vehicle's side of the operator
 * interface, fed the DDS samples a hostile console could publish (every
 * field any bit pattern, strings not terminated, sequences longer than the
 * IDL bound). Each request goes the way dbw_op_bridge.c's take_command /
 * take_path / take_tuning send a sample (that code is bound to DDS reads, so
 * its few conversion lines are repeated here): the bridge's validation
 * (src/operator/dbw_op_validate.c: dbw_op_validate_command / _path /
 * _tuning), then the daemon's callbacks (src/gateway/dbw_gw_op.c:
 * dbw_gw_op_on_command / _on_path / _on_tuning, merge included), then the
 * consumers: the supervisor's and J2's FIFOs and J3, which rebuilds a spare
 * path of full capacity in place (dbw_cfg_path_rebuild) as dbw_gw_server.c's
 * dbw_gw_j3_run does.
 *
 * Input: records, each one kind byte then its fields:
 *   0 state    mode u8, flags u8 (bit0 quiet, bit1 have_path)
 *   1 Command  command_id u64, issuer 32 bytes, kind u8, value
 *   2 Path     command_id u64, issuer 32 bytes, n u16 (taken mod 4200:
 *              beyond the IDL's 4096 too), then n x (x, y, speed, has_speed u8)
 *   3 Tuning   command_id u64, issuer 32 bytes, set_mask u32, 3 x i32, 10 x double
 * (doubles: fuzz_support.h's fuzz_double). Oracles: what the validation
 * accepts is within its documented bounds; a refusal names a reason; a
 * merged tuning validates whole. */
#include <math.h>

#include "control/ctl.h"
#include "config/dbw_cfg_path.h"
#include "fuzz_support.h"
#include "gateway/dbw_gw_op.h"
#include "operator/dbw_op_validate.h"

/* the documented bound of a local-frame coordinate (dbw_op_validate.h: 100 km) */
#define COORD_MAX_M 1e5

static struct dbw_gw_op op;
static struct dbw_op_limits lim;
static struct dbw_op_tuning tune0;
static struct dbw_op_waypoint pts[DBW_OP_PATH_MAX_POINTS];
static struct dbw_gw_op_path j3_path;
static struct ctl_waypoint j3_wp[DBW_OP_PATH_MAX_POINTS];

static void issuer(struct fuzz_in *in, char *dst, size_t cap)
{
    char raw[DBW_OP_ISSUER_LEN]; /* as on the wire: not necessarily terminated */
    fuzz_take(in, raw, sizeof raw);
    size_t k = 0;
    while (k < sizeof raw && raw[k])
        k++;
    if (k >= cap)
        k = cap - 1;
    memcpy(dst, raw, k);
    dst[k] = 0;
}

static void j3(void)
{
    if (dbw_gw_op_take_path(&op, &j3_path) != DBW_OK)
        return;
    FUZZ_CHECK(j3_path.n >= 2 && j3_path.n <= DBW_OP_PATH_MAX_POINTS);
    int has_speed = 1;
    for (uint32_t i = 0; i < j3_path.n; i++) {
        j3_wp[i] = (struct ctl_waypoint){j3_path.points[i].x_m, j3_path.points[i].y_m,
                                         j3_path.points[i].speed_m_s};
        has_speed &= j3_path.points[i].has_speed;
    }
    /* J3's spare: one path of full capacity, made once, rebuilt in place */
    static struct ctl_path *p;
    struct dbw_error e = {DBW_OK, ""};
    if (!p)
        FUZZ_CHECK(ctl_path_create_capacity(DBW_CFG_PATH_POINTS_MAX, CTL_PATH_SAMPLES_MAX, &p,
                                            &e) == DBW_OK);
    size_t before = ctl_path_sample_count(p);
    if (dbw_cfg_path_rebuild(p, j3_wp, j3_path.n, has_speed, &e) != DBW_OK) {
        /* refused whole: the reason, and the path it held */
        FUZZ_CHECK(e.msg[0] != 0 && ctl_path_sample_count(p) == before);
        return;
    }
    FUZZ_CHECK(isfinite(ctl_path_length_m(p)));
}

static void tuning_in_bounds(const struct dbw_op_tuning *t)
{
    size_t nk;
    const struct dbw_op_tune_key *k = dbw_op_tune_keys(&nk);
    FUZZ_CHECK(nk == DBW_OP_TUNE_COUNT);
    FUZZ_CHECK(t->set_mask != 0 && (t->set_mask & ~(uint32_t)DBW_OP_TUNE_ALL) == 0);
    for (size_t i = 0; i < nk; i++) {
        if (!(t->set_mask & (UINT32_C(1) << k[i].bit)))
            continue;
        double v = dbw_op_tuning_get(t, k[i].bit);
        FUZZ_CHECK(isfinite(v) && v >= k[i].min && v <= k[i].max);
    }
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    dbw_op_limits_default(&lim);
    dbw_op_tuning_defaults(&tune0);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct dbw_error e = {DBW_OK, ""};
    FUZZ_CHECK(dbw_gw_op_init(&op, &lim, &tune0, &e) == DBW_OK);
    struct dbw_gw_op_state s0 = {.mode = DBW_GW_IDLE, .quiet = true};
    FUZZ_CHECK(dbw_gw_op_publish_state(&op, &s0, 1) == DBW_OK);
    struct fuzz_in in = {data, size};
    dbw_time_ns now = 2;
    while (in.n > 0) {
        uint8_t kind = fuzz_u8(&in) % 4;
        e = (struct dbw_error){DBW_OK, ""};
        if (kind == 0) {
            uint8_t mode = fuzz_u8(&in), fl = fuzz_u8(&in);
            struct dbw_gw_op_state s = {
                .mode = mode % DBW_GW_MODE_COUNT, .quiet = fl & 1, .have_path = fl & 2};
            FUZZ_CHECK(dbw_gw_op_publish_state(&op, &s, now++) == DBW_OK);
        } else if (kind == 1) {
            struct dbw_op_command c;
            c.command_id = fuzz_u64(&in);
            issuer(&in, c.issuer, sizeof c.issuer);
            c.kind = fuzz_u8(&in);
            c.value = fuzz_double(&in);
            dbw_status_t st = dbw_op_validate_command(&c, &lim, &e);
            if (st == DBW_OK) {
                FUZZ_CHECK(c.kind >= DBW_OP_CMD_START && c.kind <= DBW_OP_CMD_SET_SPEED);
                if (c.kind == DBW_OP_CMD_SET_SPEED)
                    FUZZ_CHECK(c.value >= 0 && c.value <= lim.speed_max_m_s);
                st = dbw_gw_op_on_command(&op, &c, &e);
            }
            if (st != DBW_OK)
                FUZZ_CHECK(e.msg[0] != 0);
            struct dbw_gw_op_cmd q;
            while (dbw_gw_op_take_command(&op, &q) == DBW_OK)
                FUZZ_CHECK(q.kind >= DBW_OP_CMD_START && q.kind <= DBW_OP_CMD_SET_SPEED);
        } else if (kind == 2) {
            struct dbw_op_path p = {.points = pts};
            p.command_id = fuzz_u64(&in);
            issuer(&in, p.issuer, sizeof p.issuer);
            size_t n = fuzz_u16(&in) % 4200;
            size_t keep = n < DBW_OP_PATH_MAX_POINTS ? n : DBW_OP_PATH_MAX_POINTS;
            for (size_t i = 0; i < n; i++) {
                struct dbw_op_waypoint w;
                w.x_m = fuzz_double(&in);
                w.y_m = fuzz_double(&in);
                w.speed_m_s = fuzz_double(&in);
                w.has_speed = fuzz_u8(&in) & 1;
                if (i < keep)
                    pts[i] = w;
            }
            dbw_status_t st;
            if (n > DBW_OP_PATH_MAX_POINTS) {
                st = DBW_E_RANGE; /* the bridge's own check of the sequence length */
            } else {
                p.n = n;
                st = dbw_op_validate_path(pts, n, &lim, &e);
                if (st == DBW_OK) {
                    FUZZ_CHECK(n >= 2 && n <= lim.path_max_points);
                    for (size_t i = 0; i < n; i++)
                        FUZZ_CHECK(isfinite(pts[i].x_m) && isfinite(pts[i].y_m) &&
                                   fabs(pts[i].x_m) <= COORD_MAX_M &&
                                   fabs(pts[i].y_m) <= COORD_MAX_M);
                    st = dbw_gw_op_on_path(&op, &p, &e);
                }
                if (st != DBW_OK)
                    FUZZ_CHECK(e.msg[0] != 0);
            }
            j3();
        } else {
            struct dbw_op_tuning t;
            t.command_id = fuzz_u64(&in);
            issuer(&in, t.issuer, sizeof t.issuer);
            t.set_mask = fuzz_u32(&in);
            t.n2_yl = (int32_t)fuzz_u32(&in);
            t.n2_theta = (int32_t)fuzz_u32(&in);
            t.nu = (int32_t)fuzz_u32(&in);
            t.q_y = fuzz_double(&in);
            t.q_theta = fuzz_double(&in);
            t.r = fuzz_double(&in);
            t.lookahead_base_m = fuzz_double(&in);
            t.lookahead_gain = fuzz_double(&in);
            t.lookahead_min_m = fuzz_double(&in);
            t.lookahead_max_m = fuzz_double(&in);
            t.steer_max_rad = fuzz_double(&in);
            t.steer_rate_max_rad_s = fuzz_double(&in);
            t.speed_max_m_s = fuzz_double(&in);
            dbw_status_t st = dbw_op_validate_tuning(&t, &e);
            if (st == DBW_OK) {
                tuning_in_bounds(&t);
                st = dbw_gw_op_on_tuning(&op, &t, &e);
            }
            if (st != DBW_OK)
                FUZZ_CHECK(e.msg[0] != 0);
            struct dbw_op_tuning m;
            while (dbw_gw_op_take_tuning(&op, &m) == DBW_OK) {
                FUZZ_CHECK(m.set_mask == DBW_OP_TUNE_ALL);
                FUZZ_CHECK(dbw_op_validate_tuning(&m, &e) == DBW_OK);
                tuning_in_bounds(&m);
            }
        }
    }
    dbw_gw_op_destroy(&op);
    return 0;
}
