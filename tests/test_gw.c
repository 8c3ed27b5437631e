/* test_gw.c: the task bodies (src/gateway/dbw_gw_*.c) on a gateway created without start (no
 * threads, no CAN): the supervisor's systemd notification leaves the
 * real-time task without a heap allocation, and the main thread sends it
 * (dbw_gw_notify) to $NOTIFY_SOCKET: WATCHDOG=1 once per marked period,
 * STATUS= only when it changed; J3 (the [path] file's reload and the
 * operator's path) and tau1's handover allocate nothing. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cmocka.h>
#include "dbw_test_tmpdir.h"

#include "ctl_alloc_count.h"
#include "dbw_test_assert.h"

#include "gateway/dbw_gw.h"
#include "gateway/dbw_gw_config.h"
#include "operator/dbw_op_validate.h"

static const char *base = "[can]\ninterface = vcan0\n"
                          "[vehicle]\nfile = %s/src/control/params/minibaja.ini\n"
                          "[estimation]\ndatum_lat_deg = -30\ndatum_lon_deg = -51\n"
                          "period_s = 0.02\n";

static char dir[64];

static int setup(void **state)
{
    (void)state;
    return dbw_test_tmpdir_make(dir, sizeof dir, "test_gw");
}

static int teardown(void **state)
{
    (void)state;
    return dbw_test_tmpdir_remove(dir);
}

/* A gateway (not started) from the base config plus the extra sections. */
static struct dbw_gw *create_gw(const char *name, const char *extra)
{
    char cwd[160], path[256];
    assert_non_null(getcwd(cwd, sizeof cwd));
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, base, cwd);
    fputs(extra, f);
    assert_int_equal(fclose(f), 0);
    struct dbw_gw_config c;
    struct dbw_error e;
    assert_status_err(dbw_gw_config_load(path, &c, &e), DBW_OK, &e);
    struct dbw_gw *g = NULL;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_OK, &e);
    return g;
}

/* every datagram waiting on fd, joined by '|' into out; the count */
static int drain(int fd, char *out, size_t cap)
{
    int n = 0;
    out[0] = 0;
    char buf[512];
    for (;;) {
        ssize_t r = recv(fd, buf, sizeof buf - 1, MSG_DONTWAIT);
        if (r < 0) {
            assert_true(errno == EAGAIN || errno == EWOULDBLOCK);
            return n;
        }
        buf[r] = 0;
        size_t l = strlen(out);
        snprintf(out + l, cap - l, "%s%s", n ? "|" : "", buf);
        n++;
    }
}

static void supervisor_marks_watchdog_and_status_main_thread_sends_them(void **state)
{
    (void)state;
    struct dbw_gw *g = create_gw("gw.ini", "");

    /* systemd's notification socket, played by this test */
    int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    assert_true(fd >= 0);
    struct sockaddr_un sa = {.sun_family = AF_UNIX};
    snprintf(sa.sun_path, sizeof sa.sun_path, "%s/notify", dir);
    assert_int_equal(bind(fd, (struct sockaddr *)&sa, sizeof sa), 0);
    assert_int_equal(setenv("NOTIFY_SOCKET", sa.sun_path, 1), 0);
    char got[2048];

    /* nothing marked yet: nothing sent */
    dbw_gw_notify(g);
    assert_int_equal(drain(fd, got, sizeof got), 0);

    /* a supervisor period (not started: no periodic task to wait for, so it
     * marks progress) allocates nothing; the main thread then sends both */
    dbw_gw_supervisor_run(g, 100000000);
    size_t a0 = ctl_alloc_count();
    dbw_gw_supervisor_run(g, 200000000);
    dbw_gw_supervisor_run(g, 300000000);
    assert_int_equal(ctl_alloc_count() - a0, 0);
    dbw_gw_notify(g);
    assert_int_equal(drain(fd, got, sizeof got), 2);
    assert_non_null(strstr(got, "WATCHDOG=1"));
    assert_non_null(strstr(got, "STATUS=IDLE, est "));

    /* no new period: nothing; a new period with the same status: only the watchdog */
    dbw_gw_notify(g);
    assert_int_equal(drain(fd, got, sizeof got), 0);
    dbw_gw_supervisor_run(g, 400000000);
    dbw_gw_notify(g);
    assert_int_equal(drain(fd, got, sizeof got), 1);
    assert_string_equal(got, "WATCHDOG=1");

    unsetenv("NOTIFY_SOCKET");
    close(fd);
    dbw_gw_destroy(g);
}

/* ---- J3: a new path while stopped, with no allocation ------------------- */

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    assert_int_equal(fclose(f), 0);
}

/* The length of the path tau1 has installed: dbw_gw_describe's path line
 * ("# path FILE: ok (N points, L m, ...)"). */
static double installed_length_m(struct dbw_gw *g)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    assert_non_null(f);
    dbw_gw_describe(g, f);
    assert_int_equal(fclose(f), 0);
    const char *line = strstr(buf, "\n# path ");
    assert_non_null(line);
    const char *pts = strstr(line, " points, ");
    assert_non_null(pts);
    double l = -1.0;
    assert_int_equal(sscanf(pts, " points, %lf m", &l), 1);
    free(buf);
    return l;
}

/* The log lines queued since the last call, one string. */
static void drain_logs(struct dbw_gw *g, char *out, size_t cap)
{
    FILE *f = fmemopen(out, cap, "w");
    assert_non_null(f);
    dbw_gw_drain_logs(g, f);
    assert_int_equal(fclose(f), 0);
}

/* An operator path straight north, len_m long, in 3 points at 1 m/s. */
static void offer_operator_path(struct dbw_gw *g, uint64_t id, double len_m)
{
    struct dbw_op_waypoint pts[3] = {{0, 0, 1, true}, {0, len_m / 2, 1, true}, {0, len_m, 1, true}};
    struct dbw_op_path p = {.command_id = id, .n = 3, .points = pts};
    struct dbw_error e;
    assert_status_err(dbw_gw_operator_path(g, &p, &e), DBW_OK, &e);
}

/* J3 as the server runs it, and tau1 installing while stopped: the SIGHUP
 * reload of the [path] file and the operator's DDS path rebuild the gateway's
 * spare path objects and allocate nothing after create, through every
 * handover (a second J3 while a path is pending replaces it; a refused path
 * leaves the installed one). */
static void j3_reload_and_operator_path_allocate_nothing(void **state)
{
    (void)state;
    char csv[256], extra[400], logs[8192];
    snprintf(csv, sizeof csv, "%s/j3.csv", dir);
    write_file(csv, "x,y\n0,0\n5,0\n10,0\n");
    snprintf(extra, sizeof extra, "[path]\nfile = %s\n[dds]\nenabled = true\nsecurity = false\n",
             csv);
    struct dbw_gw *g = create_gw("gw-j3.ini", extra);
    assert_near(installed_length_m(g), 10.0, 1e-6);
    dbw_time_ns t = 100000000;
    dbw_gw_supervisor_run(g, t); /* the vehicle state the operator's path is checked against */

    /* SIGHUP: the file changed (15 m, with speeds); J3 builds, tau1 installs */
    write_file(csv, "x,y,speed\n0,0,1\n3,4,1\n6,8,1\n9,12,1\n");
    size_t a0 = ctl_alloc_count();
    dbw_gw_j3_run(g);
    dbw_gw_tau1_run(g, t += 50000000);
    size_t file_allocs = ctl_alloc_count() - a0;
    drain_logs(g, logs, sizeof logs);
    assert_non_null(strstr(logs, "J3: path "));
    assert_non_null(strstr(logs, ": 4 points, 15.00 m (installed by tau1 while stopped)"));
    assert_near(installed_length_m(g), 15.0, 1e-6);

    /* two operator paths before tau1 runs: the second replaces the pending
     * first; then a refused file leaves the installed path */
    offer_operator_path(g, 7, 20.0);
    a0 = ctl_alloc_count();
    dbw_gw_j3_run(g);
    size_t op_allocs = ctl_alloc_count() - a0;
    offer_operator_path(g, 8, 30.0);
    a0 = ctl_alloc_count();
    dbw_gw_j3_run(g);
    dbw_gw_tau1_run(g, t += 50000000);
    op_allocs += ctl_alloc_count() - a0;
    drain_logs(g, logs, sizeof logs);
    assert_non_null(strstr(logs, "J3: operator path 7: 3 points, 20.00 m"));
    assert_non_null(strstr(logs, "J3: operator path 8: 3 points, 30.00 m"));
    assert_near(installed_length_m(g), 30.0, 1e-6);
    write_file(csv, "x,y\n0,0\n1,0\n1,0\n");
    a0 = ctl_alloc_count();
    dbw_gw_j3_run(g);
    dbw_gw_tau1_run(g, t += 50000000);
    file_allocs += ctl_alloc_count() - a0;
    drain_logs(g, logs, sizeof logs);
    char want[400];
    snprintf(want, sizeof want, "J3: path refused, the old one stays: %s:4: (1, 0) repeats", csv);
    assert_non_null(strstr(logs, want));
    assert_near(installed_length_m(g), 30.0, 1e-6);

    /* many handovers in a row cycle through the same objects */
    write_file(csv, "x,y\n0,0\n0,-12\n");
    a0 = ctl_alloc_count();
    for (int k = 0; k < 6; k++) {
        dbw_gw_j3_run(g);
        if (k % 2)
            dbw_gw_tau1_run(g, t += 50000000);
    }
    file_allocs += ctl_alloc_count() - a0;
    drain_logs(g, logs, sizeof logs);
    assert_null(strstr(logs, "no spare path object"));
    assert_near(installed_length_m(g), 12.0, 1e-6);
    printf("# allocations: J3 file reloads (and tau1) %zu, J3 operator paths %zu\n", file_allocs,
           op_allocs);
    assert_int_equal(file_allocs, 0);
    assert_int_equal(op_allocs, 0);
    dbw_gw_destroy(g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(supervisor_marks_watchdog_and_status_main_thread_sends_them),
        cmocka_unit_test(j3_reload_and_operator_path_allocate_nothing),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
