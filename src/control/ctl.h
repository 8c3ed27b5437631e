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

/* ==== reference path, abs2Local, Pure-Pursuit approaching path ============= */

/* ==== kinematic LGPC, E-SSPC, dynamic GPC, delay compensation ============= */

/* ==== speed loop (tau9, ACC) ================================================ */

/* ==== nonlinear plant (shared by dbw-sim and dbw-plant) ==================== */

#ifdef __cplusplus
}
#endif

#endif
