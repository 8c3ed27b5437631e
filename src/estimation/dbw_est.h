/* dbw_est.h: tau4, integration error correction.
 *
 * Dead reckoning from compass heading and rear wheel speed between GPS fixes,
 * and a correction of the integrated position with each accepted fix.
 *
 * Points. The wheel speed sensors sit on the rear (non-steered) axle, whose
 * middle moves along the body axis without slip (exact in the kinematic model
 * (1), a small-slip approximation in the dynamic one): that point is dead-
 * reckoned. The published pose is the controller's guiding point (middle of
 * the front axle), rear_to_guide_m (the wheelbase, cg_to_front_m +
 * cg_to_rear_m) ahead along the heading; the GPS antenna offsets are given
 * relative to the guiding point too. The published speed is the rear axle's
 * (the wheel speed); the guiding point's is vf = v / cos(delta).
 *
 * Model. Heading comes from the compass (theta = pi/2 - (reading + offset));
 * it is not a filter state. The rear point (x east, y north, metres, plane of
 * dbw_est_geo) is integrated on each step along the exact circular arc from
 * the previous step's heading to the current one (exact for a constant speed
 * and turn rate), with the mean of the previous and latest wheel speed. Its
 * 2x2 covariance P grows per metre travelled: along-track variance
 * dr_along_sigma^2 * ds, cross-track dr_cross_sigma^2 * ds (ds = |v| dt), so
 * the growth does not depend on the step period.
 *
 * GPS correction is a Kalman update of (x, y) with R = (gps_sigma_m * max(1,
 * hdop))^2 I, at the time the fix refers to: t_rx - gps_latency_s. Every step
 * stores its pose and P in a ring of DBW_EST_HISTORY entries; the fix is
 * compared with the pose interpolated at its time, and the correction (a
 * translation dx, dy and a covariance change) is applied to that pose and
 * to every later one, including the current. Because heading and speed do not
 * depend on the position, this is exactly re-applying the motion since the
 * fix. A fix is rejected, with a counted reason, when it is invalid, below
 * the fix quality or above the HDOP limit, not newer than the last accepted
 * one, older than the history, in the future, or when its innovation is
 * outside the gate (Mahalanobis distance > gate_sigma). Rejected fixes never
 * move the estimate; there is no automatic re-initialisation (a vehicle whose
 * fixes keep failing the gate reaches the GPS timeout and is stopped).
 * The first valid fix initialises the position (no gate).
 *
 * Health (dbw_est_step's status, first failure wins): compass older than
 * compass_timeout_s, wheel speed older than speed_timeout_s (DBW_E_TIMEOUT);
 * no accepted fix yet (DBW_E_STATE); the newest accepted fix (by its
 * measurement time) older than gps_timeout_s (DBW_E_TIMEOUT, "gps lost for X
 * s"). Within gps_timeout_s without a fix the estimate dead-reckons and the
 * status stays DBW_OK with out.dead_reckoning set.
 *
 * No allocation, no clock, no I/O: time is a parameter (dbw_time_ns, the
 * same clock for every timestamp). Single writer; not thread-safe.
 *
 * Use (the tau4 body, every period, inputs from the sensor mailboxes):
 *   dbw_est_compass(e, heading_deg, t_compass);
 *   dbw_est_wheel_speed(e, 0.5 * (rear_left + rear_right), t_wheel);
 *   if (a new GPS_LATITUDE/GPS_LONGITUDE pair) dbw_est_gps(e, &fix, now, &err);
 *   st = dbw_est_step(e, now, &out, &err);  publish out; st != DBW_OK: stop
 * The compass heading is held between its readings (no extrapolation by the
 * yaw rate); at 20 Hz and 0.25 rad/s that lags 6 mrad on average, which the
 * GPS correction absorbs. */
#ifndef DBW_EST_H
#define DBW_EST_H

#include <stdbool.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "common/dbw_time.h"
#include "estimation/dbw_est_geo.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Steps of pose history kept for latency compensation: at a 10 ms tau4 period
 * 2.56 s, at 50 ms 12.8 s. dbw_est_init rejects a latency the ring cannot
 * cover at the configured period. */
#define DBW_EST_HISTORY 256

/* Why a GPS fix was rejected. */
enum dbw_est_reject {
    DBW_EST_REJ_INVALID = 0, /* NaN, lat/lon out of range, > 100 km from the datum */
    DBW_EST_REJ_NO_FIX,      /* fix quality below gps_quality_min */
    DBW_EST_REJ_HDOP,        /* HDOP above gps_hdop_max */
    DBW_EST_REJ_ORDER,       /* not newer than the last accepted fix */
    DBW_EST_REJ_TOO_OLD,     /* refers to a time before the pose history */
    DBW_EST_REJ_FUTURE,      /* refers to a time after now */
    DBW_EST_REJ_GATE,        /* innovation outside the gate */
    DBW_EST_REJ_COUNT
};

/* Short stable name of a reject reason ("gate", ...); never NULL. */
const char *dbw_est_reject_name(enum dbw_est_reject r);

struct dbw_est_config {
    double datum_lat_deg; /* origin of the local plane */
    double datum_lon_deg;
    double datum_h_m;
    double period_s;           /* tau4 period (sizes the history check) */
    double gps_period_s;       /* expected interval between fixes */
    double gps_latency_s;      /* fix measurement time = reception time - latency */
    double gps_timeout_s;      /* dead-reckoning bound after the last accepted fix */
    double gps_sigma_m;        /* 1-sigma error per axis of a fix at HDOP 1 */
    double gps_hdop_max;       /* fixes with a larger HDOP are rejected */
    int gps_quality_min;       /* fixes with a lower quality are rejected (1 = GPS) */
    double gate_sigma;         /* innovation gate (Mahalanobis distance) */
    double antenna_fwd_m;      /* GPS antenna ahead of the guiding point, body frame */
    double antenna_left_m;     /* GPS antenna left of the guiding point */
    double compass_offset_deg; /* added to every reading (declination, mounting) */
    double compass_timeout_s;
    double speed_timeout_s;
    double speed_scale;    /* wheel speed multiplier (rolling radius calibration) */
    double dr_along_sigma; /* along-track random walk, m per sqrt(m) travelled */
    double dr_cross_sigma; /* cross-track random walk, m per sqrt(m) travelled */
    double yaw_rate_tau_s; /* low-pass of the heading-difference yaw rate (0: none) */
};

/* One GPS fix as received. */
struct dbw_est_gps_fix {
    double lat_deg;
    double lon_deg;
    double hdop;         /* <= 0 or NaN: unknown, taken as 1 */
    int quality;         /* NMEA GGA fix quality: 0 none, 1 GPS, 2 DGPS, 4/5 RTK */
    dbw_time_ns t_rx_ns; /* reception time */
};

/* One stored step of the pose history (the rear axle point). */
struct dbw_est_hist {
    dbw_time_ns t_ns;
    double x_m, y_m, theta_rad;
    double pxx, pxy, pyy;
};

/* The estimator (no allocation: embed or declare it). Fields are private;
 * read the estimate with dbw_est_step's out. */
struct dbw_est {
    struct dbw_est_config cfg;
    double rear_to_guide_m;
    struct dbw_est_geo_datum datum;
    struct dbw_est_hist hist[DBW_EST_HISTORY];
    unsigned hist_head; /* index of the newest entry */
    unsigned hist_len;
    bool initialised; /* an accepted fix set the position */
    bool have_t;      /* hist holds at least the current pose */
    /* inputs */
    bool have_compass, have_speed;
    double theta_rad; /* latest compass heading (offset applied), local frame */
    dbw_time_ns compass_t_ns;
    double speed_m_s; /* latest wheel speed (scaled) */
    dbw_time_ns speed_t_ns;
    double yaw_rate_rad_s;
    bool have_yaw_rate;
    double step_theta_rad; /* heading used at the previous step */
    double step_speed_m_s; /* speed used at the previous step */
    /* GPS */
    dbw_time_ns last_fix_t_ns; /* measurement time of the newest accepted fix */
    uint32_t fixes_accepted;
    uint32_t rejected[DBW_EST_REJ_COUNT];
    uint32_t consecutive_rejects;
    double last_innovation_m; /* |z - predicted| of the last fix looked at */
};

/* What tau4 publishes (to the integrating memory). */
struct dbw_est_out {
    dbw_time_ns t_ns;           /* time of the pose (the last step) */
    double x_m, y_m, theta_rad; /* pose of the guiding point, local frame */
    double speed_m_s;           /* rear axle (wheel) speed, signed */
    double yaw_rate_rad_s;      /* from heading differences, low-passed */
    double pxx, pxy, pyy;       /* position covariance, m^2 */
    double pos_sigma_m;         /* sqrt of P's largest eigenvalue */
    double gps_age_s;           /* now - measurement time of the last accepted fix (inf: none) */
    double compass_age_s;       /* inf: none yet */
    double speed_age_s;
    bool initialised;    /* position set by an accepted fix */
    bool dead_reckoning; /* gps_age_s > gps_latency_s + 1.5 gps_period_s */
    bool compass_stale, speed_stale, gps_lost;
    uint32_t fixes_accepted;
    uint32_t rejected[DBW_EST_REJ_COUNT];
    uint32_t consecutive_rejects;
};

/* Defaults for every cfg field (datum 0, 0, 0: set your own). */
void dbw_est_config_default(struct dbw_est_config *cfg);

/* Check cfg: datum valid, every field finite and within its range (the same
 * ranges as the [estimation] keys of estimation/dbw_est_cfg.h), latency plus one
 * fix interval within the history at period_s. DBW_E_RANGE naming the field. */
dbw_status_t dbw_est_config_check(const struct dbw_est_config *cfg, struct dbw_error *err);

/* dbw_est_config_check(cfg), then reset e to "no inputs, no fix".
 * rear_to_guide_m in [0, 20]: distance from the rear axle middle forward to
 * the published guiding point (the vehicle's cg_to_front_m + cg_to_rear_m). */
dbw_status_t dbw_est_init(struct dbw_est *e, const struct dbw_est_config *cfg,
                          double rear_to_guide_m, struct dbw_error *err);

/* Latest compass reading (degrees clockwise from north) at time t_ns.
 * DBW_E_INVALID_ARG (ignored) if not finite. Hot. */
dbw_status_t dbw_est_compass(struct dbw_est *e, double heading_deg, dbw_time_ns t_ns);

/* Latest rear axle speed (m/s, signed, before speed_scale: the mean of the
 * two rear wheel speeds)
 * at time t_ns. DBW_E_INVALID_ARG (ignored) if not finite. Hot. */
dbw_status_t dbw_est_wheel_speed(struct dbw_est *e, double v_m_s, dbw_time_ns t_ns);

/* Offer a GPS fix at time now (>= fix->t_rx_ns). DBW_OK if accepted
 * (position corrected or initialised); otherwise the fix is counted in its
 * reject reason and DBW_E_RANGE (gate, hdop, quality, invalid) or DBW_E_STATE
 * (order, too old, future) is returned with the reason in err. Hot. */
dbw_status_t dbw_est_gps(struct dbw_est *e, const struct dbw_est_gps_fix *fix, dbw_time_ns now,
                         struct dbw_error *err);

/* The periodic step at time now: integrate from the previous step to now,
 * store the pose in the history, fill out (if not NULL), and return the health
 * (see above). A step with now <= the previous step's time integrates nothing.
 * Hot. */
dbw_status_t dbw_est_step(struct dbw_est *e, dbw_time_ns now, struct dbw_est_out *out,
                          struct dbw_error *err);

#ifdef __cplusplus
}
#endif

#endif
