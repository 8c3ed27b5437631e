/* dbw_plant_trac.h: the emulated TRACTION_PLC's logic (pure, like the
 * steering PLC's).
 *
 * Modes (TRACTION_REPORT MODE): SPEED follows GW_SPEED_CMD with the PLC's own
 * level-1 speed loop (setpoint ramped by ACCEL_LIMIT / DECEL_LIMIT, 0 = the
 * PLC's maxima; feed-forward m a + rolling resistance plus a PI on the speed
 * error, anti-windup by conditional integration; force split into throttle or
 * brake, never both); THROTTLE_BRAKE passes GW_THROTTLE_BRAKE_CMD through.
 * The mode is chosen at the enable edge by which traction command is fresh;
 * both fresh is FAULT_CMD_CONFLICT and refuses the enable (while enabled the
 * other command is ignored and the bit reported). Disabled (never engaged,
 * disengaged, timed out): the same speed loop brakes to a stop with a ramp of
 * stop_decel_m_s2 and then holds hold_brake. The lags of throttle and brake
 * are the plant's (ctl_plant). Faults: throttle (throttle forced 0,
 * ACTUATOR_FAULT), brake (brake forced 0, ACTUATOR_FAULT), speed sensor
 * (SENSOR_FAULT); each blocks an enable while present. */
#ifndef DBW_PLANT_TRAC_H
#define DBW_PLANT_TRAC_H

#include <stdbool.h>

#include "common/dbw_time.h"
#include "plant/dbw_plant_plc.h"

#define DBW_PLANT_TRAC_FAULT_THROTTLE 0x1u
#define DBW_PLANT_TRAC_FAULT_BRAKE 0x2u
#define DBW_PLANT_TRAC_FAULT_SPEED_SENSOR 0x4u

enum dbw_plant_trac_mode {
    DBW_PLANT_TRAC_OFF = 0,
    DBW_PLANT_TRAC_SPEED = 1,
    DBW_PLANT_TRAC_THROTTLE_BRAKE = 2,
};

struct dbw_plant_trac_cfg {
    struct dbw_plant_plc_timing tm;
    dbw_time_ns cmd_timeout_ns; /* GW_SPEED_CMD / GW_THROTTLE_BRAKE_CMD DbwTimeoutMs */
    double mass_kg;
    double drive_force_max_n;
    double brake_force_max_n;
    double rolling_resist_n;
    double accel_max_m_s2; /* speed-mode ramp limits when the command says 0 */
    double decel_max_m_s2;
    double stop_decel_m_s2; /* controlled deceleration of the stop on disengage */
    double kp_1_s;          /* PI gains of the level-1 speed loop */
    double ki_1_s2;
    double integ_max_m_s2;
    double hold_brake;     /* brake held at standstill when disabled, [0, 1] */
    double standstill_m_s; /* below this with the ramp at 0: hold */
};

struct dbw_plant_trac {
    struct dbw_plant_trac_cfg cfg;
    struct dbw_plant_plc plc;
    unsigned hw_faults;
    enum dbw_plant_trac_mode mode;
    bool have_speed;
    dbw_time_ns speed_ns;
    double speed_cmd_m_s, accel_lim_m_s2, decel_lim_m_s2;
    bool have_tb;
    dbw_time_ns tb_ns;
    double throttle_cmd, brake_cmd;
    bool conflict;    /* live: both commands fresh */
    bool stopping;    /* the loop runs toward 0 (disabled) */
    double v_ref_m_s; /* ramped setpoint of the speed loop */
    double integ_m_s2;
    double v_meas_m_s;
    double throttle, brake; /* last outputs */
    unsigned long accepted;
};

struct dbw_plant_trac_report {
    int mode;
    bool enabled, override, fault_throttle, fault_brake, fault_cmd_timeout, fault_cmd_e2e,
        fault_heartbeat, fault_cmd_conflict, fault_speed_sensor;
    double throttle_actual, brake_actual, speed_m_s;
    int disengage_reason;
};

/* Start disabled at speed v_m_s (the loop starts there and stops the car). */
void dbw_plant_trac_init(struct dbw_plant_trac *t, const struct dbw_plant_trac_cfg *cfg,
                         double v_m_s);
void dbw_plant_trac_on_speed_cmd(struct dbw_plant_trac *t, dbw_time_ns now, double speed_m_s,
                                 double accel_limit_m_s2, double decel_limit_m_s2);
void dbw_plant_trac_on_tb_cmd(struct dbw_plant_trac *t, dbw_time_ns now, double throttle,
                              double brake);
int dbw_plant_trac_on_system(struct dbw_plant_trac *t, dbw_time_ns now, int request, int reason);
void dbw_plant_trac_on_heartbeat(struct dbw_plant_trac *t, dbw_time_ns now);
void dbw_plant_trac_on_reject(struct dbw_plant_trac *t, enum dbw_plant_reject why);
void dbw_plant_trac_set_faults(struct dbw_plant_trac *t, unsigned faults);
void dbw_plant_trac_override(struct dbw_plant_trac *t, bool active);
enum dbw_plant_refuse dbw_plant_trac_ready(const struct dbw_plant_trac *t, dbw_time_ns now);
/* One step: watchdogs, then the throttle and brake commands for the plant
 * (each in [0, 1]) from the measured speed. Hot. */
void dbw_plant_trac_step(struct dbw_plant_trac *t, dbw_time_ns now, double dt_s, double v_meas_m_s,
                         double *throttle, double *brake);
/* actual_throttle / actual_brake: the lagged actuator positions (plant). */
void dbw_plant_trac_report(const struct dbw_plant_trac *t, dbw_time_ns now, double actual_throttle,
                           double actual_brake, struct dbw_plant_trac_report *out);

#endif
