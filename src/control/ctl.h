/* ctl.h: the control library's one C header (C11 and C++17 compatible).
 *
 * Sections II to V of Raffo et al. 2009 behind opaque handles. Nothing here does
 * I/O, reads a clock or starts a thread: time is a parameter. Design calls
 * (ctl_*_create, ctl_*_design) may allocate; per-sample calls (ctl_*_step and
 * everything marked "hot") never allocate, never throw, and check their outputs
 * for NaN before returning them.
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
    double mass_kg;                 /* [m] */
    double yaw_inertia_kg_m2;       /* [Jz] */
    double cg_to_front_m;           /* [df] CM to front axle */
    double cg_to_rear_m;            /* [dr] CM to rear axle */
    double cornering_front_n_rad;   /* [cf] front axle cornering stiffness */
    double cornering_rear_n_rad;    /* [cr] rear axle cornering stiffness */
    double kin_length_m;            /* length in theta' = (vf / L) sin(delta), see ctl.h models */
    double tire_mu;                 /* road friction: lateral force saturates at mu * Fz */
    double steer_max_rad;           /* |delta| limit of the steering drive */
    double steer_rate_max_rad_s;    /* steering drive rate limit */
    double steer_lag_s;             /* first-order time constant of the steering drive */
    double steer_delay_s;           /* pure input delay of the steering drive */
    double speed_max_m_s;           /* top speed */
    double accel_max_m_s2;          /* comfortable acceleration limit (speed loop) */
    double decel_max_m_s2;          /* bounded deceleration, also for obstacle stops */
    double jerk_max_m_s3;           /* jerk limit (speed loop) */
    double drive_force_max_n;       /* traction force at full throttle */
    double brake_force_max_n;       /* braking force at full brake */
    double traction_lag_s;          /* first-order lag of throttle and brake */
    double rolling_resist_n;        /* constant rolling resistance while moving */
};

/* ==== reference path, abs2Local, Pure-Pursuit approaching path ============= */

/* ==== kinematic LGPC, E-SSPC, dynamic GPC, delay compensation ============= */

/* ==== speed loop (tau9, ACC) ================================================ */

/* ==== nonlinear plant (shared by dbw-sim and dbw-plant) ==================== */

#ifdef __cplusplus
}
#endif

#endif
