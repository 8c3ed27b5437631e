/* test_gw.c: dbw_gw.c's task bodies on a gateway created without start (no
 * threads, no CAN): the supervisor's systemd notification leaves the
 * real-time task without a heap allocation, and the main thread sends it
 * (dbw_gw_notify) to $NOTIFY_SOCKET: WATCHDOG=1 once per marked period,
 * STATUS= only when it changed. */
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
    char cwd[160], path[256];
    assert_non_null(getcwd(cwd, sizeof cwd));
    snprintf(path, sizeof path, "%s/gw.ini", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, base, cwd);
    fclose(f);
    struct dbw_gw_config c;
    struct dbw_error e;
    assert_status_err(dbw_gw_config_load(path, &c, &e), DBW_OK, &e);
    struct dbw_gw *g = NULL;
    assert_status_err(dbw_gw_create(&g, &c, &e), DBW_OK, &e);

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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(supervisor_marks_watchdog_and_status_main_thread_sends_them),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
