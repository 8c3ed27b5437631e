/* dbw_cfg_vehicle.h: the vehicle file (src/control/params/minibaja.ini) read
 * into struct ctl_vehicle_params.
 *
 * Sections and keys (every key required, named like its struct field, SI units
 * in the name):
 *   [mass]      mass_kg yaw_inertia_kg_m2
 *   [geometry]  cg_to_front_m cg_to_rear_m kin_length_m
 *   [tires]     cornering_front_n_rad cornering_rear_n_rad tire_mu
 *   [steering]  steer_max_rad steer_rate_max_rad_s steer_lag_s steer_delay_s
 *   [speed]     speed_max_m_s accel_max_m_s2 decel_max_m_s2 jerk_max_m_s3
 *   [traction]  drive_force_max_n brake_force_max_n traction_lag_s rolling_resist_n
 * Each key has a plausibility range (a unit slip fails with file:line); the
 * physical consistency across keys is ctl_vehicle_validate()'s, run as the
 * schema's whole-struct check. */
#ifndef DBW_CFG_VEHICLE_H
#define DBW_CFG_VEHICLE_H

#include "common/dbw_status.h"
#include "config/dbw_cfg.h"
#include "control/ctl.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The schema of the vehicle file (for --set, --check-config dumps and for
 * embedding the keys in another file's table). Static storage, never NULL. */
const struct dbw_cfg_schema *dbw_cfg_vehicle_schema(void);

/* Read the vehicle file at path into *out and validate it with
 * ctl_vehicle_validate(). On failure *out is unchanged and err names
 * file:line, [section] key and the reason (see dbw_cfg_load). */
dbw_status_t dbw_cfg_vehicle_load(const char *path, struct ctl_vehicle_params *out,
                                  struct dbw_error *err);

#ifdef __cplusplus
}
#endif

#endif
