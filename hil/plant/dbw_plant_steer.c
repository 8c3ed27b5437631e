/* dbw_plant_steer.c: STEERING_PLC logic. See dbw_plant_steer.h. */
#include "plant/dbw_plant_steer.h"

#include <math.h>
#include <string.h>

void dbw_plant_steer_init(struct dbw_plant_steer *s, const struct dbw_plant_steer_cfg *cfg,
                          double angle_rad)
{
    memset(s, 0, sizeof *s);
    s->cfg = *cfg;
    dbw_plant_plc_init(&s->plc, &cfg->tm);
    s->setpoint_rad = angle_rad;
    s->angle_meas_rad = angle_rad;
}

void dbw_plant_steer_on_cmd(struct dbw_plant_steer *s, dbw_time_ns now, double angle_rad,
                            double rate_limit_rad_s)
{
    s->have_cmd = true;
    s->cmd_ns = now;
    s->cmd_angle_rad = angle_rad;
    s->cmd_rate_rad_s = rate_limit_rad_s;
    s->accepted++;
}

enum dbw_plant_refuse dbw_plant_steer_ready(const struct dbw_plant_steer *s, dbw_time_ns now)
{
    if (s->hw_faults)
        return DBW_PLANT_REFUSE_FAULT;
    if (!dbw_plant_plc_fresh(s->have_cmd, s->cmd_ns, now, s->cfg.cmd_timeout_ns))
        return DBW_PLANT_REFUSE_STALE_CMD;
    return DBW_PLANT_REFUSE_NONE;
}

int dbw_plant_steer_on_system(struct dbw_plant_steer *s, dbw_time_ns now, int request, int reason)
{
    int engaged =
        dbw_plant_plc_request(&s->plc, now, request, reason, dbw_plant_steer_ready(s, now));
    if (engaged)
        s->setpoint_rad = s->angle_meas_rad; /* ramp from where the wheels are */
    return engaged;
}

void dbw_plant_steer_on_heartbeat(struct dbw_plant_steer *s, dbw_time_ns now)
{
    dbw_plant_plc_heartbeat(&s->plc, now);
}

void dbw_plant_steer_on_reject(struct dbw_plant_steer *s, enum dbw_plant_reject why)
{
    dbw_plant_plc_reject(&s->plc, why);
}

void dbw_plant_steer_set_faults(struct dbw_plant_steer *s, unsigned faults)
{
    unsigned rising = faults & ~s->hw_faults;
    s->hw_faults = faults;
    if (rising & DBW_PLANT_STEER_FAULT_DRIVE)
        dbw_plant_plc_disengage(&s->plc, DBW_PLANT_DIS_ACTUATOR_FAULT);
    else if (rising & DBW_PLANT_STEER_FAULT_SENSOR)
        dbw_plant_plc_disengage(&s->plc, DBW_PLANT_DIS_SENSOR_FAULT);
    else if (rising & DBW_PLANT_STEER_FAULT_POWER)
        dbw_plant_plc_disengage(&s->plc, DBW_PLANT_DIS_POWER);
}

void dbw_plant_steer_override(struct dbw_plant_steer *s, bool active)
{
    dbw_plant_plc_override(&s->plc, active);
}

double dbw_plant_steer_step(struct dbw_plant_steer *s, dbw_time_ns now, double dt_s,
                            double angle_meas_rad)
{
    struct dbw_plant_plc *c = &s->plc;
    s->angle_meas_rad = angle_meas_rad;
    dbw_plant_plc_check(c, now);
    if (c->enabled && !dbw_plant_plc_fresh(s->have_cmd, s->cmd_ns, now, s->cfg.cmd_timeout_ns)) {
        c->fault_timeout = true;
        dbw_plant_plc_disengage(c, DBW_PLANT_DIS_CMD_TIMEOUT);
    }
    if (c->hold_pending) {
        s->setpoint_rad = angle_meas_rad;
        c->hold_pending = false;
    }
    if (s->hw_faults & DBW_PLANT_STEER_FAULT_DRIVE)
        return s->setpoint_rad; /* the motor does not move the setpoint */
    if (c->enabled) {
        double lim = s->cfg.angle_max_rad;
        double target = fmin(fmax(s->cmd_angle_rad, -lim), lim);
        if (s->cmd_rate_rad_s > 0.0 && s->cmd_rate_rad_s < s->cfg.rate_max_rad_s) {
            /* the gateway asked for a slower move than the drive's own */
            double step = s->cmd_rate_rad_s * dt_s;
            double d = target - s->setpoint_rad;
            if (d > step)
                d = step;
            else if (d < -step)
                d = -step;
            s->setpoint_rad += d;
        } else {
            s->setpoint_rad = target; /* the drive rate-limits itself */
        }
    }
    return s->setpoint_rad;
}

void dbw_plant_steer_report(const struct dbw_plant_steer *s, dbw_time_ns now,
                            struct dbw_plant_steer_report *out)
{
    const struct dbw_plant_plc *c = &s->plc;
    memset(out, 0, sizeof *out);
    out->angle_actual_rad = s->angle_meas_rad;
    out->angle_cmd_rad = s->have_cmd ? s->cmd_angle_rad : 0.0;
    out->enabled = c->enabled;
    out->override = c->override_latched;
    out->fault_sensor = (s->hw_faults & DBW_PLANT_STEER_FAULT_SENSOR) != 0;
    out->fault_drive = (s->hw_faults & DBW_PLANT_STEER_FAULT_DRIVE) != 0;
    out->fault_power = (s->hw_faults & DBW_PLANT_STEER_FAULT_POWER) != 0;
    out->fault_cmd_timeout =
        c->fault_timeout ||
        (c->enabled && !dbw_plant_plc_fresh(s->have_cmd, s->cmd_ns, now, s->cfg.cmd_timeout_ns));
    out->fault_cmd_e2e = c->fault_e2e;
    out->fault_heartbeat = c->fault_heartbeat;
    out->disengage_reason = c->enabled ? DBW_PLANT_DIS_NONE : c->reason;
}
