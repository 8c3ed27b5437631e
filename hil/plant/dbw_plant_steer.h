/* dbw_plant_steer.h: the emulated STEERING_PLC's logic (pure: time and the
 * measured angle are parameters, frames arrive already decoded and checked).
 *
 * Position loop: while enabled the drive setpoint is the last accepted
 * GW_STEERING_CMD ANGLE (clamped to the drive's angle limit); when the
 * command's RATE_LIMIT is below the drive's own rate limit the setpoint ramps
 * toward it at RATE_LIMIT instead (0 = the drive's maximum). The drive itself
 * (ctl_plant: delay, lag, rate limit, clamp) follows the setpoint. Disabled: the setpoint is held
 * at the angle measured at the first step after the disengage ("steering held"). Watchdog: enabled
 * and the last accepted command is cmd_timeout_ns old: disengage with CMD_TIMEOUT,
 * FAULT_CMD_TIMEOUT set. A rejected command never reaches the setpoint. Hardware faults (scenario):
 * drive, sensor, power; each disengages with its reason and blocks an enable while present; a drive
 * fault also freezes the setpoint (the motor no longer moves). */
#ifndef DBW_PLANT_STEER_H
#define DBW_PLANT_STEER_H

#include <stdbool.h>

#include "common/dbw_time.h"
#include "plant/dbw_plant_plc.h"

#define DBW_PLANT_STEER_FAULT_SENSOR 0x1u
#define DBW_PLANT_STEER_FAULT_DRIVE 0x2u
#define DBW_PLANT_STEER_FAULT_POWER 0x4u

struct dbw_plant_steer_cfg {
    struct dbw_plant_plc_timing tm;
    dbw_time_ns cmd_timeout_ns; /* GW_STEERING_CMD DbwTimeoutMs (100 ms) */
    double angle_max_rad;       /* drive angle limit (vehicle steer_max_rad) */
    double rate_max_rad_s;      /* drive rate limit (vehicle steer_rate_max_rad_s) */
};

struct dbw_plant_steer {
    struct dbw_plant_steer_cfg cfg;
    struct dbw_plant_plc plc;
    unsigned hw_faults; /* DBW_PLANT_STEER_FAULT_* present now */
    bool have_cmd;
    dbw_time_ns cmd_ns;     /* receive time of the last accepted command */
    double cmd_angle_rad;   /* last accepted ANGLE */
    double cmd_rate_rad_s;  /* last accepted RATE_LIMIT */
    double setpoint_rad;    /* what the PLC asks the drive for */
    double angle_meas_rad;  /* angle seen at the last step */
    unsigned long accepted; /* accepted GW_STEERING_CMD frames */
};

/* What STEERING_REPORT carries. */
struct dbw_plant_steer_report {
    double angle_actual_rad;
    double angle_cmd_rad;
    bool enabled, override, fault_sensor, fault_drive, fault_cmd_timeout, fault_cmd_e2e,
        fault_heartbeat, fault_power;
    int disengage_reason;
};

/* Start disabled with the setpoint at angle_rad. */
void dbw_plant_steer_init(struct dbw_plant_steer *s, const struct dbw_plant_steer_cfg *cfg,
                          double angle_rad);
/* An accepted GW_STEERING_CMD (range-checked by the codec) received at now. */
void dbw_plant_steer_on_cmd(struct dbw_plant_steer *s, dbw_time_ns now, double angle_rad,
                            double rate_limit_rad_s);
/* An accepted GW_SYSTEM_CMD at now. Returns 1 when it engaged the PLC. */
int dbw_plant_steer_on_system(struct dbw_plant_steer *s, dbw_time_ns now, int request, int reason);
/* An accepted GW_HEARTBEAT at now. */
void dbw_plant_steer_on_heartbeat(struct dbw_plant_steer *s, dbw_time_ns now);
/* A GW_STEERING_CMD or GW_SYSTEM_CMD rejected by its rx check. */
void dbw_plant_steer_on_reject(struct dbw_plant_steer *s, enum dbw_plant_reject why);
/* Set or clear hardware fault bits (DBW_PLANT_STEER_FAULT_*). Setting a bit
 * disengages with ACTUATOR_FAULT (drive), SENSOR_FAULT or POWER. */
void dbw_plant_steer_set_faults(struct dbw_plant_steer *s, unsigned faults);
/* Driver override (scenario event): active = the driver acts now. */
void dbw_plant_steer_override(struct dbw_plant_steer *s, bool active);
/* Why an enable now would be refused by this node (fresh command, no
 * hardware fault), DBW_PLANT_REFUSE_NONE when it would be accepted. */
enum dbw_plant_refuse dbw_plant_steer_ready(const struct dbw_plant_steer *s, dbw_time_ns now);
/* One step of dt_s at now with the measured angle: watchdogs, then the
 * setpoint. Returns the drive setpoint (rad). Hot, pure apart from s. */
double dbw_plant_steer_step(struct dbw_plant_steer *s, dbw_time_ns now, double dt_s,
                            double angle_meas_rad);
/* The report's content now. */
void dbw_plant_steer_report(const struct dbw_plant_steer *s, dbw_time_ns now,
                            struct dbw_plant_steer_report *out);

#endif
