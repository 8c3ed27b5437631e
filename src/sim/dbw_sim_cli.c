/* dbw_sim_cli.c: the command line of dbw-sim, callable in-process (tests).
 *   dbw-sim SCENARIO.ini [--set section.key=value ...] [--csv OUT.csv] [--dump-qp OUT.txt]
 *   dbw-sim --dump-path OUT.csv SCENARIO.ini [--set ...]  (write the path, no run)
 *   dbw-sim --tune TUNE.ini [--tune-out FILE]  (fit a controller: src/sim/dbw_sim_tune.h)
 * Prints, as the last line of out, one JSON object of metrics. Returns the
 * exit status: 0 done, 1 the run failed (numerics, I/O), 2 bad command line,
 * scenario file or --set (the message on errf names file, key and reason). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/dbw_sim.h"
#include "sim/dbw_sim_tune.h"

static void usage(FILE *f)
{
    fprintf(
        f,
        "usage: dbw-sim SCENARIO.ini [--set section.key=value ...] [--csv OUT.csv]\n"
        "               [--dump-qp OUT.txt]   (each constrained LGPC step's QP, for make bench)\n"
        "       dbw-sim --dump SCENARIO.ini [--set ...]   (print the effective scenario)\n"
        "       dbw-sim --dump-path OUT.csv SCENARIO.ini [--set ...]   (write its path CSV)\n"
        "       dbw-sim --tune TUNE.ini [--tune-out FILE]   (fit a controller on a suite)\n");
}

/* the command line as one shell-quoted string */
static void command_of(int argc, char **argv, char *buf, size_t cap)
{
    size_t n = 0;
    buf[0] = 0;
    for (int i = 0; i < argc && n + 1 < cap; i++) {
        const char *a = argv[i];
        int plain = *a != 0;
        for (const char *c = a; *c; c++)
            if (!strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=:,+@%",
                        *c))
                plain = 0;
        int w = snprintf(buf + n, cap - n, plain ? "%s%s" : "%s'%s'", i ? " " : "", a);
        if (w < 0)
            break;
        n += (size_t)w;
    }
}

static int tune_cli(const char *tune, const char *tune_out, int argc, char **argv, FILE *out,
                    FILE *errf)
{
    struct dbw_sim_tune *t = NULL;
    struct dbw_error err;
    if (dbw_sim_tune_load(tune, &t, &err) != DBW_OK) {
        fprintf(errf, "dbw-sim: %s\n", err.msg);
        return 2;
    }
    char cmd[1024];
    command_of(argc, argv, cmd, sizeof cmd);
    int rc = 0;
    if (dbw_sim_tune_run(t, errf, &err) != DBW_OK) {
        fprintf(errf, "dbw-sim: %s\n", err.msg);
        rc = 1;
    } else {
        dbw_sim_tune_report(t, cmd, out);
        if (tune_out && dbw_sim_tune_write(t, cmd, tune_out, &err) != DBW_OK) {
            fprintf(errf, "dbw-sim: %s\n", err.msg);
            rc = 1;
        }
    }
    dbw_sim_tune_free(t);
    return rc;
}

int dbw_sim_cli(int argc, char **argv, FILE *out, FILE *errf)
{
    const char *scen = NULL, *csv_path = NULL, *path_out = NULL, *tune = NULL, *tune_out = NULL,
               *qp_path = NULL;
    int dump = 0;
    const char *sets[256];
    int n_sets = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--tune") == 0 || strcmp(argv[i], "--tune-out") == 0) {
            if (i + 1 >= argc) {
                fprintf(errf, "dbw-sim: %s needs an argument\n", argv[i]);
                usage(errf);
                return 2;
            }
            if (argv[i][6] == 0)
                tune = argv[++i];
            else
                tune_out = argv[++i];
        } else if (strcmp(argv[i], "--dump-path") == 0) {
            if (i + 1 >= argc) {
                fprintf(errf, "dbw-sim: --dump-path needs an argument\n");
                usage(errf);
                return 2;
            }
            path_out = argv[++i];
        } else if (strcmp(argv[i], "--dump-qp") == 0) {
            if (i + 1 >= argc) {
                fprintf(errf, "dbw-sim: --dump-qp needs an argument\n");
                usage(errf);
                return 2;
            }
            qp_path = argv[++i];
        } else if (strcmp(argv[i], "--set") == 0 || strcmp(argv[i], "--csv") == 0) {
            if (i + 1 >= argc) {
                fprintf(errf, "dbw-sim: %s needs an argument\n", argv[i]);
                usage(errf);
                return 2;
            }
            if (argv[i][2] == 's') {
                if (n_sets == (int)(sizeof sets / sizeof sets[0])) {
                    fprintf(errf, "dbw-sim: too many --set\n");
                    return 2;
                }
                sets[n_sets++] = argv[++i];
            } else {
                csv_path = argv[++i];
            }
        } else if (strncmp(argv[i], "--set=", 6) == 0) {
            if (n_sets < (int)(sizeof sets / sizeof sets[0]))
                sets[n_sets++] = argv[i] + 6;
        } else if (strcmp(argv[i], "--dump") == 0) {
            dump = 1;
        } else if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            usage(out);
            return 0;
        } else if (argv[i][0] == '-' || scen) {
            fprintf(errf, "dbw-sim: unexpected argument '%s'\n", argv[i]);
            usage(errf);
            return 2;
        } else {
            scen = argv[i];
        }
    }
    if (tune_out && !tune) {
        fprintf(errf, "dbw-sim: --tune-out needs --tune\n");
        return 2;
    }
    if (tune) {
        if (scen || n_sets || csv_path || path_out || dump || qp_path) {
            fprintf(errf, "dbw-sim: --tune takes no scenario, --set, --csv, --dump, "
                          "--dump-path or --dump-qp (the tune file names the suite)\n");
            return 2;
        }
        return tune_cli(tune, tune_out, argc, argv, out, errf);
    }
    if (!scen) {
        usage(errf);
        return 2;
    }
    struct dbw_sim_scenario sc;
    struct dbw_error err;
    if (dbw_sim_scenario_load(scen, &sc, &err) != DBW_OK) {
        fprintf(errf, "dbw-sim: %s\n", err.msg);
        return 2;
    }
    for (int i = 0; i < n_sets; i++) {
        if (dbw_sim_scenario_set(&sc, sets[i], &err) != DBW_OK) {
            fprintf(errf, "dbw-sim: %s: %s\n", scen, err.msg);
            return 2;
        }
    }
    if (dump)
        return dbw_cfg_dump(out, dbw_sim_schema(), &sc) == DBW_OK ? 0 : 1;
    if (path_out) {
        FILE *pf = strcmp(path_out, "-") == 0 ? out : fopen(path_out, "w");
        if (!pf) {
            fprintf(errf, "dbw-sim: %s: cannot create: %s\n", path_out, strerror(errno));
            return 1;
        }
        dbw_status_t pst = dbw_sim_path_write(&sc, pf, &err);
        if (pf != out && fclose(pf) != 0 && pst == DBW_OK) {
            fprintf(errf, "dbw-sim: %s: write failed\n", path_out);
            return 1;
        }
        if (pst != DBW_OK) {
            fprintf(errf, "dbw-sim: %s\n", err.msg);
            return 2;
        }
        return 0;
    }
    FILE *csv = NULL;
    if (csv_path) {
        csv = fopen(csv_path, "w");
        if (!csv) {
            fprintf(errf, "dbw-sim: %s: cannot create: %s\n", csv_path, strerror(errno));
            return 1;
        }
    }
    FILE *qpf = NULL;
    if (qp_path) {
        qpf = fopen(qp_path, "w");
        if (!qpf) {
            fprintf(errf, "dbw-sim: %s: cannot create: %s\n", qp_path, strerror(errno));
            if (csv)
                fclose(csv);
            return 1;
        }
    }
    struct dbw_sim_metrics m;
    int setup_failed = 0;
    dbw_status_t st = dbw_sim_run_dump(&sc, csv, qpf, &m, &setup_failed, &err);
    int wfail = 0;
    if (csv && fclose(csv) != 0) {
        fprintf(errf, "dbw-sim: %s: write failed\n", csv_path);
        wfail = 1;
    }
    if (qpf && fclose(qpf) != 0) {
        fprintf(errf, "dbw-sim: %s: write failed\n", qp_path);
        wfail = 1;
    }
    if (wfail)
        return 1;
    if (st != DBW_OK) {
        fprintf(errf, "dbw-sim: %s\n", err.msg);
        return setup_failed ? 2 : 1;
    }
    char buf[2048];
    dbw_sim_metrics_json(&m, buf, sizeof buf);
    fprintf(out, "%s\n", buf);
    return 0;
}
