/* test_sim_claims.c: the paper's claims (Raffo et al. 2009) as closed-loop
 * assertions on the shipped scenarios, run in-process through the dbw_sim
 * library. This binary prints TAP itself (not cmocka) so that a claim our
 * measurement does not reproduce is an honest expected failure:
 *     not ok N - CLAIM # TODO claim not reproduced: measured ...
 * which tools/run-tests.sh accepts only when tests/expected-failures.txt
 * lists it (this source, the exact CLAIM text, the numbers, why); an
 * unlisted one fails the run, and so does a listed one that passes.
 * Safety properties (no constraint or rate-limit violation, every run
 * completes without a failed step) are checks, never TODOs: a violation is
 * a plain failure. The claims of the 9 and 15 m/s cascade simulation run on
 * three steering drives: the scenario files' fast lag-free one ("fastdrive",
 * not the Mini-Baja's), that drive with a 0.05 s lag and 0.01 s delay, and
 * the Mini-Baja's own (the vehicle file's rate, lag and delay). The numbers
 * are on every TAP line, so re-measuring the list is reading this output.
 * Run from the top of the tree (tools/run-tests.sh does). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "sim/dbw_sim.h"

#define DIR "hil/scenarios/"

static int n_test, n_real_fail;
static long total_violations;
static int all_completed = 1;
static char violators[1024];
static char incomplete[1024];

/* Run scenario file with up to 8 --set assignments (NULL-terminated). */
static int run(const char *file, struct dbw_sim_metrics *m, ...)
{
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    char label[256];
    snprintf(label, sizeof label, "%s", file);
    if (dbw_sim_scenario_load(file, &sc, &e) != DBW_OK) {
        printf("# %s\n", e.msg);
        return -1;
    }
    va_list ap;
    va_start(ap, m);
    const char *set;
    while ((set = va_arg(ap, const char *)) != NULL) {
        if (dbw_sim_scenario_set(&sc, set, &e) != DBW_OK) {
            printf("# %s: %s\n", file, e.msg);
            va_end(ap);
            return -1;
        }
        snprintf(label + strlen(label), sizeof label - strlen(label), " %s", set);
    }
    va_end(ap);
    int sf;
    if (dbw_sim_run(&sc, NULL, m, &sf, &e) != DBW_OK) {
        printf("# %s: %s\n", label, e.msg);
        return -1;
    }
    char json[2048];
    dbw_sim_metrics_json(m, json, sizeof json);
    printf("# %s\n#   %s\n", label, json);
    /* the paper's claim is about its constrained controllers; an
     * unconstrained run's violations are reported, not counted */
    if (!sc.ctl.constrained) {
        if (m->constraint_violations)
            printf("#   (unconstrained run: %ld commands outside the limits)\n",
                   m->constraint_violations);
    } else {
        total_violations += m->constraint_violations;
    }
    if (sc.ctl.constrained && m->constraint_violations)
        snprintf(violators + strlen(violators), sizeof violators - strlen(violators), " [%s: %ld]",
                 label, m->constraint_violations);
    if (!m->path_completed || m->step_failures) {
        all_completed = 0;
        snprintf(incomplete + strlen(incomplete), sizeof incomplete - strlen(incomplete),
                 " [%s: completed %d, step failures %ld]", label, m->path_completed,
                 m->step_failures);
    }
    return 0;
}

/* A paper claim: holds -> ok; does not hold -> not ok # TODO with the numbers. */
static void claim(int holds, const char *what, const char *fmt, ...)
{
    char nums[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(nums, sizeof nums, fmt, ap);
    va_end(ap);
    n_test++;
    if (holds)
        printf("ok %d - %s (measured %s)\n", n_test, what, nums);
    else
        printf("not ok %d - %s # TODO claim not reproduced: measured %s\n", n_test, what, nums);
}

/* A check that must hold (not a paper claim). */
static void check(int holds, const char *what, const char *detail)
{
    n_test++;
    if (holds) {
        printf("ok %d - %s\n", n_test, what);
    } else {
        printf("not ok %d - %s:%s\n", n_test, what, detail);
        n_real_fail++;
    }
}

/* The steering drives the 9 and 15 m/s claims run on (--set overrides of the
 * fastdrive scenario files; -1 keeps the vehicle file's value). */
#define N_DRIVES 3
static const char *const drive_name[N_DRIVES] = {"fast lag-free drive (fastdrive files)",
                                                 "fast drive, lag 0.05 s, delay 0.01 s",
                                                 "the Mini-Baja's own steering drive"};
static const char *const drive_set[N_DRIVES][3] = {
    {NULL, NULL, NULL},
    {"vehicle.steer_lag_s=0.05", "vehicle.steer_delay_s=0.01", NULL},
    {"vehicle.steer_rate_max_rad_s=-1", "vehicle.steer_lag_s=-1", "vehicle.steer_delay_s=-1"},
};

static int run_drive(const char *file, int d, struct dbw_sim_metrics *m, const char *extra)
{
    const char *a[5] = {NULL, NULL, NULL, NULL, NULL};
    int n = 0;
    for (int i = 0; i < 3; i++)
        if (drive_set[d][i])
            a[n++] = drive_set[d][i];
    if (extra)
        a[n++] = extra;
    return run(file, m, a[0], a[1], a[2], a[3], NULL);
}

int main(void)
{
    printf("1..%d\n", 9 + 3 * N_DRIVES);
    struct dbw_sim_metrics r10, r40, e1f, e1a, l20, s20, l30, s30, m;
    struct dbw_sim_metrics c9[N_DRIVES], k9[N_DRIVES], c15[N_DRIVES], k15[N_DRIVES];
    int bad = 0;
    bad |= run(DIR "exp2-s-path-r10.ini", &r10, NULL);
    bad |= run(DIR "exp2-s-path-r40.ini", &r40, NULL);
    /* the sign changes counted with a rate deadband below both runs' rates
     * (10 % of the smaller steering-rate RMS), so that they count reversals
     * of the steering and not nothing */
    struct dbw_sim_metrics r10d, r40d;
    double db = 0.1 * fmin(r10.steer_rate_rms_rad_s, r40.steer_rate_rms_rad_s);
    char dbset[64];
    snprintf(dbset, sizeof dbset, "metrics.rate_deadband_rad_s=%.6g", db);
    bad |= run(DIR "exp2-s-path-r10.ini", &r10d, dbset, NULL);
    bad |= run(DIR "exp2-s-path-r40.ini", &r40d, dbset, NULL);
    bad |= run(DIR "exp1-rounded-rect.ini", &e1f, NULL);
    /* exp1 with exp2's adaptive law instead of the fixed 5 m */
    bad |= run(DIR "exp1-rounded-rect.ini", &e1a, "lookahead.ld0_m=2.5", "lookahead.k_lat=2",
               "lookahead.ld_min_m=2.5", "lookahead.ld_max_m=6", NULL);
    for (int d = 0; d < N_DRIVES; d++) {
        bad |= run_drive(DIR "sim-9ms-fastdrive-cascade.ini", d, &c9[d], NULL);
        bad |= run_drive(DIR "sim-9ms-fastdrive-kinematic.ini", d, &k9[d], NULL);
        bad |= run_drive(DIR "sim-15ms-fastdrive-cascade.ini", d, &c15[d], NULL);
        bad |= run_drive(DIR "sim-15ms-fastdrive-kinematic.ini", d, &k15[d], NULL);
    }
    /* Table I: the unconstrained case, LGPC vs E-SSPC on the same horizons */
    bad |= run(DIR "exp1-rounded-rect.ini", &l20, "control.constrained=false", NULL);
    bad |= run(DIR "exp1-rounded-rect.ini", &s20, "control.constrained=false",
               "control.controller=essp", NULL);
    bad |= run(DIR "exp2-s-path-r10.ini", &l30, "control.constrained=false", NULL);
    bad |= run(DIR "exp2-s-path-r10.ini", &s30, "control.constrained=false",
               "control.controller=essp", NULL);
    /* every experiment also with E-SSPC (constrained): constraint check */
    bad |= run(DIR "exp2-s-path-r40.ini", &m, "control.controller=essp", NULL);
    bad |= run(DIR "exp1-rounded-rect.ini", &m, "control.controller=essp", NULL);
    for (int d = 0; d < N_DRIVES; d++) {
        bad |= run_drive(DIR "sim-9ms-fastdrive-cascade.ini", d, &m, "control.controller=essp");
        bad |= run_drive(DIR "sim-15ms-fastdrive-kinematic.ini", d, &m, "control.controller=essp");
    }
    /* delay compensation pairs (the "show what it buys") */
    struct dbw_sim_metrics r10dc, sd, sddc;
    bad |= run(DIR "exp2-s-path-r10-dc.ini", &r10dc, NULL);
    bad |= run(DIR "sim-9ms-slowdrive.ini", &sd, NULL);
    bad |= run(DIR "sim-9ms-slowdrive-dc.ini", &sddc, NULL);

    check(bad == 0, "every scenario loads and runs", " a run failed, see the # lines above");
    if (bad) {
        printf("# Bail out! scenarios did not run\n");
        return 1;
    }
    check(all_completed, "every run completes its path without a failed controller step",
          incomplete);
    /* a safety property: never a TODO */
    char viol[1100];
    snprintf(viol, sizeof viol, " %ld violations:%s", total_violations, violators);
    check(total_violations == 0,
          "no constraint violation (steering, rate, speed limits) in any constrained run", viol);
    claim(r10.lateral_rms_m < r40.lateral_rms_m, "exp2: R = 10 has lower lateral RMS than R = 40",
          "R10 %.4f m, R40 %.4f m", r10.lateral_rms_m, r40.lateral_rms_m);
    claim(
        r40d.steer_sign_changes < r10d.steer_sign_changes,
        "exp2: R = 40 has fewer steering oscillations (steering-rate sign changes, deadband 10% "
        "of the smaller rate RMS) than R = 10",
        "R10 %ld, R40 %ld (deadband %.3g rad/s; steer rate RMS R10 %.4f, R40 %.4f rad/s; with the "
        "scenarios' 0.02 rad/s deadband R10 %ld, R40 %ld)",
        r10d.steer_sign_changes, r40d.steer_sign_changes, db, r10.steer_rate_rms_rad_s,
        r40.steer_rate_rms_rad_s, r10.steer_sign_changes, r40.steer_sign_changes);
    claim(e1a.corner_lateral_rms_m < e1f.corner_lateral_rms_m,
          "exp1: adaptive lookahead beats the fixed 5 m one in the corners (|kappa| > 0.1 1/m)",
          "corner lateral RMS adaptive %.4f m, fixed %.4f m (%ld samples)",
          e1a.corner_lateral_rms_m, e1f.corner_lateral_rms_m, e1f.corner_samples);
    for (int d = 0; d < N_DRIVES; d++) {
        char what[256];
        snprintf(what, sizeof what,
                 "15 m/s, %s: the cascade has lower lateral RMS than kinematic-only",
                 drive_name[d]);
        claim(c15[d].lateral_rms_m < k15[d].lateral_rms_m, what,
              "cascade %.4f m, kinematic %.4f m (steering-rate RMS %.4f / %.4f rad/s, sign changes "
              "%ld / %ld)",
              c15[d].lateral_rms_m, k15[d].lateral_rms_m, c15[d].steer_rate_rms_rad_s,
              k15[d].steer_rate_rms_rad_s, c15[d].steer_sign_changes, k15[d].steer_sign_changes);
        double lo = fmin(c9[d].lateral_rms_m, k9[d].lateral_rms_m),
               hi = fmax(c9[d].lateral_rms_m, k9[d].lateral_rms_m);
        snprintf(what, sizeof what,
                 "9 m/s, %s: cascade and kinematic-only lateral RMS within 20%% of each other",
                 drive_name[d]);
        claim(hi <= 1.2 * lo, what, "cascade %.4f m, kinematic %.4f m, ratio %.3f",
              c9[d].lateral_rms_m, k9[d].lateral_rms_m, lo > 0 ? hi / lo : INFINITY);
        /* "alike" is the steering too: a cascade that tracks as well while
         * its steering rings is not alike */
        lo = fmin(c9[d].steer_rate_rms_rad_s, k9[d].steer_rate_rms_rad_s);
        hi = fmax(c9[d].steer_rate_rms_rad_s, k9[d].steer_rate_rms_rad_s);
        snprintf(
            what, sizeof what,
            "9 m/s, %s: cascade and kinematic-only steering-rate RMS within 20%% of each other",
            drive_name[d]);
        claim(hi <= 1.2 * lo, what,
              "cascade %.4f rad/s, kinematic %.4f rad/s, ratio %.3f (sign changes %ld / %ld)",
              c9[d].steer_rate_rms_rad_s, k9[d].steer_rate_rms_rad_s, lo > 0 ? hi / lo : INFINITY,
              c9[d].steer_sign_changes, k9[d].steer_sign_changes);
    }
    claim(s20.kin_flops_per_step > l20.kin_flops_per_step &&
              s30.kin_flops_per_step > l30.kin_flops_per_step,
          "E-SSPC costs more operations per step than LGPC (unconstrained, Table I)",
          "N=20: E-SSPC %.0f vs LGPC %.0f flops; N=30: E-SSPC %.0f vs LGPC %.0f flops",
          s20.kin_flops_per_step, l20.kin_flops_per_step, s30.kin_flops_per_step,
          l30.kin_flops_per_step);
    claim(r10.unconstrained_fraction == 1.0 && r40.unconstrained_fraction == 1.0,
          "exp2: the unconstrained (analytic) solution is taken in every sample",
          "fraction R10 %.4f, R40 %.4f", r10.unconstrained_fraction, r40.unconstrained_fraction);
    claim(sddc.corner_lateral_rms_m < sd.corner_lateral_rms_m,
          "9 m/s with the Mini-Baja's slow steering drive: delay compensation lowers the corner "
          "lateral RMS",
          "with %.4f m, without %.4f m (lateral RMS %.4f / %.4f m; exp2 R = 10: with %.4f m, "
          "without %.4f m)",
          sddc.corner_lateral_rms_m, sd.corner_lateral_rms_m, sddc.lateral_rms_m, sd.lateral_rms_m,
          r10dc.lateral_rms_m, r10.lateral_rms_m);
    if (n_test != 9 + 3 * N_DRIVES)
        printf("# %d results, the plan says %d: fix the plan\n", n_test, 9 + 3 * N_DRIVES);
    return n_real_fail ? 1 : 0;
}
