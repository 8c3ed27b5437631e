/* ctl.h: the control library's one C header (C11 and C++17 compatible).
 *
 * Sections II to V of Raffo et al. 2009 behind opaque handles. Nothing here does
 * I/O, reads a clock or starts a thread: time is a parameter. Design calls
 * (ctl_*_create, ctl_*_design) may allocate; per-sample calls (ctl_*_step and
 * everything marked "hot") never allocate and never throw. Those returning
 * dbw_status_t check their outputs for NaN before returning them; the void
 * "pure" model helpers do no checks (see "vehicle parameters and models").
 *
 * Units are SI and appear in names: _m, _rad, _m_s, _rad_s, _s, _n (newton).
 * Every fallible call returns dbw_status_t and, where it can explain itself,
 * fills a struct dbw_error. */
#ifndef DBW_CTL_H
#define DBW_CTL_H

#include <stddef.h>
#include <stdint.h>

#include "common/dbw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Compile-time bound of every horizon (N2yL, N2theta, Nu, dynamic N2/Nu). */
#define CTL_HORIZON_MAX 50

/* ==== vehicle parameters and models ======================================= */

/* The vehicle (Mini-Baja by default), loaded from a vehicle file by
 * src/config/dbw_cfg_vehicle and checked by ctl_vehicle_validate(). Symbols of
 * the paper in brackets. */
struct ctl_vehicle_params {
    double mass_kg;               /* [m] */
    double yaw_inertia_kg_m2;     /* [Jz] */
    double cg_to_front_m;         /* [df] CM to front axle */
    double cg_to_rear_m;          /* [dr] CM to rear axle */
    double cornering_front_n_rad; /* [cf] front axle cornering stiffness */
    double cornering_rear_n_rad;  /* [cr] rear axle cornering stiffness */
    double kin_length_m;          /* length L in theta' = (vf / L) sin(delta), see below */
    double tire_mu;               /* road friction: lateral force saturates at mu * Fz */
    double steer_max_rad;         /* |delta| limit of the steering drive */
    double steer_rate_max_rad_s;  /* steering drive rate limit */
    double steer_lag_s;           /* first-order time constant of the steering drive */
    double steer_delay_s;         /* pure input delay of the steering drive */
    double speed_max_m_s;         /* top speed */
    double accel_max_m_s2;        /* comfortable acceleration limit (speed loop) */
    double decel_max_m_s2;        /* bounded deceleration, also for obstacle stops */
    double jerk_max_m_s3;         /* jerk limit (speed loop) */
    double drive_force_max_n;     /* traction force at full throttle */
    double brake_force_max_n;     /* braking force at full brake */
    double traction_lag_s;        /* first-order lag of throttle and brake */
    double rolling_resist_n;      /* constant rolling resistance while moving */
};

/* Choice of kin_length_m (the length L in theta' = (vf / L) sin(delta) of (1),
 * (5), (6), (16)): the paper writes df (CM to front axle). With the guiding point
 * at the middle of the front axle and vf the speed of that point, the rear axle
 * moves along the body and the heading rate of a rigid bicycle is exactly
 * theta' = vf sin(delta) / (df + dr): the wheelbase, not df. The Mini-Baja
 * file therefore sets kin_length_m = df + dr; a scenario that wants the
 * paper's literal df sets kin_length_m = cg_to_front_m. Every model
 * and controller reads the length only from kin_length_m.
 *
 * The void model functions below are pure arithmetic for the hot path and do
 * no checks: p must be valid (ctl_vehicle_validate) and a non-finite input
 * gives a non-finite output, so their callers check what they pass on. The
 * functions returning dbw_status_t check their inputs and outputs. */

/* A planar pose: position of the guiding point (middle of the front axle) and
 * heading of the body. Also used as a 3-vector state [x, y, theta] and for its
 * derivative [x', y', theta']. */
struct ctl_pose {
    double x_m;
    double y_m;
    double theta_rad;
};

/* Check every field of p: finite, masses/inertia/lengths/stiffnesses/forces/
 * limits > 0 where physical, lags, delay and rolling resistance >= 0, each
 * below a plausibility bound that catches unit slips (tire_mu <= 2,
 * steer_max_rad <= 1.2, ...), kin_length_m within [0.2, 3] * wheelbase,
 * rolling_resist_n < drive_force_max_n. Returns DBW_OK, DBW_E_INVALID_ARG
 * (p NULL) or DBW_E_RANGE with err->msg naming the field
 * ("cornering_rear_n_rad = -1 must be > 0"). */
dbw_status_t ctl_vehicle_validate(const struct ctl_vehicle_params *p, struct dbw_error *err);

/* (10) vmax = sqrt(cr dr (dr + df) / (df m)): the speed below which the
 * steady-state side-slip gain keeps its sign. p must be valid. */
double ctl_vmax_m_s(const struct ctl_vehicle_params *p);

/* (9) Ks_beta(v): steady-state side slip per steering angle (beta / delta) of
 * the linear bicycle (7)/(8) with Fxf = 0; > 0 for v < vmax, 0 at vmax,
 * < 0 above. Equals G_beta(0) of (22). v_m_s >= 0. */
double ctl_ks_beta(const struct ctl_vehicle_params *p, double v_m_s);

/* (1) kinematic model, continuous: writes [x', y', theta'] of the guiding
 * point for front-point speed vf and steering delta. Hot, pure. */
void ctl_kin_deriv(const struct ctl_vehicle_params *p, const struct ctl_pose *s, double vf_m_s,
                   double delta_rad, struct ctl_pose *dot);

/* (1) integrated exactly over dt_s with vf and delta held constant (circular
 * arc; straight line when theta' is ~0). Hot, pure; out may alias s. */
void ctl_kin_step(const struct ctl_vehicle_params *p, const struct ctl_pose *s, double vf_m_s,
                  double delta_rad, double dt_s, struct ctl_pose *out);

/* (1) one classical RK4 step of ctl_kin_deriv (for comparison with the exact
 * step and for tests). Hot, pure; out may alias s. */
void ctl_kin_step_rk4(const struct ctl_vehicle_params *p, const struct ctl_pose *s, double vf_m_s,
                      double delta_rad, double dt_s, struct ctl_pose *out);

/* (5) local model: [xL', yL', theta'] = [vf cos(delta), vf sin(delta),
 * (vf / L) sin(delta)] (independent of the local state). Hot, pure. */
void ctl_local_deriv(const struct ctl_vehicle_params *p, double vf_m_s, double delta_rad,
                     struct ctl_pose *dot);

/* (6) small-angle Euler step of the local model over the sample T_s:
 * xL += vf T, yL += vf T delta, theta += (vf T / L) delta. Hot, pure; out may
 * alias s. */
void ctl_local_step(const struct ctl_vehicle_params *p, const struct ctl_pose *s, double vf_m_s,
                    double delta_rad, double T_s, struct ctl_pose *out);

/* (15)/(16) error model x~(k+1) = A(k) x~(k) + B(k) u~(k) about the reference
 * (theta_r, delta_r) at speed vf and sample T. A is 3x3 row-major, B is 3x1.
 * Hot, pure. */
void ctl_error_model(const struct ctl_vehicle_params *p, double vf_m_s, double T_s,
                     double theta_r_rad, double delta_r_rad, double A[9], double B[3]);

/* (7)/(8) dynamic linear bicycle, continuous: derivative of [beta, yaw rate] for
 * speed v at the CM, front traction force Fxf and steering delta.
 * v_m_s must be > 0 (DBW_E_RANGE otherwise); outputs checked for NaN
 * (DBW_E_NUMERIC). */
dbw_status_t ctl_dyn_deriv(const struct ctl_vehicle_params *p, double v_m_s, double fxf_n,
                           double beta_rad, double yaw_rate_rad_s, double delta_rad,
                           double *beta_dot_rad_s, double *yaw_acc_rad_s2);

/* The same model as x' = Ac x + Bc delta with x = [beta; yaw rate]:
 * Ac = [[-a, b], [c, -d]] (row-major), Bc = [e; f] with a..f of (22).
 * v_m_s > 0. */
dbw_status_t ctl_dyn_matrices(const struct ctl_vehicle_params *p, double v_m_s, double fxf_n,
                              double Ac[4], double Bc[2]);

/* (22) transfer matrix from delta to [beta; yaw rate] at one speed:
 *   G(s) = 1/(s^2 + den[1] s + den[2]) * [num_beta[0] s + num_beta[1];
 *                                         num_yaw[0]  s + num_yaw[1]]
 * den = {1, a + d, a d - b c}, num_beta = {e, d e + b f}, num_yaw = {f, a f + c e}. */
struct ctl_tf22 {
    double a, b, c, d, e, f;
    double den[3];
    double num_beta[2];
    double num_yaw[2];
};

/* Fill tf for speed v_m_s > 0 and front traction force fxf_n. DBW_E_RANGE for
 * v <= 0, DBW_E_NUMERIC for a non-finite result. */
dbw_status_t ctl_tf22_compute(const struct ctl_vehicle_params *p, double v_m_s, double fxf_n,
                              struct ctl_tf22 *tf);

/* ==== reference path, abs2Local, Pure-Pursuit approaching path ============= */

/* A reference path: waypoints (x, y[, speed]) smoothed by a natural cubic
 * spline in chord length, resampled into a dense polyline (spacing
 * ctl_path_config.ds_m) that carries arc length s, heading and curvature
 * (curvature from the spline's derivatives). Queries interpolate the dense
 * samples. Created and destroyed off the hot path (at start-up, or
 * ctl_path_rebuild in place in J3); everything else on a path is hot (no
 * allocation) and the path itself is read-only after create or rebuild,
 * so several tasks may read it. The only mutable per-user state is the small
 * ctl_path_tracker. */
struct ctl_path;

struct ctl_waypoint {
    double x_m;
    double y_m;
    double speed_m_s; /* read only when ctl_path_create(.., has_speed = 1, ..) */
};

struct ctl_path_config {
    double ds_m;          /* dense resampling step, (0, 1]; default 0.05 */
    double window_back_m; /* projection window behind the previous s; default 2 */
    double window_fwd_m;  /* projection window ahead of the previous s; default 6 */
};

/* Defaults above. */
void ctl_path_config_default(struct ctl_path_config *cfg);

/* Most dense samples of one path: 1000 m at the default 0.05 m step is 20001
 * samples, plus one per waypoint for the rounding up of each segment (4096
 * waypoints); about 1.2 MB of samples. */
#define CTL_PATH_SAMPLES_MAX 25000

/* Build a path from n waypoints. Rejects (whole, with the index in err->msg):
 * wp NULL or n < 2 (DBW_E_INVALID_ARG), a non-finite coordinate or speed, a
 * negative speed, two consecutive points closer than 1e-6 m (DBW_E_RANGE),
 * a bad cfg (DBW_E_RANGE), more than CTL_PATH_SAMPLES_MAX dense samples
 * (DBW_E_RANGE, counted before anything is allocated: "path resamples to N
 * samples: the limit is M"). cfg NULL = defaults. Allocates; *out is NULL on
 * failure. The entry points build paths through dbw_cfg_path_build
 * (src/config/dbw_cfg_path.h), which adds the length and point limits. */
dbw_status_t ctl_path_create(const struct ctl_waypoint *wp, size_t n, int has_speed,
                             const struct ctl_path_config *cfg, struct ctl_path **out,
                             struct dbw_error *err);
void ctl_path_destroy(struct ctl_path *path);

/* A path object of fixed capacity, for a caller that must not allocate after
 * start-up (dbw-gatewayd's J3): room for points_max waypoints and samples_max
 * dense samples (2 <= samples_max <= CTL_PATH_SAMPLES_MAX), allocated here
 * once, about 48 bytes a sample and 56 a waypoint (the gateway's
 * DBW_CFG_PATH_POINTS_MAX and CTL_PATH_SAMPLES_MAX: 1.4 MB). Empty until its
 * first successful ctl_path_rebuild: only ctl_path_rebuild,
 * ctl_path_sample_count (0) and ctl_path_destroy may be called on an empty
 * path. DBW_E_INVALID_ARG for out NULL or points_max < 2, DBW_E_RANGE for
 * samples_max outside its bounds, DBW_E_NOMEM; *out is NULL on failure. */
dbw_status_t ctl_path_create_capacity(size_t points_max, size_t samples_max, struct ctl_path **out,
                                      struct dbw_error *err);

/* Rebuild path in place from n waypoints: the path ctl_path_create gives for
 * the same arguments (the same samples, bit for bit), written into path's
 * own memory, no allocation. Every rejection of ctl_path_create (same
 * statuses and reasons) and a path bigger than the capacity (DBW_E_RANGE:
 * "path: 5000 waypoints: this path holds at most 4096 (unchanged)", "path
 * resamples to N samples: this path holds at most M (unchanged)") are found
 * before anything is written: path is then unchanged, still the previous
 * path. Only a sample that is not finite while resampling (DBW_E_NUMERIC;
 * coordinates near the double range, never for waypoints within
 * dbw_cfg_path_check's limits) or a broken invariant (DBW_E_INTERNAL) leave
 * path empty. A path being read by another thread must not be rebuilt: the
 * gateway rebuilds a spare one and hands it over. Works on a path of
 * ctl_path_create too (its capacity is its own size). Not hot: the cost of
 * ctl_path_create without the allocation (J3). */
dbw_status_t ctl_path_rebuild(struct ctl_path *path, const struct ctl_waypoint *wp, size_t n,
                              int has_speed, const struct ctl_path_config *cfg,
                              struct dbw_error *err);

/* Total arc length (of the smoothed path) in metres. */
double ctl_path_length_m(const struct ctl_path *path);
/* 1 when the waypoints carried speeds. */
int ctl_path_has_speed(const struct ctl_path *path);

/* A point of the path at arc length s. */
struct ctl_path_point {
    double s_m;
    double x_m;
    double y_m;
    double heading_rad;   /* direction of travel, unwrapped along s */
    double curvature_1_m; /* signed, > 0 turning left */
    double speed_m_s;     /* interpolated waypoint speed, 0 without speeds */
};

/* Point at s (clamped to [0, length]). Hot, pure. */
void ctl_path_point_at(const struct ctl_path *path, double s_m, struct ctl_path_point *out);

/* Dense samples of the path (0 for an empty capacity path). */
size_t ctl_path_sample_count(const struct ctl_path *path);
/* The dense sample i (< ctl_path_sample_count) as stored: s, x, y, heading,
 * curvature, speed. Pure. */
void ctl_path_sample(const struct ctl_path *path, size_t i, struct ctl_path_point *out);

/* Per-user projection state: the previous projection's arc length. Set
 * initialised = 0 (or call ctl_path_tracker_reset) to force a global search
 * at the next projection. */
struct ctl_path_tracker {
    double s_m;
    int initialised;
};
void ctl_path_tracker_reset(struct ctl_path_tracker *t);

/* Result of a projection. */
struct ctl_path_proj {
    struct ctl_path_point pt; /* nearest point on the path */
    double lateral_m;         /* signed distance, > 0 when the query is left of the path */
    double dist_m;            /* |lateral_m| (Euclidean distance to pt) */
    int at_end;               /* 1 when pt is the path's last point */
};

/* Nearest point of (x, y). Initialised tracker: search only s in
 * [t->s_m - window_back_m, t->s_m + window_fwd_m], so a self-crossing path
 * never makes the projection jump to the other branch; otherwise a global
 * search. Updates t. Hot (bounded: window / ds samples), no allocation.
 * DBW_E_INVALID_ARG on NULL or non-finite input. */
dbw_status_t ctl_path_project(const struct ctl_path *path, struct ctl_path_tracker *t, double x_m,
                              double y_m, struct ctl_path_proj *out);

/* abs2Local: express world pose w in the local frame of the vehicle pose veh
 * (origin at veh, x_L along the body heading veh->theta_rad). theta of the
 * result is wrapped to (-pi, pi]. Hot, pure; out may alias w. */
void ctl_abs2local(const struct ctl_pose *veh, const struct ctl_pose *w, struct ctl_pose *out);
/* The inverse: local pose l of vehicle veh back to the world. */
void ctl_local2abs(const struct ctl_pose *veh, const struct ctl_pose *l, struct ctl_pose *out);

/* Lookahead law (the paper's "adaptive lookahead", its exact law not given):
 *   Ld = clamp(ld0_m + k_lat * |e|, ld_min_m, ld_max_m)
 * with e the lateral distance from the vehicle to the path. Fixed lookahead:
 * k_lat = 0 and ld_min_m <= ld0_m <= ld_max_m (exp1: 5 m). Near the path the
 * lookahead is short (accurate in corners); far from it, long (gentle approach). */
struct ctl_lookahead {
    double ld0_m;
    double k_lat;
    double ld_min_m;
    double ld_max_m;
};

/* The N2 local reference points of one sample (input of the LGPC), all in the
 * vehicle's local frame at the time of the call. Index j = 0..n-1 holds the
 * paper's j + 1 (the point vf T (j + 1) along the approach path). */
struct ctl_local_ref {
    int n;
    double xL_m[CTL_HORIZON_MAX];
    double yL_m[CTL_HORIZON_MAX];
    double theta_rad[CTL_HORIZON_MAX];
    struct ctl_path_proj proj;  /* projection of the vehicle (guiding point) */
    double lookahead_m;         /* Ld used */
    struct ctl_pose look_local; /* lookahead point in the local frame */
    double arc_curvature_1_m;   /* pure-pursuit arc 2 yL / Ld^2 */
    double arc_length_m;        /* length of the arc from the vehicle to the lookahead point */
    int past_end;               /* 1 when points beyond the path end were extrapolated */
};

/* Reference Trajectory Generator of one sample (tau1): project the vehicle
 * pose veh (guiding point, body heading) onto the path (windowed, updates t),
 * choose Ld by la, find the path point ahead of the projection at Euclidean
 * distance Ld, and build the approach path: the pure-pursuit circular arc
 * tangent to the body axis through that point, followed by the path itself
 * from the lookahead point on (straight extrapolation past the path end).
 * Points are taken by arc length s_j = (j + 1) vf T along that approach path;
 * theta is the approach path's tangent direction in the local frame
 * (continuous along the arc, then the path heading). Hot: no allocation
 * (bounded by Ld_max / ds + n2 * vf T / ds samples). Rejects NULLs, non-finite
 * input, n2 outside [1, CTL_HORIZON_MAX], vf_m_s < 0, T_s <= 0, a bad la
 * (DBW_E_INVALID_ARG / DBW_E_RANGE); output checked for NaN (DBW_E_NUMERIC). */
dbw_status_t ctl_path_reference(const struct ctl_path *path, struct ctl_path_tracker *t,
                                const struct ctl_pose *veh, double vf_m_s, double T_s, int n2,
                                const struct ctl_lookahead *la, struct ctl_local_ref *out);

/* ==== kinematic LGPC, E-SSPC, dynamic GPC, delay compensation ============= */

/* Overview (owner: ctl_qp.cpp, ctl_lgpc.cpp, ctl_essp.cpp, ctl_dyn.cpp,
 * ctl_delay.cpp).
 * - A law (ctl_lgpc_law, ctl_dyn_schedule) is a value built by a design call
 *   (the paper's J2: may allocate, preemptible, run in the background) and
 *   read by the per-sample step (tau1 / tau8: hot). Laws have fixed-size
 *   storage, so ctl_*_copy(dst, src) into a preallocated slot never allocates:
 *   J2 designs into a spare law, the daemon copies or swaps it in atomically.
 * - A controller state (ctl_lgpc, ctl_essp, ctl_dyn) holds what one loop
 *   remembers between samples (past command, the ring of commands not yet
 *   acted on, past outputs, the QP workspace). Created off the hot path.
 * - Every step validates its whole input first (bad input: nothing changes,
 *   DBW_E_INVALID_ARG / DBW_E_RANGE and a reason), checks its outputs for NaN
 *   (DBW_E_NUMERIC), never allocates, and reports the floating-point
 *   operations it executed (counted from the sizes actually used), so the
 *   cost of E-SSPC and LGPC can be compared in operations, not wall time.
 * - On a QP failure (infeasible, iteration bound, numerical), the step
 *   returns the status with a reason, outputs the previous command
 *   (d_delta = 0) and keeps its state: the caller falls back safely. */

/* Maximum input delay of the steering drive, in samples of the loop. */
#define CTL_DELAY_MAX 32
/* Maximum general (non-box) rows of a QP; its variables are <= CTL_HORIZON_MAX. */
#define CTL_QP_ROWS_MAX (2 * CTL_HORIZON_MAX)
/* Maximum grid points of the dynamic GPC gain schedule. */
#define CTL_DYN_GRID_MAX 32

/* ---- dense convex QP (Goldfarb-Idnani dual active set) ------------------- */

/*   min 1/2 x' H x + g' x   s.t.  lb <= x <= ub,  lbA <= A x <= ubA
 * n <= CTL_HORIZON_MAX variables, m <= CTL_QP_ROWS_MAX general rows, each row
 * and each box entry two-sided (use -INFINITY / INFINITY for a missing side;
 * lb < ub required, no equalities). H symmetric positive definite.
 * Multipliers: H x + g + lam_box + A' lam_A = 0 at the solution, with
 * lam > 0 where the upper side is active, < 0 where the lower side is. */
struct ctl_qp_problem {
    int n;
    int m;
    const double *H;   /* n x n, row-major */
    const double *g;   /* n */
    const double *lb;  /* n, or NULL: no box */
    const double *ub;  /* n, or NULL: no box (lb and ub NULL together) */
    const double *A;   /* m x n, row-major (NULL when m = 0) */
    const double *lbA; /* m */
    const double *ubA; /* m */
};

enum ctl_qp_reason {
    CTL_QP_SOLVED = 0, /* optimal; unconstrained_feasible tells which kind */
    CTL_QP_BAD_INPUT,  /* sizes, NULLs, NaN, lb >= ub (DBW_E_INVALID_ARG/RANGE) */
    CTL_QP_NOT_CONVEX, /* H not positive definite (DBW_E_NUMERIC) */
    CTL_QP_INFEASIBLE, /* the constraints admit no x (DBW_E_INFEASIBLE) */
    CTL_QP_MAX_ITER,   /* iteration bound reached (DBW_E_NUMERIC) */
    CTL_QP_DEPENDENT,  /* numerically dependent active constraints (DBW_E_NUMERIC) */
    CTL_QP_NAN,        /* a NaN appeared in the iterates (DBW_E_NUMERIC) */
};

/* How a solve started (ctl_qp_info.warm_start). */
enum ctl_qp_start {
    CTL_QP_START_COLD = 0,           /* from the unconstrained minimiser (no guess to try) */
    CTL_QP_START_GUESS = 1,          /* solved from the guessed active set, verified */
    CTL_QP_START_GUESS_REJECTED = 2, /* the guess did not verify: solved cold after it */
};

/* What one solve did. */
struct ctl_qp_info {
    dbw_status_t status;
    enum ctl_qp_reason reason;
    int unconstrained_feasible;   /* 1: the unconstrained minimiser met every bound */
    int active_set_size;          /* active constraints at the solution */
    int iterations;               /* cold start's constraint additions + removals */
    uint64_t flops;               /* floating-point operations of the solve */
    enum ctl_qp_start warm_start; /* how it started (CTL_QP_START_COLD without a warm mode) */
    int warm_rounds;              /* solves of the guess-and-verify start (0: not tried) */
    int cache_built;              /* 1: this solve built the warm-start cache of a new factor,
                                   * O((n + m) n^2), the work ctl_qp_prepare and an LGPC law's
                                   * design (J2) do ahead; 0: it had one */
};

/* Warm start of ctl_qp_solve (and of the LGPC's QP, ctl_lgpc_config.qp_warm):
 *   CTL_QP_WARM_OFF    every solve from the unconstrained minimiser (default);
 *   CTL_QP_WARM_SAME   the previous successful solve's active set as a guess;
 *   CTL_QP_WARM_SHIFT  that set moved one step along a receding horizon: the
 *                      constraint on variable i (row j) of the previous
 *                      problem is the one on variable i-1 (row j-1) now, the
 *                      last variable (row) keeps its state. For problems
 *                      whose variables are the samples of a horizon.
 * A guess is only a start: the point that makes the guessed constraints
 * active is accepted when it is the solution (no constraint violated by
 * more than 1e-9, every multiplier >= 0, up to 1e-9 of the largest); up to
 * 6 rounds add the most violated constraint or drop the most negative
 * multiplier. When the mode's guess is rejected, the other mode's (SAME <->
 * SHIFT) gets its 6 rounds, then the solve starts cold, so the result is the
 * same with any guess (to those tolerances) and the cost at worst that of
 * 12 rounds plus a cold solve. The start needs boxes and structured rows
 * (none, cumulative sums, differences, as the LGPC's): dense rows start
 * cold. Every round is O(k^2 + n k) for k active constraints, from the
 * Gram matrix of all the constraints built once per factor of H
 * (O((n + m) n^2), at the first warm solve after H changed). */
enum ctl_qp_warm {
    CTL_QP_WARM_OFF = 0,
    CTL_QP_WARM_SAME = 1,
    CTL_QP_WARM_SHIFT = 2,
};

/* Workspace of fixed maximum size (no allocation after create). */
struct ctl_qp;
struct ctl_qp *ctl_qp_create(void); /* NULL on allocation failure */
void ctl_qp_destroy(struct ctl_qp *qp);
/* Iteration bound (additions + removals); <= 0 restores the default
 * 4 * (n + 2 m) + 10. */
void ctl_qp_set_max_iter(struct ctl_qp *qp, int max_iter);
/* Warm start of the next solves (enum ctl_qp_warm; CTL_QP_WARM_OFF after
 * create). Changing it forgets the remembered active set. */
void ctl_qp_set_warm(struct ctl_qp *qp, enum ctl_qp_warm mode);

/* Solve p: factorises H (kept for the next solve while H is the same,
 * element for element), then the dual active set from the unconstrained
 * minimiser, or from a guess (ctl_qp_set_warm). Rows whose A is the
 * cumulative-sum (lower triangle of ones) or difference (e_j - e_{j-1})
 * pattern of a horizon, m = n, are solved by that structure. x (n) receives
 * the solution; lam_box (n) and lam_A (m) the multipliers (either may be
 * NULL). info may be NULL. Hot: no allocation.
 * On failure x is all zeros (nothing is written when n itself is out of
 * [1, CTL_HORIZON_MAX]) and the status/reason/err say why. */
dbw_status_t ctl_qp_solve(struct ctl_qp *qp, const struct ctl_qp_problem *p, double *x,
                          double *lam_box, double *lam_A, struct ctl_qp_info *info,
                          struct dbw_error *err);

/* The work of a new H and A done ahead, as the daemon's J2 does it with a
 * new law: H checked and factorised, A's structure found, and for structured
 * rows (cumulative sums, differences, none) the warm-start cache of that
 * factor built (O((n + m) n^2)), so that the next ctl_qp_solve with the same
 * H and A (bit for bit) does none of it. g and the bounds are not read (may
 * be NULL). *flops (may be NULL) receives the operations done. Not hot: call
 * it when H or A changed; a solve with another H or A works as before. */
dbw_status_t ctl_qp_prepare(struct ctl_qp *qp, const struct ctl_qp_problem *p, uint64_t *flops,
                            struct dbw_error *err);

/* ---- kinematic LGPC (17)-(21) on the CARIMA model (19) of (6) ------------ */

/* Design parameters of one LGPC law. Outputs yL (horizon n2_y) and theta
 * (horizon n2_theta), one input delta, decision d_delta(k .. k+nu-1).
 * Delay compensation (delay_comp = 1): the prediction model gets the steering
 * drive, as Autoware's MPC does: the actual steering follows the command
 * through a pure delay d = round(steer_delay_s / sample_s) samples and a
 * first-order lag a = exp(-sample_s / steer_lag_s):
 *   s(k) = a s(k-1) + (1 - a) u(k - d),  yL(k+1) = yL(k) + vf T s(k), ...
 * G becomes the step response of that model, and the free response starts
 * from the state propagated through the commands already sent but not yet
 * acted on (a ring of the last d commands) and the actual steering (measured
 * or modelled). delay_comp = 0 is the paper's model (6) exactly. */
struct ctl_lgpc_config {
    int n2_y;                  /* N2yL, 1 .. CTL_HORIZON_MAX */
    int n2_theta;              /* N2theta, 0 .. CTL_HORIZON_MAX */
    int nu;                    /* Nu, 1 .. min(CTL_HORIZON_MAX, max(n2_y, n2_theta)) */
    double q_y;                /* Qb weight of yL, >= 0 */
    double q_theta;            /* Qb weight of theta, >= 0 (not both 0) */
    double r;                  /* Rb (scalar weight of d_delta^2), > 0 */
    double sample_s;           /* T, (0, 1] */
    double length_m;           /* L of theta' = (vf / L) sin(delta): vehicle kin_length_m */
    int constrained;           /* 1: exact QP every sample; 0: analytic law (21) only */
    double steer_max_rad;      /* delta_max (> 0), used when constrained */
    double steer_step_max_rad; /* d_delta_max per sample (> 0), used when constrained */
    int delay_comp;            /* 1: model the steering delay and lag (see above) */
    double steer_lag_s;        /* first-order lag time constant, >= 0 (delay_comp) */
    double steer_delay_s;      /* pure delay, >= 0, <= CTL_DELAY_MAX samples (delay_comp) */
    int qp_max_iter;           /* 0: default bound */
    enum ctl_qp_warm qp_warm;  /* start of each QP (constrained): default CTL_QP_WARM_SAME,
                                * the previous sample's active set */
};

/* Defaults from the paper's experiment 2 (N2 = [30 30], Nu = 30, Q = I,
 * R = 10) with the vehicle's length and limits (d_delta_max =
 * steer_rate_max_rad_s * sample_s), constrained, delay compensation off with
 * the vehicle's lag and delay filled in. vp may be NULL (L = 1 m, 0.5 rad,
 * 0.5 rad/s, no lag), the QP warm-started from the previous sample's active
 * set (CTL_QP_WARM_SAME: on the QP sequences of `make bench`'s 12 track
 * paths, the 9 with active constraints, it needed fewer rounds than
 * CTL_QP_WARM_SHIFT on 8; on offset_lat3's 2 such QPs it needed more). */
void ctl_lgpc_config_default(struct ctl_lgpc_config *cfg, const struct ctl_vehicle_params *vp,
                             double sample_s);

/* A designed law for one speed: G, the free-response model, the gain row k
 * (first row of (G' Qb G + Rb)^-1 G' Qb), and what the exact constrained
 * step needs (G' Qb, the inverse Cholesky factor of the QP Hessian). */
struct ctl_lgpc_law;
struct ctl_lgpc_law *ctl_lgpc_law_create(void); /* empty law; NULL on allocation failure */
void ctl_lgpc_law_destroy(struct ctl_lgpc_law *law);

/* J2: design law for cfg at speed vf_m_s (> 0, finite). Rejects a bad cfg
 * whole with the field named (law unchanged). Builds into the scratch law that
 * ctl_lgpc_law_create made with the handle (law is written only on success),
 * allocates nothing, and is O(Nu^3 + Nu^2 Ny): not for the hot path. */
dbw_status_t ctl_lgpc_law_design(struct ctl_lgpc_law *law, const struct ctl_lgpc_config *cfg,
                                 double vf_m_s, struct dbw_error *err);
/* Copy a designed (or empty) law into a preallocated one. Hot-safe: no
 * allocation, copies only the used sizes. */
void ctl_lgpc_law_copy(struct ctl_lgpc_law *dst, const struct ctl_lgpc_law *src);
/* 1 when law is designed and |vf_m_s - designed speed| <= tol_m_s, else 0
 * (then J2 should redesign). Hot. */
int ctl_lgpc_law_valid_for(const struct ctl_lgpc_law *law, double vf_m_s, double tol_m_s);
/* Designed speed (NaN when empty). */
double ctl_lgpc_law_speed(const struct ctl_lgpc_law *law);
/* The configuration the law was designed with (zeros when empty). */
void ctl_lgpc_law_config(const struct ctl_lgpc_law *law, struct ctl_lgpc_config *cfg);
/* The gain row k of (21): k[0 .. n2_y-1] for yL, k[n2_y .. n2_y+n2_theta-1]
 * for theta. cap = room in k. Writes *n. DBW_E_STATE if empty, DBW_E_RANGE
 * if cap is too small. */
dbw_status_t ctl_lgpc_law_gain(const struct ctl_lgpc_law *law, double *k, size_t cap, int *n);
/* The step-response matrix G, row-major rows = n2_y + n2_theta, cols = nu
 * (rows 0 .. n2_y-1: yL(k+1 ..), then theta(k+1 ..)). */
dbw_status_t ctl_lgpc_law_step_matrix(const struct ctl_lgpc_law *law, double *G, size_t cap,
                                      int *rows, int *cols);

/* Per-loop LGPC state: the previous command u(k-1), the ring of commands not
 * yet acted on, the modelled actual steering, QP workspace. */
struct ctl_lgpc;
struct ctl_lgpc *ctl_lgpc_create(void); /* NULL on allocation failure */
void ctl_lgpc_destroy(struct ctl_lgpc *c);
/* Restart with the steering at rest at steer_rad: u(k-1), the delay ring
 * and the modelled actual steering all set to it. */
void ctl_lgpc_reset(struct ctl_lgpc *c, double steer_rad);

/* One sample's input, all in the vehicle's local frame (the paper's frame:
 * the vehicle is at its origin, so y_m = theta_rad = 0 unless the caller
 * uses another frame). */
struct ctl_lgpc_input {
    double y_m;                  /* yL(k) */
    double theta_rad;            /* theta(k) */
    const double *y_ref_m;       /* yr(k+1 .. k+n2_y): n2_y values (ctl_local_ref.yL_m) */
    const double *theta_ref_rad; /* thetar(k+1 .. k+n2_theta) (ctl_local_ref.theta_rad); NULL if
                                    n2_theta = 0 */
    int has_steer_measured;      /* delay_comp: 1 when steer_measured_rad is valid */
    double steer_measured_rad;   /* actual steering angle now (else the model's estimate is used) */
    int want_plan;               /* 1: fill steer_plan_rad also when unconstrained */
};

struct ctl_lgpc_output {
    double steer_rad;                       /* delta(k) = delta(k-1) + d_delta(k): the command */
    double steer_step_rad;                  /* d_delta(k) */
    struct ctl_qp_info qp;                  /* constrained: the QP; unconstrained: status only */
    int n_plan;                             /* entries in steer_plan_rad (nu), 0 if not computed */
    double steer_plan_rad[CTL_HORIZON_MAX]; /* planned delta(k .. k+nu-1): the kinematic horizon */
    uint64_t flops; /* floating-point operations of this step (QP included) */
};

/* tau1: one LGPC sample with law: free response f from the (delay-
 * propagated) local state and past commands, then d_delta = k (yr - f)
 * (unconstrained law) or the exact QP (constrained law; the analytic
 * solution when it meets every bound, flagged in out->qp). Updates c
 * (u(k-1) = out->steer_rad, ring) only on success. Hot: no allocation. */
dbw_status_t ctl_lgpc_step(struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                           const struct ctl_lgpc_input *in, struct ctl_lgpc_output *out,
                           struct dbw_error *err);

/* The constrained QP that ctl_lgpc_step would solve for (c, law, in), in
 * ctl_qp_problem form (for tests and the OSQP comparison of the bench):
 * n = m = nu, box |d_delta| <= steer_step_max_rad, rows |delta| <=
 * steer_max_rad (infinite bounds for an unconstrained law). buf is
 * caller-owned and receives H (nu x nu), g, lb/ub, A (nu x nu, lower
 * triangular ones) and lbA/ubA (nu); p's pointers are set into buf. Does
 * not change c. Not hot (allocates a scratch copy of c). */
struct ctl_qp_buffers {
    double H[CTL_HORIZON_MAX * CTL_HORIZON_MAX];
    double g[CTL_HORIZON_MAX];
    double lb[CTL_HORIZON_MAX];
    double ub[CTL_HORIZON_MAX];
    double A[CTL_QP_ROWS_MAX * CTL_HORIZON_MAX];
    double lbA[CTL_QP_ROWS_MAX];
    double ubA[CTL_QP_ROWS_MAX];
};
dbw_status_t ctl_lgpc_qp(const struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                         const struct ctl_lgpc_input *in, struct ctl_qp_buffers *buf,
                         struct ctl_qp_problem *p, struct dbw_error *err);
/* The QP that the last constrained ctl_lgpc_step solved with law (call it
 * before the law is redesigned), in the same form as ctl_lgpc_qp: for
 * benchmarks that replay a closed loop's QPs (dbw-sim --dump-qp).
 * DBW_E_STATE when no constrained step was made since the last reset. */
dbw_status_t ctl_lgpc_last_qp(const struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                              struct ctl_qp_buffers *buf, struct ctl_qp_problem *p,
                              struct dbw_error *err);

/* Operation count of one unconstrained LGPC step at these sizes (the same
 * number ctl_lgpc_step reports for an unconstrained law). */
uint64_t ctl_lgpc_flops_unconstrained(const struct ctl_lgpc_config *cfg);

/* ---- E-SSPC (11)-(16): error-model state-space MPC ----------------------- */

/* Successive linearisation along the reference each sample: A(k+i), B(k+i)
 * of (15)/(16) (ctl_error_model) at the reference's theta_r, delta_r;
 * predictions (12)-(13) x^ = Px x~(k) + Hx u~ over n2 steps (u~ held after
 * nu); cost (11) with Qa = diag(q_x, q_y, q_theta) per step, Ra = r, target
 * x~r = 0, u~r = 0; unconstrained solution (14), or the QP with
 * |delta_r + u~| <= steer_max_rad and |delta(k+i) - delta(k+i-1)| <=
 * steer_step_max_rad. */
struct ctl_essp_config {
    int n2;                   /* 1 .. CTL_HORIZON_MAX */
    int nu;                   /* 1 .. n2 */
    double q_x, q_y, q_theta; /* Qa diagonal, >= 0, not all 0 */
    double r;                 /* Ra, > 0 */
    double sample_s;          /* T */
    int constrained;
    double steer_max_rad;
    double steer_step_max_rad;
    int qp_max_iter; /* 0: default */
};

struct ctl_essp;
/* Validate cfg and vp (copied) and allocate the state (fixed sizes). */
dbw_status_t ctl_essp_create(const struct ctl_essp_config *cfg, const struct ctl_vehicle_params *vp,
                             struct ctl_essp **out, struct dbw_error *err);
void ctl_essp_destroy(struct ctl_essp *e);
/* Restart with the previous command delta(k-1) = steer_rad (0 if not finite). */
void ctl_essp_reset(struct ctl_essp *e, double steer_rad);

struct ctl_essp_input {
    double vf_m_s;               /* speed of the guiding point, > 0 */
    struct ctl_pose vehicle;     /* world pose now */
    const struct ctl_pose *ref;  /* reference robot (2) at k .. k+n2: n2 + 1 poses */
    const double *ref_steer_rad; /* its input delta_r(k .. k+n2-1): n2 values */
};

struct ctl_essp_output {
    double steer_rad;     /* delta(k) = delta_r(k) + u~(k) */
    double steer_err_rad; /* u~(k) */
    struct ctl_qp_info qp;
    uint64_t flops;
};

/* One E-SSPC sample. Hot: no allocation. */
dbw_status_t ctl_essp_step(struct ctl_essp *e, const struct ctl_essp_input *in,
                           struct ctl_essp_output *out, struct dbw_error *err);

/* ---- geometric baselines: pure pursuit and Stanley ----------------------- */

/* Pure pursuit (Coulter 1992; PythonRobotics' pure_pursuit.py) on the REAR
 * axle. With the guiding point (middle of the front axle) at pose p and L =
 * length_m (the kinematic length, kin_length_m):
 *   rear  = (p.x - L cos th, p.y - L sin th)
 *   Ld    = clamp(k_v_s * v + ld0_m, ld_min_m, ld_max_m)
 *   goal  = the path point at arc length s_rear + Ld (s_rear: projection of
 *           the rear axle; clamped to the path's end)
 *   alpha = direction of goal - rear, relative to the body heading
 *   d     = |goal - rear| (the chord; = Ld on a straight path with no offset)
 *   delta = atan(2 L sin(alpha) / d), clamped to +-steer_max_rad
 * i.e. the steering of model (1) whose rear axle drives the circular arc
 * tangent to the body through the goal point (PythonRobotics divides by Ld
 * instead of d; the two agree when the rear axle is on a straight path).
 * Stateless apart from the caller's projection tracker. */
struct ctl_pursuit_config {
    double k_v_s;    /* lookahead growth per m/s of speed, s; >= 0 */
    double ld0_m;    /* lookahead at standstill, m; > 0 */
    double ld_min_m; /* lookahead bounds, m; 0 < ld_min_m <= ld_max_m */
    double ld_max_m;
    double length_m;      /* L, the kinematic length, m; > 0 */
    double steer_max_rad; /* |delta| limit, rad; in (0, 1.2] */
};

/* PythonRobotics' tuning: k = 0.1 s, Lfc = 2 m; bounds [1, 20] m; length and
 * steering limit from vp (NULL: 1.5 m, 0.5 rad). */
void ctl_pursuit_config_default(struct ctl_pursuit_config *cfg,
                                const struct ctl_vehicle_params *vp);
/* Every field finite and in the range above; DBW_E_INVALID_ARG (NULL) or
 * DBW_E_RANGE naming the field ("pure_pursuit ld_min_m = 3 must be <=
 * ld_max_m = 2"). Pure. */
dbw_status_t ctl_pursuit_check(const struct ctl_pursuit_config *cfg, struct dbw_error *err);

struct ctl_pursuit_output {
    double steer_rad; /* delta, clamped */
    double steer_unclamped_rad;
    double lookahead_m; /* Ld used */
    double alpha_rad;   /* goal direction relative to the body */
    double chord_m;     /* d */
    struct ctl_path_point goal;
    struct ctl_path_proj rear; /* projection of the rear axle */
    int saturated;             /* 1: |delta| was clamped */
    uint64_t flops;
};

/* One pure-pursuit sample: front = pose of the guiding point, v_m_s >= 0 the
 * speed, rear_tracker the projection state of the rear axle (updated by
 * ctl_path_project). cfg is not re-checked (call ctl_pursuit_check once).
 * Rejects NULLs and non-finite input (DBW_E_INVALID_ARG: nothing changes,
 * the tracker included), a non-finite result (DBW_E_NUMERIC). Hot: no
 * allocation. */
dbw_status_t ctl_pursuit_step(const struct ctl_pursuit_config *cfg, const struct ctl_path *path,
                              struct ctl_path_tracker *rear_tracker, const struct ctl_pose *front,
                              double v_m_s, struct ctl_pursuit_output *out, struct dbw_error *err);

/* Stanley (Thrun et al. 2006; PythonRobotics' stanley_controller.py) on the
 * FRONT axle (the guiding point). With proj the projection of the guiding
 * point (e = proj.lateral_m, > 0 left of the path) and
 * heading_err = wrap(th - path heading at proj) (> 0 turned left of it):
 *   delta = -k_heading * heading_err - atan2(k * e, v + v0_m_s)
 * clamped to +-steer_max_rad (a vehicle left of the path, or turned left of
 * it, steers right). v0_m_s softens the gain at low speed (0: the original
 * law, atan2 keeps it finite at v = 0). */
struct ctl_stanley_config {
    double k;             /* cross-track gain, m/s per m = 1/s; > 0 */
    double k_heading;     /* heading-error gain, -; > 0 (1 = the original law) */
    double v0_m_s;        /* softening speed, m/s; >= 0 */
    double steer_max_rad; /* |delta| limit, rad; in (0, 1.2] */
};

/* PythonRobotics' tuning: k = 0.5, k_heading = 1, v0_m_s = 0; steering limit
 * from vp (NULL: 0.5 rad). */
void ctl_stanley_config_default(struct ctl_stanley_config *cfg,
                                const struct ctl_vehicle_params *vp);
/* As ctl_pursuit_check ("stanley k = -1 must be > 0"). Pure. */
dbw_status_t ctl_stanley_check(const struct ctl_stanley_config *cfg, struct dbw_error *err);

struct ctl_stanley_output {
    double steer_rad; /* delta, clamped */
    double steer_unclamped_rad;
    double heading_term_rad; /* -k_heading * heading_err */
    double cross_term_rad;   /* -atan2(k e, v + v0) */
    int saturated;
    uint64_t flops;
};

/* One Stanley sample from the pose of the guiding point, its speed
 * (>= 0) and its projection proj onto the path (ctl_path_project with the
 * caller's tracker). Rejects NULLs and non-finite input (DBW_E_INVALID_ARG),
 * a non-finite result (DBW_E_NUMERIC). Pure, hot. */
dbw_status_t ctl_stanley_step(const struct ctl_stanley_config *cfg, const struct ctl_pose *front,
                              double v_m_s, const struct ctl_path_proj *proj,
                              struct ctl_stanley_output *out, struct dbw_error *err);
/* ---- path-frame predictive controller (controller = mpc) --------------- */

/* Not the paper's: a predictive path-tracking controller on the path-frame
 * error dynamics of model (1) linearised along the reference (as Autoware's
 * MPC lateral controller), next to the paper's LGPC (which stays untouched).
 * States of the guiding point (middle of the front axle): lateral error e_y
 * (> 0 left of the path), heading error e_psi = theta - psi_path(s), the
 * actual steering angle d_a, and (nominal only) the arc length s:
 *   e_y'   = v sin(e_psi + d_a)
 *   s'     = v cos(e_psi + d_a) / (1 - kappa(s) e_y)
 *   e_psi' = (v / L) sin(d_a) - kappa(s) s'
 * with the steering drive: the command u acts after the pure delay
 * steer_delay_s, through the first-order lag steer_lag_s (d_a' = (u - d_a) /
 * lag). Each step: the state is predicted over the delay from the measured
 * (or modelled) actual steering through the commands already sent; the model
 * is discretised at sample T (midpoint rule on e_y, e_psi, exact lag,
 * ctl_pmpc_model_step) and linearised about a nominal trajectory (the
 * previous plan shifted, rolled out through the nonlinear model), kappa(s)
 * taken from the path at the nominal s; iterations > 1 re-linearises about
 * the new plan (sequential QP). Reference: e_y = 0, e_psi = -delta_ff with
 * the curvature feedforward sin(delta_ff) = L kappa (steady state on a
 * circle). Cost over n2 steps (u held after nu moves):
 *   sum q_y e_y^2 + q_psi (e_psi + delta_ff)^2   (x term_factor at the last step)
 *   + r_ff (u - delta_ff)^2 + r_du (u(k+j) - u(k+j-1))^2
 * Constraints of the QP (ctl_qp): |u| <= min(steer_max_rad, asin(lat_accel_max_m_s2
 * L / v^2)), |u(k) - u(k-1)| <=
 * steer_rate_max_rad_s * period_s (the real time between two commands),
 * |u(k+j) - u(k+j-1)| <= steer_rate_max_rad_s * T after. Horizon: T =
 * max(sample_s, horizon_m / (n2 v)) when horizon_m > 0 (a horizon of fixed
 * length in metres at low speed), else sample_s. */
struct ctl_pmpc_config {
    int n2;                    /* prediction steps, 1 .. CTL_HORIZON_MAX */
    int nu;                    /* free moves, 1 .. n2 (u held after) */
    double sample_s;           /* T (minimum), [period_s, 1] */
    double horizon_m;          /* >= 0; > 0: stretch T to cover this distance */
    double q_y;                /* weight of e_y^2 (1/m^2), >= 0 */
    double q_psi;              /* weight of (e_psi + delta_ff)^2 (1/rad^2), >= 0 */
    double term_factor;        /* >= 1: the last step's q_y, q_psi multiplied by it */
    double r_ff;               /* weight of (u - delta_ff)^2, >= 0 */
    double r_du;               /* weight of the command increments, > 0 */
    int iterations;            /* linearisations per step, 1 .. 5 */
    int drive_model;           /* 1: delay and lag in the model; 0: u acts at once */
    int rate_on_actual;        /* 1 (with drive_model): the rate limit bounds the modelled
                                * actual steering, |d_a(j+1) - d_a(j)| <= rate T, not the
                                * command's increments (the command may lead the lag) */
    double lat_accel_max_m_s2; /* > 0: also |u| <= asin(lat_accel_max L / v^2), the lateral
                                * acceleration of model (1) (tire limit); 0: none */
    /* vehicle and loop (ctl_pmpc_config_default fills them) */
    double length_m;             /* L (kin_length_m), > 0 */
    double steer_max_rad;        /* > 0 */
    double steer_rate_max_rad_s; /* > 0 */
    double steer_lag_s;          /* >= 0 */
    double steer_delay_s;        /* >= 0, <= CTL_DELAY_MAX periods */
    double period_s;             /* time between two steps (tau1), (0, 1] */
    int qp_max_iter;             /* 0: default bound */
};

/* Defaults (the tuning measured in README "mpc") with the vehicle's length,
 * limits, lag and delay (vp NULL: L = 1.6 m, 0.5 rad, 0.4 rad/s, 0.25 s,
 * 0.04 s) and period_s. */
void ctl_pmpc_config_default(struct ctl_pmpc_config *cfg, const struct ctl_vehicle_params *vp,
                             double period_s);
/* Check every field; DBW_E_RANGE with the field named ("pmpc: r_du = 0 must
 * be > 0"), DBW_E_INVALID_ARG for NULL. Pure. */
dbw_status_t ctl_pmpc_config_check(const struct ctl_pmpc_config *cfg, struct dbw_error *err);

struct ctl_pmpc;
/* Validate cfg (copied) and allocate the state: every buffer of the step
 * (fixed sizes) and the QP workspace. *out NULL on failure. */
dbw_status_t ctl_pmpc_create(const struct ctl_pmpc_config *cfg, struct ctl_pmpc **out,
                             struct dbw_error *err);
void ctl_pmpc_destroy(struct ctl_pmpc *c);
/* Restart at rest with the steering at steer_rad (0 if not finite): the
 * commands in flight, the modelled actual steering and the plan all at it. */
void ctl_pmpc_reset(struct ctl_pmpc *c, double steer_rad);

struct ctl_pmpc_input {
    const struct ctl_path *path; /* the reference (kappa along s) */
    double s_m;                  /* arc length of the guiding point's projection */
    double lateral_m;            /* e_y now, > 0 left of the path */
    double heading_err_rad;      /* e_psi now (wrapped) */
    double vf_m_s;               /* speed of the guiding point, > 0 */
    int has_steer_measured;      /* 1: steer_measured_rad is the actual angle now */
    double steer_measured_rad;
};

struct ctl_pmpc_output {
    double steer_rad;                       /* u(k): the command */
    double steer_ff_rad;                    /* delta_ff at the first predicted step */
    double sample_s;                        /* T used */
    int n_plan;                             /* n2 */
    double steer_plan_rad[CTL_HORIZON_MAX]; /* planned u(k .. k+n2-1), one per T */
    double steer_act_rad[CTL_HORIZON_MAX];  /* modelled actual steering over each T (mean) */
    double e_y_m[CTL_HORIZON_MAX];          /* predicted e_y at the end of step j (linear model) */
    double e_psi_rad[CTL_HORIZON_MAX];      /* predicted e_psi at the end of step j */
    double delay_s;                         /* the prediction starts this long after now */
    double steer_act0_rad;                  /* modelled actual steering then (start of the plan) */
    struct ctl_qp_info qp;                  /* the last iteration's QP */
    int iterations;                         /* linearisations done */
    uint64_t flops;
};

/* One sample. Validates the input whole (NULL path, non-finite values, v <=
 * 0: DBW_E_INVALID_ARG / DBW_E_RANGE, state unchanged). A failed QP returns
 * its status with the reason, out->steer_rad = the previous command, state
 * unchanged. Outputs checked for NaN (DBW_E_NUMERIC). Hot: no allocation. */
dbw_status_t ctl_pmpc_step(struct ctl_pmpc *c, const struct ctl_pmpc_input *in,
                           struct ctl_pmpc_output *out, struct dbw_error *err);

/* The path-frame model of one sample T at speed v with kappa held: x = [e_y,
 * e_psi, d_a] advanced by command u (the discretisation the controller
 * predicts with, drive lag included when lag_s > 0, no delay). For tests.
 * Pure. */
void ctl_pmpc_model_step(double length_m, double lag_s, double v_m_s, double kappa_1_m, double T_s,
                         const double x[3], double u_rad, double out[3]);

/* ---- dynamic cascade GPC on [beta; yaw rate] from (22) ------------------- */

/* One input (delta), two outputs [beta; yaw rate], model (22) discretised
 * at sample_s with a zero-order hold, GPC on its CARIMA form (free response
 * by the Diophantine-free recursion of A(z^-1) Delta), designed for each
 * point of a uniform speed grid [speed_min, speed_max] (gain schedule, J2);
 * the step uses the grid point nearest to the current speed. */
struct ctl_dyn_config {
    int n2_beta;          /* paper: 10 */
    int n2_yaw;           /* paper: 10 */
    int nu;               /* paper: 10 */
    double q_beta, q_yaw; /* paper: Q = I */
    double r;             /* paper: 0.5 */
    double sample_s;      /* dynamic sample time */
    double speed_min_m_s; /* below: no dynamic law (DBW_E_RANGE, use kinematic only) */
    double speed_max_m_s; /* top of the grid */
    int grid_n;           /* 1 .. CTL_DYN_GRID_MAX points */
    double fxf_n;         /* front traction force Fxf in (22) (0: rear drive) */
    double steer_max_rad; /* |delta| bound used by the step's QP when constrained */
    double steer_step_max_rad;
    int constrained;
};
/* Defaults: Section V's N2 = [10 10], Nu = 10, Q = I, R = 0.5 at sample_s;
 * grid 1 .. 16 m/s in 31 points (covers the paper's 15 m/s cascade
 * simulation; ctl_loop_config_default narrows it to the vehicle), Fxf = 0,
 * unconstrained, limits from vp (NULL: 0.5 rad, 0.5 rad/s). */
void ctl_dyn_config_default(struct ctl_dyn_config *cfg, const struct ctl_vehicle_params *vp,
                            double sample_s);

struct ctl_dyn_schedule;
struct ctl_dyn_schedule *ctl_dyn_schedule_create(void); /* empty; NULL on allocation failure */
void ctl_dyn_schedule_destroy(struct ctl_dyn_schedule *s);
/* J2: design every grid point for vehicle vp into a scratch schedule that it
 * allocates and frees (s is written only on success). Rejects bad input
 * whole. Not hot. */
dbw_status_t ctl_dyn_schedule_design(struct ctl_dyn_schedule *s, const struct ctl_dyn_config *cfg,
                                     const struct ctl_vehicle_params *vp, struct dbw_error *err);
void ctl_dyn_schedule_copy(struct ctl_dyn_schedule *dst, const struct ctl_dyn_schedule *src);
/* Index of the grid point used at speed v (-1 below speed_min or empty). */
int ctl_dyn_schedule_index(const struct ctl_dyn_schedule *s, double v_m_s);
/* Step response (of the discretised model) at grid point i: g_beta[j],
 * g_yaw[j] = output j + 1 samples after a unit step of delta, j < n. */
dbw_status_t ctl_dyn_schedule_step_response(const struct ctl_dyn_schedule *s, int i, double *g_beta,
                                            double *g_yaw, int n);

struct ctl_dyn;
struct ctl_dyn *ctl_dyn_create(void); /* NULL on allocation failure */
void ctl_dyn_destroy(struct ctl_dyn *d);
/* Restart: past outputs set to (beta, yaw rate), past command to steer_rad. */
void ctl_dyn_reset(struct ctl_dyn *d, double steer_rad, double beta_rad, double yaw_rate_rad_s);

struct ctl_dyn_input {
    double speed_m_s;            /* speed at the CM */
    double beta_rad;             /* side slip now (measured or estimated) */
    double yaw_rate_rad_s;       /* yaw rate now */
    const double *beta_ref_rad;  /* beta references (k+1 .. k+n2_beta) */
    const double *yaw_ref_rad_s; /* yaw-rate references (k+1 .. k+n2_yaw) */
};

struct ctl_dyn_output {
    double steer_rad;
    double steer_step_rad;
    int grid_index;
    double grid_speed_m_s;
    struct ctl_qp_info qp;
    uint64_t flops;
};

/* tau8: one dynamic GPC sample. DBW_E_RANGE "speed below the dynamic
 * minimum" when v < speed_min (out->steer_rad = previous command; the caller
 * uses the kinematic loop only). Hot: no allocation. */
dbw_status_t ctl_dyn_step(struct ctl_dyn *d, const struct ctl_dyn_schedule *s,
                          const struct ctl_dyn_input *in, struct ctl_dyn_output *out,
                          struct dbw_error *err);

/* Cascade: references of the dynamic loop from the kinematic horizon. The
 * planned steering plan[0 .. n_plan-1] (one value per kin_sample_s, e.g.
 * ctl_lgpc_output.steer_plan_rad) is held over each kinematic sample and
 * sampled at dyn_sample_s; each value maps to the kinematic bicycle's
 * beta = atan(dr tan(delta) / L) and yaw rate = (vf / L) sin(delta).
 * Fills n_beta and n_yaw references (time k+1 ..). Hot, pure. */
dbw_status_t ctl_dyn_refs_from_plan(const struct ctl_vehicle_params *vp, double vf_m_s,
                                    const double *plan, int n_plan, double kin_sample_s,
                                    double dyn_sample_s, double *beta_ref, int n_beta,
                                    double *yaw_ref, int n_yaw);

/* ---- delay compensation (steering drive) --------------------------------- */

/* The steering drive as the controllers model it: pure delay of d samples
 * then a first-order lag a = exp(-T / lag): s(k) = a s(k-1) + (1-a) u(k-d).
 * A fixed ring of the last CTL_DELAY_MAX commands. Public struct (no
 * allocation); used inside ctl_lgpc and usable on its own. */
struct ctl_steer_model {
    int delay_n;                /* d */
    double lag_a;               /* a in [0, 1) */
    double steer_rad;           /* modelled actual steering s(k-1) */
    int head;                   /* ring position of the oldest command */
    double ring[CTL_DELAY_MAX]; /* u(k-d) .. u(k-1) from head on */
};
/* Set up for sample T, lag, delay (rounded to samples): DBW_E_RANGE when the
 * delay exceeds CTL_DELAY_MAX samples or an argument is not finite/positive. */
dbw_status_t ctl_steer_model_init(struct ctl_steer_model *m, double sample_s, double lag_s,
                                  double delay_s, double steer_rad, struct dbw_error *err);
/* Advance one sample with the command u(k) just sent: s(k) from u(k-d),
 * then push u(k). Returns s(k). Hot. */
double ctl_steer_model_push(struct ctl_steer_model *m, double u_rad);
/* Command acting i samples ahead (0 = now: u(k-d)); for i >= d returns
 * u_hold (the future command). Hot. */
double ctl_steer_model_pending(const struct ctl_steer_model *m, int i, double u_hold);

/* ==== speed loop (tau9, ACC) ================================================ */

/* ACC-style speed loop. A jerk- and acceleration-limited internal reference
 * (v_ref, a_ref) moves toward the setpoint (clamped to [0, speed_max_m_s];
 * scenarios above the Mini-Baja's 2.77 m/s must raise speed_max_m_s) and
 * reaches it without overshoot (|a| bounded by what a jerk-limited ramp to 0
 * can absorb). The force command is m (a_ref + traction_lag * jerk_ref) +
 * rolling resistance (feed-forward through the lagged actuator) plus a PI on
 * v_ref - v (conditional integration = anti-windup), bounded so that the
 * car's own acceleration stays in [-decel_max, accel_max] on flat ground
 * (drive - roll <= m accel_max, brake + roll <= m decel_max), and split into
 * throttle (force > 0) or brake (force < -coast band), never both.
 * Obstacle: target 0. With a known distance: the comfortable profile
 * (|a| <= accel_max) unless stopping stop_margin_m before the obstacle needs
 * more, never more than decel_max; unknown distance: decel_max. Braking sets
 * in at the jerk limit and ends when the reference reaches 0 (from 2.77 m/s
 * the shortest stop is about 3.1 m with the Mini-Baja's limits).
 * Public struct so the caller owns the memory: no allocation anywhere. */
struct ctl_speed_params {
    double kp_1_s;          /* accel per speed error (1/s); default 1.5 */
    double ki_1_s2;         /* integral gain (1/s^2); default 0.5 */
    double integ_max_m_s2;  /* |integral term| bound (m/s^2); default 1.0 */
    double coast_band_m_s2; /* |negative accel| below this: neither pedal; default 0.05 */
    double stop_margin_m;   /* obstacle stop this far before it; default 1.0 */
    double standstill_m_s;  /* below this with v_ref = 0: hold brake; default 0.05 */
    double hold_brake;      /* brake at standstill [0, 1]; default 0.3 */
};
void ctl_speed_params_default(struct ctl_speed_params *sp);

struct ctl_speed {
    struct ctl_speed_params prm;
    double mass_kg, accel_max_m_s2, decel_max_m_s2, jerk_max_m_s3, speed_max_m_s;
    double drive_force_max_n, brake_force_max_n, rolling_resist_n, traction_lag_s;
    double v_ref_m_s;  /* internal reference speed */
    double a_ref_m_s2; /* internal reference acceleration */
    double integ_m_s2; /* integral term */
};

struct ctl_speed_input {
    double setpoint_m_s;    /* desired speed (>= 0; clamped to speed_max) */
    double measured_m_s;    /* measured longitudinal speed */
    int obstacle;           /* 1: obstacle ahead, stop */
    double obstacle_dist_m; /* distance to it; <= 0 or inf = unknown (brake at decel_max) */
};

struct ctl_speed_output {
    double throttle; /* [0, 1] */
    double brake;    /* [0, 1]; throttle and brake are never both > 0 */
    double v_ref_m_s;
    double a_ref_m_s2;
    double force_cmd_n; /* signed force wanted before the pedal split */
};

/* Initialise s from the vehicle (mass, limits, forces) and prm (NULL =
 * defaults), reference at rest. Validates both (DBW_E_RANGE with the field). */
dbw_status_t ctl_speed_init(struct ctl_speed *s, const struct ctl_vehicle_params *veh,
                            const struct ctl_speed_params *prm, struct dbw_error *err);
/* Restart the reference at the measured speed (a_ref = 0, integral = 0). */
void ctl_speed_reset(struct ctl_speed *s, double v_m_s);
/* One period of tau9 (dt_s in (0, 1]). Hot: pure apart from s, no allocation.
 * DBW_E_INVALID_ARG on NULL or non-finite input (obstacle_dist_m may be
 * infinite, not NaN), s unchanged; outputs checked for NaN (DBW_E_NUMERIC).
 * No struct dbw_error: the status alone is the reason. */
dbw_status_t ctl_speed_step(struct ctl_speed *s, const struct ctl_speed_input *in, double dt_s,
                            struct ctl_speed_output *out);

/* ==== closed-loop stages (tau1, tau8, tau9 task-body cores) ================ */

/* Owner: ctl_loop.cpp. The pure cores of the daemon's periodic task bodies, so
 * dbw-sim and dbw-gatewayd run the same control code:
 *   tau1 kinematic stage: pose + speed + path -> projection, Pure-Pursuit
 *        reference points, LGPC or E-SSPC step (unconstrained or the exact
 *        constrained QP, with or without steering-delay compensation) ->
 *        kinematic delta command and the kinematic horizon (plan) for tau8;
 *   tau8 dynamic stage: with the cascade on, the beta / yaw-rate GPC follows
 *        the references of the kinematic horizon and gives the steering
 *        command; with the cascade off (or below the dynamic speed grid) the
 *        kinematic delta goes straight to the steering actuator;
 *   tau9 speed stage: the ACC loop (ctl_speed_step) with the setpoint (path
 *        speed when the path carries speeds), obstacle stop, stop at the end.
 * Time is a parameter (t_s, seconds on any monotonic base); no stage reads a
 * clock. Each stage's state lives in a handle created at init (allocates);
 * the J2 redesign (ctl_kin_stage_redesign) is O(Nu^3) and allocates a scratch
 * law; the steps never allocate. Controller selection: lgpc | essp |
 * pure_pursuit | stanley, cascade on/off, constrained on/off (lgpc, essp),
 * delay compensation on/off (lgpc only: the others have no steering-drive
 * model; ctl_kin_stage_create rejects them with delay_comp). The geometric
 * baselines have no law (redesign is a no-op) and give tau8 their command
 * held over 30 samples as the horizon.
 *
 * Sample times: tau1 runs every kin_period_s (the paper: every 50 ms) while
 * the kinematic prediction model is sampled at kin_sample_s (the paper:
 * 0.1 s, Table I); kin_sample_s >= kin_period_s. Each call re-anchors the
 * local frame at the vehicle, so the receding horizon simply restarts; the
 * steering-step bound of the constrained QP is steer_rate_max_rad_s *
 * kin_period_s (the real time between two commands; on the model's later
 * samples this is conservative by kin_sample_s / kin_period_s). Delay
 * compensation advances ctl_lgpc's ring of pending commands once per call, so
 * with kin_sample_s > kin_period_s it is accepted only while the steering
 * delay rounds to 0 model samples (the lag, and the measured actual steering,
 * are still used); otherwise set kin_sample_s = kin_period_s. */

enum ctl_loop_controller {
    CTL_LOOP_LGPC = 0,
    CTL_LOOP_ESSP = 1,
    CTL_LOOP_PURE_PURSUIT = 2, /* ctl_pursuit_step on the rear axle: no law, no QP */
    CTL_LOOP_STANLEY = 3,      /* ctl_stanley_step on the front axle: no law, no QP */
    CTL_LOOP_MPC = 4,          /* ctl_pmpc: path-frame predictive controller (not the paper's) */
};

struct ctl_loop_config {
    enum ctl_loop_controller controller;
    int cascade;         /* 1: tau8's dynamic GPC drives the steering */
    int constrained;     /* 1: exact QP each sample (|delta|, |d_delta| bounds) */
    int delay_comp;      /* 1: steering delay + lag in the prediction (lgpc only) */
    double kin_period_s; /* tau1 period, (0, 1] */
    double kin_sample_s; /* T of the kinematic model, [kin_period_s, 1] */
    double dyn_period_s; /* tau8 period, (0, kin_period_s] */
    double
        dyn_sample_s;        /* dynamic GPC sample: a whole multiple of dyn_period_s (0: =
                              * dyn_period_s);     between its samples tau8 holds the GPC's last command */
    double speed_period_s;   /* tau9 period, (0, 1] */
    double redesign_tol_m_s; /* LGPC law redesigned when |vf - designed| exceeds it (> 0) */
    double speed_min_m_s;    /* below: the kinematic stage holds its command (> 0) */
    struct ctl_lookahead lookahead;
    /* LGPC: n2_y, n2_theta, nu, q_y, q_theta, r, qp_max_iter are read; sample_s,
     * length_m, constrained, steer_max_rad, steer_step_max_rad, delay_comp,
     * steer_lag_s, steer_delay_s are set by the stage from the switches above
     * and the vehicle. */
    struct ctl_lgpc_config lgpc;
    /* E-SSPC: n2, nu, q_x, q_y, q_theta, r, qp_max_iter are read; sample_s,
     * constrained and the limits are set by the stage. */
    struct ctl_essp_config essp;
    /* Pure pursuit: k_v_s, ld0_m, ld_min_m, ld_max_m are read; length_m and
     * steer_max_rad are set by the stage from the vehicle. */
    struct ctl_pursuit_config pursuit;
    /* Stanley: k, k_heading, v0_m_s are read; steer_max_rad from the vehicle. */
    struct ctl_stanley_config stanley;
    /* mpc (ctl_pmpc): n2, nu, sample_s, horizon_m, q_y, q_psi, term_factor,
     * r_ff, r_du, iterations, drive_model, qp_max_iter are read; length_m,
     * the steering limits, lag, delay and period_s are set by the stage. */
    struct ctl_pmpc_config pmpc;
    /* Dynamic GPC: n2_beta, n2_yaw, nu, q_beta, q_yaw, r, speed_min_m_s,
     * speed_max_m_s, grid_n, fxf_n are read; sample_s = dyn_sample_s,
     * constrained and the limits are set by the stage. */
    struct ctl_dyn_config dyn;
};

/* Defaults: LGPC of the paper's experiment 2 (N2 = [30 30], Nu = 30, Q = I,
 * R = 10), constrained, no cascade, no delay compensation, tau1 50 ms with
 * T = 0.1 s, tau8 10 ms, tau9 20 ms, adaptive lookahead Ld = clamp(2.5 +
 * 2 |e|, 2.5, 6) m, E-SSPC N2 = Nu = 30, Qa = I, Ra = 10, the dynamic GPC of
 * Section V (N2 = [10 10], Nu = 10, Q = I, R = 0.5) on a grid from 3 m/s to
 * the vehicle's top speed (at least 3.5 m/s). vp may be NULL (Mini-Baja-like
 * top speed 2.77 m/s). */
void ctl_loop_config_default(struct ctl_loop_config *cfg, const struct ctl_vehicle_params *vp);

/* 1 when the kinematic stage of cfg's controller bounds its own command step
 * per tau1 call to |d delta| <= steer_rate_max_rad_s * kin_period_s (the
 * paper's constraint of lgpc and essp, in their QP; mpc with rate_on_actual
 * = 0); 0 for controllers that leave the rate to the steering drive
 * (pure_pursuit, stanley) or bound the modelled actual steering's rate
 * instead (mpc with drive_model and rate_on_actual: the command may lead
 * the drive's lag, the drive's own limit holds the wheel). A simulator
 * counts a step beyond that bound as a constraint violation only where the
 * controller declares it. |delta| <= steer_max_rad holds for every
 * controller. */
int ctl_loop_bounds_step(const struct ctl_loop_config *cfg);

/* The kinematic horizon written by tau1 and read by tau8 (the paper's shared
 * resource "kinematic control horizon"): the planned delta(k .. k+n-1), one
 * value per kin_sample_s from t_s on, and the local-model prediction (6)
 * (with the steering-drive model when delay_comp) of yL and theta at
 * k+1 .. k+n, in the local frame of the vehicle at t_s. A plain value: copy it
 * under the resource's mutex. */
struct ctl_kin_horizon {
    int valid;                         /* 0 until the first successful step */
    double t_s;                        /* time of the sample that made it */
    double vf_m_s;                     /* speed it was planned for */
    double kin_sample_s;               /* spacing of the entries */
    int n;                             /* entries, <= CTL_HORIZON_MAX */
    double steer_rad[CTL_HORIZON_MAX]; /* planned delta(k + j) */
    double yL_m[CTL_HORIZON_MAX];      /* predicted yL(k + j + 1) */
    double theta_rad[CTL_HORIZON_MAX]; /* predicted theta(k + j + 1) */
};

struct ctl_kin_stage;

struct ctl_kin_input {
    double t_s;             /* time of this sample */
    struct ctl_pose pose;   /* estimated pose of the guiding point */
    double vf_m_s;          /* estimated speed of the guiding point, >= 0 */
    int has_steer_measured; /* 1: steer_measured_rad is the actual angle */
    double steer_measured_rad;
};

struct ctl_kin_output {
    double steer_cmd_rad;   /* kinematic delta command */
    double steer_step_rad;  /* its change since the previous sample */
    double lateral_err_m;   /* signed, > 0 vehicle left of the path */
    double heading_err_rad; /* body heading - path heading, wrapped */
    double s_m;             /* arc length of the projection */
    double curvature_1_m;   /* path curvature at the projection */
    double lookahead_m;     /* Ld used */
    int at_end;             /* projection at the path's end */
    int held;               /* 1: below speed_min, command held, no MPC step */
    int unconstrained;      /* 1: the analytic (unconstrained) solution was applied */
    int needs_redesign; /* 1: speed out of the law's tolerance: call ctl_kin_stage_redesign (J2) */
    struct ctl_qp_info qp; /* the step's QP (constrained) */
    uint64_t flops;        /* operations of the controller step (reference generation excluded) */
    struct ctl_kin_horizon horizon; /* the plan for tau8 */
};

/* Validate cfg against vp (copied) and build the stage: the controller state,
 * its law designed for vf_design_m_s (> 0), the projection tracker (reset),
 * scratch. The path is borrowed (must outlive the stage; replace it with
 * ctl_kin_stage_set_path). Allocates. Reasons name the offending field. */
dbw_status_t ctl_kin_stage_create(const struct ctl_loop_config *cfg,
                                  const struct ctl_vehicle_params *vp, const struct ctl_path *path,
                                  double vf_design_m_s, struct ctl_kin_stage **out,
                                  struct dbw_error *err);
void ctl_kin_stage_destroy(struct ctl_kin_stage *k);
/* New path (J3, vehicle stopped). path not NULL. The projection restarts at
 * the path's beginning (windowed around s = 0, so a closed path whose end
 * meets its start is followed from the start). */
void ctl_kin_stage_set_path(struct ctl_kin_stage *k, const struct ctl_path *path);
/* Restart: controller state at rest at steer_rad, projection back at the
 * path's start, horizon invalid. */
void ctl_kin_stage_reset(struct ctl_kin_stage *k, double steer_rad);
/* J2: redesign the law for speed vf_m_s (> 0) with ctl_lgpc_law_design. Not
 * hot: O(Nu^3); allocates nothing. DBW_OK without work for
 * essp, pure_pursuit and stanley. */
dbw_status_t ctl_kin_stage_redesign(struct ctl_kin_stage *k, double vf_m_s, struct dbw_error *err);
/* Designed speed of the current law (NaN for essp, which linearises every
 * sample, and for the geometric baselines). */
double ctl_kin_stage_design_speed(const struct ctl_kin_stage *k);
/* J2 in the background (dbw-gatewayd): the LGPC configuration the stage
 * designs its laws with, so a law designed elsewhere with ctl_lgpc_law_design
 * (into a spare law, off the hot path) matches the stage. DBW_E_STATE for
 * essp (no law). Pure read of what create fixed (safe while tau1 steps). */
dbw_status_t ctl_kin_stage_lgpc_config(const struct ctl_kin_stage *k, struct ctl_lgpc_config *out,
                                       struct dbw_error *err);
/* Install a designed law (copied with ctl_lgpc_law_copy: no allocation):
 * DBW_E_STATE for essp or an empty law, DBW_E_RANGE when its horizons or
 * sample differ from the stage's configuration (stage unchanged). Hot-safe. */
dbw_status_t ctl_kin_stage_set_law(struct ctl_kin_stage *k, const struct ctl_lgpc_law *law,
                                   struct dbw_error *err);

/* tau1: one kinematic sample. Bad input (NULL, non-finite) rejected whole
 * (state unchanged). A failed controller step (QP infeasible, iteration
 * bound) returns its status with the reason, out->steer_cmd_rad = the
 * previous command and the horizon left as it was: the caller holds the
 * steering. Hot: no allocation. */
dbw_status_t ctl_kin_stage_step(struct ctl_kin_stage *k, const struct ctl_kin_input *in,
                                struct ctl_kin_output *out, struct dbw_error *err);
/* The QP of the stage's last step (ctl_lgpc_last_qp) for a constrained lgpc
 * stage; DBW_E_STATE for another controller, an unconstrained law, or before
 * the first constrained step. Not hot (a benchmark's recorder). */
dbw_status_t ctl_kin_stage_last_qp(const struct ctl_kin_stage *k, struct ctl_qp_buffers *buf,
                                   struct ctl_qp_problem *p, struct dbw_error *err);

struct ctl_dyn_stage;

struct ctl_dyn_stage_input {
    double t_s;       /* time of this sample */
    double speed_m_s; /* speed at the CM */
    double beta_rad;  /* side slip (measured or estimated) */
    double yaw_rate_rad_s;
    const struct ctl_kin_horizon *horizon; /* latest kinematic horizon (may be invalid) */
    double kin_steer_cmd_rad;              /* latest kinematic command */
};

struct ctl_dyn_stage_output {
    double steer_cmd_rad; /* to the steering actuator */
    int dynamic_active;   /* 1: the dynamic GPC made it; 0: kinematic pass-through */
    int grid_index;       /* schedule point used (-1: none) */
    int stepped;          /* 1: the GPC ran this call (0: held or pass-through) */
    struct ctl_qp_info qp;
    uint64_t flops;
};

/* Build the dynamic stage; with cfg->cascade the schedule is designed here
 * (J2; allocates). Reasons name the field. */
dbw_status_t ctl_dyn_stage_create(const struct ctl_loop_config *cfg,
                                  const struct ctl_vehicle_params *vp, struct ctl_dyn_stage **out,
                                  struct dbw_error *err);
void ctl_dyn_stage_destroy(struct ctl_dyn_stage *d);
void ctl_dyn_stage_reset(struct ctl_dyn_stage *d, double steer_rad);

/* tau8: cascade on, a valid horizon and speed inside the grid: references
 * from the horizon's plan (held per kin_sample_s, mapped by
 * ctl_dyn_refs_from_plan, shifted by t_s - horizon->t_s) and one
 * ctl_dyn_step every dyn_sample_s (the command held in between); otherwise
 * the kinematic command passes through (with the cascade on, the GPC is
 * reset to it, so switching back is bumpless). A failed dynamic step passes the
 * kinematic command through and returns the status. Non-finite input is
 * rejected (DBW_E_INVALID_ARG). Hot: no allocation. */
dbw_status_t ctl_dyn_stage_step(struct ctl_dyn_stage *d, const struct ctl_dyn_stage_input *in,
                                struct ctl_dyn_stage_output *out, struct dbw_error *err);

struct ctl_spd_stage {
    struct ctl_speed speed; /* the ACC loop */
    double period_s;        /* dt of the first step */
    double last_t_s;
    int started;
};

struct ctl_spd_stage_input {
    double t_s;
    double setpoint_m_s;         /* operator / scenario speed */
    double measured_m_s;         /* longitudinal speed */
    const struct ctl_path *path; /* may be NULL; with speeds, they cap the setpoint */
    double s_m;                  /* projection on path (from tau1) */
    int at_end;                  /* 1: path end reached: stop */
    int obstacle;                /* crash/obstacle sensor */
    double obstacle_dist_m;
};

/* Initialise from the vehicle and prm (NULL: defaults) with the tau9 period. */
dbw_status_t ctl_spd_stage_init(struct ctl_spd_stage *s, const struct ctl_vehicle_params *vp,
                                const struct ctl_speed_params *prm, double period_s, double v0_m_s,
                                struct dbw_error *err);
/* 0 < ld_min_m <= ld_max_m, k_lat >= 0, all finite (the check of the loop
 * config); DBW_E_RANGE with the values otherwise. Pure. */
dbw_status_t ctl_lookahead_check(const struct ctl_lookahead *la, struct dbw_error *err);
/* Replace the stage's lookahead law (an operator tuning), checked first;
 * nothing changes on error. Hot: no allocation. */
dbw_status_t ctl_kin_stage_set_lookahead(struct ctl_kin_stage *k, const struct ctl_lookahead *la,
                                         struct dbw_error *err);

/* A new run from measured speed v0_m_s: the ACC loop reset to it and the
 * stage clock restarted (the next step uses period_s), so a run started long
 * after the previous one ended is not refused for its dt. */
void ctl_spd_stage_reset(struct ctl_spd_stage *s, double v0_m_s);
/* tau9: setpoint = min(setpoint, path speed at s) (0 at the end), then
 * ctl_speed_step with dt = t_s - previous t_s (period_s on the first call).
 * Hot. */
dbw_status_t ctl_spd_stage_step(struct ctl_spd_stage *s, const struct ctl_spd_stage_input *in,
                                struct ctl_speed_output *out, struct dbw_error *err);

/* ==== nonlinear plant (shared by dbw-sim and dbw-plant) ==================== */

/* The vehicle as a nonlinear plant, one implementation for dbw-sim and for the
 * HIL emulator dbw-plant. Actuators of both kinds:
 *   steering: command -> pure delay steer_delay_s -> clamp to steer_max_rad ->
 *     first-order lag steer_lag_s with rate limit steer_rate_max_rad_s;
 *   traction: throttle * drive_force_max_n and brake * brake_force_max_n, each
 *     through a first-order lag traction_lag_s; drive on the rear axle, brake
 *     split by static axle load; brake and rolling resistance oppose motion
 *     and never reverse the vehicle (speed >= 0).
 * CTL_PLANT_DYNAMIC: planar bicycle at the CM with states u, vy, yaw rate;
 *   tire lateral force Fy = -Fmax tanh(C alpha / Fmax), Fmax = tire_mu * Fz of
 *   the axle (static load), so the linear part is (7)/(8) and side slip grows
 *   beyond the linear model near saturation. Below 0.3 m/s it is the kinematic
 *   bicycle, above 0.6 m/s fully dynamic, blended between (no division by
 *   speed at rest).
 * CTL_PLANT_KINEMATIC: model (1) for the guiding point, vf = u / cos(delta),
 *   with L = kin_length_m (the dynamic plant's geometry is always df, dr).
 * Brake and rolling resistance act like friction: at rest they hold the car
 * against a drive force up to their sum (no creep).
 * Integration: RK4 with fixed sub-steps of at most 1 ms inside each
 * ctl_plant_step (deterministic: same inputs, same outputs). The steering
 * delay line holds 4096 commands: steps shorter than steer_delay_s / 4096
 * make the oldest pending command act early. */
enum ctl_plant_kind {
    CTL_PLANT_KINEMATIC = 0,
    CTL_PLANT_DYNAMIC = 1,
};

struct ctl_plant;

struct ctl_plant_state {
    double t_s;                 /* plant time since reset */
    double x_m, y_m, theta_rad; /* guiding point (middle of the front axle), body heading */
    double cg_x_m, cg_y_m;      /* centre of mass */
    double speed_m_s;           /* longitudinal body speed u (what a wheel-speed sensor sees) */
    double vf_m_s;              /* speed of the guiding point (vf of model (1)) */
    double lat_vel_m_s;         /* lateral velocity vy at the CM */
    double beta_rad;            /* side slip at the CM, atan2(vy, u); 0 at rest */
    double yaw_rate_rad_s;
    double accel_m_s2;            /* longitudinal acceleration u' (last sub-step) */
    double lat_accel_m_s2;        /* lateral acceleration at the CM (last sub-step) */
    double steer_rad;             /* actual steering angle */
    double steer_rate_rad_s;      /* its rate (last sub-step) */
    double steer_cmd_delayed_rad; /* command now acting after the delay (clamped) */
    double drive_force_n;         /* lagged traction force */
    double brake_force_n;         /* lagged brake force */
};

/* Allocate a plant for valid params (copied) of the given kind, at rest at
 * the origin. Allocates (delay line included). */
dbw_status_t ctl_plant_create(const struct ctl_vehicle_params *p, enum ctl_plant_kind kind,
                              struct ctl_plant **out, struct dbw_error *err);
void ctl_plant_destroy(struct ctl_plant *plant);
/* Place the guiding point at pose, longitudinal speed speed_m_s >= 0, straight
 * wheels, actuators settled (drive force = rolling resistance if moving, so a
 * coasting start is steady), delay line filled with 0, t = 0. */
dbw_status_t ctl_plant_reset(struct ctl_plant *plant, const struct ctl_pose *pose,
                             double speed_m_s);
/* Advance by dt_s in (0, 1] s holding the commands: steer_cmd_rad (finite,
 * clamped by the drive), throttle and brake in [0, 1]. Rejects bad input
 * whole (DBW_E_INVALID_ARG / DBW_E_RANGE, state unchanged); DBW_E_NUMERIC if
 * the state became non-finite. Hot: no allocation. */
dbw_status_t ctl_plant_step(struct ctl_plant *plant, double steer_cmd_rad, double throttle,
                            double brake, double dt_s);
/* Copy the current state. */
void ctl_plant_state(const struct ctl_plant *plant, struct ctl_plant_state *out);
/* The kind and the parameters the plant was created with. */
enum ctl_plant_kind ctl_plant_kind_of(const struct ctl_plant *plant);
const struct ctl_vehicle_params *ctl_plant_params(const struct ctl_plant *plant);

#ifdef __cplusplus
}
#endif

#endif
