// ctl_models.cpp: the paper's models (1), (5)/(6), (9), (10), (15)/(16),
// (7)/(8), (22) and the vehicle parameter check. Pure functions, no
// allocation, no exceptions.
#include "control/ctl.h"

#include <Eigen/Dense>
#include <cmath>

#include "control/ctl_internal.hpp"

using ctl_detail::is_fin;

namespace
{

struct field_rule {
    const char *name;
    double ctl_vehicle_params::*ptr;
    double lo; // inclusive unless lo_open
    bool lo_open;
    double hi; // inclusive
};

// Ranges: physical sign first, then a generous plausibility bound so that a
// unit slip (grams for kilograms, degrees for radians) is caught.
const field_rule kRules[] = {
    {"mass_kg", &ctl_vehicle_params::mass_kg, 0.0, true, 1e5},
    {"yaw_inertia_kg_m2", &ctl_vehicle_params::yaw_inertia_kg_m2, 0.0, true, 1e6},
    {"cg_to_front_m", &ctl_vehicle_params::cg_to_front_m, 0.0, true, 20.0},
    {"cg_to_rear_m", &ctl_vehicle_params::cg_to_rear_m, 0.0, true, 20.0},
    {"cornering_front_n_rad", &ctl_vehicle_params::cornering_front_n_rad, 0.0, true, 1e7},
    {"cornering_rear_n_rad", &ctl_vehicle_params::cornering_rear_n_rad, 0.0, true, 1e7},
    {"kin_length_m", &ctl_vehicle_params::kin_length_m, 0.0, true, 60.0},
    {"tire_mu", &ctl_vehicle_params::tire_mu, 0.0, true, 2.0},
    {"steer_max_rad", &ctl_vehicle_params::steer_max_rad, 0.0, true, 1.2},
    {"steer_rate_max_rad_s", &ctl_vehicle_params::steer_rate_max_rad_s, 0.0, true, 20.0},
    {"steer_lag_s", &ctl_vehicle_params::steer_lag_s, 0.0, false, 10.0},
    {"steer_delay_s", &ctl_vehicle_params::steer_delay_s, 0.0, false, 1.0},
    {"speed_max_m_s", &ctl_vehicle_params::speed_max_m_s, 0.0, true, 100.0},
    {"accel_max_m_s2", &ctl_vehicle_params::accel_max_m_s2, 0.0, true, 20.0},
    {"decel_max_m_s2", &ctl_vehicle_params::decel_max_m_s2, 0.0, true, 20.0},
    {"jerk_max_m_s3", &ctl_vehicle_params::jerk_max_m_s3, 0.0, true, 100.0},
    {"drive_force_max_n", &ctl_vehicle_params::drive_force_max_n, 0.0, true, 1e6},
    {"brake_force_max_n", &ctl_vehicle_params::brake_force_max_n, 0.0, true, 1e6},
    {"traction_lag_s", &ctl_vehicle_params::traction_lag_s, 0.0, false, 10.0},
    {"rolling_resist_n", &ctl_vehicle_params::rolling_resist_n, 0.0, false, 1e5},
};

double kin_len(const ctl_vehicle_params *p)
{
    return p->kin_length_m;
}

} // namespace

extern "C" dbw_status_t ctl_vehicle_validate(const struct ctl_vehicle_params *p,
                                             struct dbw_error *err)
{
    if (!p)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "vehicle params: NULL");
    for (const field_rule &r : kRules) {
        double v = p->*(r.ptr);
        if (!is_fin(v))
            return dbw_error_set(err, DBW_E_RANGE, "%s = %g is not finite", r.name, v);
        bool lo_bad = r.lo_open ? !(v > r.lo) : !(v >= r.lo);
        if (lo_bad)
            return dbw_error_set(err, DBW_E_RANGE, "%s = %g must be %s %g", r.name, v,
                                 r.lo_open ? ">" : ">=", r.lo);
        if (v > r.hi)
            return dbw_error_set(err, DBW_E_RANGE, "%s = %g must be <= %g", r.name, v, r.hi);
    }
    double wb = p->cg_to_front_m + p->cg_to_rear_m;
    if (p->kin_length_m < 0.2 * wb || p->kin_length_m > 3.0 * wb)
        return dbw_error_set(err, DBW_E_RANGE, "kin_length_m = %g outside [0.2, 3] x wheelbase %g",
                             p->kin_length_m, wb);
    if (p->rolling_resist_n >= p->drive_force_max_n)
        return dbw_error_set(err, DBW_E_RANGE,
                             "rolling_resist_n = %g must be < drive_force_max_n = %g",
                             p->rolling_resist_n, p->drive_force_max_n);
    return DBW_OK;
}

extern "C" double ctl_vmax_m_s(const struct ctl_vehicle_params *p)
{
    const double df = p->cg_to_front_m, dr = p->cg_to_rear_m;
    return std::sqrt(p->cornering_rear_n_rad * dr * (dr + df) / (df * p->mass_kg));
}

extern "C" double ctl_ks_beta(const struct ctl_vehicle_params *p, double v_m_s)
{
    const double df = p->cg_to_front_m, dr = p->cg_to_rear_m;
    const double cf = p->cornering_front_n_rad, cr = p->cornering_rear_n_rad;
    const double m = p->mass_kg, v2 = v_m_s * v_m_s;
    const double num = cr * cf * dr * (dr + df) - cf * df * m * v2;
    const double den = cr * cf * (dr + df) * (dr + df) + m * v2 * (cr * dr - cf * df);
    return num / den;
}

extern "C" void ctl_kin_deriv(const struct ctl_vehicle_params *p, const struct ctl_pose *s,
                              double vf_m_s, double delta_rad, struct ctl_pose *dot)
{
    const double phi = s->theta_rad + delta_rad;
    dot->x_m = vf_m_s * std::cos(phi);
    dot->y_m = vf_m_s * std::sin(phi);
    dot->theta_rad = vf_m_s / kin_len(p) * std::sin(delta_rad);
}

extern "C" void ctl_kin_step(const struct ctl_vehicle_params *p, const struct ctl_pose *s,
                             double vf_m_s, double delta_rad, double dt_s, struct ctl_pose *out)
{
    // theta' = w is constant, so the guiding point moves on a circle with its
    // velocity direction phi = theta + delta + w t.
    const double w = vf_m_s / kin_len(p) * std::sin(delta_rad);
    const double phi0 = s->theta_rad + delta_rad;
    const double wt = w * dt_s;
    const double sc = ctl_detail::sinc(wt), cc = ctl_detail::cosc(wt);
    const double d = vf_m_s * dt_s;
    const double c0 = std::cos(phi0), s0 = std::sin(phi0);
    const double x = s->x_m + d * (c0 * sc - s0 * cc);
    const double y = s->y_m + d * (s0 * sc + c0 * cc);
    out->theta_rad = s->theta_rad + wt;
    out->x_m = x;
    out->y_m = y;
}

extern "C" void ctl_kin_step_rk4(const struct ctl_vehicle_params *p, const struct ctl_pose *s,
                                 double vf_m_s, double delta_rad, double dt_s, struct ctl_pose *out)
{
    using V3 = Eigen::Vector3d;
    auto f = [&](const V3 &x) {
        ctl_pose ps{x(0), x(1), x(2)}, d;
        ctl_kin_deriv(p, &ps, vf_m_s, delta_rad, &d);
        return V3(d.x_m, d.y_m, d.theta_rad);
    };
    const V3 x0(s->x_m, s->y_m, s->theta_rad);
    const V3 k1 = f(x0);
    const V3 k2 = f(x0 + 0.5 * dt_s * k1);
    const V3 k3 = f(x0 + 0.5 * dt_s * k2);
    const V3 k4 = f(x0 + dt_s * k3);
    const V3 x1 = x0 + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    out->x_m = x1(0);
    out->y_m = x1(1);
    out->theta_rad = x1(2);
}

extern "C" void ctl_local_deriv(const struct ctl_vehicle_params *p, double vf_m_s, double delta_rad,
                                struct ctl_pose *dot)
{
    dot->x_m = vf_m_s * std::cos(delta_rad);
    dot->y_m = vf_m_s * std::sin(delta_rad);
    dot->theta_rad = vf_m_s / kin_len(p) * std::sin(delta_rad);
}

extern "C" void ctl_local_step(const struct ctl_vehicle_params *p, const struct ctl_pose *s,
                               double vf_m_s, double delta_rad, double T_s, struct ctl_pose *out)
{
    const double vt = vf_m_s * T_s;
    const double x = s->x_m + vt;
    const double y = s->y_m + vt * delta_rad;
    const double th = s->theta_rad + vt / kin_len(p) * delta_rad;
    out->x_m = x;
    out->y_m = y;
    out->theta_rad = th;
}

extern "C" void ctl_error_model(const struct ctl_vehicle_params *p, double vf_m_s, double T_s,
                                double theta_r_rad, double delta_r_rad, double A[9], double B[3])
{
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Am(A);
    Eigen::Map<Eigen::Vector3d> Bm(B);
    const double vt = vf_m_s * T_s;
    const double sn = std::sin(theta_r_rad + delta_r_rad), cs = std::cos(theta_r_rad + delta_r_rad);
    Am.setIdentity();
    Am(0, 2) = -vt * sn;
    Am(1, 2) = vt * cs;
    Bm << -vt * sn, vt * cs, vt / kin_len(p) * std::cos(delta_r_rad);
}

extern "C" dbw_status_t ctl_tf22_compute(const struct ctl_vehicle_params *p, double v_m_s,
                                         double fxf_n, struct ctl_tf22 *tf)
{
    if (!p || !tf)
        return DBW_E_INVALID_ARG;
    if (!(v_m_s > 0.0) || !is_fin(v_m_s) || !is_fin(fxf_n))
        return DBW_E_RANGE;
    const double df = p->cg_to_front_m, dr = p->cg_to_rear_m;
    const double cf = p->cornering_front_n_rad, cr = p->cornering_rear_n_rad;
    const double m = p->mass_kg, jz = p->yaw_inertia_kg_m2, v = v_m_s;
    ctl_tf22 t;
    t.a = (cr + cf) / (m * v);
    t.b = (cr * dr - cf * df) / (m * v * v) - 1.0;
    t.c = (cr * dr - cf * df) / jz;
    t.d = (cr * dr * dr + cf * df * df) / (jz * v);
    t.e = (cf + fxf_n) / (m * v);
    t.f = df * (cf + fxf_n) / jz;
    t.den[0] = 1.0;
    t.den[1] = t.a + t.d;
    t.den[2] = t.a * t.d - t.b * t.c;
    t.num_beta[0] = t.e;
    t.num_beta[1] = t.d * t.e + t.b * t.f;
    t.num_yaw[0] = t.f;
    t.num_yaw[1] = t.a * t.f + t.c * t.e;
    const double all[] = {t.a, t.b,      t.c,      t.d,           t.e,
                          t.f, t.den[1], t.den[2], t.num_beta[1], t.num_yaw[1]};
    for (double x : all)
        if (!is_fin(x))
            return DBW_E_NUMERIC;
    *tf = t;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_dyn_matrices(const struct ctl_vehicle_params *p, double v_m_s,
                                         double fxf_n, double Ac[4], double Bc[2])
{
    if (!Ac || !Bc)
        return DBW_E_INVALID_ARG;
    ctl_tf22 t;
    dbw_status_t st = ctl_tf22_compute(p, v_m_s, fxf_n, &t);
    if (st != DBW_OK)
        return st;
    Ac[0] = -t.a;
    Ac[1] = t.b;
    Ac[2] = t.c;
    Ac[3] = -t.d;
    Bc[0] = t.e;
    Bc[1] = t.f;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_dyn_deriv(const struct ctl_vehicle_params *p, double v_m_s,
                                      double fxf_n, double beta_rad, double yaw_rate_rad_s,
                                      double delta_rad, double *beta_dot_rad_s,
                                      double *yaw_acc_rad_s2)
{
    if (!beta_dot_rad_s || !yaw_acc_rad_s2)
        return DBW_E_INVALID_ARG;
    if (!is_fin(beta_rad) || !is_fin(yaw_rate_rad_s) || !is_fin(delta_rad))
        return DBW_E_INVALID_ARG;
    double Ac[4], Bc[2];
    dbw_status_t st = ctl_dyn_matrices(p, v_m_s, fxf_n, Ac, Bc);
    if (st != DBW_OK)
        return st;
    // (7)/(8) written out: the traction force enters as Fxf delta (small angle).
    const double bd = Ac[0] * beta_rad + Ac[1] * yaw_rate_rad_s + Bc[0] * delta_rad;
    const double rd = Ac[2] * beta_rad + Ac[3] * yaw_rate_rad_s + Bc[1] * delta_rad;
    if (!is_fin(bd) || !is_fin(rd))
        return DBW_E_NUMERIC;
    *beta_dot_rad_s = bd;
    *yaw_acc_rad_s2 = rd;
    return DBW_OK;
}
