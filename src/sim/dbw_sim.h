/* dbw_sim.h: the offline closed-loop simulator behind dbw-sim.
 *
 * One scenario (an INI file, hil/scenarios/ *.ini) = a path, a vehicle (the
 * vehicle file plus the scenario's [vehicle] overrides), a plant kind, an
 * initial pose and speed, the controller selection and tuning. dbw_sim_run
 * closes the loop of the control library's stages (ctl_kin_stage = tau1,
 * ctl_dyn_stage = tau8, ctl_spd_stage = tau9, the same code as dbw-gatewayd)
 * around ctl_plant, integrated in fixed 1 ms steps, every task at its period
 * on an integer millisecond clock: no CAN, no threads, deterministic (the
 * same scenario gives the same metrics, apart from the measured wall times
 * step_us_*). The controllers see the plant's true state (no estimator, no
 * sensor noise).
 *
 * Metrics (also the JSON line of dbw-sim). Angles and errors are sampled
 * every [metrics] sample_s of simulated time, rates every 1 ms tick, from
 * t = 0 to the end of the run; a sample whose projection is clamped to the
 * path's last point (past the end: the distance to that point is no lateral
 * error) is not counted, nor are the ticks since the previous sample, and the
 * CSV's lateral_err_m is nan there:
 *   lateral_*   signed distance of the guiding point (middle of the front
 *               axle) to the path, by a projection of its own (not the
 *               controller's); lateral_samples = samples counted;
 *   converge_time_s  the first sample time from which |lateral| stays below
 *               [metrics] converge_band_m (0.2 m) to the end of the run
 *               (JSON null, NaN in the struct, when the last sample is out);
 *   heading_*   body heading - path heading at that projection;
 *   steer_rms_rad  the actual steering angle (per sample);
 *   steer_rate_rms_rad_s  the actual steering's rate, differenced over every
 *               1 ms tick (the plant's integration step): the metric of record;
 *   steer_cmd_rate_rms_rad_s  the commanded steering's slope between its
 *               update instants (tau1's periods; the dynamic GPC's samples
 *               while it drives), time-weighted;
 *   steer_sign_changes  reversals of the 1 ms actual steering rate: a tick's
 *               rate has a sign only where |rate| > [metrics]
 *               sign_change_deadband_rad_s (0.02 rad/s; old name
 *               rate_deadband_rad_s still read; smaller rates neither
 *               start nor end a reversal), and every change of that sign
 *               counts (a half oscillation each);
 *   corner_lateral_rms_m  lateral RMS over the samples whose path curvature
 *               at the projection has |kappa| > [metrics] corner_curvature_1_m;
 *   constraint_violations  commands outside the controller's limits: a
 *               tau1 (cascade off) or tau8 (cascade on) command with |delta| >
 *               steer_max_rad, or changing by more than steer_rate_max_rad_s
 *               times the task's period (tau8: the GPC's sample), +1e-9 rad
 *               tolerance; the step bound only where the controller declares
 *               it (ctl_loop_bounds_step: lgpc, essp; the GPC); pure_pursuit
 *               and stanley leave the rate to the drive;
 *   unconstrained_fraction  fraction of tau1 samples whose command is the
 *               analytic (unconstrained) solution (1 in unconstrained mode);
 *   step_us_p50/p99  measured wall time of ctl_kin_stage_step (never
 *               asserted: the machine's timing is noisy);
 *   kin_flops_per_step  mean operations of the kinematic controller step, as
 *               counted by the library (ctl_*_output.flops). */
#ifndef DBW_SIM_H
#define DBW_SIM_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "common/dbw_status.h"
#include "config/dbw_cfg.h"
#include "config/dbw_cfg_ctl.h"
#include "control/ctl.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DBW_SIM_NAME_MAX 64
#define DBW_SIM_FILE_MAX 256
/* Most waypoints of a generated or loaded path. */
#define DBW_SIM_WAYPOINTS_MAX 20000

enum dbw_sim_path_type {
    DBW_SIM_PATH_ROUNDED_RECT = 0,
    DBW_SIM_PATH_S = 1,
    DBW_SIM_PATH_CSV = 2,
};

/* A scenario, as the schema (dbw_sim_schema) fills it. Field docs are in the
 * schema table of dbw_sim.c and in README "dbw-sim". */
struct dbw_sim_scenario {
    /* [scenario] */
    char name[DBW_SIM_NAME_MAX];
    char vehicle_file[DBW_SIM_FILE_MAX];
    int plant; /* enum ctl_plant_kind */
    double duration_max_s;
    double end_margin_m;
    /* [vehicle] overrides; < 0 keeps the vehicle file's value */
    double v_speed_max_m_s, v_steer_max_rad, v_steer_rate_max_rad_s, v_steer_lag_s, v_steer_delay_s,
        v_drive_force_max_n, v_tire_mu, v_kin_length_m;
    /* [path] */
    int path_type; /* enum dbw_sim_path_type */
    char path_file[DBW_SIM_FILE_MAX];
    double path_x0_m, path_y0_m, path_heading_rad;
    double rr_width_m, rr_height_m, rr_corner_radius_m;
    double s_amplitude_m, s_length_m, s_lead_in_m, s_lead_out_m;
    double spacing_m;
    /* [initial] */
    double x0_m, y0_m, theta0_rad, v0_m_s;
    /* [speed] */
    double setpoint_m_s;
    /* [control] task periods (the daemon takes them from its task table) */
    double kin_period_s, dyn_period_s, speed_period_s;
    /* [control] [lookahead] [lgpc] [essp] [dynamic] [pure_pursuit] [stanley]:
     * the controller keys shared with dbw-gatewayd (config/dbw_cfg_ctl.h) */
    struct dbw_cfg_ctl ctl;
    /* [obstacle] */
    bool obstacle;
    double obstacle_s_m, obstacle_range_m;
    /* [metrics] */
    double m_sample_s, m_corner_curvature_1_m, m_sign_change_deadband_rad_s, m_converge_band_m;
    double m_rate_deadband_rad_s; /* old name of the above, < 0 unset */
    /* not in the file: directory of the scenario file (relative file names
     * in it are resolved against it), and the file's name for messages */
    char dir[DBW_SIM_FILE_MAX];
    char file[DBW_SIM_FILE_MAX];
};

struct dbw_sim_metrics {
    char name[DBW_SIM_NAME_MAX];
    const char
        *controller;   /* dbw_cfg_ctl_name: "lgpc" | "essp" | "pure_pursuit" | "stanley" | "mpc" */
    const char *plant; /* "kinematic" | "dynamic" */
    int cascade, constrained, delay_comp;
    double speed_m_s; /* mean measured speed */
    double lateral_rms_m, lateral_max_m, heading_rms_rad;
    double corner_lateral_rms_m;
    long corner_samples;
    long lateral_samples;   /* metrics samples counted (none past the path's end) */
    double converge_time_s; /* NaN: never within [metrics] converge_band_m to the end */
    double steer_rms_rad, steer_rate_rms_rad_s, steer_cmd_rate_rms_rad_s;
    long steer_sign_changes;
    long constraint_violations;
    double unconstrained_fraction;
    double step_us_p50, step_us_p99;
    double kin_flops_per_step, dyn_flops_per_step;
    double dyn_active_fraction;
    long kin_steps, dyn_steps, dyn_gpc_steps, redesigns, step_failures;
    int path_completed;
    double path_length_m;
    double sim_time_s;
};

/* The scenario file's schema (static storage). */
const struct dbw_cfg_schema *dbw_sim_schema(void);

/* Load the scenario at path into *sc (defaults, then the file; see
 * dbw_cfg_load for the error form "FILE:LINE: [section] key: reason"). */
dbw_status_t dbw_sim_scenario_load(const char *path, struct dbw_sim_scenario *sc,
                                   struct dbw_error *err);
/* Apply "section.key=value" (dbw_cfg_apply_set; "--set section.key: reason"). */
dbw_status_t dbw_sim_scenario_set(struct dbw_sim_scenario *sc, const char *assignment,
                                  struct dbw_error *err);

/* Path generators (pure; out has room for cap points; *n set).
 * Rounded rectangle: starts at (x0, y0) heading h at the beginning of the
 * first straight side (w - 2 rc long), turns left (counter-clockwise) at each
 * corner with radius rc, sides w and h, and ends back at the start.
 * S-path: a lead-in straight of lead_in, then y = a (1 - cos(pi u)) / 2,
 * u = 0 .. 1 over length l along the heading (an S that shifts the path
 * sideways by a with zero slope at both ends), then lead_out straight.
 * Points every spacing_m (arcs: at most spacing_m of arc). DBW_E_RANGE for
 * bad dimensions or too many points: more than cap are refused before any is
 * generated, the reason naming the count ("s_path: 4600001 waypoints at
 * spacing 0.01 m, more than 20000"), so the time is bounded by cap. */
dbw_status_t dbw_sim_path_rounded_rect(double x0, double y0, double heading, double w, double h,
                                       double rc, double spacing_m, struct ctl_waypoint *out,
                                       size_t cap, size_t *n, struct dbw_error *err);
dbw_status_t dbw_sim_path_s(double x0, double y0, double heading, double a, double l,
                            double lead_in, double lead_out, double spacing_m,
                            struct ctl_waypoint *out, size_t cap, size_t *n, struct dbw_error *err);

/* Write the scenario's path (the waypoints dbw_sim_run follows) as a path
 * CSV to out: a '#' comment line, a header "x,y" (or "x,y,speed"), one row per
 * waypoint, 6 decimals; the form dbw_cfg_path_load reads (dbw-gatewayd's
 * [path] file). DBW_E_RANGE etc. from the generator or the path file. */
dbw_status_t dbw_sim_path_write(const struct dbw_sim_scenario *sc, FILE *out,
                                struct dbw_error *err);
/* Run the scenario. csv (may be NULL) receives a header and one row per
 * metrics sample. On a set-up failure (vehicle file, path, controller
 * design) returns its status with the reason (prefixed by the scenario
 * file) and *setup_failed = 1; a failure while running (plant NaN) returns
 * its status with *setup_failed = 0. Controller step failures are counted
 * (step_failures; the steering is held), not fatal. */
dbw_status_t dbw_sim_run(const struct dbw_sim_scenario *sc, FILE *csv, struct dbw_sim_metrics *m,
                         int *setup_failed, struct dbw_error *err);

/* dbw_sim_run, and qp_out (may be NULL) receives the QP of every constrained
 * LGPC step (the scenario must use controller = lgpc, constrained = 1, else
 * a set-up error): the replay sequence of `make bench`. Text, one block per
 * step, '#' comment lines first:
 *   qp STEP T_S N M
 *   H h00 h01 ... (N*N, row-major)   or   "H =" (the previous block's H)
 *   g ... / lb ... / ub ...          (N values each)
 *   A cumsum                         (row j = x_0 + ... + x_j, M = N)
 *   lbA ... / ubA ...                (M values each)
 * numbers as %.17g. */
dbw_status_t dbw_sim_run_dump(const struct dbw_sim_scenario *sc, FILE *csv, FILE *qp_out,
                              struct dbw_sim_metrics *m, int *setup_failed, struct dbw_error *err);

/* The metrics as one JSON object (no newline) into buf; returns the length
 * snprintf would have written. */
int dbw_sim_metrics_json(const struct dbw_sim_metrics *m, char *buf, size_t cap);

/* The command line of dbw-sim, in-process: argv as main's. Prints the JSON
 * line on out and messages on errf; returns the exit status (0 done, 1 run
 * failed, 2 bad command line, scenario or --set: "dbw-sim: FILE:LINE:
 * [section] key: reason" or "dbw-sim: FILE: --set section.key: reason"). */
int dbw_sim_cli(int argc, char **argv, FILE *out, FILE *errf);

#ifdef __cplusplus
}
#endif

#endif
