/* ctl_pmpc.cpp: the path-frame predictive controller (controller = mpc), see
 * ctl.h "path-frame predictive controller". Not the paper's LGPC: the error
 * dynamics of model (1) about the path, linearised along a nominal
 * trajectory each sample (the previous plan shifted and rolled out through
 * the nonlinear model), with the curvature feedforward sin(delta_ff) =
 * L kappa, the steering drive's delay and lag in the model, and the drive's
 * limits as QP constraints (ctl_qp.cpp). Decision: the command increments
 * du(k .. k+nu-1) (as the LGPC's QP: box on du, cumulative-sum rows on
 * |u|). Everything is preallocated in ctl_pmpc_create. */
#include <cmath>
#include <cstring>
#include <new>

#include "control/ctl_internal.hpp"
#include "control/ctl_qp.hpp"

namespace
{

using ctl::MatN;
using ctl::NMAX;
using ctl_detail::clamp;

constexpr double kDmin = 0.2;       /* floor of 1 - kappa e_y (inside the centre of curvature) */
constexpr double kSubstep_s = 0.01; /* integration step of the delay prediction */

bool fin(double v)
{
    return std::isfinite(v);
}

/* The model of one interval of length T at speed v, curvature kappa held:
 * state x = [e_y, e_psi, d_a], command u (acting over the whole interval).
 * The steering follows the exact first-order lag, d_a(t) = u + (d_a - u)
 * exp(-t / lag); e_y, e_psi by the midpoint rule (RK2) with the steering at
 * the start and at the middle of the interval. *ds receives the arc length
 * travelled by the projection. */
struct Disc {
    double a = 0.0;      /* lag pole exp(-T / lag) (0: no lag) */
    double a_half = 0.0; /* exp(-T / (2 lag)) */
    double beta = 0.0;   /* weight of d_a in the interval's mean steering */
};

Disc disc_of(double lag_s, double T, int drive_model)
{
    Disc d;
    if (drive_model && lag_s > 0.0) {
        d.a = std::exp(-T / lag_s);
        d.a_half = std::exp(-0.5 * T / lag_s);
        d.beta = lag_s / T * (1.0 - d.a);
    }
    return d;
}

/* continuous path-frame kinematics: [e_y', e_psi', s'] */
inline void deriv(double L, double v, double kap, double ey, double ep, double d, double *dy,
                  double *dp, double *dsdt)
{
    double D = 1.0 - kap * ey;
    if (D < kDmin)
        D = kDmin;
    const double phi = ep + d;
    const double sd = v * std::cos(phi) / D;
    *dy = v * std::sin(phi);
    *dp = v * std::sin(d) / L - kap * sd;
    *dsdt = sd;
}

void f_step(const Disc &dc, double L, double v, double kap, double T, const double x[3], double u,
            double out[3], double *ds)
{
    const double d0 = dc.a > 0.0 ? x[2] : u;
    const double dmid = u + (x[2] - u) * dc.a_half;
    double k1y, k1p, k1s, k2y, k2p, k2s;
    deriv(L, v, kap, x[0], x[1], d0, &k1y, &k1p, &k1s);
    deriv(L, v, kap, x[0] + 0.5 * T * k1y, x[1] + 0.5 * T * k1p, dmid, &k2y, &k2p, &k2s);
    out[0] = x[0] + T * k2y;
    out[1] = x[1] + T * k2p;
    out[2] = dc.a * x[2] + (1.0 - dc.a) * u;
    if (ds)
        *ds = T * k2s;
}

/* Jacobians of f_step at (x, u) by central differences: A (3x3 row-major),
 * B (3). The d_a row is exact (linear). */
void f_jac(const Disc &dc, double L, double v, double kap, double T, const double x[3], double u,
           double A[9], double B[3])
{
    constexpr double h = 1e-6;
    double xp[3], xm[3], fp[3], fm[3];
    for (int c = 0; c < 4; c++) {
        double up = u, um = u;
        for (int r = 0; r < 3; r++)
            xp[r] = xm[r] = x[r];
        if (c < 3) {
            xp[c] += h;
            xm[c] -= h;
        } else {
            up += h;
            um -= h;
        }
        f_step(dc, L, v, kap, T, xp, up, fp, nullptr);
        f_step(dc, L, v, kap, T, xm, um, fm, nullptr);
        for (int r = 0; r < 2; r++) {
            const double dv = (fp[r] - fm[r]) / (2.0 * h);
            if (c < 3)
                A[3 * r + c] = dv;
            else
                B[r] = dv;
        }
    }
    A[6] = 0.0;
    A[7] = 0.0;
    A[8] = dc.a;
    B[2] = 1.0 - dc.a;
}

double ff_of(double L, double kap, double smax)
{
    const double s = clamp(L * kap, -std::sin(smax), std::sin(smax));
    return std::asin(s);
}

} // namespace

struct ctl_pmpc {
    ctl_pmpc_config cfg{};
    ctl::QpSolver qp;
    double u_prev = 0.0;          /* last command */
    double da_model = 0.0;        /* modelled actual steering now (no measurement) */
    double ring[CTL_DELAY_MAX]{}; /* ring[i] = u(k-1-i): commands sent, newest first */
    int ring_n = 0;               /* entries that the delay can still reach */
    double plan[NMAX]{};          /* previous plan, one per plan_T */
    int plan_n = 0;
    double plan_T = 0.0;
    /* scratch of one step */
    double ubar[NMAX]{}, xbar[NMAX + 1][3]{}, sbar[NMAX + 1]{}, kap[NMAX]{}, uff[NMAX]{};
    double A[NMAX][9]{}, B[NMAX][3]{}, cv[NMAX][3]{};
    double S[3][NMAX]{};           /* d x_j / d du */
    double S2h[NMAX + 1][NMAX]{};  /* d d_a(j) / d du per step (rate_on_actual) */
    double f2h[NMAX + 1]{};        /* d_a(j) at du = 0 */
    double Ad[ctl::MMAX * NMAX]{}; /* dense rows (rate_on_actual) */
    double f[3]{};
    MatN H, J0;
    double g[NMAX]{}, lb[NMAX]{}, ub[NMAX]{}, lbA[ctl::MMAX]{}, ubA[ctl::MMAX]{}, du[NMAX]{};
};

namespace
{

/* Command acting tau seconds from now (tau < delay): sent m = ceil((delay -
 * tau) / period) steps ago. */
double acting(const ctl_pmpc *c, double tau)
{
    const double d = c->cfg.steer_delay_s, P = c->cfg.period_s;
    int m = (int)std::ceil((d - tau) / P - 1e-9);
    if (m < 1)
        m = 1;
    if (m > c->ring_n)
        m = c->ring_n;
    return c->ring[m - 1];
}

/* Advance the nonlinear path-frame state z = [e_y, e_psi, d_a, s] over the
 * delay with the commands in flight (sub-steps of at most kSubstep_s, exact
 * lag per sub-step, kappa at the current s). */
void predict_delay(const ctl_pmpc *c, const ctl_path *path, double v, double z[4], uint64_t *fl)
{
    const double d = c->cfg.steer_delay_s;
    if (d <= 0.0)
        return;
    int n = (int)std::ceil(d / kSubstep_s - 1e-9);
    if (n < 1)
        n = 1;
    const double h = d / n;
    const Disc dc = disc_of(c->cfg.steer_lag_s, h, 1);
    for (int i = 0; i < n; i++) {
        const double u = acting(c, (i + 0.5) * h);
        ctl_path_point pt;
        ctl_path_point_at(path, z[3], &pt);
        double x[3] = {z[0], z[1], z[2]}, xn[3], ds;
        f_step(dc, c->cfg.length_m, v, pt.curvature_1_m, h, x, u, xn, &ds);
        z[0] = xn[0];
        z[1] = xn[1];
        z[2] = xn[2];
        z[3] += ds;
    }
    *fl += (uint64_t)n * 40u;
}

/* Roll the nominal trajectory from x0, s0 with ubar and linearise about it. */
void linearise(ctl_pmpc *c, const ctl_path *path, double v, double T, const Disc &dc,
               const double x0[3], double s0, uint64_t *fl)
{
    const ctl_pmpc_config &g = c->cfg;
    const int n2 = g.n2;
    c->xbar[0][0] = x0[0];
    c->xbar[0][1] = x0[1];
    c->xbar[0][2] = x0[2];
    c->sbar[0] = s0;
    for (int j = 0; j < n2; j++) {
        ctl_path_point pt;
        /* kappa of the interval at its middle (nominal s) */
        ctl_path_point_at(path, c->sbar[j], &pt);
        double k0 = pt.curvature_1_m, ds;
        double xn[3];
        f_step(dc, g.length_m, v, k0, T, c->xbar[j], c->ubar[j], xn, &ds);
        ctl_path_point_at(path, c->sbar[j] + 0.5 * ds, &pt);
        const double kap = pt.curvature_1_m;
        c->kap[j] = kap;
        c->uff[j] = ff_of(g.length_m, kap, g.steer_max_rad);
        f_step(dc, g.length_m, v, kap, T, c->xbar[j], c->ubar[j], c->xbar[j + 1], &ds);
        c->sbar[j + 1] = c->sbar[j] + ds;
        f_jac(dc, g.length_m, v, kap, T, c->xbar[j], c->ubar[j], c->A[j], c->B[j]);
        for (int r = 0; r < 3; r++) {
            const double *Ar = c->A[j] + 3 * r;
            c->cv[j][r] = c->xbar[j + 1][r] -
                          (Ar[0] * c->xbar[j][0] + Ar[1] * c->xbar[j][1] + Ar[2] * c->xbar[j][2]) -
                          c->B[j][r] * c->ubar[j];
        }
    }
    *fl += (uint64_t)n2 * 330u; /* 9 model steps of ~35 operations each */
}

/* Condense and solve the QP for the current linearisation. x0 = the state at
 * the start of the horizon. Fills c->du. */
dbw_status_t solve_qp(ctl_pmpc *c, double T, double v, const double x0[3], ctl_qp_info *info,
                      uint64_t *fl, dbw_error *err)
{
    const ctl_pmpc_config &g = c->cfg;
    const int n2 = g.n2, nu = g.nu;
    c->H.setZero(nu, nu);
    double *Hd = c->H.data(); /* column-major, leading dimension nu (symmetric) */
    for (int i = 0; i < nu; i++) {
        c->g[i] = 0.0;
        c->S[0][i] = c->S[1][i] = c->S[2][i] = 0.0;
    }
    c->f[0] = x0[0];
    c->f[1] = x0[1];
    c->f[2] = x0[2];
    c->f2h[0] = x0[2];
    const double up = c->u_prev;
    /* weights per unit time: the configured ones hold at T = sample_s; a
     * stretched T (horizon_m) scales the state and feedforward terms by
     * T / sample_s and the increments' by sample_s / T (a cost on the rate) */
    const double ts = T / g.sample_s;
    const double rff = g.r_ff * ts, rdu = g.r_du / ts;
    for (int j = 0; j < n2; j++) {
        const double *A = c->A[j], *B = c->B[j];
        const int jj = j < nu ? j : nu - 1;
        /* x_{j+1} = A x_j + B (up + sum_{i <= jj} du_i) + c_j */
        for (int i = 0; i < nu; i++) {
            const double s0 = c->S[0][i], s1 = c->S[1][i], s2 = c->S[2][i];
            const double add = i <= jj ? 1.0 : 0.0;
            c->S[0][i] = A[0] * s0 + A[1] * s1 + A[2] * s2 + B[0] * add;
            c->S[1][i] = A[3] * s0 + A[4] * s1 + A[5] * s2 + B[1] * add;
            c->S[2][i] = A[6] * s0 + A[7] * s1 + A[8] * s2 + B[2] * add;
        }
        const double f0 = c->f[0], f1 = c->f[1], f2 = c->f[2];
        c->f[0] = A[0] * f0 + A[1] * f1 + A[2] * f2 + B[0] * up + c->cv[j][0];
        c->f[1] = A[3] * f0 + A[4] * f1 + A[5] * f2 + B[1] * up + c->cv[j][1];
        c->f[2] = A[6] * f0 + A[7] * f1 + A[8] * f2 + B[2] * up + c->cv[j][2];
        c->f2h[j + 1] = c->f[2];
        for (int i = 0; i < nu; i++)
            c->S2h[j + 1][i] = c->S[2][i];
        const double w = j == n2 - 1 ? g.term_factor : 1.0;
        const double qy = g.q_y * w * ts, qp = g.q_psi * w * ts;
        const double ey = c->f[0], ep = c->f[1] + c->uff[j];
        for (int a = 0; a < nu; a++) {
            const double sa0 = c->S[0][a], sa1 = c->S[1][a];
            c->g[a] += qy * sa0 * ey + qp * sa1 * ep;
            double *col = Hd + (size_t)a * (size_t)nu;
            for (int b = a; b < nu; b++)
                col[b] += qy * sa0 * c->S[0][b] + qp * sa1 * c->S[1][b];
        }
        /* r_ff (u_j - uff_j)^2, u_j = up + sum_{i <= jj} du_i */
        if (rff > 0.0) {
            const double e = up - c->uff[j];
            for (int a = 0; a <= jj; a++) {
                c->g[a] += rff * e;
                double *col = Hd + (size_t)a * (size_t)nu;
                for (int b = a; b <= jj; b++)
                    col[b] += rff;
            }
        }
    }
    for (int a = 0; a < nu; a++) {
        Hd[(size_t)a * (size_t)nu + (size_t)a] += rdu;
        for (int b = a + 1; b < nu; b++) /* mirror the lower triangle into the upper */
            Hd[(size_t)b * (size_t)nu + (size_t)a] = Hd[(size_t)a * (size_t)nu + (size_t)b];
    }
    *fl += (uint64_t)n2 * (uint64_t)nu * (30u + 4u * (uint64_t)nu) + (uint64_t)n2 * 30u;

    const double step0 = g.steer_rate_max_rad_s * g.period_s;
    const double step = g.steer_rate_max_rad_s * T;
    /* |u| bound: the drive's, and the lateral acceleration of model (1),
     * v^2 sin(u) / L <= lat_accel_max (0: none); a command beyond it now
     * (the speed grew) is brought back at the rate limit, never refused */
    double smax = g.steer_max_rad;
    if (g.lat_accel_max_m_s2 > 0.0) {
        const double sa = g.lat_accel_max_m_s2 * g.length_m / (v * v);
        if (sa < 1.0 && std::asin(sa) < smax)
            smax = std::asin(sa);
    }
    double reach = std::fabs(up) < g.steer_max_rad ? std::fabs(up) : g.steer_max_rad;
    for (int i = 0; i < nu; i++) {
        c->lb[i] = -(i == 0 ? step0 : step);
        c->ub[i] = i == 0 ? step0 : step;
        reach -= i == 0 ? step0 : step;
        const double bound = reach > smax ? reach : smax;
        c->lbA[i] = -bound - up;
        c->ubA[i] = bound - up;
    }
    int m = nu;
    ctl::Rows rows = ctl::Rows::Cumsum;
    if (g.rate_on_actual && g.drive_model) {
        /* the rate limit on the modelled actual steering: |d_a(j+1) - d_a(j)|
         * <= rate T (rows nu .. nu + n2 - 1); the command moves freely
         * within |du| <= 2 steer_max (the box must be finite and two-sided) */
        rows = ctl::Rows::Dense;
        m = nu + n2;
        for (int i = 0; i < nu; i++) {
            c->lb[i] = -2.0 * g.steer_max_rad;
            c->ub[i] = 2.0 * g.steer_max_rad;
            double *row = c->Ad + (size_t)i * (size_t)nu;
            for (int b = 0; b < nu; b++)
                row[b] = b <= i ? 1.0 : 0.0;
        }
        for (int j = 0; j < n2; j++) {
            double *row = c->Ad + (size_t)(nu + j) * (size_t)nu;
            for (int b = 0; b < nu; b++)
                row[b] = c->S2h[j + 1][b] - c->S2h[j][b];
            const double f = c->f2h[j + 1] - c->f2h[j];
            c->lbA[nu + j] = -step - f;
            c->ubA[nu + j] = step - f;
        }
        *fl += (uint64_t)n2 * (uint64_t)nu;
    }
    if (!ctl::qp_factor(c->H, nu, c->J0, fl)) {
        info->status = DBW_E_NUMERIC;
        info->reason = CTL_QP_NOT_CONVEX;
        return dbw_error_set(err, DBW_E_NUMERIC, "pmpc: QP Hessian not positive definite");
    }
    ctl::QpIn q;
    q.n = nu;
    q.g = c->g;
    q.lb = c->lb;
    q.ub = c->ub;
    q.rows = rows;
    q.m = m;
    q.A = rows == ctl::Rows::Dense ? c->Ad : nullptr;
    q.lbA = c->lbA;
    q.ubA = c->ubA;
    c->qp.set_max_iter(g.qp_max_iter);
    dbw_status_t st = c->qp.solve(c->J0, q, c->du, nullptr, nullptr, info, err);
    *fl += info->flops;
    return st;
}

} // namespace

extern "C" {

void ctl_pmpc_config_default(ctl_pmpc_config *cfg, const ctl_vehicle_params *vp, double period_s)
{
    if (!cfg)
        return;
    std::memset(cfg, 0, sizeof *cfg);
    cfg->n2 = 50;
    cfg->nu = 25;
    cfg->sample_s = 0.1;
    cfg->horizon_m = 0.0;
    cfg->q_y = 1.0;
    cfg->q_psi = 1.5;
    cfg->term_factor = 1.0;
    cfg->r_ff = 0.3;
    cfg->r_du = 200.0;
    cfg->iterations = 1;
    cfg->drive_model = 1;
    cfg->rate_on_actual = 1;
    cfg->lat_accel_max_m_s2 = 5.0;
    cfg->length_m = vp ? vp->kin_length_m : 1.6;
    cfg->steer_max_rad = vp ? vp->steer_max_rad : 0.5;
    cfg->steer_rate_max_rad_s = vp ? vp->steer_rate_max_rad_s : 0.4;
    cfg->steer_lag_s = vp ? vp->steer_lag_s : 0.25;
    cfg->steer_delay_s = vp ? vp->steer_delay_s : 0.04;
    cfg->period_s = period_s;
    cfg->qp_max_iter = 0;
}

dbw_status_t ctl_pmpc_config_check(const ctl_pmpc_config *c, dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pmpc: NULL config");
    if (c->n2 < 1 || c->n2 > CTL_HORIZON_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: n2 = %d outside [1, %d]", c->n2,
                             CTL_HORIZON_MAX);
    if (c->nu < 1 || c->nu > c->n2)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: nu = %d outside [1, n2 = %d]", c->nu, c->n2);
    if (!fin(c->period_s) || !(c->period_s > 0.0) || c->period_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: period_s = %g outside (0, 1]", c->period_s);
    if (!fin(c->sample_s) || c->sample_s < c->period_s * (1.0 - 1e-9) || c->sample_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: sample_s = %g outside [period_s = %g, 1]",
                             c->sample_s, c->period_s);
    if (!fin(c->horizon_m) || c->horizon_m < 0.0 || c->horizon_m > 1000.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: horizon_m = %g outside [0, 1000]",
                             c->horizon_m);
    if (!fin(c->q_y) || c->q_y < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: q_y = %g must be finite and >= 0", c->q_y);
    if (!fin(c->q_psi) || c->q_psi < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: q_psi = %g must be finite and >= 0",
                             c->q_psi);
    if (c->q_y == 0.0 && c->q_psi == 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: q_y and q_psi are both 0 (nothing tracked)");
    if (!fin(c->term_factor) || c->term_factor < 1.0 || c->term_factor > 1e6)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: term_factor = %g outside [1, 1e6]",
                             c->term_factor);
    if (!fin(c->r_ff) || c->r_ff < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: r_ff = %g must be finite and >= 0", c->r_ff);
    if (!fin(c->r_du) || !(c->r_du > 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: r_du = %g must be > 0", c->r_du);
    if (c->iterations < 1 || c->iterations > 5)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: iterations = %d outside [1, 5]",
                             c->iterations);
    if (c->drive_model != 0 && c->drive_model != 1)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: drive_model = %d must be 0 or 1",
                             c->drive_model);
    if (!fin(c->length_m) || !(c->length_m > 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: length_m = %g must be > 0", c->length_m);
    if (!fin(c->steer_max_rad) || !(c->steer_max_rad > 0.0) || c->steer_max_rad > 1.5)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: steer_max_rad = %g outside (0, 1.5]",
                             c->steer_max_rad);
    if (!fin(c->steer_rate_max_rad_s) || !(c->steer_rate_max_rad_s > 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: steer_rate_max_rad_s = %g must be > 0",
                             c->steer_rate_max_rad_s);
    if (!fin(c->steer_lag_s) || c->steer_lag_s < 0.0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: steer_lag_s = %g must be >= 0",
                             c->steer_lag_s);
    if (!fin(c->steer_delay_s) || c->steer_delay_s < 0.0 ||
        c->steer_delay_s > CTL_DELAY_MAX * c->period_s)
        return dbw_error_set(err, DBW_E_RANGE,
                             "pmpc: steer_delay_s = %g outside [0, CTL_DELAY_MAX = %d periods]",
                             c->steer_delay_s, CTL_DELAY_MAX);
    if (!fin(c->lat_accel_max_m_s2) || c->lat_accel_max_m_s2 < 0.0)
        return dbw_error_set(err, DBW_E_RANGE,
                             "pmpc: lat_accel_max_m_s2 = %g must be finite and >= 0 (0: none)",
                             c->lat_accel_max_m_s2);
    if (c->rate_on_actual != 0 && c->rate_on_actual != 1)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: rate_on_actual = %d must be 0 or 1",
                             c->rate_on_actual);
    if (c->qp_max_iter < 0)
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: qp_max_iter = %d must be >= 0",
                             c->qp_max_iter);
    return DBW_OK;
}

dbw_status_t ctl_pmpc_create(const ctl_pmpc_config *cfg, ctl_pmpc **out, dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pmpc: out is NULL");
    *out = nullptr;
    dbw_status_t st = ctl_pmpc_config_check(cfg, err);
    if (st != DBW_OK)
        return st;
    ctl_pmpc *c = new (std::nothrow) ctl_pmpc();
    if (!c)
        return dbw_error_set(err, DBW_E_NOMEM, "pmpc: out of memory");
    c->cfg = *cfg;
    c->H.setZero(NMAX, NMAX);
    c->J0.setZero(NMAX, NMAX);
    ctl_pmpc_reset(c, 0.0);
    *out = c;
    return DBW_OK;
}

void ctl_pmpc_destroy(ctl_pmpc *c)
{
    delete c;
}

void ctl_pmpc_reset(ctl_pmpc *c, double steer_rad)
{
    if (!c)
        return;
    if (!fin(steer_rad))
        steer_rad = 0.0;
    steer_rad = clamp(steer_rad, -c->cfg.steer_max_rad, c->cfg.steer_max_rad);
    c->u_prev = steer_rad;
    c->da_model = steer_rad;
    for (int i = 0; i < CTL_DELAY_MAX; i++)
        c->ring[i] = steer_rad;
    int rn = (int)std::ceil(c->cfg.steer_delay_s / c->cfg.period_s - 1e-9) + 1;
    c->ring_n = rn < 1 ? 1 : (rn > CTL_DELAY_MAX ? CTL_DELAY_MAX : rn);
    c->plan_n = 0;
    c->plan_T = 0.0;
}

void ctl_pmpc_model_step(double length_m, double lag_s, double v_m_s, double kappa_1_m, double T_s,
                         const double x[3], double u_rad, double out[3])
{
    const Disc dc = disc_of(lag_s, T_s, 1);
    f_step(dc, length_m, v_m_s, kappa_1_m, T_s, x, u_rad, out, nullptr);
}

dbw_status_t ctl_pmpc_step(ctl_pmpc *c, const ctl_pmpc_input *in, ctl_pmpc_output *out,
                           dbw_error *err)
{
    if (!c || !in || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pmpc: NULL argument");
    out->steer_rad = c->u_prev;
    out->steer_ff_rad = 0.0;
    out->n_plan = 0;
    out->iterations = 0;
    out->flops = 0;
    std::memset(&out->qp, 0, sizeof out->qp);
    out->qp.status = DBW_E_STATE;
    if (!in->path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "pmpc: NULL path");
    if (!fin(in->s_m) || !fin(in->lateral_m) || !fin(in->heading_err_rad) || !fin(in->vf_m_s) ||
        (in->has_steer_measured && !fin(in->steer_measured_rad)))
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "pmpc: non-finite input (s %g, e_y %g, e_psi %g, v %g)", in->s_m,
                             in->lateral_m, in->heading_err_rad, in->vf_m_s);
    if (!(in->vf_m_s > 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "pmpc: vf_m_s = %g must be > 0", in->vf_m_s);
    const ctl_pmpc_config &g = c->cfg;
    const double v = in->vf_m_s;
    double T = g.sample_s;
    if (g.horizon_m > 0.0) {
        const double Th = g.horizon_m / (g.n2 * v);
        if (Th > T)
            T = Th > 1.0 ? 1.0 : Th;
    }
    const Disc dc = disc_of(g.steer_lag_s, T, g.drive_model);
    uint64_t fl = 0;

    /* the state when the next command starts acting */
    const double da_now = in->has_steer_measured ? in->steer_measured_rad : c->da_model;
    double z[4] = {in->lateral_m, in->heading_err_rad, g.drive_model ? da_now : c->u_prev, in->s_m};
    if (g.drive_model)
        predict_delay(c, in->path, v, z, &fl);
    const double x0[3] = {z[0], z[1], z[2]};

    /* nominal: the previous plan shifted by one period, else the last command */
    for (int j = 0; j < g.n2; j++) {
        double u = c->u_prev;
        if (c->plan_n > 0) {
            int idx = (int)std::floor((g.period_s + j * T) / c->plan_T + 1e-9);
            if (idx > c->plan_n - 1)
                idx = c->plan_n - 1;
            u = c->plan[idx];
        }
        c->ubar[j] = u;
    }

    dbw_status_t st = DBW_OK;
    ctl_qp_info info;
    std::memset(&info, 0, sizeof info);
    for (int it = 0; it < g.iterations; it++) {
        linearise(c, in->path, v, T, dc, x0, z[3], &fl);
        st = solve_qp(c, T, v, x0, &info, &fl, err);
        out->iterations = it + 1;
        if (st != DBW_OK)
            break;
        double u = c->u_prev;
        for (int j = 0; j < g.n2; j++) {
            if (j < g.nu)
                u += c->du[j];
            c->ubar[j] = u;
        }
    }
    out->qp = info;
    out->flops = fl;
    if (st != DBW_OK)
        return st; /* out: the previous command; the state is unchanged */

    /* plan, predicted errors (linear model), actual steering; NaN checks */
    double x[3] = {x0[0], x0[1], x0[2]};
    for (int j = 0; j < g.n2; j++) {
        const double u = c->ubar[j];
        const double *A = c->A[j], *B = c->B[j];
        double xn[3];
        for (int r = 0; r < 3; r++)
            xn[r] = A[3 * r] * x[0] + A[3 * r + 1] * x[1] + A[3 * r + 2] * x[2] + B[r] * u +
                    c->cv[j][r];
        out->steer_act_rad[j] = g.drive_model ? u + (x[2] - u) * dc.beta : u;
        x[0] = xn[0];
        x[1] = xn[1];
        x[2] = xn[2];
        out->steer_plan_rad[j] = u;
        out->e_y_m[j] = x[0];
        out->e_psi_rad[j] = x[1];
        if (!fin(u) || !fin(x[0]) || !fin(x[1]) || !fin(x[2])) {
            out->qp.status = DBW_E_NUMERIC;
            out->qp.reason = CTL_QP_NAN;
            return dbw_error_set(err, DBW_E_NUMERIC, "pmpc: non-finite plan or prediction at %d",
                                 j);
        }
    }
    const double cmd = c->ubar[0];
    out->steer_rad = cmd;
    out->steer_ff_rad = c->uff[0];
    out->sample_s = T;
    out->n_plan = g.n2;
    out->delay_s = g.drive_model ? g.steer_delay_s : 0.0;
    out->steer_act0_rad = x0[2];

    /* commit: the modelled actual steering one period on, the command ring, the plan */
    if (g.drive_model) {
        const double d = g.steer_delay_s, P = g.period_s;
        double da = da_now;
        const int n = (int)std::ceil(P / kSubstep_s - 1e-9);
        const double h = P / n;
        const double a = g.steer_lag_s > 0.0 ? std::exp(-h / g.steer_lag_s) : 0.0;
        for (int i = 0; i < n; i++) {
            const double tau = (i + 0.5) * h;
            const double u = tau < d ? acting(c, tau) : cmd;
            da = a * da + (1.0 - a) * u;
        }
        c->da_model = da;
    } else {
        c->da_model = cmd;
    }
    for (int i = CTL_DELAY_MAX - 1; i > 0; i--)
        c->ring[i] = c->ring[i - 1];
    c->ring[0] = cmd;
    for (int j = 0; j < g.n2; j++)
        c->plan[j] = c->ubar[j];
    c->plan_n = g.n2;
    c->plan_T = T;
    c->u_prev = cmd;
    return DBW_OK;
}

} // extern "C"
