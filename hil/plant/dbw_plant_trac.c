/* dbw_plant_trac.c: TRACTION_PLC logic. See dbw_plant_trac.h. */
#include "plant/dbw_plant_trac.h"

#include <math.h>
#include <string.h>

static double clamp01(double v)
{
    return v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v);
}

void dbw_plant_trac_init(struct dbw_plant_trac *t, const struct dbw_plant_trac_cfg *cfg,
                         double v_m_s)
{
    memset(t, 0, sizeof *t);
    t->cfg = *cfg;
    dbw_plant_plc_init(&t->plc, &cfg->tm);
    t->mode = DBW_PLANT_TRAC_OFF;
    t->stopping = true;
    t->v_ref_m_s = v_m_s;
    t->v_meas_m_s = v_m_s;
}

void dbw_plant_trac_on_speed_cmd(struct dbw_plant_trac *t, dbw_time_ns now, double speed_m_s,
                                 double accel_limit_m_s2, double decel_limit_m_s2)
{
    t->have_speed = true;
    t->speed_ns = now;
    t->speed_cmd_m_s = speed_m_s;
    t->accel_lim_m_s2 = accel_limit_m_s2;
    t->decel_lim_m_s2 = decel_limit_m_s2;
    t->accepted++;
}

void dbw_plant_trac_on_tb_cmd(struct dbw_plant_trac *t, dbw_time_ns now, double throttle,
                              double brake)
{
    t->have_tb = true;
    t->tb_ns = now;
    t->throttle_cmd = throttle;
    t->brake_cmd = brake;
    t->accepted++;
}

static int speed_fresh(const struct dbw_plant_trac *t, dbw_time_ns now)
{
    return dbw_plant_plc_fresh(t->have_speed, t->speed_ns, now, t->cfg.cmd_timeout_ns);
}

static int tb_fresh(const struct dbw_plant_trac *t, dbw_time_ns now)
{
    return dbw_plant_plc_fresh(t->have_tb, t->tb_ns, now, t->cfg.cmd_timeout_ns);
}

enum dbw_plant_refuse dbw_plant_trac_ready(const struct dbw_plant_trac *t, dbw_time_ns now)
{
    if (t->hw_faults)
        return DBW_PLANT_REFUSE_FAULT;
    int s = speed_fresh(t, now), b = tb_fresh(t, now);
    if (s && b)
        return DBW_PLANT_REFUSE_CONFLICT;
    if (!s && !b)
        return DBW_PLANT_REFUSE_STALE_CMD;
    return DBW_PLANT_REFUSE_NONE;
}

int dbw_plant_trac_on_system(struct dbw_plant_trac *t, dbw_time_ns now, int request, int reason)
{
    int engaged =
        dbw_plant_plc_request(&t->plc, now, request, reason, dbw_plant_trac_ready(t, now));
    if (engaged) {
        t->mode = speed_fresh(t, now) ? DBW_PLANT_TRAC_SPEED : DBW_PLANT_TRAC_THROTTLE_BRAKE;
        t->stopping = false;
        t->v_ref_m_s = t->v_meas_m_s;
        t->integ_m_s2 = 0.0;
    }
    return engaged;
}

void dbw_plant_trac_on_heartbeat(struct dbw_plant_trac *t, dbw_time_ns now)
{
    dbw_plant_plc_heartbeat(&t->plc, now);
}

void dbw_plant_trac_on_reject(struct dbw_plant_trac *t, enum dbw_plant_reject why)
{
    dbw_plant_plc_reject(&t->plc, why);
}

void dbw_plant_trac_set_faults(struct dbw_plant_trac *t, unsigned faults)
{
    unsigned rising = faults & ~t->hw_faults;
    t->hw_faults = faults;
    if (rising & (DBW_PLANT_TRAC_FAULT_THROTTLE | DBW_PLANT_TRAC_FAULT_BRAKE))
        dbw_plant_plc_disengage(&t->plc, DBW_PLANT_DIS_ACTUATOR_FAULT);
    else if (rising & DBW_PLANT_TRAC_FAULT_SPEED_SENSOR)
        dbw_plant_plc_disengage(&t->plc, DBW_PLANT_DIS_SENSOR_FAULT);
}

void dbw_plant_trac_override(struct dbw_plant_trac *t, bool active)
{
    dbw_plant_plc_override(&t->plc, active);
}

/* The level-1 speed loop toward target with ramp limits acc / dec (> 0). */
static void speed_loop(struct dbw_plant_trac *t, double target, double acc, double dec, double dt,
                       double v, double *thr, double *brk)
{
    const struct dbw_plant_trac_cfg *c = &t->cfg;
    double d = target - t->v_ref_m_s;
    double a_ff = 0.0;
    if (d > acc * dt) {
        t->v_ref_m_s += acc * dt;
        a_ff = acc;
    } else if (d < -dec * dt) {
        t->v_ref_m_s -= dec * dt;
        a_ff = -dec;
    } else {
        t->v_ref_m_s = target;
    }
    if (t->v_ref_m_s < 0.0)
        t->v_ref_m_s = 0.0;
    double e = t->v_ref_m_s - v;
    double a = a_ff + c->kp_1_s * e + t->integ_m_s2;
    double force = c->mass_kg * a + ((v > 0.05 || a > 0.0) ? c->rolling_resist_n : 0.0);
    double th = force > 0.0 ? force / c->drive_force_max_n : 0.0;
    double br = force < 0.0 ? -force / c->brake_force_max_n : 0.0;
    /* conditional integration: only while the pedal is not saturated */
    int sat = th >= 1.0 || br >= 1.0;
    if (!sat || (th >= 1.0 && e < 0.0) || (br >= 1.0 && e > 0.0)) {
        t->integ_m_s2 += c->ki_1_s2 * e * dt;
        if (t->integ_m_s2 > c->integ_max_m_s2)
            t->integ_m_s2 = c->integ_max_m_s2;
        if (t->integ_m_s2 < -c->integ_max_m_s2)
            t->integ_m_s2 = -c->integ_max_m_s2;
    }
    if (target <= 0.0 && t->v_ref_m_s <= 0.0 && v < c->standstill_m_s) {
        th = 0.0;
        br = fmax(br, c->hold_brake);
        t->integ_m_s2 = 0.0;
    }
    *thr = clamp01(th);
    *brk = clamp01(br);
}

void dbw_plant_trac_step(struct dbw_plant_trac *t, dbw_time_ns now, double dt_s, double v_meas_m_s,
                         double *throttle, double *brake)
{
    struct dbw_plant_plc *c = &t->plc;
    t->v_meas_m_s = v_meas_m_s;
    dbw_plant_plc_check(c, now);
    int s = speed_fresh(t, now), b = tb_fresh(t, now);
    t->conflict = s && b;
    if (c->enabled) {
        int fresh = t->mode == DBW_PLANT_TRAC_SPEED ? s : b;
        if (!fresh) {
            c->fault_timeout = true;
            dbw_plant_plc_disengage(c, DBW_PLANT_DIS_CMD_TIMEOUT);
        }
    }
    if (c->hold_pending) {
        c->hold_pending = false;
        t->stopping = true;
        t->v_ref_m_s = v_meas_m_s;
        t->integ_m_s2 = 0.0;
    }
    double th = 0.0, br = 0.0;
    if (c->enabled && t->mode == DBW_PLANT_TRAC_THROTTLE_BRAKE) {
        th = clamp01(t->throttle_cmd);
        br = clamp01(t->brake_cmd);
    } else if (c->enabled && t->mode == DBW_PLANT_TRAC_SPEED) {
        double acc = t->accel_lim_m_s2 > 0.0 ? fmin(t->accel_lim_m_s2, t->cfg.accel_max_m_s2)
                                             : t->cfg.accel_max_m_s2;
        double dec = t->decel_lim_m_s2 > 0.0 ? fmin(t->decel_lim_m_s2, t->cfg.decel_max_m_s2)
                                             : t->cfg.decel_max_m_s2;
        speed_loop(t, t->speed_cmd_m_s, acc, dec, dt_s, v_meas_m_s, &th, &br);
    } else {
        speed_loop(t, 0.0, t->cfg.accel_max_m_s2, t->cfg.stop_decel_m_s2, dt_s, v_meas_m_s, &th,
                   &br);
    }
    if (t->hw_faults & DBW_PLANT_TRAC_FAULT_THROTTLE)
        th = 0.0;
    if (t->hw_faults & DBW_PLANT_TRAC_FAULT_BRAKE)
        br = 0.0;
    t->throttle = th;
    t->brake = br;
    *throttle = th;
    *brake = br;
}

void dbw_plant_trac_report(const struct dbw_plant_trac *t, dbw_time_ns now, double actual_throttle,
                           double actual_brake, struct dbw_plant_trac_report *out)
{
    const struct dbw_plant_plc *c = &t->plc;
    memset(out, 0, sizeof *out);
    out->mode = c->enabled ? (int)t->mode : DBW_PLANT_TRAC_OFF;
    out->enabled = c->enabled;
    out->override = c->override_latched;
    out->fault_throttle = (t->hw_faults & DBW_PLANT_TRAC_FAULT_THROTTLE) != 0;
    out->fault_brake = (t->hw_faults & DBW_PLANT_TRAC_FAULT_BRAKE) != 0;
    out->fault_speed_sensor = (t->hw_faults & DBW_PLANT_TRAC_FAULT_SPEED_SENSOR) != 0;
    out->fault_cmd_timeout = c->fault_timeout;
    out->fault_cmd_e2e = c->fault_e2e;
    out->fault_heartbeat = c->fault_heartbeat;
    out->fault_cmd_conflict = t->conflict;
    out->throttle_actual = clamp01(actual_throttle);
    out->brake_actual = clamp01(actual_brake);
    out->speed_m_s = t->v_meas_m_s;
    out->disengage_reason = c->enabled ? DBW_PLANT_DIS_NONE : c->reason;
    (void)now;
}
