/* test_sim_claims.c: the paper's claims (Raffo et al. 2009) as closed-loop
 * assertions on the shipped scenarios, run in-process through the dbw_sim
 * library. This binary prints TAP itself (not cmocka) so that a claim our
 * measurement does not reproduce is an honest expected failure:
 *     not ok N - CLAIM # TODO claim not reproduced: measured ...
 * which tools/run-tests.sh counts as an expected failure. A scenario that
 * cannot run, or a check that is not a paper claim, fails for real.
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

int main(void)
{
    printf("1..11\n");
    struct dbw_sim_metrics r10, r40, e1f, e1a, c9, k9, c15, k15, l20, s20, l30, s30, m;
    int bad = 0;
    bad |= run(DIR "exp2-s-path-r10.ini", &r10, NULL);
    bad |= run(DIR "exp2-s-path-r40.ini", &r40, NULL);
    bad |= run(DIR "exp1-rounded-rect.ini", &e1f, NULL);
    /* exp1 with exp2's adaptive law instead of the fixed 5 m */
    bad |= run(DIR "exp1-rounded-rect.ini", &e1a, "lookahead.ld0_m=2.5", "lookahead.k_lat=2",
               "lookahead.ld_min_m=2.5", "lookahead.ld_max_m=6", NULL);
    bad |= run(DIR "sim-9ms-cascade.ini", &c9, NULL);
    bad |= run(DIR "sim-9ms-kinematic.ini", &k9, NULL);
    bad |= run(DIR "sim-15ms-cascade.ini", &c15, NULL);
    bad |= run(DIR "sim-15ms-kinematic.ini", &k15, NULL);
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
    bad |= run(DIR "sim-9ms-cascade.ini", &m, "control.controller=essp", NULL);
    bad |= run(DIR "sim-15ms-kinematic.ini", &m, "control.controller=essp", NULL);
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
    claim(r10.lateral_rms_m < r40.lateral_rms_m, "exp2: R = 10 has lower lateral RMS than R = 40",
          "R10 %.4f m, R40 %.4f m", r10.lateral_rms_m, r40.lateral_rms_m);
    claim(r40.steer_sign_changes < r10.steer_sign_changes,
          "exp2: R = 40 has fewer steering oscillations (steering-rate sign changes) than R = 10",
          "R10 %ld, R40 %ld (rate deadband 0.02 rad/s; steer rate RMS R10 %.4f, R40 %.4f rad/s)",
          r10.steer_sign_changes, r40.steer_sign_changes, r10.steer_rate_rms_rad_s,
          r40.steer_rate_rms_rad_s);
    claim(e1a.corner_lateral_rms_m < e1f.corner_lateral_rms_m,
          "exp1: adaptive lookahead beats the fixed 5 m one in the corners (|kappa| > 0.1 1/m)",
          "corner lateral RMS adaptive %.4f m, fixed %.4f m (%ld samples)",
          e1a.corner_lateral_rms_m, e1f.corner_lateral_rms_m, e1f.corner_samples);
    claim(c15.lateral_rms_m < k15.lateral_rms_m,
          "15 m/s: the cascade has lower lateral RMS than kinematic-only",
          "cascade %.4f m, kinematic %.4f m", c15.lateral_rms_m, k15.lateral_rms_m);
    double lo = fmin(c9.lateral_rms_m, k9.lateral_rms_m),
           hi = fmax(c9.lateral_rms_m, k9.lateral_rms_m);
    claim(hi <= 1.2 * lo, "9 m/s: cascade and kinematic-only lateral RMS within 20% of each other",
          "cascade %.4f m, kinematic %.4f m, ratio %.3f", c9.lateral_rms_m, k9.lateral_rms_m,
          lo > 0 ? hi / lo : INFINITY);
    claim(total_violations == 0, "no constraint violation in any constrained run",
          "%ld violations:%s", total_violations, violators);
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
    return n_real_fail ? 1 : 0;
}
