/* dbw_plant_scn.c: the scenario file's key table. See dbw_plant_scn.h. */
#include "plant/dbw_plant_scn.h"

#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define S struct dbw_plant_scenario
#define D(f, sec, k, lo, hi, def, doc) DBW_CFG_KEY_DOUBLE(S, f, sec, k, lo, hi, def, doc)
#define I(f, sec, k, lo, hi, def, doc) DBW_CFG_KEY_INT(S, f, sec, k, lo, hi, def, doc)

static const struct dbw_cfg_enum_name model_names[] = {{"kinematic", 0}, {"dynamic", 1}, {NULL, 0}};
static const struct dbw_cfg_enum_name type_names[] = {
    {"none", DBW_PLANT_EV_NONE},
    {"obstacle", DBW_PLANT_EV_OBSTACLE},
    {"gps_dropout", DBW_PLANT_EV_GPS_DROPOUT},
    {"compass_stuck", DBW_PLANT_EV_COMPASS_STUCK},
    {"actuator_fault", DBW_PLANT_EV_ACTUATOR_FAULT},
    {"override", DBW_PLANT_EV_OVERRIDE},
    {"corrupt", DBW_PLANT_EV_CORRUPT},
    {"drop", DBW_PLANT_EV_DROP},
    {"flood", DBW_PLANT_EV_FLOOD},
    {NULL, 0}};
static const struct dbw_cfg_enum_name trigger_names[] = {
    {"time", DBW_PLANT_TRIG_TIME}, {"position", DBW_PLANT_TRIG_POSITION}, {NULL, 0}};
static const struct dbw_cfg_enum_name node_names[] = {
    {"none", DBW_PLANT_NODE_NONE},         {"steering", DBW_PLANT_NODE_STEERING},
    {"traction", DBW_PLANT_NODE_TRACTION}, {"gps", DBW_PLANT_NODE_GPS},
    {"compass", DBW_PLANT_NODE_COMPASS},   {"wheel_speed", DBW_PLANT_NODE_WHEEL_SPEED},
    {"crash", DBW_PLANT_NODE_CRASH},       {NULL, 0}};
static const struct dbw_cfg_enum_name kind_names[] = {{"none", DBW_PLANT_FK_NONE},
                                                      {"drive", DBW_PLANT_FK_DRIVE},
                                                      {"sensor", DBW_PLANT_FK_SENSOR},
                                                      {"power", DBW_PLANT_FK_POWER},
                                                      {"throttle", DBW_PLANT_FK_THROTTLE},
                                                      {"brake", DBW_PLANT_FK_BRAKE},
                                                      {"speed_sensor", DBW_PLANT_FK_SPEED_SENSOR},
                                                      {NULL, 0}};

static const struct dbw_cfg_key base_keys[] = {
    D(x0_m, "initial", "x_m", -1e5, 1e5, "0", "initial x of the guiding point (east), m"),
    D(y0_m, "initial", "y_m", -1e5, 1e5, "0", "initial y of the guiding point (north), m"),
    D(theta0_rad, "initial", "theta_rad", -7.0, 7.0, "0", "initial heading, rad ccw from east"),
    D(speed0_m_s, "initial", "speed_m_s", 0.0, 50.0, "0", "initial longitudinal speed, m/s"),
    D(lat0_deg, "datum", "lat_deg", -89.0, 89.0, "-30.0725", "datum latitude, deg (UFRGS)"),
    D(lon0_deg, "datum", "lon_deg", -180.0, 180.0, "-51.1200", "datum longitude, deg"),
    D(alt0_m, "datum", "alt_m", -500.0, 3000.0, "10", "datum altitude (GPS_LONGITUDE ALTITUDE), m"),
    DBW_CFG_KEY_ENUM(S, model, "plant", "model", model_names, "dynamic",
                     "vehicle model of ctl_plant: dynamic | kinematic"),
    D(truth_rate_hz, "plant", "truth_rate_hz", 1.0, 1000.0, "100",
      "rows per second of the --truth log (1000: every step)"),
    D(gps_noise_m, "gps", "noise_m", 0.0, 50.0, "0.02", "position noise, 1 sigma per axis, m"),
    D(gps_latency_s, "gps", "latency_s", 0.0, 1.0, "0.05", "age of a fix when sent, s"),
    I(gps_fix_quality, "gps", "fix_quality", 0, 8, "4", "FIX_QUALITY sent (NMEA GGA; 4 RTK fixed)"),
    I(gps_satellites, "gps", "satellites", 0, 63, "12", "SATELLITES sent"),
    D(gps_hdop, "gps", "hdop", 0.0, 25.5, "0.8", "HDOP sent"),
    D(compass_noise_deg, "compass", "noise_deg", 0.0, 45.0, "0.3", "heading noise, 1 sigma, deg"),
    D(compass_bias_deg, "compass", "bias_deg", -180.0, 180.0, "0", "constant heading bias, deg"),
    D(wheel_noise_m_s, "wheel_speed", "noise_m_s", 0.0, 5.0, "0.005",
      "wheel speed noise, 1 sigma, m/s"),
    D(track_m, "wheel_speed", "track_m", 0.3, 3.0, "1.2", "rear track width, m"),
    D(crash_range_m, "crash", "range_m", 0.5, 20.0, "20", "sensor range (DISTANCE when clear), m"),
    D(crash_half_cone_deg, "crash", "half_cone_deg", 1.0, 89.0, "15",
      "half opening of the cone, deg"),
    D(crash_stop_zone_m, "crash", "stop_zone_m", 0.0, 20.0, "5",
      "OBSTACLE = 1 within this distance, m"),
    D(trac_kp_1_s, "traction", "kp_1_s", 0.0, 20.0, "1.5", "speed loop P gain, (m/s^2)/(m/s)"),
    D(trac_ki_1_s2, "traction", "ki_1_s2", 0.0, 20.0, "0.5", "speed loop I gain, (m/s^2)/m"),
    D(trac_stop_decel_m_s2, "traction", "stop_decel_m_s2", 0.1, 10.0, "1.5",
      "deceleration of the stop on disengage, m/s^2"),
    D(trac_hold_brake, "traction", "hold_brake", 0.0, 1.0, "0.3", "brake held at standstill, -"),
    D(trigger_radius_m, "events", "trigger_radius_m", 0.01, 100.0, "1",
      "a position trigger fires within this distance, m"),
};

#define N_BASE (sizeof base_keys / sizeof base_keys[0])
#define N_EV_KEYS 14
#define N_KEYS (N_BASE + DBW_PLANT_EVENTS_MAX * N_EV_KEYS)

static struct dbw_cfg_key keys[N_KEYS];
static char sec_names[DBW_PLANT_EVENTS_MAX][sizeof "event-2147483648"]; /* any int fits */
static struct dbw_cfg_schema schema;

static size_t ev_off(int i, size_t field)
{
    return offsetof(S, ev) + (size_t)i * sizeof(struct dbw_plant_event) + field;
}

#define EVD(f, k, lo, hi, def, doc)                                                                \
    (struct dbw_cfg_key)                                                                           \
    {                                                                                              \
        sec, k, DBW_CFG_DOUBLE, lo, hi, def, ev_off(i, offsetof(struct dbw_plant_event, f)),       \
            sizeof(double), NULL, doc                                                              \
    }
#define EVI(f, k, lo, hi, def, doc)                                                                \
    (struct dbw_cfg_key)                                                                           \
    {                                                                                              \
        sec, k, DBW_CFG_INT, lo, hi, def, ev_off(i, offsetof(struct dbw_plant_event, f)),          \
            sizeof(int), NULL, doc                                                                 \
    }
#define EVE(f, k, names, def, doc)                                                                 \
    (struct dbw_cfg_key)                                                                           \
    {                                                                                              \
        sec, k, DBW_CFG_ENUM, 0, 0, def, ev_off(i, offsetof(struct dbw_plant_event, f)),           \
            sizeof(int), names, doc                                                                \
    }

static dbw_status_t scn_check(const void *cfg, struct dbw_error *err)
{
    const S *s = cfg;
    for (int i = 0; i < DBW_PLANT_EVENTS_MAX; i++) {
        const struct dbw_plant_event *e = &s->ev[i];
        const char *sec = sec_names[i];
        switch (e->type) {
        case DBW_PLANT_EV_ACTUATOR_FAULT:
            if (e->node == DBW_PLANT_NODE_STEERING) {
                if (e->kind != DBW_PLANT_FK_DRIVE && e->kind != DBW_PLANT_FK_SENSOR &&
                    e->kind != DBW_PLANT_FK_POWER)
                    return dbw_error_set(
                        err, DBW_E_RANGE,
                        "[%s] kind: '%s' is not a steering fault (drive, sensor, power)", sec,
                        dbw_plant_fault_kind_name(e->kind));
            } else if (e->node == DBW_PLANT_NODE_TRACTION) {
                if (e->kind != DBW_PLANT_FK_THROTTLE && e->kind != DBW_PLANT_FK_BRAKE &&
                    e->kind != DBW_PLANT_FK_SPEED_SENSOR)
                    return dbw_error_set(
                        err, DBW_E_RANGE,
                        "[%s] kind: '%s' is not a traction fault (throttle, brake, speed_sensor)",
                        sec, dbw_plant_fault_kind_name(e->kind));
            } else {
                return dbw_error_set(
                    err, DBW_E_RANGE,
                    "[%s] node: actuator_fault needs node = steering or traction, got '%s'", sec,
                    dbw_plant_node_name(e->node));
            }
            break;
        case DBW_PLANT_EV_OVERRIDE:
            if (e->node != DBW_PLANT_NODE_STEERING && e->node != DBW_PLANT_NODE_TRACTION)
                return dbw_error_set(
                    err, DBW_E_RANGE,
                    "[%s] node: override needs node = steering or traction, got '%s'", sec,
                    dbw_plant_node_name(e->node));
            break;
        case DBW_PLANT_EV_CORRUPT:
        case DBW_PLANT_EV_DROP:
            if (e->node == DBW_PLANT_NODE_NONE)
                return dbw_error_set(err, DBW_E_RANGE, "[%s] node: %s needs the sending node", sec,
                                     dbw_plant_ev_type_name(e->type));
            if (e->count == 0 && e->probability <= 0.0)
                return dbw_error_set(err, DBW_E_RANGE,
                                     "[%s] probability: %s needs probability > 0 or count > 0", sec,
                                     dbw_plant_ev_type_name(e->type));
            break;
        case DBW_PLANT_EV_FLOOD:
            if (e->rate_hz <= 0.0)
                return dbw_error_set(err, DBW_E_RANGE, "[%s] rate_hz: flood needs rate_hz > 0",
                                     sec);
            break;
        default: break;
        }
    }
    return DBW_OK;
}

const struct dbw_cfg_schema *dbw_plant_scn_schema(void)
{
    if (schema.keys)
        return &schema;
    size_t n = 0;
    for (size_t k = 0; k < N_BASE; k++)
        keys[n++] = base_keys[k];
    for (int i = 0; i < DBW_PLANT_EVENTS_MAX; i++) {
        snprintf(sec_names[i], sizeof sec_names[i], "event%d", i + 1);
        const char *sec = sec_names[i];
        keys[n++] = EVE(type, "type", type_names, "none", "what happens");
        keys[n++] = EVE(trigger, "trigger", trigger_names, "time", "time | position");
        keys[n++] = EVD(at_s, "at_s", 0.0, 1e6, "0", "trigger time, s");
        keys[n++] = EVD(at_x_m, "at_x_m", -1e5, 1e5, "0", "trigger position x, m");
        keys[n++] = EVD(at_y_m, "at_y_m", -1e5, 1e5, "0", "trigger position y, m");
        keys[n++] = EVD(duration_s, "duration_s", 0.0, 1e6, "0", "how long, s (0: to the end)");
        keys[n++] = EVD(x_m, "x_m", -1e5, 1e5, "0", "obstacle x, m");
        keys[n++] = EVD(y_m, "y_m", -1e5, 1e5, "0", "obstacle y, m");
        keys[n++] = EVE(node, "node", node_names, "none", "node concerned");
        keys[n++] = EVE(kind, "kind", kind_names, "none", "actuator fault kind");
        keys[n++] =
            EVD(probability, "probability", 0.0, 1.0, "0", "per-frame chance (corrupt, drop)");
        keys[n++] =
            EVI(count, "count", 0, 100000, "0", "one-shot: next count frames (corrupt, drop)");
        keys[n++] = EVI(id, "id", 0, 0x7FF, "0x7FF", "flood frame ID, hex (0x050)");
        keys[n - 1].type = DBW_CFG_CAN_ID;
        keys[n++] = EVD(rate_hz, "rate_hz", 0.0, 20000.0, "4000", "flood frames per second");
    }
    schema.name = "scenario file";
    schema.keys = keys;
    schema.n_keys = n;
    schema.struct_size = sizeof(S);
    schema.check = scn_check;
    return &schema;
}

void dbw_plant_scn_defaults(struct dbw_plant_scenario *s)
{
    memset(s, 0, sizeof *s);
    (void)dbw_cfg_defaults(dbw_plant_scn_schema(), s, NULL);
}

dbw_status_t dbw_plant_scn_load(const char *path, struct dbw_plant_scenario *s,
                                struct dbw_error *err)
{
    struct dbw_plant_scenario tmp;
    dbw_plant_scn_defaults(&tmp);
    dbw_status_t st = dbw_cfg_load(path, dbw_plant_scn_schema(), &tmp, err);
    if (st == DBW_OK)
        *s = tmp;
    return st;
}

const char *dbw_plant_ev_type_name(int t)
{
    for (const struct dbw_cfg_enum_name *n = type_names; n->name; n++)
        if (n->value == t)
            return n->name;
    return "?";
}

const char *dbw_plant_node_name(int v)
{
    for (const struct dbw_cfg_enum_name *n = node_names; n->name; n++)
        if (n->value == v)
            return n->name;
    return "?";
}

const char *dbw_plant_fault_kind_name(int k)
{
    for (const struct dbw_cfg_enum_name *n = kind_names; n->name; n++)
        if (n->value == k)
            return n->name;
    return "?";
}
