/* gatewayd_main.c: dbw-gatewayd, the drive-by-wire gateway daemon.
 *
 *   dbw-gatewayd --config FILE [--check-config] [--set section.key=value]... [--help]
 *
 * Exit status: 0 clean shutdown (or --check-config ok), 1 runtime failure,
 * 2 bad command line / configuration (nothing started). Signals: SIGTERM and
 * SIGINT stop the vehicle (J7, controlled stop) and exit; SIGHUP reloads the
 * [path] file (J3, only while stopped). */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include "common/dbw_version.h"
#include "gateway/dbw_gw.h"
#include "gateway/dbw_gw_mode.h"
#include "sched/dbw_sched.h"

#define MAX_SETS                                                                                   \
    DBW_CFG_KEYS_MAX /* every key of the schema once (hil/run passes every controller key) */

static void usage(FILE *f)
{
    fprintf(
        f,
        "usage: dbw-gatewayd --config FILE [--check-config] [--set section.key=value]... [--help]\n"
        "  --config FILE    the daemon's INI configuration (see README \"dbw-gatewayd\")\n"
        "  --check-config   validate config, vehicle file, path and schedule table, print\n"
        "                   what was found and exit 0 (valid) or 2 without touching the bus\n"
        "  --set S.K=V      override one key after loading (repeatable)\n");
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-gatewayd"))
        return 0;
    const char *config = NULL;
    const char *sets[MAX_SETS];
    int nsets = 0, check = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--check-config")) {
            check = 1;
        } else if (!strcmp(a, "--config") && i + 1 < argc) {
            config = argv[++i];
        } else if (!strcmp(a, "--set") && i + 1 < argc) {
            if (nsets == MAX_SETS) {
                fprintf(stderr, "<3>dbw-gatewayd: more than %d --set options\n", MAX_SETS);
                return 2;
            }
            sets[nsets++] = argv[++i];
        } else {
            fprintf(stderr, "<3>dbw-gatewayd: unknown or incomplete argument '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (!config) {
        fprintf(stderr, "<3>dbw-gatewayd: --config FILE is required\n");
        usage(stderr);
        return 2;
    }
    struct dbw_gw_config cfg;
    struct dbw_error e;
    if (dbw_gw_config_load(config, &cfg, &e) != DBW_OK) {
        fprintf(stderr, "<3>dbw-gatewayd: %s\n", e.msg);
        return 2;
    }
    for (int i = 0; i < nsets; i++)
        if (dbw_gw_config_set(&cfg, sets[i], &e) != DBW_OK) {
            fprintf(stderr, "<3>dbw-gatewayd: %s: %s\n", config, e.msg);
            return 2;
        }
    cfg.check_only = check;
    struct dbw_gw *g;
    if (dbw_gw_create(&g, &cfg, &e) != DBW_OK) {
        fprintf(stderr, "<3>dbw-gatewayd: %s: %s\n", config, e.msg);
        return 2;
    }
    if (check) {
        dbw_gw_describe(g, stdout);
        printf("\n# %s: configuration valid\n", config);
        dbw_gw_destroy(g);
        return 0;
    }
    sigset_t ss;
    sigemptyset(&ss);
    sigaddset(&ss, SIGINT);
    sigaddset(&ss, SIGTERM);
    sigaddset(&ss, SIGHUP);
    sigaddset(&ss, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &ss, NULL); /* every thread inherits the mask */
    int sfd = signalfd(-1, &ss, SFD_CLOEXEC | SFD_NONBLOCK);
    if (sfd < 0) {
        fprintf(stderr, "<3>dbw-gatewayd: signalfd: %s\n", strerror(errno));
        dbw_gw_destroy(g);
        return 1;
    }
    if (dbw_gw_start(g, &e) != DBW_OK) {
        fprintf(stderr, "<3>dbw-gatewayd: %s\n", e.msg);
        dbw_gw_drain_logs(g, stderr);
        dbw_gw_destroy(g);
        close(sfd);
        return e.status == DBW_E_NO_DEVICE ? 2 : 1;
    }
    dbw_gw_drain_logs(g, stderr);
    fprintf(stderr, "<6>dbw-gatewayd: ready on %s (%s, traction %s)\n", cfg.can_interface,
            dbw_cfg_ctl_name(cfg.ctl.controller), cfg.traction ? "speed" : "throttle_brake");
    sd_notify(0, "READY=1\nSTATUS=IDLE");
    if (cfg.autostart) {
        /* the first supervisor period publishes IDLE; J6 then starts */
        usleep(200000);
        if (dbw_gw_request_start(g, &e) != DBW_OK)
            fprintf(stderr, "<4>dbw-gatewayd: autostart: %s\n", e.msg);
        else
            fprintf(stderr, "<6>dbw-gatewayd: autostart: J6 posted\n");
    }
    int stopping = 0, rc = 0;
    int64_t stop_deadline = 0;
    for (;;) {
        struct pollfd pfd = {sfd, POLLIN, 0};
        poll(&pfd, 1, 50);
        dbw_gw_drain_logs(g, stderr);
        dbw_gw_notify(g);
        struct signalfd_siginfo si;
        while (read(sfd, &si, sizeof si) == (ssize_t)sizeof si) {
            if (si.ssi_signo == SIGHUP) {
                if (dbw_gw_request_path_reload(g, &e) != DBW_OK)
                    fprintf(stderr, "<4>dbw-gatewayd: SIGHUP: path reload refused: %s\n", e.msg);
            } else if (si.ssi_signo == SIGTERM || si.ssi_signo == SIGINT) {
                if (!stopping) {
                    fprintf(stderr, "<5>dbw-gatewayd: %s: stopping the vehicle, then exiting\n",
                            si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT");
                    sd_notify(0, "STOPPING=1");
                    stopping = 1;
                    stop_deadline =
                        dbw_sched_now() + (int64_t)(cfg.stop_timeout_s + 2.0) * 1000000000LL;
                    if (!dbw_gw_is_quiet(g))
                        (void)dbw_gw_request_stop(g, NULL);
                } else {
                    fprintf(stderr, "<4>dbw-gatewayd: second signal: exiting now\n");
                    stop_deadline = 0;
                }
            }
        }
        if (stopping && (dbw_gw_is_quiet(g) || dbw_sched_now() >= stop_deadline)) {
            if (!dbw_gw_is_quiet(g)) {
                fprintf(stderr,
                        "<3>dbw-gatewayd: vehicle not stopped at exit (mode %s): the PLC watchdogs "
                        "take over\n",
                        dbw_gw_mode_name((enum dbw_gw_mode)dbw_gw_mode_now(g)));
                rc = 1;
            }
            break;
        }
    }
    usleep(150000); /* the last supervisor/cantx periods send the DISABLE */
    dbw_gw_stop(g, stderr);
    dbw_gw_destroy(g);
    close(sfd);
    return rc;
}
