/* baselines.c: development reference for ctl_pmpc, NOT the project's
 * baselines (those are being added as controllers of the library on another
 * branch). Runs pure pursuit (rear axle, Ld = 0.1 v + 2.0 m, delta =
 * atan(2 L sin(alpha) / Ld)) or Stanley (front axle, delta = -e_psi -
 * atan(0.5 e / v), e > 0 left) on a dbw-sim scenario with the same plant
 * (ctl_plant, 1 ms steps), speed stage (tau9), tau1 period and metrics
 * sampling as dbw-sim, and writes dbw-sim's CSV columns. The command is
 * clamped to |delta| <= steer_max_rad; the drive's delay, lag and rate limit
 * act in the plant, as in the PythonRobotics runs.
 *   usage: baselines pp|stanley SCENARIO.ini OUT.csv */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/dbw_cfg_path.h"
#include "config/dbw_cfg_vehicle.h"
#include "control/ctl.h"
#include "sim/dbw_sim.h"

static double wrap(double a)
{
    while (a > M_PI)
        a -= 2 * M_PI;
    while (a <= -M_PI)
        a += 2 * M_PI;
    return a;
}

int main(int argc, char **argv)
{
    if (argc != 4)
        return 2;
    int stanley = strcmp(argv[1], "stanley") == 0;
    struct dbw_sim_scenario sc;
    struct dbw_error e;
    if (dbw_sim_scenario_load(argv[2], &sc, &e) != DBW_OK) {
        fprintf(stderr, "%s\n", e.msg);
        return 2;
    }
    char buf[1024];
    snprintf(buf, sizeof buf, "%s/%s", sc.dir, sc.vehicle_file);
    struct ctl_vehicle_params vp;
    if (dbw_cfg_vehicle_load(buf, &vp, &e) != DBW_OK) {
        fprintf(stderr, "%s\n", e.msg);
        return 2;
    }
    FILE *tf = tmpfile();
    dbw_sim_path_write(&sc, tf, &e);
    rewind(tf);
    char tmpn[] = "/tmp/bl_pathXXXXXX";
    int fd = mkstemp(tmpn);
    FILE *pf = fdopen(fd, "w");
    int ch;
    while ((ch = fgetc(tf)) != EOF)
        fputc(ch, pf);
    fclose(pf);
    fclose(tf);
    static struct ctl_waypoint wp[DBW_SIM_WAYPOINTS_MAX];
    size_t n;
    int hs;
    if (dbw_cfg_path_load(tmpn, wp, DBW_SIM_WAYPOINTS_MAX, &n, &hs, &e) != DBW_OK) {
        fprintf(stderr, "%s\n", e.msg);
        return 2;
    }
    remove(tmpn);
    struct ctl_path *path;
    if (ctl_path_create(wp, n, 0, NULL, &path, &e) != DBW_OK)
        return 2;
    struct ctl_plant *pl;
    ctl_plant_create(&vp, (enum ctl_plant_kind)sc.plant, &pl, &e);
    double v0 = sc.v0_m_s >= 0 ? sc.v0_m_s : sc.setpoint_m_s;
    struct ctl_pose p0 = {sc.x0_m, sc.y0_m, sc.theta0_rad};
    ctl_plant_reset(pl, &p0, v0);
    struct ctl_spd_stage spd;
    ctl_spd_stage_init(&spd, &vp, NULL, sc.speed_period_s, v0, &e);
    FILE *csv = fopen(argv[3], "w");
    fprintf(csv, "t_s,x_m,y_m,theta_rad,speed_m_s,steer_cmd_rad,steer_rad,beta_rad,"
                 "yaw_rate_rad_s,lateral_err_m,heading_err_rad,s_m\n");
    const double L = vp.kin_length_m, plen = ctl_path_length_m(path);
    struct ctl_path_tracker tr = {0.0, 1}, etr = {0.0, 1};
    long nk = lround(sc.kin_period_s / 0.001), ns = lround(sc.speed_period_s / 0.001),
         nm = lround(sc.m_sample_s / 0.001), nt = lround(sc.duration_max_s / 0.001);
    double cmd = 0, kin_s = 0;
    int at_end = 0;
    struct ctl_speed_output so = {0};
    for (long i = 0; i <= nt; i++) {
        double t = i * 0.001;
        struct ctl_plant_state ps;
        ctl_plant_state(pl, &ps);
        if (i % nk == 0) {
            struct ctl_path_proj pr;
            if (!stanley) {
                double rx = ps.x_m - L * cos(ps.theta_rad), ry = ps.y_m - L * sin(ps.theta_rad);
                ctl_path_project(path, &tr, rx, ry, &pr);
                double ld = 0.1 * ps.vf_m_s + 2.0, s = pr.pt.s_m;
                struct ctl_path_point q;
                for (;;) {
                    ctl_path_point_at(path, s, &q);
                    if (hypot(q.x_m - rx, q.y_m - ry) >= ld || s >= plen)
                        break;
                    s += 0.02;
                }
                double alpha = wrap(atan2(q.y_m - ry, q.x_m - rx) - ps.theta_rad);
                cmd = atan2(2 * L * sin(alpha), ld);
                /* front-point projection for the speed stage */
                ctl_path_project(path, &etr, ps.x_m, ps.y_m, &pr);
                etr.s_m = pr.pt.s_m;
            } else {
                ctl_path_project(path, &tr, ps.x_m, ps.y_m, &pr);
                double epsi = wrap(ps.theta_rad - pr.pt.heading_rad);
                double v = ps.vf_m_s > 0.1 ? ps.vf_m_s : 0.1;
                cmd = -epsi - atan2(0.5 * pr.lateral_m, v);
            }
            if (cmd > vp.steer_max_rad)
                cmd = vp.steer_max_rad;
            if (cmd < -vp.steer_max_rad)
                cmd = -vp.steer_max_rad;
            kin_s = pr.pt.s_m;
            at_end = pr.at_end;
        }
        if (i % ns == 0) {
            struct ctl_spd_stage_input si = {t, sc.setpoint_m_s, ps.speed_m_s, path, kin_s, at_end, 0, 0};
            ctl_spd_stage_step(&spd, &si, &so, &e);
        }
        if (i % nm == 0) {
            static struct ctl_path_tracker mtr = {0.0, 1};
            struct ctl_path_proj pr;
            ctl_path_project(path, &mtr, ps.x_m, ps.y_m, &pr);
            double he = wrap(ps.theta_rad - pr.pt.heading_rad);
            fprintf(csv, "%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f\n", t, ps.x_m,
                    ps.y_m, ps.theta_rad, ps.speed_m_s, cmd, ps.steer_rad, ps.beta_rad,
                    ps.yaw_rate_rad_s, pr.lateral_m, he, pr.pt.s_m);
            if (pr.pt.s_m >= plen - sc.end_margin_m || pr.at_end)
                break;
        }
        ctl_plant_step(pl, cmd, so.throttle, so.brake, 0.001);
    }
    fclose(csv);
    return 0;
}
