/* ctl_essp.cpp: E-SSPC, the error-model state-space MPC of Raffo et al.
 * (11)-(16). Each sample the error model x~(k+1) = A(k) x~(k) + B(k) u~(k)
 * is relinearised along the reference (A, B from (15)/(16), ctl_error_model
 * of ctl_models.cpp) at every step of the horizon; the predictions (12)-(13)
 * x^ = Px x~(k) + Hx u~ are built by the recursion Px_i = A_i Px_{i-1},
 * Hx_i = A_i Hx_{i-1} + [0 .. B_i .. 0] (u~ held after nu), then the cost
 * (11) with target x~r = 0, u~r = 0 gives the QP
 *   H = Hx' Qa Hx + Ra I,  g = Hx' Qa Px x~(k)
 * solved unconstrained (14) by Cholesky or exactly constrained (ctl_qp.cpp).
 * Because H changes every sample it is factorised every sample: that, and
 * building Hx, is why E-SSPC costs more per step than the LGPC (whose
 * factor is designed once per speed). Operations are counted as executed. */
#include <cmath>
#include <cstring>
#include <new>

#include "control/ctl_internal.hpp"
#include "control/ctl_qp.hpp"

namespace
{
constexpr int XMAX = 3 * CTL_HORIZON_MAX;
using MatXN =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, XMAX, ctl::NMAX>;

using ctl_detail::wrap_pi;
} // namespace

struct ctl_essp {
    ctl_essp_config cfg{};
    ctl_vehicle_params vp{};
    double u_prev = 0.0;
    ctl::QpSolver qp;
    MatXN Hx;
    double w[XMAX]; /* Px x~(k): free prediction */
    ctl::MatN H, J0;
    double g[ctl::NMAX], u[ctl::NMAX], lb[ctl::NMAX], ub[ctl::NMAX], lbA[ctl::NMAX], ubA[ctl::NMAX];
};

static dbw_status_t check_cfg(const ctl_essp_config *c, dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: NULL config");
    if (c->n2 < 1 || c->n2 > CTL_HORIZON_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "essp: n2 = %d outside [1, %d]", c->n2,
                             CTL_HORIZON_MAX);
    if (c->nu < 1 || c->nu > c->n2)
        return dbw_error_set(err, DBW_E_RANGE, "essp: nu = %d outside [1, n2 = %d]", c->nu, c->n2);
    const double q[3] = {c->q_x, c->q_y, c->q_theta};
    const char *qn[3] = {"q_x", "q_y", "q_theta"};
    for (int i = 0; i < 3; i++)
        if (!std::isfinite(q[i]) || q[i] < 0)
            return dbw_error_set(err, DBW_E_RANGE, "essp: %s = %g must be finite and >= 0", qn[i],
                                 q[i]);
    if (q[0] + q[1] + q[2] <= 0)
        return dbw_error_set(err, DBW_E_RANGE, "essp: Qa is zero");
    if (!std::isfinite(c->r) || !(c->r > 0))
        return dbw_error_set(err, DBW_E_RANGE, "essp: r = %g must be > 0", c->r);
    if (!std::isfinite(c->sample_s) || !(c->sample_s > 0) || c->sample_s > 1)
        return dbw_error_set(err, DBW_E_RANGE, "essp: sample_s = %g outside (0, 1]", c->sample_s);
    if (c->constrained) {
        if (!std::isfinite(c->steer_max_rad) || !(c->steer_max_rad > 0))
            return dbw_error_set(err, DBW_E_RANGE, "essp: steer_max_rad = %g must be > 0",
                                 c->steer_max_rad);
        if (!std::isfinite(c->steer_step_max_rad) || !(c->steer_step_max_rad > 0))
            return dbw_error_set(err, DBW_E_RANGE, "essp: steer_step_max_rad = %g must be > 0",
                                 c->steer_step_max_rad);
    }
    return DBW_OK;
}

extern "C" dbw_status_t ctl_essp_create(const struct ctl_essp_config *cfg,
                                        const struct ctl_vehicle_params *vp, struct ctl_essp **out,
                                        struct dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: NULL out");
    *out = nullptr;
    dbw_status_t st = check_cfg(cfg, err);
    if (st != DBW_OK)
        return st;
    if (!vp)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: NULL vehicle");
    if (!std::isfinite(vp->kin_length_m) || !(vp->kin_length_m > 0))
        return dbw_error_set(err, DBW_E_RANGE, "essp: vehicle kin_length_m = %g must be > 0",
                             vp->kin_length_m);
    ctl_essp *e = new (std::nothrow) ctl_essp();
    if (!e)
        return dbw_error_set(err, DBW_E_NOMEM, "essp: no memory");
    e->cfg = *cfg;
    e->vp = *vp;
    e->qp.set_max_iter(cfg->qp_max_iter);
    *out = e;
    return DBW_OK;
}

extern "C" void ctl_essp_destroy(struct ctl_essp *e)
{
    delete e;
}

extern "C" void ctl_essp_reset(struct ctl_essp *e, double steer_rad)
{
    if (e)
        e->u_prev = std::isfinite(steer_rad) ? steer_rad : 0.0;
}

extern "C" dbw_status_t ctl_essp_step(struct ctl_essp *e, const struct ctl_essp_input *in,
                                      struct ctl_essp_output *out, struct dbw_error *err)
{
    if (!e || !in || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: NULL argument");
    std::memset(out, 0, sizeof *out);
    out->steer_rad = e->u_prev;
    out->qp.status = DBW_E_INVALID_ARG;
    const ctl_essp_config &c = e->cfg;
    const int n2 = c.n2, nu = c.nu;
    if (!std::isfinite(in->vf_m_s) || !(in->vf_m_s > 0))
        return dbw_error_set(err, DBW_E_RANGE, "essp: vf_m_s = %g must be > 0", in->vf_m_s);
    if (!std::isfinite(in->vehicle.x_m) || !std::isfinite(in->vehicle.y_m) ||
        !std::isfinite(in->vehicle.theta_rad))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: vehicle pose not finite");
    if (!in->ref || !in->ref_steer_rad)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: NULL reference");
    for (int i = 0; i <= n2; i++)
        if (!std::isfinite(in->ref[i].x_m) || !std::isfinite(in->ref[i].y_m) ||
            !std::isfinite(in->ref[i].theta_rad))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: ref[%d] not finite", i);
    for (int i = 0; i < n2; i++)
        if (!std::isfinite(in->ref_steer_rad[i]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "essp: ref_steer_rad[%d] not finite", i);

    uint64_t fl = 0;
    /* x~(k) */
    double x0[3] = {in->vehicle.x_m - in->ref[0].x_m, in->vehicle.y_m - in->ref[0].y_m,
                    wrap_pi(in->vehicle.theta_rad - in->ref[0].theta_rad)};
    fl += 3;
    /* Predictions: P (3x3) and the 3 x nu block row of Hx, step by step. */
    double P[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    MatXN &Hx = e->Hx;
    const int rows = 3 * n2;
    Hx.setZero(rows, nu);
    double *Hxd = Hx.data(); /* column-major rows x nu */
    double Hr[3][ctl::NMAX];
    for (int r = 0; r < 3; r++)
        for (int j = 0; j < nu; j++)
            Hr[r][j] = 0.0;
    for (int i = 0; i < n2; i++) {
        double A[9], B[3];
        ctl_error_model(&e->vp, in->vf_m_s, c.sample_s, in->ref[i].theta_rad, in->ref_steer_rad[i],
                        A, B);
        fl += 12; /* sin, cos (x2), products of (15)/(16) */
        double Pn[9];
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 3; s++)
                Pn[3 * r + s] = A[3 * r] * P[s] + A[3 * r + 1] * P[3 + s] + A[3 * r + 2] * P[6 + s];
        std::memcpy(P, Pn, sizeof P);
        fl += 45;
        const int jmax = (i < nu) ? i : nu - 1; /* columns 0 .. jmax are nonzero */
        for (int j = 0; j <= jmax; j++) {
            double h0 = Hr[0][j], h1 = Hr[1][j], h2 = Hr[2][j];
            Hr[0][j] = A[0] * h0 + A[1] * h1 + A[2] * h2;
            Hr[1][j] = A[3] * h0 + A[4] * h1 + A[5] * h2;
            Hr[2][j] = A[6] * h0 + A[7] * h1 + A[8] * h2;
        }
        fl += 15u * (uint64_t)(jmax + 1);
        for (int r = 0; r < 3; r++)
            Hr[r][jmax] += B[r];
        fl += 3;
        for (int r = 0; r < 3; r++) {
            for (int j = 0; j <= jmax; j++)
                Hxd[(size_t)(j) * (size_t)rows + (size_t)(3 * i + r)] = Hr[r][j];
            e->w[3 * i + r] = P[3 * r] * x0[0] + P[3 * r + 1] * x0[1] + P[3 * r + 2] * x0[2];
        }
        fl += 15;
    }
    /* H = Hx' Qa Hx + r I (symmetric: upper half computed), g = Hx' Qa w */
    const double q[3] = {c.q_x, c.q_y, c.q_theta};
    e->H.resize(nu, nu);
    double *Hd = e->H.data();
    for (int a = 0; a < nu; a++) {
        double ga = 0.0;
        for (int t = 3 * a; t < rows; t++) /* Hx(t, a) = 0 for t < 3a */
            ga += Hxd[(size_t)(a) * (size_t)rows + (size_t)(t)] * q[t % 3] * e->w[t];
        e->g[a] = ga;
        fl += 3u * (uint64_t)(rows - 3 * a);
        for (int b = a; b < nu; b++) {
            double s = 0.0;
            for (int t = 3 * b; t < rows; t++)
                s += Hxd[(size_t)(a) * (size_t)rows + (size_t)(t)] * q[t % 3] *
                     Hxd[(size_t)(b) * (size_t)rows + (size_t)(t)];
            Hd[(size_t)(b) * (size_t)nu + (size_t)(a)] =
                Hd[(size_t)(a) * (size_t)nu + (size_t)(b)] = s + (a == b ? c.r : 0.0);
            fl += 3u * (uint64_t)(rows - 3 * b) + (a == b);
        }
    }
    if (!ctl::qp_factor(e->H, nu, e->J0, &fl)) {
        out->qp.status = DBW_E_NUMERIC;
        out->qp.reason = CTL_QP_NOT_CONVEX;
        out->flops = fl;
        return dbw_error_set(err, DBW_E_NUMERIC, "essp: Hessian not positive definite");
    }
    ctl::QpIn qi;
    qi.n = nu;
    qi.g = e->g;
    if (c.constrained) {
        for (int i = 0; i < nu; i++) {
            double dr = in->ref_steer_rad[i];
            e->lb[i] = -c.steer_max_rad - dr;
            e->ub[i] = c.steer_max_rad - dr;
            double ddr = dr - (i ? in->ref_steer_rad[i - 1] : e->u_prev);
            e->lbA[i] = -c.steer_step_max_rad - ddr;
            e->ubA[i] = c.steer_step_max_rad - ddr;
        }
        fl += 6u * (uint64_t)nu;
        qi.lb = e->lb;
        qi.ub = e->ub;
        qi.rows = ctl::Rows::Diff;
        qi.m = nu;
        qi.lbA = e->lbA;
        qi.ubA = e->ubA;
    }
    dbw_status_t st = e->qp.solve(e->J0, qi, e->u, nullptr, nullptr, &out->qp, err);
    fl += out->qp.flops;
    out->flops = fl;
    if (st != DBW_OK)
        return st;
    if (!c.constrained) {
        out->qp.unconstrained_feasible = 1;
    }
    double delta = in->ref_steer_rad[0] + e->u[0];
    if (!std::isfinite(delta)) {
        out->qp.status = DBW_E_NUMERIC;
        out->qp.reason = CTL_QP_NAN;
        return dbw_error_set(err, DBW_E_NUMERIC, "essp: non-finite steering");
    }
    out->flops = fl + 1;
    out->steer_rad = delta;
    out->steer_err_rad = e->u[0];
    e->u_prev = delta;
    return DBW_OK;
}
