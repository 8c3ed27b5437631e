// ctl_plant.cpp: the nonlinear vehicle plant shared by dbw-sim and the HIL
// emulator (hil/plant): steering drive (delay line, angle clamp, first-order
// lag with rate limit), traction (lagged drive/brake forces, rolling
// resistance, no reversing) and either the kinematic model (1) or a dynamic
// bicycle with saturating tires, blended to kinematic at low speed. Fixed
// RK4 sub-steps of at most 1 ms; no allocation after ctl_plant_create.
#include "control/ctl.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>

#include "control/ctl_internal.hpp"

using ctl_detail::clamp;
using ctl_detail::is_fin;

namespace
{

constexpr double kSubStepMax_s = 1e-3;
constexpr size_t kDelaySlots = 4096;  // enough for steps >= steer_delay_s / 4096
constexpr double kBlendLo_m_s = 0.3;  // pure kinematic at or below
constexpr double kBlendHi_m_s = 0.6;  // pure dynamic at or above
constexpr double kRelax_s = 0.01;     // kinematic relaxation of vy, r at low speed
constexpr double kStopEps_m_s = 0.01; // resistances fade in below this speed
constexpr double kStick_m_s = 1e-3;   // below this with drive <= resistance: stopped

using Vec6 = Eigen::Matrix<double, 6, 1>; // X, Y, psi, u, vy, r

double smoothstep(double x)
{
    x = clamp(x, 0.0, 1.0);
    return x * x * (3.0 - 2.0 * x);
}

} // namespace

struct ctl_plant {
    ctl_vehicle_params p;
    ctl_plant_kind kind;
    double t;
    // Dynamic: X, Y at the CM. Kinematic: X, Y of the guiding point.
    // u: longitudinal body speed. vy, r: CM lateral velocity and yaw rate
    // (dynamic: states; kinematic: derived).
    Vec6 x;
    double delta, delta_rate, cmd_delayed;
    double fd, fb;
    double ax, ay;
    // delay line of (time, command)
    double *dl_t, *dl_v;
    size_t dl_head, dl_count;
    double dl_active;
};

namespace
{

struct forces {
    double fd, fb;
};

// Brake and rolling resistance act like friction: at rest they hold the car
// against a drive force up to their sum (no creep, no reversing); in motion
// they act fully, faded in over the first kStopEps of speed so the stop is
// smooth. Returns the factor applied to both.
double resist_scale(const ctl_vehicle_params &p, double u, const forces &f)
{
    const double R = f.fb + p.rolling_resist_n;
    if (R <= 0.0)
        return 0.0;
    const double fade = clamp(u / kStopEps_m_s, 0.0, 1.0);
    const double held = f.fd < R ? f.fd : R;
    return (held + (R - held) * fade) / R;
}

// Effective lateral velocity and yaw rate (blend of dynamic states and the
// kinematic bicycle at low speed) and the blend weight.
void effective(const ctl_plant *pl, const Vec6 &s, double delta, double *vy_e, double *r_e,
               double *w, double *vy_k, double *r_k)
{
    const double L = pl->p.cg_to_front_m + pl->p.cg_to_rear_m;
    const double u = s(3);
    *r_k = u * std::tan(delta) / L;
    *vy_k = *r_k * pl->p.cg_to_rear_m;
    *w = smoothstep((u - kBlendLo_m_s) / (kBlendHi_m_s - kBlendLo_m_s));
    *vy_e = *w * s(4) + (1.0 - *w) * *vy_k;
    *r_e = *w * s(5) + (1.0 - *w) * *r_k;
}

Vec6 deriv_dyn(const ctl_plant *pl, const Vec6 &s, double delta, const forces &f)
{
    const ctl_vehicle_params &p = pl->p;
    const double m = p.mass_kg, jz = p.yaw_inertia_kg_m2, df = p.cg_to_front_m, dr = p.cg_to_rear_m,
                 L = df + dr;
    const double psi = s(2), u = s(3), vy = s(4), r = s(5);
    double vy_e, r_e, w, vy_k, r_k;
    effective(pl, s, delta, &vy_e, &r_e, &w, &vy_k, &r_k);

    const double scale = resist_scale(p, u, f);
    const double res_b = f.fb * scale, res_r = p.rolling_resist_n * scale;
    const double share_f = dr / L; // brake split by static axle load
    const double fxf = -res_b * share_f;
    const double fxr = f.fd - res_b * (1.0 - share_f) - res_r;

    const double cd = std::cos(delta), sd = std::sin(delta);
    double du_dyn = 0.0, dvy_dyn = 0.0, dr_dyn = 0.0;
    if (w > 0.0) {
        const double g = ctl_detail::kGravity_m_s2;
        const double fzf = m * g * dr / L, fzr = m * g * df / L;
        const double fmf = p.tire_mu * fzf, fmr = p.tire_mu * fzr;
        const double us = u > 0.05 ? u : 0.05;
        const double af = std::atan2(vy + df * r, us) - delta;
        const double ar = std::atan2(vy - dr * r, us);
        const double fyf = -fmf * std::tanh(p.cornering_front_n_rad * af / fmf);
        const double fyr = -fmr * std::tanh(p.cornering_rear_n_rad * ar / fmr);
        du_dyn = (fxr + fxf * cd - fyf * sd) / m + vy * r;
        dvy_dyn = (fyr + fxf * sd + fyf * cd) / m - u * r;
        dr_dyn = (df * (fyf * cd + fxf * sd) - dr * fyr) / jz;
    }
    const double du_kin = (fxr + fxf * cd) / m;
    Vec6 d;
    d(0) = u * std::cos(psi) - vy_e * std::sin(psi);
    d(1) = u * std::sin(psi) + vy_e * std::cos(psi);
    d(2) = r_e;
    d(3) = w * du_dyn + (1.0 - w) * du_kin;
    d(4) = w * dvy_dyn + (1.0 - w) * (vy_k - vy) / kRelax_s;
    d(5) = w * dr_dyn + (1.0 - w) * (r_k - r) / kRelax_s;
    return d;
}

Vec6 deriv_kin(const ctl_plant *pl, const Vec6 &s, double delta, const forces &f)
{
    const ctl_vehicle_params &p = pl->p;
    const double psi = s(2), u = s(3);
    const double scale = resist_scale(p, u, f);
    const double vf = u / std::cos(delta);
    Vec6 d;
    d(0) = vf * std::cos(psi + delta);
    d(1) = vf * std::sin(psi + delta);
    d(2) = vf * std::sin(delta) / p.kin_length_m;
    d(3) = (f.fd - (f.fb + p.rolling_resist_n) * scale) / p.mass_kg;
    d(4) = 0.0;
    d(5) = 0.0;
    return d;
}

Vec6 deriv(const ctl_plant *pl, const Vec6 &s, double delta, const forces &f)
{
    return pl->kind == CTL_PLANT_DYNAMIC ? deriv_dyn(pl, s, delta, f) : deriv_kin(pl, s, delta, f);
}

// Exact update of the steering drive over h: first-order lag toward cmd with
// the rate clamped to +-rate.
double steer_update(double delta, double cmd, double lag, double rate, double h)
{
    const double e = cmd - delta;
    const double ae = std::fabs(e), sg = e >= 0.0 ? 1.0 : -1.0;
    if (lag <= 0.0) {
        const double step = rate * h;
        return ae <= step ? cmd : delta + sg * step;
    }
    double t_rl = 0.0; // time spent at the rate limit
    double e_now = ae;
    if (ae > rate * lag) {
        t_rl = (ae - rate * lag) / rate;
        if (t_rl >= h)
            return delta + sg * rate * h;
        e_now = rate * lag;
    }
    const double e_end = e_now * std::exp(-(h - t_rl) / lag);
    return cmd - sg * e_end;
}

double lag_update(double x, double target, double lag, double h)
{
    if (lag <= 0.0)
        return target;
    return target + (x - target) * std::exp(-h / lag);
}

// Command acting at time tau (after the delay); drops entries it passed.
double delayed_cmd(ctl_plant *pl, double tau)
{
    const double due = tau - pl->p.steer_delay_s + 1e-9;
    while (pl->dl_count > 0) {
        const size_t i = pl->dl_head;
        if (pl->dl_t[i] > due)
            break;
        pl->dl_active = pl->dl_v[i];
        pl->dl_head = (pl->dl_head + 1) % kDelaySlots;
        pl->dl_count--;
    }
    return pl->dl_active;
}

void delay_push(ctl_plant *pl, double t, double v)
{
    if (pl->dl_count == kDelaySlots) { // full: the oldest becomes active now
        pl->dl_active = pl->dl_v[pl->dl_head];
        pl->dl_head = (pl->dl_head + 1) % kDelaySlots;
        pl->dl_count--;
    }
    const size_t i = (pl->dl_head + pl->dl_count) % kDelaySlots;
    pl->dl_t[i] = t;
    pl->dl_v[i] = v;
    pl->dl_count++;
}

} // namespace

extern "C" dbw_status_t ctl_plant_create(const struct ctl_vehicle_params *p,
                                         enum ctl_plant_kind kind, struct ctl_plant **out,
                                         struct dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "plant: out is NULL");
    *out = nullptr;
    dbw_status_t st = ctl_vehicle_validate(p, err);
    if (st != DBW_OK)
        return st;
    const long long k = ctl_detail::enum_raw(kind); // any int from C
    if (k != CTL_PLANT_KINEMATIC && k != CTL_PLANT_DYNAMIC)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "plant: unknown kind %lld", k);
    void *mem = std::malloc(sizeof(ctl_plant));
    double *dl = static_cast<double *>(std::malloc(sizeof(double) * 2 * kDelaySlots));
    if (!mem || !dl) {
        std::free(mem);
        std::free(dl);
        return dbw_error_set(err, DBW_E_NOMEM, "plant: no memory");
    }
    ctl_plant *pl = new (mem) ctl_plant;
    pl->p = *p;
    pl->kind = kind;
    pl->dl_t = dl;
    pl->dl_v = dl + kDelaySlots;
    ctl_pose origin{0.0, 0.0, 0.0};
    ctl_plant_reset(pl, &origin, 0.0);
    *out = pl;
    return DBW_OK;
}

extern "C" void ctl_plant_destroy(struct ctl_plant *plant)
{
    if (!plant)
        return;
    std::free(plant->dl_t);
    plant->~ctl_plant();
    std::free(plant);
}

extern "C" dbw_status_t ctl_plant_reset(struct ctl_plant *pl, const struct ctl_pose *pose,
                                        double speed_m_s)
{
    if (!pl || !pose || !is_fin(pose->x_m) || !is_fin(pose->y_m) || !is_fin(pose->theta_rad) ||
        !is_fin(speed_m_s))
        return DBW_E_INVALID_ARG;
    if (speed_m_s < 0.0)
        return DBW_E_RANGE;
    const double df = pl->p.cg_to_front_m;
    pl->x.setZero();
    if (pl->kind == CTL_PLANT_DYNAMIC) {
        pl->x(0) = pose->x_m - df * std::cos(pose->theta_rad);
        pl->x(1) = pose->y_m - df * std::sin(pose->theta_rad);
    } else {
        pl->x(0) = pose->x_m;
        pl->x(1) = pose->y_m;
    }
    pl->x(2) = pose->theta_rad;
    pl->x(3) = speed_m_s;
    pl->t = 0.0;
    pl->delta = pl->delta_rate = pl->cmd_delayed = 0.0;
    pl->fd = speed_m_s > 0.0 ? pl->p.rolling_resist_n : 0.0;
    pl->fb = 0.0;
    pl->ax = pl->ay = 0.0;
    pl->dl_head = pl->dl_count = 0;
    pl->dl_active = 0.0;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_plant_step(struct ctl_plant *pl, double steer_cmd_rad, double throttle,
                                       double brake, double dt_s)
{
    if (!pl || !is_fin(steer_cmd_rad) || !is_fin(throttle) || !is_fin(brake) || !is_fin(dt_s))
        return DBW_E_INVALID_ARG;
    if (throttle < 0.0 || throttle > 1.0 || brake < 0.0 || brake > 1.0 || !(dt_s > 0.0) ||
        dt_s > 1.0)
        return DBW_E_RANGE;
    const ctl_vehicle_params &p = pl->p;
    delay_push(pl, pl->t, steer_cmd_rad);
    const int nsub = (int)std::ceil(dt_s / kSubStepMax_s - 1e-9);
    const double h = dt_s / (nsub < 1 ? 1 : nsub);
    const double fd_cmd = throttle * p.drive_force_max_n, fb_cmd = brake * p.brake_force_max_n;
    Vec6 x = pl->x;
    double delta = pl->delta, fd = pl->fd, fb = pl->fb, t = pl->t, cmd = pl->cmd_delayed;
    double delta_rate = pl->delta_rate;
    Vec6 dlast = Vec6::Zero();
    for (int k = 0; k < (nsub < 1 ? 1 : nsub); k++) {
        cmd = clamp(delayed_cmd(pl, t), -p.steer_max_rad, p.steer_max_rad);
        const double d0 = delta;
        const double d1 = clamp(steer_update(d0, cmd, p.steer_lag_s, p.steer_rate_max_rad_s, h),
                                -p.steer_max_rad, p.steer_max_rad);
        const forces f0{fd, fb};
        fd = lag_update(fd, fd_cmd, p.traction_lag_s, h);
        fb = lag_update(fb, fb_cmd, p.traction_lag_s, h);
        const forces f1{fd, fb};
        const forces fm{0.5 * (f0.fd + f1.fd), 0.5 * (f0.fb + f1.fb)};
        const double dm = 0.5 * (d0 + d1);
        const Vec6 k1 = deriv(pl, x, d0, f0);
        const Vec6 k2 = deriv(pl, x + 0.5 * h * k1, dm, fm);
        const Vec6 k3 = deriv(pl, x + 0.5 * h * k2, dm, fm);
        const Vec6 k4 = deriv(pl, x + h * k3, d1, f1);
        x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        dlast = (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
        if (x(3) < 0.0)
            x(3) = 0.0;
        if (x(3) <= kStick_m_s && fd <= fb + p.rolling_resist_n) {
            x(3) = 0.0;
            x(4) = 0.0;
            x(5) = 0.0;
            dlast(3) = 0.0;
        }
        delta_rate = (d1 - d0) / h;
        delta = d1;
        t += h;
    }
    for (int i = 0; i < 6; i++)
        if (!is_fin(x(i)))
            return DBW_E_NUMERIC;
    pl->x = x;
    pl->delta = delta;
    pl->delta_rate = delta_rate;
    pl->cmd_delayed = cmd;
    pl->fd = fd;
    pl->fb = fb;
    pl->t = t;
    pl->ax = dlast(3);
    if (pl->kind == CTL_PLANT_DYNAMIC) {
        double vy_e, r_e, w, vy_k, r_k;
        effective(pl, x, delta, &vy_e, &r_e, &w, &vy_k, &r_k);
        // lateral acceleration of the CM: vy' + u r (weighted as in the model)
        pl->ay = w * dlast(4) + (1.0 - w) * (vy_k - x(4)) / kRelax_s + x(3) * r_e;
        (void)w;
    } else {
        const double r = x(3) * std::tan(delta) / p.kin_length_m;
        pl->ay = x(3) * r;
    }
    if (!is_fin(pl->ay) || !is_fin(pl->ax))
        return DBW_E_NUMERIC;
    return DBW_OK;
}

extern "C" void ctl_plant_state(const struct ctl_plant *pl, struct ctl_plant_state *o)
{
    const ctl_vehicle_params &p = pl->p;
    const double df = p.cg_to_front_m, dr = p.cg_to_rear_m;
    const double psi = pl->x(2), u = pl->x(3), delta = pl->delta;
    std::memset(o, 0, sizeof *o);
    o->t_s = pl->t;
    o->theta_rad = psi;
    o->speed_m_s = u;
    double vy, r;
    if (pl->kind == CTL_PLANT_DYNAMIC) {
        double w, vy_k, r_k;
        effective(pl, pl->x, delta, &vy, &r, &w, &vy_k, &r_k);
        o->cg_x_m = pl->x(0);
        o->cg_y_m = pl->x(1);
        o->x_m = pl->x(0) + df * std::cos(psi);
        o->y_m = pl->x(1) + df * std::sin(psi);
        o->vf_m_s = std::hypot(u, vy + df * r);
    } else {
        r = u * std::tan(delta) / p.kin_length_m;
        vy = u * std::tan(delta) - r * df; // CM is df behind the guiding point
        (void)dr;
        o->x_m = pl->x(0);
        o->y_m = pl->x(1);
        o->cg_x_m = pl->x(0) - df * std::cos(psi);
        o->cg_y_m = pl->x(1) - df * std::sin(psi);
        o->vf_m_s = u / std::cos(delta);
    }
    o->lat_vel_m_s = vy;
    o->yaw_rate_rad_s = r;
    o->beta_rad = u > 0.01 ? std::atan2(vy, u) : 0.0;
    o->accel_m_s2 = pl->ax;
    o->lat_accel_m_s2 = pl->ay;
    o->steer_rad = delta;
    o->steer_rate_rad_s = pl->delta_rate;
    o->steer_cmd_delayed_rad = pl->cmd_delayed;
    o->drive_force_n = pl->fd;
    o->brake_force_n = pl->fb;
}

extern "C" enum ctl_plant_kind ctl_plant_kind_of(const struct ctl_plant *plant)
{
    return plant->kind;
}

extern "C" const struct ctl_vehicle_params *ctl_plant_params(const struct ctl_plant *plant)
{
    return &plant->p;
}
