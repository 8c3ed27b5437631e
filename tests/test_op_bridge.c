/* test_op_bridge.c: the daemon-side DDS bridge inside one process: requests
 * written by a second participant on the same (private, loopback-only)
 * domain reach the callbacks only after validation, every request gets its
 * ack with the reason, an accepted path is republished, the poll budget is
 * honoured. Security is off here (the HIL test covers it). No absolute time
 * is asserted: waits are bounded retries. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "operator/dbw_op_bridge.h"
#include "operator/dbw_op_dds.h"
#include "dbw_test_assert.h"

#define LOOPBACK_ONLY                                                                              \
    "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface "                       \
    "name=\"lo\"/></Interfaces>"                                                                   \
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>none</"          \
    "ParticipantIndex>"                                                                            \
    "</Discovery><Tracing><Verbosity>severe</Verbosity></Tracing></Domain></CycloneDDS>"

struct rec {
    unsigned commands, paths, tunings;
    struct dbw_op_command last_cmd;
    size_t last_path_n;
    double last_path_x1;
    struct dbw_op_tuning last_tuning;
    bool refuse_start;
};

struct fx {
    struct rec rec;
    struct dbw_op_bridge *b;
    struct dbw_op_dds_config dds;
    dds_entity_t pp, w_cmd, w_path, w_tuning, r_ack, r_path_active, r_tel;
};

static dbw_status_t on_command(void *u, const struct dbw_op_command *c, struct dbw_error *reason)
{
    struct rec *r = u;
    if (c->kind == DBW_OP_CMD_START && r->refuse_start)
        return dbw_error_set(reason, DBW_E_STATE, "start: no path loaded (test)");
    r->commands++;
    r->last_cmd = *c;
    return DBW_OK;
}

static dbw_status_t on_path(void *u, const struct dbw_op_path *p, struct dbw_error *reason)
{
    (void)reason;
    struct rec *r = u;
    r->paths++;
    r->last_path_n = p->n;
    r->last_path_x1 = p->points[1].x_m;
    return DBW_OK;
}

static dbw_status_t on_tuning(void *u, const struct dbw_op_tuning *t, struct dbw_error *reason)
{
    (void)reason;
    struct rec *r = u;
    r->tunings++;
    r->last_tuning = *t;
    return DBW_OK;
}

static void nap(void)
{
    struct timespec ts = {0, 10 * 1000 * 1000};
    nanosleep(&ts, NULL);
}

static int setup(void **state)
{
    static struct fx f;
    memset(&f, 0, sizeof f);
    struct dbw_op_bridge_config c;
    dbw_op_bridge_config_default(&c);
    c.domain_id = 200 + (uint32_t)(getpid() % 30);
    c.dds_config = LOOPBACK_ONLY;
    c.security = false; /* logged as a warning: expected here */
    c.user = &f.rec;
    c.on_command = on_command;
    c.on_path = on_path;
    c.on_tuning = on_tuning;
    c.log = NULL;
    struct dbw_error e = {0};
    if (dbw_op_bridge_create(&c, &f.b, &e) != DBW_OK) {
        fprintf(stderr, "bridge: %s\n", e.msg);
        return -1;
    }
    f.dds = (struct dbw_op_dds_config){
        .domain_id = c.domain_id, .liveliness_lease_s = 1.0, .deadline_s = 1.0};
    f.pp = dds_create_participant(c.domain_id, NULL, NULL); /* joins the bridge's domain */
    if (f.pp < 0)
        return -1;
    f.w_cmd = dbw_op_dds_writer(f.pp, DBW_OP_T_COMMAND, &f.dds, &e);
    f.w_path = dbw_op_dds_writer(f.pp, DBW_OP_T_PATH, &f.dds, &e);
    f.w_tuning = dbw_op_dds_writer(f.pp, DBW_OP_T_TUNING, &f.dds, &e);
    f.r_ack = dbw_op_dds_reader(f.pp, DBW_OP_T_ACK, &f.dds, NULL, &e);
    f.r_path_active = dbw_op_dds_reader(f.pp, DBW_OP_T_PATH_ACTIVE, &f.dds, NULL, &e);
    f.r_tel = dbw_op_dds_reader(f.pp, DBW_OP_T_TELEMETRY, &f.dds, NULL, &e);
    if (f.w_cmd < 0 || f.w_path < 0 || f.w_tuning < 0 || f.r_ack < 0 || f.r_path_active < 0 ||
        f.r_tel < 0)
        return -1;
    *state = &f;
    return 0;
}

static int teardown(void **state)
{
    struct fx *f = *state;
    dds_delete(f->pp);
    dbw_op_bridge_destroy(f->b);
    return 0;
}

/* Poll the bridge until the ack of id arrives (bounded retries). */
static bool await_ack(struct fx *f, uint64_t id, dbw_msgs_msg_dds__CommandAck_ *out)
{
    for (int i = 0; i < 500; i++) {
        dbw_op_bridge_poll(f->b, 16, NULL);
        void *ptr = out;
        dds_sample_info_t si;
        while (dds_take(f->r_ack, &ptr, &si, 1, 1) > 0)
            if (si.valid_data && out->command_id == id)
                return true;
        nap();
    }
    return false;
}

static uint64_t send_cmd(struct fx *f, uint64_t id, uint8_t kind, double v)
{
    dbw_msgs_msg_dds__Command_ m = {.command_id = id, .kind = kind, .value = v};
    snprintf(m.issuer, sizeof m.issuer, "test");
    assert_true(dds_write(f->w_cmd, &m) >= 0);
    return id;
}

static void command_valid_reaches_callback_and_is_acked(void **state)
{
    struct fx *f = *state;
    dbw_msgs_msg_dds__CommandAck_ a;
    unsigned before = f->rec.commands;
    assert_true(await_ack(f, send_cmd(f, 11, DBW_OP_CMD_SET_SPEED, 1.25), &a));
    assert_true(a.accepted);
    assert_status(a.reason_code, DBW_OK);
    assert_string_equal(a.issuer, "test");
    assert_int_equal(a.topic, dbw_msgs_msg_dds__ACK_COMMAND);
    assert_int_equal(f->rec.commands, before + 1);
    assert_true(f->rec.last_cmd.value == 1.25);
    assert_string_equal(f->rec.last_cmd.issuer, "test");
}

/* An ack that the vehicle wrote before the console's ack reader existed (the
 * vehicle's writer matches that reader only later: discovery is not
 * symmetric) still reaches the reader when it comes: the ack topic is
 * transient local (last 32). A command is written and taken by the bridge
 * with no ack reader on the console's side; a reader made afterwards gets
 * its ack. */
static void an_ack_written_before_the_reader_matched_still_arrives(void **state)
{
    struct fx *f = *state;
    struct dbw_error e = {0};
    dds_delete(f->r_ack); /* no ack reader while the command is taken */
    unsigned before = f->rec.commands;
    send_cmd(f, 77, DBW_OP_CMD_SET_SPEED, 0.5);
    for (int i = 0; i < 500 && f->rec.commands == before; i++) {
        dbw_op_bridge_poll(f->b, 16, NULL);
        nap();
    }
    assert_int_equal(f->rec.commands, before + 1); /* taken and acked, no reader yet */
    f->r_ack = dbw_op_dds_reader(f->pp, DBW_OP_T_ACK, &f->dds, NULL, &e);
    assert_true(f->r_ack > 0);
    dbw_msgs_msg_dds__CommandAck_ a;
    assert_true(await_ack(f, 77, &a));
    assert_true(a.accepted);
    assert_string_equal(a.issuer, "test");
}

static void command_invalid_rejected_before_callback(void **state)
{
    struct fx *f = *state;
    dbw_msgs_msg_dds__CommandAck_ a;
    unsigned before = f->rec.commands;
    uint32_t rej = dbw_op_bridge_rejected_count(f->b);
    assert_true(await_ack(f, send_cmd(f, 12, DBW_OP_CMD_SET_SPEED, 99.0), &a));
    assert_false(a.accepted);
    assert_status(a.reason_code, DBW_E_RANGE);
    assert_non_null(strstr(a.reason, "99 m/s outside"));
    assert_true(await_ack(f, send_cmd(f, 13, 77, 0), &a));
    assert_false(a.accepted);
    assert_non_null(strstr(a.reason, "unknown kind 77"));
    assert_int_equal(f->rec.commands, before); /* the daemon never saw them */
    assert_int_equal(dbw_op_bridge_rejected_count(f->b), rej + 2);
}

static void command_refused_by_daemon_carries_its_reason(void **state)
{
    struct fx *f = *state;
    dbw_msgs_msg_dds__CommandAck_ a;
    f->rec.refuse_start = true;
    assert_true(await_ack(f, send_cmd(f, 14, DBW_OP_CMD_START, 0), &a));
    f->rec.refuse_start = false;
    assert_false(a.accepted);
    assert_status(a.reason_code, DBW_E_STATE);
    assert_string_equal(a.reason, "start: no path loaded (test)");
}

static void path_validated_acked_and_republished(void **state)
{
    struct fx *f = *state;
    dbw_msgs_msg_dds__Waypoint_ wp[3] = {{0, 0, 0, false}, {2.5, 0, 1.0, true}, {NAN, 1, 0, false}};
    dbw_msgs_msg_dds__Path_ m = {.command_id = 21};
    snprintf(m.issuer, sizeof m.issuer, "test");
    m.points._buffer = wp;
    m.points._length = 3;
    m.points._maximum = 3;
    unsigned before = f->rec.paths;
    assert_true(dds_write(f->w_path, &m) >= 0);
    dbw_msgs_msg_dds__CommandAck_ a;
    assert_true(await_ack(f, 21, &a));
    assert_false(a.accepted);
    assert_int_equal(a.topic, dbw_msgs_msg_dds__ACK_PATH);
    assert_non_null(strstr(a.reason, "point 2"));
    assert_int_equal(f->rec.paths, before);
    wp[2].x_m = 5.0;
    m.command_id = 22;
    assert_true(dds_write(f->w_path, &m) >= 0);
    assert_true(await_ack(f, 22, &a));
    assert_true(a.accepted);
    assert_int_equal(f->rec.paths, before + 1);
    assert_int_equal(f->rec.last_path_n, 3);
    assert_true(f->rec.last_path_x1 == 2.5);
    /* the accepted path comes back on rt/dbw/path_active */
    dbw_msgs_msg_dds__Path_ back;
    memset(&back, 0, sizeof back);
    bool got = false;
    for (int i = 0; i < 300 && !got; i++) {
        void *ptr = &back;
        dds_sample_info_t si;
        got = dds_take(f->r_path_active, &ptr, &si, 1, 1) > 0 && si.valid_data &&
              back.command_id == 22;
        if (!got)
            nap();
    }
    assert_true(got);
    assert_int_equal(back.points._length, 3);
    assert_true(back.points._buffer[1].has_speed && back.points._buffer[1].speed_m_s == 1.0);
    dds_sample_free(&back, &dbw_msgs_msg_dds__Path__desc, DDS_FREE_CONTENTS);
}

static void tuning_partial_update_validated(void **state)
{
    struct fx *f = *state;
    dbw_msgs_msg_dds__Tuning_ m = {.command_id = 31, .set_mask = 1u << DBW_OP_TUNE_R, .r = 4e7};
    snprintf(m.issuer, sizeof m.issuer, "test");
    unsigned before = f->rec.tunings;
    assert_true(dds_write(f->w_tuning, &m) >= 0);
    dbw_msgs_msg_dds__CommandAck_ a;
    assert_true(await_ack(f, 31, &a));
    assert_false(a.accepted);
    assert_non_null(strstr(a.reason, "tuning key r "));
    assert_int_equal(f->rec.tunings, before);
    m.command_id = 32;
    m.r = 40;
    assert_true(dds_write(f->w_tuning, &m) >= 0);
    assert_true(await_ack(f, 32, &a));
    assert_true(a.accepted);
    assert_int_equal(f->rec.tunings, before + 1);
    assert_int_equal(f->rec.last_tuning.set_mask, 1u << DBW_OP_TUNE_R);
    assert_true(f->rec.last_tuning.r == 40.0);
}

static void poll_budget_bounds_the_work(void **state)
{
    struct fx *f = *state;
    dds_publication_matched_status_t pm;
    dds_get_publication_matched_status(f->w_cmd, &pm);
    assert_true(pm.current_count > 0);
    for (uint64_t i = 0; i < 5; i++)
        send_cmd(f, 100 + i, DBW_OP_CMD_STOP, 0);
    /* wait until all 5 are in the bridge's reader (bounded), then poll with budget 2 */
    struct dbw_op_poll_result r = {0};
    unsigned taken = 0;
    for (int i = 0; i < 500 && taken < 5; i++) {
        dbw_op_bridge_poll(f->b, 2, &r);
        assert_true(r.commands <= 2);
        taken += r.commands;
        nap();
    }
    assert_int_equal(taken, 5);
}

static void telemetry_published_with_source(void **state)
{
    struct fx *f = *state;
    struct dbw_op_telemetry t = {.seq = 7, .mode = DBW_OP_MODE_RUNNING, .x_m = 1.5, .path_id = 22};
    dbw_msgs_msg_dds__Telemetry_ m;
    bool got = false;
    for (int i = 0; i < 300 && !got; i++) {
        assert_status(dbw_op_bridge_publish_telemetry(f->b, &t), DBW_OK);
        nap();
        void *ptr = &m;
        dds_sample_info_t si;
        got = dds_take(f->r_tel, &ptr, &si, 1, 1) > 0 && si.valid_data;
    }
    assert_true(got);
    assert_int_equal(m.seq, 7);
    assert_int_equal(m.mode, DBW_OP_MODE_RUNNING);
    assert_true(m.x_m == 1.5);
    assert_string_equal(m.source, "dbw-gatewayd");
    assert_true(m.commands_rejected >= 2); /* the bridge adds its own rejections */
}

/* Telemetry_.stamp (builtin_interfaces/Time) is the wall-clock time of the
 * sample's monotonic stamp_ns: a sample 2 s old carries the wall time of 2 s
 * ago (measured against this process's own pair of clock reads). */
static void telemetry_stamp_is_wall_time_of_sample(void **state)
{
    struct fx *f = *state;
    struct timespec rt0, mo0;
    clock_gettime(CLOCK_REALTIME, &rt0);
    clock_gettime(CLOCK_MONOTONIC, &mo0);
    const int64_t age_ns = 2000000000;
    struct dbw_op_telemetry t = {
        .seq = 8, .stamp_ns = (int64_t)mo0.tv_sec * 1000000000 + mo0.tv_nsec - age_ns};
    dbw_msgs_msg_dds__Telemetry_ m;
    bool got = false;
    for (int i = 0; i < 300 && !got; i++) {
        assert_status(dbw_op_bridge_publish_telemetry(f->b, &t), DBW_OK);
        nap();
        void *ptr = &m;
        dds_sample_info_t si;
        got = dds_take(f->r_tel, &ptr, &si, 1, 1) > 0 && si.valid_data && m.seq == 8;
    }
    assert_true(got);
    assert_true(m.stamp.nanosec < 1000000000u);
    double stamp_s = (double)m.stamp.sec + 1e-9 * m.stamp.nanosec;
    double want_s = (double)rt0.tv_sec + 1e-9 * rt0.tv_nsec - 1e-9 * age_ns;
    /* the clock offset between the two reads and the bridge's: microseconds */
    assert_near(stamp_s, want_s, 1e-3);
}

static void config_errors_named(void **state)
{
    (void)state;
    struct dbw_op_bridge_config c;
    struct dbw_op_bridge *b = NULL;
    struct dbw_error e = {0};
    dbw_op_bridge_config_default(&c);
    assert_status_err(dbw_op_bridge_create(&c, &b, &e), DBW_E_INVALID_ARG, &e); /* no callbacks */
    assert_non_null(strstr(e.msg, "on_command"));
    c.on_command = on_command;
    c.on_path = on_path;
    c.on_tuning = on_tuning;
    c.liveliness_lease_s = 0;
    assert_status_err(dbw_op_bridge_create(&c, &b, &e), DBW_E_RANGE, &e);
    assert_non_null(strstr(e.msg, "liveliness_lease_s"));
    c.liveliness_lease_s = 1;
    c.domain_id = 231;
    c.identity_ca = "/nonexistent/ca.pem"; /* security on by default: files are checked */
    assert_status_err(dbw_op_bridge_create(&c, &b, &e), DBW_E_IO, &e);
    assert_non_null(strstr(e.msg, "/nonexistent/ca.pem"));
    assert_null(b);
    enum dbw_op_lost_policy p;
    assert_status_err(dbw_op_lost_policy_parse("estop", &p, &e), DBW_OK, &e);
    assert_int_equal(p, DBW_OP_LOST_ESTOP);
    assert_status_err(dbw_op_lost_policy_parse("panic", &p, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "'panic'"));
}

/* ---- a fleet's vehicle: topics rt/baja1/dbw/..., requests naming it ---- */

struct fleet_fx {
    struct rec rec;
    struct dbw_op_bridge *b;
    dds_entity_t pp, w_cmd, w_cmd_plain, r_ack, r_ev, r_tel;
};

static int fleet_setup(void **state)
{
    static struct fleet_fx f;
    memset(&f, 0, sizeof f);
    struct dbw_op_bridge_config c;
    dbw_op_bridge_config_default(&c);
    c.domain_id = 170 + (uint32_t)(getpid() % 30);
    c.dds_config = LOOPBACK_ONLY;
    c.security = false;
    c.vehicle = "baja1";
    c.user = &f.rec;
    c.on_command = on_command;
    c.on_path = on_path;
    c.on_tuning = on_tuning;
    struct dbw_error e = {0};
    if (dbw_op_bridge_create(&c, &f.b, &e) != DBW_OK) {
        fprintf(stderr, "bridge: %s\n", e.msg);
        return -1;
    }
    struct dbw_op_dds_config d = {
        .domain_id = c.domain_id, .vehicle = "baja1", .liveliness_lease_s = 1.0, .deadline_s = 1.0};
    struct dbw_op_dds_config plain = d;
    plain.vehicle = NULL;
    f.pp = dds_create_participant(c.domain_id, NULL, NULL);
    if (f.pp < 0)
        return -1;
    f.w_cmd = dbw_op_dds_writer(f.pp, DBW_OP_T_COMMAND, &d, &e);
    f.w_cmd_plain = dbw_op_dds_writer(f.pp, DBW_OP_T_COMMAND, &plain, &e);
    f.r_ack = dbw_op_dds_reader(f.pp, DBW_OP_T_ACK, &d, NULL, &e);
    f.r_ev = dbw_op_dds_reader(f.pp, DBW_OP_T_EVENT, &d, NULL, &e);
    f.r_tel = dbw_op_dds_reader(f.pp, DBW_OP_T_TELEMETRY, &d, NULL, &e);
    if (f.w_cmd < 0 || f.w_cmd_plain < 0 || f.r_ack < 0 || f.r_ev < 0 || f.r_tel < 0)
        return -1;
    *state = &f;
    return 0;
}

static int fleet_teardown(void **state)
{
    struct fleet_fx *f = *state;
    dds_delete(f->pp);
    dbw_op_bridge_destroy(f->b);
    return 0;
}

static void fleet_send(dds_entity_t w, uint64_t id, const char *vehicle)
{
    dbw_msgs_msg_dds__Command_ m = {.command_id = id, .kind = DBW_OP_CMD_SET_SPEED, .value = 0.5};
    snprintf(m.issuer, sizeof m.issuer, "ops");
    snprintf(m.vehicle, sizeof m.vehicle, "%s", vehicle);
    assert_true(dds_write(w, &m) >= 0);
}

/* Poll until the ack of id arrives (true) or 2 s of polls pass (false). */
static bool fleet_ack(struct fleet_fx *f, uint64_t id)
{
    for (int i = 0; i < 200; i++) {
        dbw_op_bridge_poll(f->b, 16, NULL);
        dbw_msgs_msg_dds__CommandAck_ a;
        void *ptr = &a;
        dds_sample_info_t si;
        while (dds_take(f->r_ack, &ptr, &si, 1, 1) > 0)
            if (si.valid_data && a.command_id == id)
                return true;
        nap();
    }
    return false;
}

static void a_fleet_vehicle_obeys_requests_naming_it_on_its_own_topics(void **state)
{
    struct fleet_fx *f = *state;
    unsigned before = f->rec.commands;
    fleet_send(f->w_cmd, 31, "baja1");
    assert_true(fleet_ack(f, 31));
    assert_int_equal(f->rec.commands, before + 1);
    /* the same command on the unnamed rt/dbw/command never reaches it */
    fleet_send(f->w_cmd_plain, 32, "baja1");
    assert_false(fleet_ack(f, 32));
    assert_int_equal(f->rec.commands, before + 1);
}

static void a_request_naming_another_vehicle_is_ignored_counted_and_logged(void **state)
{
    struct fleet_fx *f = *state;
    unsigned before = f->rec.commands;
    uint32_t ignored = dbw_op_bridge_not_for_vehicle_count(f->b);
    fleet_send(f->w_cmd, 41, "baja2");
    assert_false(fleet_ack(f, 41)); /* no ack: ignored */
    assert_int_equal(f->rec.commands, before);
    assert_int_equal(dbw_op_bridge_not_for_vehicle_count(f->b), ignored + 1);
    bool logged = false;
    for (int i = 0; i < 200 && !logged; i++) {
        dbw_msgs_msg_dds__Event_ ev;
        void *ptr = &ev;
        dds_sample_info_t si;
        while (dds_take(f->r_ev, &ptr, &si, 1, 1) > 0)
            if (si.valid_data && ev.kind == DBW_OP_EV_REJECTED &&
                strstr(ev.reason, "command 41 from ops ignored: it is for vehicle 'baja2', this is "
                                  "'baja1'"))
                logged = true;
        nap();
    }
    assert_true(logged);
    /* telemetry names the vehicle and carries the count */
    struct dbw_op_telemetry t = {.seq = 9};
    dbw_msgs_msg_dds__Telemetry_ m;
    bool got = false;
    for (int i = 0; i < 300 && !got; i++) {
        assert_status(dbw_op_bridge_publish_telemetry(f->b, &t), DBW_OK);
        nap();
        void *ptr = &m;
        dds_sample_info_t si;
        got = dds_take(f->r_tel, &ptr, &si, 1, 1) > 0 && si.valid_data && m.seq == 9;
    }
    assert_true(got);
    assert_string_equal(m.vehicle, "baja1");
    assert_int_equal(m.requests_not_for_vehicle, ignored + 1);
}

static void vehicle_names_and_topic_names(void **state)
{
    (void)state;
    struct dbw_error e = {0};
    char tn[DBW_OP_TOPIC_NAME_LEN], v[DBW_OP_VEHICLE_LEN];
    assert_string_equal(dbw_op_dds_topic_name("baja1", DBW_OP_T_ACK, tn),
                        "rt/baja1/dbw/command_ack");
    assert_string_equal(dbw_op_dds_topic_name(NULL, DBW_OP_T_TELEMETRY, tn), "rt/dbw/telemetry");
    assert_string_equal(dbw_op_dds_topic_name("", DBW_OP_T_TELEMETRY, tn), "rt/dbw/telemetry");
    assert_true(dbw_op_dds_topic_vehicle("rt/baja_2/dbw/telemetry", DBW_OP_T_TELEMETRY, v));
    assert_string_equal(v, "baja_2");
    assert_true(dbw_op_dds_topic_vehicle("rt/dbw/telemetry", DBW_OP_T_TELEMETRY, v));
    assert_string_equal(v, "");
    assert_false(dbw_op_dds_topic_vehicle("rt/baja1/dbw/event", DBW_OP_T_TELEMETRY, v));
    assert_false(dbw_op_dds_topic_vehicle("rt/a/b/dbw/telemetry", DBW_OP_T_TELEMETRY, v));
    assert_false(dbw_op_dds_topic_vehicle("rt/1x/dbw/telemetry", DBW_OP_T_TELEMETRY, v));
    assert_false(dbw_op_dds_topic_vehicle("rt//dbw/telemetry", DBW_OP_T_TELEMETRY, v));
    /* a bridge refuses a bad name before joining the domain */
    struct dbw_op_bridge_config c;
    struct dbw_op_bridge *b = NULL;
    dbw_op_bridge_config_default(&c);
    c.on_command = on_command;
    c.on_path = on_path;
    c.on_tuning = on_tuning;
    c.vehicle = "baja 1";
    assert_status_err(dbw_op_bridge_create(&c, &b, &e), DBW_E_INVALID_ARG, &e);
    assert_non_null(strstr(e.msg, "vehicle name 'baja 1'"));
    assert_null(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(command_valid_reaches_callback_and_is_acked),
        cmocka_unit_test(command_invalid_rejected_before_callback),
        cmocka_unit_test(an_ack_written_before_the_reader_matched_still_arrives),
        cmocka_unit_test(command_refused_by_daemon_carries_its_reason),
        cmocka_unit_test(path_validated_acked_and_republished),
        cmocka_unit_test(tuning_partial_update_validated),
        cmocka_unit_test(poll_budget_bounds_the_work),
        cmocka_unit_test(telemetry_published_with_source),
        cmocka_unit_test(telemetry_stamp_is_wall_time_of_sample),
    };
    const struct CMUnitTest plain[] = {
        cmocka_unit_test(config_errors_named),
        cmocka_unit_test(vehicle_names_and_topic_names),
    };
    const struct CMUnitTest fleet[] = {
        cmocka_unit_test(a_fleet_vehicle_obeys_requests_naming_it_on_its_own_topics),
        cmocka_unit_test(a_request_naming_another_vehicle_is_ignored_counted_and_logged),
    };
    int fails = cmocka_run_group_tests_name("bridge", tests, setup, teardown);
    fails += cmocka_run_group_tests_name("bridge_config", plain, NULL, NULL);
    fails += cmocka_run_group_tests_name("bridge_fleet", fleet, fleet_setup, fleet_teardown);
    return fails;
}
