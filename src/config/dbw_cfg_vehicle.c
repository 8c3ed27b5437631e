/* dbw_cfg_vehicle.c: the vehicle file's key table. See dbw_cfg_vehicle.h. */
#include "config/dbw_cfg_vehicle.h"

#include <stddef.h>

#define V(f, sec, lo, hi, doc)                                                                     \
    DBW_CFG_KEY_DOUBLE(struct ctl_vehicle_params, f, sec, #f, lo, hi, NULL, doc)

static const struct dbw_cfg_key vehicle_keys[] = {
    V(mass_kg, "mass", 1.0, 1e5, "[m] mass with driver, kg"),
    V(yaw_inertia_kg_m2, "mass", 0.01, 1e6, "[Jz] yaw inertia about the CM, kg m^2"),
    V(cg_to_front_m, "geometry", 0.01, 20.0, "[df] CM to front axle, m"),
    V(cg_to_rear_m, "geometry", 0.01, 20.0, "[dr] CM to rear axle, m"),
    V(kin_length_m, "geometry", 0.01, 60.0, "L in theta' = (vf / L) sin(delta), m"),
    V(cornering_front_n_rad, "tires", 1.0, 1e7, "[cf] front axle cornering stiffness, N/rad"),
    V(cornering_rear_n_rad, "tires", 1.0, 1e7, "[cr] rear axle cornering stiffness, N/rad"),
    V(tire_mu, "tires", 0.01, 2.0, "road friction coefficient, -"),
    V(steer_max_rad, "steering", 0.01, 1.2, "|delta| limit, rad"),
    V(steer_rate_max_rad_s, "steering", 0.001, 20.0, "steering rate limit, rad/s"),
    V(steer_lag_s, "steering", 0.0, 10.0, "first-order lag of the steering drive, s"),
    V(steer_delay_s, "steering", 0.0, 1.0, "pure delay of the steering drive, s"),
    V(speed_max_m_s, "speed", 0.01, 100.0, "top speed, m/s"),
    V(accel_max_m_s2, "speed", 0.01, 20.0, "acceleration limit, m/s^2"),
    V(decel_max_m_s2, "speed", 0.01, 20.0, "bounded deceleration, m/s^2"),
    V(jerk_max_m_s3, "speed", 0.01, 100.0, "jerk limit, m/s^3"),
    V(drive_force_max_n, "traction", 1.0, 1e6, "traction force at full throttle, N"),
    V(brake_force_max_n, "traction", 1.0, 1e6, "braking force at full brake, N"),
    V(traction_lag_s, "traction", 0.0, 10.0, "first-order lag of throttle and brake, s"),
    V(rolling_resist_n, "traction", 0.0, 1e5, "rolling resistance while moving, N"),
};

static dbw_status_t vehicle_check(const void *cfg, struct dbw_error *err)
{
    return ctl_vehicle_validate(cfg, err);
}

static const struct dbw_cfg_schema vehicle_schema = {
    .name = "vehicle file",
    .keys = vehicle_keys,
    .n_keys = sizeof vehicle_keys / sizeof vehicle_keys[0],
    .struct_size = sizeof(struct ctl_vehicle_params),
    .check = vehicle_check,
};

const struct dbw_cfg_schema *dbw_cfg_vehicle_schema(void)
{
    return &vehicle_schema;
}

dbw_status_t dbw_cfg_vehicle_load(const char *path, struct ctl_vehicle_params *out,
                                  struct dbw_error *err)
{
    return dbw_cfg_load(path, &vehicle_schema, out, err);
}
