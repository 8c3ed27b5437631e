/* ctl_xcheck_main.c: dbw-ctl-xcheck, fixed control-library computations
 * printed for comparison across targets (issue 17; not a test by itself:
 * tools/run-tests.sh cross runs it on the host and under qemu-user and
 * compares the outputs with tools/xcheck-compare.awk).
 *
 *   dbw-ctl-xcheck                      every result, one "name value" per line (%.17g)
 *   dbw-ctl-xcheck --count KIND REPS    only REPS steps of KIND (lgpc-unc, lgpc-con,
 *                                       essp-unc, essp-con), for instruction counts
 *                                       (count(REPS2) - count(REPS1)) / (REPS2 - REPS1)
 *
 * Run from the repo root (the vehicle is src/control/params/minibaja.ini).
 * Everything is at N2 = Nu = 20 (LGPC: N2yL = N2theta = Nu = 20), T = 0.1 s,
 * vf = 1 m/s, the situations of dbw-bench-ctl (the paper's exp2 approach
 * path; a 6 m circle for E-SSPC), plus a closed loop of the kinematic stage
 * (LGPC and E-SSPC, constrained) on the kinematic model along an S-shaped
 * path: 300 samples of 50 ms, dbw-sim's kinematic loop without the plant's
 * drive and noise. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/dbw_version.h"
#include "control/ctl.h"
#include "ctl_test_support.h"

#define N 20

static void die(const char *what, const struct dbw_error *e)
{
    fprintf(stderr, "dbw-ctl-xcheck: %s: %s\n", what, e ? e->msg : "failed");
    exit(1);
}

static void put(const char *name, double v)
{
    printf("%s %.17g\n", name, v);
}

static void put_vec(const char *name, const double *v, int n)
{
    char k[96];
    for (int i = 0; i < n; i++) {
        snprintf(k, sizeof k, "%s[%d]", name, i);
        put(k, v[i]);
    }
}

static double yr[N], tr[N];
static struct ctl_pose ref[N + 1];
static double drf[N];

static void situations(void)
{
    ctl_bench_approach(N, yr, tr);
    ctl_bench_circle(N, ref, drf);
}

static struct ctl_lgpc_law *lgpc_law(const struct ctl_vehicle_params *vp, int constrained)
{
    struct ctl_lgpc_config cfg;
    struct dbw_error err = {0};
    ctl_lgpc_config_default(&cfg, vp, 0.1);
    cfg.n2_y = cfg.n2_theta = cfg.nu = N;
    ctl_bench_lgpc_limits(&cfg, constrained);
    struct ctl_lgpc_law *law = ctl_lgpc_law_create();
    if (!law || ctl_lgpc_law_design(law, &cfg, 1.0, &err) != DBW_OK)
        die("lgpc design", &err);
    return law;
}

static struct ctl_essp *essp(const struct ctl_vehicle_params *vp, int constrained)
{
    struct ctl_essp_config ec = ctl_bench_essp_config(N, constrained);
    struct ctl_essp *e = NULL;
    struct dbw_error err = {0};
    if (ctl_essp_create(&ec, vp, &e, &err) != DBW_OK)
        die("essp create", &err);
    return e;
}

static int count_only(const struct ctl_vehicle_params *vp, const char *kind, long reps)
{
    struct dbw_error err = {0};
    double sink = 0.0;
    if (!strcmp(kind, "lgpc-unc") || !strcmp(kind, "lgpc-con")) {
        struct ctl_lgpc_law *law = lgpc_law(vp, !strcmp(kind, "lgpc-con"));
        struct ctl_lgpc *c = ctl_lgpc_create();
        struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr};
        struct ctl_lgpc_output out;
        for (long r = 0; r < reps; r++) {
            ctl_lgpc_reset(c, 0.0);
            if (ctl_lgpc_step(c, law, &in, &out, &err) != DBW_OK)
                die("lgpc step", &err);
            sink += out.steer_rad;
        }
        ctl_lgpc_destroy(c);
        ctl_lgpc_law_destroy(law);
    } else if (!strcmp(kind, "essp-unc") || !strcmp(kind, "essp-con")) {
        struct ctl_essp *e = essp(vp, !strcmp(kind, "essp-con"));
        struct ctl_essp_input ei = {
            .vf_m_s = 1.0, .vehicle = {0.0, -1.0, 0.0}, .ref = ref, .ref_steer_rad = drf};
        struct ctl_essp_output eo;
        for (long r = 0; r < reps; r++) {
            ctl_essp_reset(e, 0.0);
            if (ctl_essp_step(e, &ei, &eo, &err) != DBW_OK)
                die("essp step", &err);
            sink += eo.steer_rad;
        }
        ctl_essp_destroy(e);
    } else {
        fprintf(stderr,
                "dbw-ctl-xcheck: unknown kind %s (lgpc-unc, lgpc-con, essp-unc, essp-con)\n", kind);
        return 2;
    }
    printf("%s %ld steps, sum of commands %.17g\n", kind, reps, sink);
    return 0;
}

/* Closed loop of the kinematic stage on an S-shaped path: 300 tau1 calls of
 * 50 ms at 1 m/s, the command held for one period (exact kinematic step). */
static void closed_loop(const struct ctl_vehicle_params *vp, enum ctl_loop_controller ctl,
                        const char *name)
{
    struct ctl_waypoint wp[64];
    int n = 0;
    for (; n < 64; n++) {
        double x = 0.5 * n;
        wp[n] = (struct ctl_waypoint){x, 2.0 * sin(x / 5.0), 0.0};
    }
    struct ctl_path *p = NULL;
    struct dbw_error e = {0};
    if (ctl_path_create(wp, (size_t)n, 0, NULL, &p, &e) != DBW_OK)
        die("path", &e);
    struct ctl_loop_config cfg;
    ctl_loop_config_default(&cfg, vp);
    cfg.controller = ctl;
    cfg.constrained = 1;
    cfg.lgpc.n2_y = cfg.lgpc.n2_theta = cfg.lgpc.nu = N;
    cfg.essp.n2 = cfg.essp.nu = N;
    struct ctl_kin_stage *k = NULL;
    if (ctl_kin_stage_create(&cfg, vp, p, 1.0, &k, &e) != DBW_OK)
        die("kin stage", &e);
    struct ctl_pose pose = {0.0, 0.5, 0.0};
    static struct ctl_kin_output out;
    double sum_e2 = 0.0, sum_cmd = 0.0;
    const int steps = 300;
    char key[96];
    for (int i = 0; i < steps; i++) {
        struct ctl_kin_input in = {i * cfg.kin_period_s, pose, 1.0, 0, 0.0};
        if (ctl_kin_stage_step(k, &in, &out, &e) != DBW_OK)
            die("kin step", &e);
        sum_e2 += out.lateral_err_m * out.lateral_err_m;
        sum_cmd += out.steer_cmd_rad;
        if (i % 50 == 0) {
            snprintf(key, sizeof key, "%s.cmd[%d]", name, i);
            put(key, out.steer_cmd_rad);
        }
        ctl_kin_step(vp, &pose, 1.0, out.steer_cmd_rad, cfg.kin_period_s, &pose);
    }
    snprintf(key, sizeof key, "%s.lateral_rms_m", name);
    put(key, sqrt(sum_e2 / steps));
    snprintf(key, sizeof key, "%s.sum_cmd_rad", name);
    put(key, sum_cmd);
    snprintf(key, sizeof key, "%s.final_x_m", name);
    put(key, pose.x_m);
    snprintf(key, sizeof key, "%s.final_y_m", name);
    put(key, pose.y_m);
    snprintf(key, sizeof key, "%s.final_theta_rad", name);
    put(key, pose.theta_rad);
    ctl_kin_stage_destroy(k);
    ctl_path_destroy(p);
}

int main(int argc, char **argv)
{
    if (dbw_version_arg(argc, argv, "dbw-ctl-xcheck"))
        return 0;
    struct ctl_vehicle_params vp;
    if (ctl_test_load_minibaja(&vp) != 0)
        return 1;
    situations();
    if (argc == 4 && !strcmp(argv[1], "--count"))
        return count_only(&vp, argv[2], atol(argv[3]));
    if (argc != 1) {
        fprintf(stderr,
                "usage: dbw-ctl-xcheck [--count lgpc-unc|lgpc-con|essp-unc|essp-con REPS]\n");
        return 2;
    }
    struct dbw_error err = {0};

    /* LGPC: the law (gain row of (21)) and one step, unconstrained and constrained */
    for (int cons = 0; cons < 2; cons++) {
        struct ctl_lgpc_law *law = lgpc_law(&vp, cons);
        double kgain[2 * N];
        int nk = 0;
        if (ctl_lgpc_law_gain(law, kgain, 2 * N, &nk) != DBW_OK)
            die("lgpc gain", NULL);
        struct ctl_lgpc *c = ctl_lgpc_create();
        struct ctl_lgpc_input in = {.y_ref_m = yr, .theta_ref_rad = tr, .want_plan = 1};
        struct ctl_lgpc_output out;
        if (ctl_lgpc_step(c, law, &in, &out, &err) != DBW_OK)
            die("lgpc step", &err);
        const char *pfx = cons ? "lgpc_con" : "lgpc_unc";
        char key[64];
        if (!cons) {
            snprintf(key, sizeof key, "%s.gain", pfx);
            put_vec(key, kgain, nk);
        }
        snprintf(key, sizeof key, "%s.steer_rad", pfx);
        put(key, out.steer_rad);
        snprintf(key, sizeof key, "%s.plan_rad", pfx);
        put_vec(key, out.steer_plan_rad, out.n_plan);
        ctl_lgpc_destroy(c);
        ctl_lgpc_law_destroy(law);
    }

    /* E-SSPC: one step, unconstrained and constrained */
    for (int cons = 0; cons < 2; cons++) {
        struct ctl_essp *e = essp(&vp, cons);
        struct ctl_essp_input ei = {
            .vf_m_s = 1.0, .vehicle = {0.0, -1.0, 0.0}, .ref = ref, .ref_steer_rad = drf};
        struct ctl_essp_output eo;
        if (ctl_essp_step(e, &ei, &eo, &err) != DBW_OK)
            die("essp step", &err);
        put(cons ? "essp_con.steer_rad" : "essp_unc.steer_rad", eo.steer_rad);
        put(cons ? "essp_con.steer_err_rad" : "essp_unc.steer_err_rad", eo.steer_err_rad);
        ctl_essp_destroy(e);
    }

    /* dynamic GPC (Section V tuning), one step at 9 m/s */
    struct ctl_dyn_config dc;
    ctl_dyn_config_default(&dc, &vp, 0.02);
    struct ctl_dyn_schedule *ds = ctl_dyn_schedule_create();
    if (!ds || ctl_dyn_schedule_design(ds, &dc, &vp, &err) != DBW_OK)
        die("dyn design", &err);
    struct ctl_dyn *dy = ctl_dyn_create();
    double br[10], yw[10];
    for (int j = 0; j < 10; j++) {
        br[j] = 0.01;
        yw[j] = 0.3;
    }
    struct ctl_dyn_input di = {
        .speed_m_s = 9.0, .yaw_rate_rad_s = 0.1, .beta_ref_rad = br, .yaw_ref_rad_s = yw};
    struct ctl_dyn_output dout;
    if (ctl_dyn_step(dy, ds, &di, &dout, &err) != DBW_OK)
        die("dyn step", &err);
    put("dyn.steer_rad", dout.steer_rad);
    ctl_dyn_destroy(dy);
    ctl_dyn_schedule_destroy(ds);

    closed_loop(&vp, CTL_LOOP_LGPC, "loop_lgpc");
    closed_loop(&vp, CTL_LOOP_ESSP, "loop_essp");
    return 0;
}
