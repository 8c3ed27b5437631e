/* dbw_sim_tune.h: dbw-sim --tune, a controller tuner on NLopt.
 *
 * A tune file (INI) names a tracking suite (a TSV of scenarios split into
 * train and heldout rows), a controller (a row of the suite's controllers.tsv
 * giving the overrides that select and tune it), an NLopt derivative-free
 * method, and the scenario keys to fit, each with bounds and a start:
 *
 *   [tune]
 *   suite = ../track/suite.tsv      ; relative to the tune file
 *   controllers = controllers.tsv   ; optional, relative to the suite (default)
 *   controller = lgpc               ; a row of controllers.tsv
 *   method = bobyqa                 ; bobyqa | cobyla | neldermead
 *   max_evals = 60                  ; objective evaluations (each = every training case)
 *   speeds = 1.0 2.77               ; every row at each setpoint, m/s (absent: the scenario's)
 *   steer_rate_weight = 1.0         ; objective m per rad/s of steering-rate RMS
 *   incomplete_penalty_m = 1.0      ; added for a case that does not complete its path
 *   violation_penalty_m = 1.0       ; added for a case with constraint violations or step failures
 *   failure_penalty_m = 10.0        ; a case that cannot be set up or run (the whole term)
 *   initial_step = 0.2              ; first step, fraction of each parameter's (log) range
 *   xtol_rel = 1e-3                 ; stop when a step moves the normalised point less
 *   [params]
 *   lgpc.q_y = 0.01 1 100 log       ; lo start hi [log]; start 'shipped' = the case's value
 *   lookahead.ld0_m = 1 shipped 6
 *
 * Objective (minimised, metres): the mean over the training cases (each
 * train row at each speed) of
 *   J_case = lateral_rms_m + steer_rate_weight * steer_rate_rms_rad_s
 *            + incomplete_penalty_m * (path not completed)
 *            + violation_penalty_m * (constraint_violations > 0 or step_failures > 0)
 * and J_case = failure_penalty_m for a case whose set-up or run fails (the
 * controller rejected the parameters); a parameter point the scenario's own
 * cross-key checks refuse (e.g. ld0_m > ld_max_m) costs failure_penalty_m.
 *
 * Parameters: any double or int key of the scenario schema (dbw-sim --dump)
 * outside the case-defining sections: [vehicle] is refused (the vehicle's
 * limits are the car's; the tuner works under them), and so are [scenario],
 * [path], [initial], [speed], [obstacle] (they define the case) and
 * [metrics] (it defines the measurement). Bounds must lie in the key's own
 * range of the key table; int keys are rounded. Every value applied is the
 * text "%.6g" of the point, through dbw_sim_scenario_set (the --set path),
 * so the reported snippet reproduces the reported numbers exactly. The
 * optimiser works on [0, 1] per parameter (linear, or log with 'log').
 * NLopt's result is not trusted to be the best: the best point evaluated is
 * kept (the start is evaluated first), so the tuned training objective is
 * never above the start's.
 *
 * Held-out rows are never seen by the optimiser: after the fit each
 * held-out case runs exactly twice, with the shipped tuning (the case as
 * the suite and controller give it, no parameter applied) and the tuned one.
 *
 * Start-up / offline code: allocates, does I/O. */
#ifndef DBW_SIM_TUNE_H
#define DBW_SIM_TUNE_H

#include <stdio.h>

#include "common/dbw_status.h"
#include "sim/dbw_sim.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DBW_SIM_TUNE_PARAMS_MAX 16
#define DBW_SIM_TUNE_ROWS_MAX 64
#define DBW_SIM_TUNE_SPEEDS_MAX 4
#define DBW_SIM_TUNE_OVERRIDES_MAX 64
#define DBW_SIM_TUNE_KEY_MAX 130

enum dbw_sim_tune_method {
    DBW_SIM_TUNE_BOBYQA = 0,
    DBW_SIM_TUNE_COBYLA = 1,
    DBW_SIM_TUNE_NELDERMEAD = 2,
};

struct dbw_sim_tune_param {
    char key[DBW_SIM_TUNE_KEY_MAX]; /* section.key */
    double lo, start, hi;
    int start_shipped; /* start given as 'shipped' (taken from the first training case) */
    int log_scale;
    int is_int;
    int line; /* line of the tune file */
};

/* The metrics of one case that the objective and the report use. */
struct dbw_sim_tune_eval {
    int ok; /* set-up and run succeeded */
    double lateral_rms_m, steer_rate_rms_rad_s;
    int completed;
    long violations; /* constraint_violations + step_failures */
    double j;        /* J_case */
};

struct dbw_sim_tune_case {
    char name[DBW_SIM_NAME_MAX + 16]; /* suite row name @ speed */
    char row[DBW_SIM_NAME_MAX];
    char kind[DBW_SIM_NAME_MAX];
    int heldout;
    double speed_m_s;             /* setpoint of this case (the scenario's when no speeds) */
    struct dbw_sim_scenario base; /* scenario + controller overrides + speed */
    long runs;                    /* closed-loop runs of this case (all purposes) */
    struct dbw_sim_tune_eval start, tuned, shipped; /* train: start/tuned; heldout: shipped/tuned */
};

struct dbw_sim_tune {
    char file[DBW_SIM_FILE_MAX];
    char suite[2 * DBW_SIM_FILE_MAX];
    char controllers[2 * DBW_SIM_FILE_MAX];
    char controller[DBW_SIM_NAME_MAX];
    int n_overrides;
    char overrides[DBW_SIM_TUNE_OVERRIDES_MAX][DBW_CFG_STRING_MAX];
    enum dbw_sim_tune_method method;
    int max_evals;
    int n_speeds;
    double speeds[DBW_SIM_TUNE_SPEEDS_MAX];
    double steer_rate_weight, incomplete_penalty_m, violation_penalty_m, failure_penalty_m;
    double initial_step, xtol_rel;
    int n_params;
    struct dbw_sim_tune_param params[DBW_SIM_TUNE_PARAMS_MAX];
    int n_cases, n_train, n_heldout;
    struct dbw_sim_tune_case *cases; /* n_cases, heap */
    /* results of dbw_sim_tune_run */
    int done;
    double x_start[DBW_SIM_TUNE_PARAMS_MAX], x_best[DBW_SIM_TUNE_PARAMS_MAX];
    double j_start, j_best; /* training objective */
    double heldout_j_shipped, heldout_j_tuned;
    double heldout_lat_shipped_m, heldout_lat_tuned_m; /* means over held-out cases */
    double heldout_rate_shipped_rad_s, heldout_rate_tuned_rad_s;
    int evals;        /* objective evaluations (distinct points run) */
    int best_eval;    /* index of the evaluation that gave x_best (0 = the start) */
    int nlopt_result; /* nlopt_result of nlopt_optimize */
    double wall_s;
};

/* Read and check a tune file, the suite and controller table it names, every
 * scenario of the suite with the controller's overrides and each speed, and
 * every parameter (key allowed, bounds in the key's range, the start applied
 * to every case). Nothing runs. On DBW_OK *out is a new tuner (free with
 * dbw_sim_tune_free). On failure *out = NULL and err names the place:
 * "FILE:LINE: [section] key: reason", "SUITE:LINE: reason" or
 * "FILE: [tune] key: missing". */
dbw_status_t dbw_sim_tune_load(const char *path, struct dbw_sim_tune **out, struct dbw_error *err);

void dbw_sim_tune_free(struct dbw_sim_tune *t);

/* Fit the parameters on the training cases with the tune file's method
 * (at most max_evals evaluations; the start first), then run every held-out
 * case with the shipped and the tuned values; fills the result fields.
 * progress (may be NULL) gets one line per improvement. DBW_E_NOMEM or
 * DBW_E_INTERNAL (NLopt could not be set up) with the reason; a case that
 * fails is a penalty, not an error. */
dbw_status_t dbw_sim_tune_run(struct dbw_sim_tune *t, FILE *progress, struct dbw_error *err);

/* The tuned values as "section.key = value" lines (the applied text). */
void dbw_sim_tune_snippet(const struct dbw_sim_tune *t, FILE *out);

/* The Markdown report of a finished run: training objective start/tuned,
 * the held-out table (shipped vs tuned per case and the mean: lateral RMS,
 * steering-rate RMS, completed), the snippet and the command. */
void dbw_sim_tune_report(const struct dbw_sim_tune *t, const char *command, FILE *out);

/* The --tune-out file: a comment header (command, date, training objective,
 * held-out result) then the snippet. DBW_E_IO with the reason. */
dbw_status_t dbw_sim_tune_write(const struct dbw_sim_tune *t, const char *command, const char *path,
                                struct dbw_error *err);

#ifdef __cplusplus
}
#endif

#endif
