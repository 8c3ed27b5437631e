/* dbw_plant_scn.h: the dbw-plant scenario file (INI, read by dbw_cfg).
 *
 * Sections and keys (every key optional, defaults in the table of
 * dbw_plant_scn.c, printed by `dbw-plant --dump-scenario`):
 *   [initial]   x_m y_m theta_rad speed_m_s          pose of the guiding point
 *   [datum]     lat_deg lon_deg alt_m                GPS datum of the local frame
 *   [plant]     model = dynamic|kinematic, truth_rate_hz
 *   [gps]       noise_m latency_s fix_quality satellites hdop
 *   [compass]   noise_deg bias_deg
 *   [wheel_speed] noise_m_s track_m
 *   [crash]     range_m half_cone_deg stop_zone_m
 *   [traction]  kp_1_s ki_1_s2 stop_decel_m_s2 hold_brake
 *   [events]    trigger_radius_m
 *   [event1] .. [event16]: one event each:
 *     type      none|obstacle|gps_dropout|compass_stuck|actuator_fault|override|
 *               corrupt|drop|flood
 *     trigger   time (at at_s) | position (when the guiding point comes within
 *               [events] trigger_radius_m of (at_x_m, at_y_m))
 *     at_s at_x_m at_y_m duration_s (0: until the end; one step for override)
 *     x_m y_m   obstacle position
 *     node      steering|traction|gps|compass|wheel_speed|crash (actuator_fault,
 *               override: steering|traction; corrupt/drop: the sending node)
 *     kind      drive|sensor|power (steering) | throttle|brake|speed_sensor (traction)
 *     probability  corrupt/drop: chance per frame while active (seeded PRNG)
 *     count     corrupt/drop: one-shot, the next count frames of the node (0: use probability)
 *     id rate_hz  flood: frame ID (0 .. 0x7FF) sent by a second sender at rate_hz */
#ifndef DBW_PLANT_SCN_H
#define DBW_PLANT_SCN_H

#include <stdbool.h>

#include "common/dbw_status.h"
#include "config/dbw_cfg.h"

#define DBW_PLANT_EVENTS_MAX 16

enum dbw_plant_ev_type {
    DBW_PLANT_EV_NONE = 0,
    DBW_PLANT_EV_OBSTACLE,
    DBW_PLANT_EV_GPS_DROPOUT,
    DBW_PLANT_EV_COMPASS_STUCK,
    DBW_PLANT_EV_ACTUATOR_FAULT,
    DBW_PLANT_EV_OVERRIDE,
    DBW_PLANT_EV_CORRUPT,
    DBW_PLANT_EV_DROP,
    DBW_PLANT_EV_FLOOD,
};

enum dbw_plant_node {
    DBW_PLANT_NODE_NONE = 0,
    DBW_PLANT_NODE_STEERING,
    DBW_PLANT_NODE_TRACTION,
    DBW_PLANT_NODE_GPS,
    DBW_PLANT_NODE_COMPASS,
    DBW_PLANT_NODE_WHEEL_SPEED,
    DBW_PLANT_NODE_CRASH,
    DBW_PLANT_NODE_COUNT
};

enum dbw_plant_fault_kind {
    DBW_PLANT_FK_NONE = 0,
    DBW_PLANT_FK_DRIVE,
    DBW_PLANT_FK_SENSOR,
    DBW_PLANT_FK_POWER,
    DBW_PLANT_FK_THROTTLE,
    DBW_PLANT_FK_BRAKE,
    DBW_PLANT_FK_SPEED_SENSOR,
};

enum dbw_plant_trigger {
    DBW_PLANT_TRIG_TIME = 0,
    DBW_PLANT_TRIG_POSITION = 1,
};

struct dbw_plant_event {
    int type;    /* enum dbw_plant_ev_type */
    int trigger; /* enum dbw_plant_trigger */
    double at_s;
    double at_x_m, at_y_m;
    double duration_s;
    double x_m, y_m;
    int node; /* enum dbw_plant_node */
    int kind; /* enum dbw_plant_fault_kind */
    double probability;
    int count;
    int id;
    double rate_hz;
};

struct dbw_plant_scenario {
    double x0_m, y0_m, theta0_rad, speed0_m_s;
    double lat0_deg, lon0_deg, alt0_m;
    int model; /* 0 kinematic, 1 dynamic (enum ctl_plant_kind) */
    double truth_rate_hz;
    double gps_noise_m, gps_latency_s;
    int gps_fix_quality, gps_satellites;
    double gps_hdop;
    double compass_noise_deg, compass_bias_deg;
    double wheel_noise_m_s, track_m;
    double crash_range_m, crash_half_cone_deg, crash_stop_zone_m;
    double trac_kp_1_s, trac_ki_1_s2, trac_stop_decel_m_s2, trac_hold_brake;
    double trigger_radius_m;
    struct dbw_plant_event ev[DBW_PLANT_EVENTS_MAX];
};

/* The scenario schema (built once into static storage; never NULL). */
const struct dbw_cfg_schema *dbw_plant_scn_schema(void);

/* Every default (an empty scenario). */
void dbw_plant_scn_defaults(struct dbw_plant_scenario *s);

/* Read the scenario file at path into *s (defaults for absent keys). On
 * failure *s is unchanged and err says FILE:LINE: [section] key: reason
 * (cross-key problems: FILE: [eventN] key: reason). */
dbw_status_t dbw_plant_scn_load(const char *path, struct dbw_plant_scenario *s,
                                struct dbw_error *err);

const char *dbw_plant_ev_type_name(int t);
const char *dbw_plant_node_name(int n);
const char *dbw_plant_fault_kind_name(int k);

#endif
