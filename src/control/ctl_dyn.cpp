/* ctl_dyn.cpp: the dynamic cascade GPC of Raffo et al.: one input (delta),
 * two outputs [beta; yaw rate], model (22) (x' = Ac x + Bc delta with
 * x = [beta; yaw rate], ctl_dyn_matrices of ctl_models.cpp) discretised with
 * a zero-order hold at the dynamic sample time, GPC on its CARIMA form
 *   A(z^-1) y(k) = B(z^-1) u(k-1) + e(k) / Delta,
 * A = 1 + a1 z^-1 + a2 z^-2 (common denominator), B_i = b_i1 + b_i2 z^-1,
 * free response by the recursion of Delta A, G from the step response,
 * designed at every point of a speed grid (gain schedule, J2); the step uses
 * the nearest grid point. Below speed_min the model (22) degenerates (1/v
 * terms): no dynamic law, the caller uses the kinematic loop only. */
#include <cmath>
#include <cstring>
#include <new>

#include "control/ctl_qp.hpp"

namespace
{

struct dyn_point {
    double v = 0;
    double a1 = 0, a2 = 0; /* A(z^-1) */
    double b[2][2] = {};   /* B of beta, yaw: b1, b2 */
    ctl::GpcCore core;
};

/* exp(M) for a 3x3 matrix by scaling and squaring with a Taylor series. */
void expm3(const double M[9], double E[9])
{
    double nrm = 0.0;
    for (int r = 0; r < 3; r++) {
        double s = 0.0;
        for (int c = 0; c < 3; c++)
            s += std::fabs(M[3 * r + c]);
        nrm = std::fmax(nrm, s);
    }
    int sq = 0;
    while (nrm > 0.25 && sq < 60) {
        nrm *= 0.5;
        sq++;
    }
    double scale = std::ldexp(1.0, -sq);
    double A[9], term[9], tmp[9];
    for (int i = 0; i < 9; i++) {
        A[i] = M[i] * scale;
        E[i] = (i % 4 == 0) ? 1.0 : 0.0;
        term[i] = E[i];
    }
    for (int k = 1; k <= 18; k++) {
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                tmp[3 * r + c] =
                    (term[3 * r] * A[c] + term[3 * r + 1] * A[3 + c] + term[3 * r + 2] * A[6 + c]) /
                    k;
        for (int i = 0; i < 9; i++) {
            term[i] = tmp[i];
            E[i] += term[i];
        }
    }
    for (int s = 0; s < sq; s++) {
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                tmp[3 * r + c] =
                    E[3 * r] * E[c] + E[3 * r + 1] * E[3 + c] + E[3 * r + 2] * E[6 + c];
        std::memcpy(E, tmp, sizeof tmp);
    }
}

} // namespace

struct ctl_dyn_schedule {
    int designed = 0;
    ctl_dyn_config cfg{};
    int n = 0;
    dyn_point pt[CTL_DYN_GRID_MAX];
};

struct ctl_dyn {
    double u_prev = 0.0, du_prev = 0.0;
    double y[2][3] = {}; /* [beta, yaw][y(k), y(k-1), y(k-2)] */
    ctl::QpSolver qp;
    double e[ctl::YMAX];
    double xunc[ctl::NMAX], lb[ctl::NMAX], ub[ctl::NMAX], lbA[ctl::NMAX], ubA[ctl::NMAX],
        du[ctl::NMAX];
};

static dbw_status_t check_cfg(const ctl_dyn_config *c, dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: NULL config");
    if (c->n2_beta < 0 || c->n2_beta > CTL_HORIZON_MAX || c->n2_yaw < 0 ||
        c->n2_yaw > CTL_HORIZON_MAX || c->n2_beta + c->n2_yaw < 1)
        return dbw_error_set(err, DBW_E_RANGE,
                             "dyn: horizons n2_beta = %d, n2_yaw = %d outside [0, %d]", c->n2_beta,
                             c->n2_yaw, CTL_HORIZON_MAX);
    int n2max = c->n2_beta > c->n2_yaw ? c->n2_beta : c->n2_yaw;
    if (c->nu < 1 || c->nu > n2max)
        return dbw_error_set(err, DBW_E_RANGE, "dyn: nu = %d outside [1, %d]", c->nu, n2max);
    if (!std::isfinite(c->q_beta) || c->q_beta < 0 || !std::isfinite(c->q_yaw) || c->q_yaw < 0)
        return dbw_error_set(err, DBW_E_RANGE, "dyn: q_beta = %g, q_yaw = %g must be >= 0",
                             c->q_beta, c->q_yaw);
    if (!std::isfinite(c->r) || !(c->r > 0))
        return dbw_error_set(err, DBW_E_RANGE, "dyn: r = %g must be > 0", c->r);
    if (!std::isfinite(c->sample_s) || !(c->sample_s > 0) || c->sample_s > 1)
        return dbw_error_set(err, DBW_E_RANGE, "dyn: sample_s = %g outside (0, 1]", c->sample_s);
    if (!std::isfinite(c->speed_min_m_s) || !(c->speed_min_m_s > 0))
        return dbw_error_set(err, DBW_E_RANGE, "dyn: speed_min_m_s = %g must be > 0",
                             c->speed_min_m_s);
    if (!std::isfinite(c->speed_max_m_s) || c->speed_max_m_s < c->speed_min_m_s)
        return dbw_error_set(err, DBW_E_RANGE, "dyn: speed_max_m_s = %g must be >= speed_min_m_s",
                             c->speed_max_m_s);
    if (c->grid_n < 1 || c->grid_n > CTL_DYN_GRID_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "dyn: grid_n = %d outside [1, %d]", c->grid_n,
                             CTL_DYN_GRID_MAX);
    if (!std::isfinite(c->fxf_n))
        return dbw_error_set(err, DBW_E_RANGE, "dyn: fxf_n not finite");
    if (c->constrained &&
        (!(c->steer_max_rad > 0) || !(c->steer_step_max_rad > 0) ||
         !std::isfinite(c->steer_max_rad) || !std::isfinite(c->steer_step_max_rad)))
        return dbw_error_set(err, DBW_E_RANGE, "dyn: steering limits must be > 0 when constrained");
    return DBW_OK;
}

extern "C" void ctl_dyn_config_default(struct ctl_dyn_config *cfg,
                                       const struct ctl_vehicle_params *vp, double sample_s)
{
    if (!cfg)
        return;
    std::memset(cfg, 0, sizeof *cfg);
    cfg->n2_beta = 10;
    cfg->n2_yaw = 10;
    cfg->nu = 10;
    cfg->q_beta = 1.0;
    cfg->q_yaw = 1.0;
    cfg->r = 0.5;
    cfg->sample_s = sample_s;
    cfg->speed_min_m_s = 1.0;
    cfg->speed_max_m_s = 16.0; /* covers the paper's 15 m/s cascade simulation */
    cfg->grid_n = 31;          /* 0.5 m/s steps */
    cfg->fxf_n = 0.0;          /* rear drive */
    cfg->steer_max_rad = vp ? vp->steer_max_rad : 0.5;
    cfg->steer_step_max_rad = (vp ? vp->steer_rate_max_rad_s : 0.5) * sample_s;
    cfg->constrained = 0;
}

extern "C" struct ctl_dyn_schedule *ctl_dyn_schedule_create(void)
{
    return new (std::nothrow) ctl_dyn_schedule();
}

extern "C" void ctl_dyn_schedule_destroy(struct ctl_dyn_schedule *s)
{
    delete s;
}

static bool design_point(dyn_point &p, const ctl_dyn_config &c, const ctl_vehicle_params *vp,
                         double v, dbw_error *err)
{
    double Ac[4], Bc[2];
    if (ctl_dyn_matrices(vp, v, c.fxf_n, Ac, Bc) != DBW_OK) {
        dbw_error_set(err, DBW_E_NUMERIC, "dyn: model (22) undefined at %g m/s", v);
        return false;
    }
    const double T = c.sample_s;
    double M[9] = {Ac[0] * T, Ac[1] * T, Bc[0] * T, Ac[2] * T, Ac[3] * T, Bc[1] * T, 0, 0, 0}, E[9];
    expm3(M, E);
    const double Phi[4] = {E[0], E[1], E[3], E[4]}, Gam[2] = {E[2], E[5]};
    p.v = v;
    p.a1 = -(Phi[0] + Phi[3]);
    p.a2 = Phi[0] * Phi[3] - Phi[1] * Phi[2];
    const double h2[2] = {Phi[0] * Gam[0] + Phi[1] * Gam[1], Phi[2] * Gam[0] + Phi[3] * Gam[1]};
    for (int o = 0; o < 2; o++) {
        p.b[o][0] = Gam[o];
        p.b[o][1] = h2[o] + p.a1 * Gam[o];
    }
    /* step response g_j (j = 1 .. n2max) by simulating x_j = Phi x_{j-1} + Gam */
    double gs[2][CTL_HORIZON_MAX + 1];
    double x0 = 0, x1 = 0;
    gs[0][0] = gs[1][0] = 0;
    for (int j = 1; j <= CTL_HORIZON_MAX; j++) {
        double n0 = Phi[0] * x0 + Phi[1] * x1 + Gam[0];
        double n1 = Phi[2] * x0 + Phi[3] * x1 + Gam[1];
        x0 = n0;
        x1 = n1;
        gs[0][j] = x0;
        gs[1][j] = x1;
    }
    ctl::GpcCore &core = p.core;
    const int nb = c.n2_beta, nyw = c.n2_yaw, nu = c.nu;
    core.ny = nb + nyw;
    core.nu = nu;
    core.G.setZero(core.ny, nu);
    double q[ctl::YMAX];
    for (int j = 0; j < nb; j++) {
        q[j] = c.q_beta;
        for (int cc = 0; cc <= j && cc < nu; cc++)
            core.G(j, cc) = gs[0][j + 1 - cc];
    }
    for (int j = 0; j < nyw; j++) {
        q[nb + j] = c.q_yaw;
        for (int cc = 0; cc <= j && cc < nu; cc++)
            core.G(nb + j, cc) = gs[1][j + 1 - cc];
    }
    if (!core.design(q, c.r)) {
        dbw_error_set(err, DBW_E_NUMERIC, "dyn: GPC Hessian not positive definite at %g m/s", v);
        return false;
    }
    return true;
}

extern "C" dbw_status_t ctl_dyn_schedule_design(struct ctl_dyn_schedule *s,
                                                const struct ctl_dyn_config *cfg,
                                                const struct ctl_vehicle_params *vp,
                                                struct dbw_error *err)
{
    if (!s || !vp)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: NULL schedule or vehicle");
    dbw_status_t st = check_cfg(cfg, err);
    if (st != DBW_OK)
        return st;
    st = ctl_vehicle_validate(vp, err);
    if (st != DBW_OK)
        return st;
    ctl_dyn_schedule *tmp = new (std::nothrow) ctl_dyn_schedule();
    if (!tmp)
        return dbw_error_set(err, DBW_E_NOMEM, "dyn: no memory for the design");
    tmp->cfg = *cfg;
    tmp->n = cfg->grid_n;
    for (int i = 0; i < cfg->grid_n; i++) {
        double v = cfg->grid_n == 1
                       ? cfg->speed_min_m_s
                       : cfg->speed_min_m_s +
                             (cfg->speed_max_m_s - cfg->speed_min_m_s) * i / (cfg->grid_n - 1);
        if (!design_point(tmp->pt[i], *cfg, vp, v, err)) {
            delete tmp;
            return err ? err->status : DBW_E_NUMERIC;
        }
    }
    tmp->designed = 1;
    ctl_dyn_schedule_copy(s, tmp);
    delete tmp;
    return DBW_OK;
}

extern "C" void ctl_dyn_schedule_copy(struct ctl_dyn_schedule *dst,
                                      const struct ctl_dyn_schedule *src)
{
    if (!dst || !src || dst == src)
        return;
    dst->designed = 0;
    dst->cfg = src->cfg;
    dst->n = src->n;
    for (int i = 0; i < src->n; i++) {
        dyn_point &d = dst->pt[i];
        const dyn_point &o = src->pt[i];
        d.v = o.v;
        d.a1 = o.a1;
        d.a2 = o.a2;
        std::memcpy(d.b, o.b, sizeof d.b);
        d.core.copy_from(o.core);
    }
    dst->designed = src->designed;
}

extern "C" int ctl_dyn_schedule_index(const struct ctl_dyn_schedule *s, double v)
{
    if (!s || !s->designed || !std::isfinite(v) || v < s->cfg.speed_min_m_s)
        return -1;
    if (s->n == 1)
        return 0;
    double step = (s->cfg.speed_max_m_s - s->cfg.speed_min_m_s) / (s->n - 1);
    int i = (int)std::floor((v - s->cfg.speed_min_m_s) / step + 0.5);
    return i < 0 ? 0 : (i >= s->n ? s->n - 1 : i);
}

extern "C" dbw_status_t ctl_dyn_schedule_step_response(const struct ctl_dyn_schedule *s, int i,
                                                       double *g_beta, double *g_yaw, int n)
{
    if (!s || !g_beta || !g_yaw)
        return DBW_E_INVALID_ARG;
    if (!s->designed)
        return DBW_E_STATE;
    if (i < 0 || i >= s->n || n < 0 || n > s->cfg.n2_beta || n > s->cfg.n2_yaw)
        return DBW_E_RANGE;
    const ctl::GpcCore &c = s->pt[i].core;
    for (int j = 0; j < n; j++) {
        g_beta[j] = c.G(j, 0);
        g_yaw[j] = c.G(s->cfg.n2_beta + j, 0);
    }
    return DBW_OK;
}

extern "C" struct ctl_dyn *ctl_dyn_create(void)
{
    return new (std::nothrow) ctl_dyn();
}

extern "C" void ctl_dyn_destroy(struct ctl_dyn *d)
{
    delete d;
}

extern "C" void ctl_dyn_reset(struct ctl_dyn *d, double steer_rad, double beta_rad,
                              double yaw_rate_rad_s)
{
    if (!d)
        return;
    d->u_prev = std::isfinite(steer_rad) ? steer_rad : 0.0;
    d->du_prev = 0.0;
    for (int k = 0; k < 3; k++) {
        d->y[0][k] = std::isfinite(beta_rad) ? beta_rad : 0.0;
        d->y[1][k] = std::isfinite(yaw_rate_rad_s) ? yaw_rate_rad_s : 0.0;
    }
}

extern "C" dbw_status_t ctl_dyn_step(struct ctl_dyn *d, const struct ctl_dyn_schedule *s,
                                     const struct ctl_dyn_input *in, struct ctl_dyn_output *out,
                                     struct dbw_error *err)
{
    if (!d || !s || !in || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: NULL argument");
    std::memset(out, 0, sizeof *out);
    out->steer_rad = d->u_prev;
    out->grid_index = -1;
    out->grid_speed_m_s = NAN;
    out->qp.status = DBW_E_INVALID_ARG;
    if (!s->designed)
        return dbw_error_set(err, DBW_E_STATE, "dyn: schedule not designed");
    const ctl_dyn_config &c = s->cfg;
    if (!std::isfinite(in->speed_m_s) || !std::isfinite(in->beta_rad) ||
        !std::isfinite(in->yaw_rate_rad_s))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: speed/beta/yaw rate not finite");
    if ((c.n2_beta > 0 && !in->beta_ref_rad) || (c.n2_yaw > 0 && !in->yaw_ref_rad_s))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: NULL reference");
    for (int j = 0; j < c.n2_beta; j++)
        if (!std::isfinite(in->beta_ref_rad[j]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: beta_ref_rad[%d] not finite", j);
    for (int j = 0; j < c.n2_yaw; j++)
        if (!std::isfinite(in->yaw_ref_rad_s[j]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "dyn: yaw_ref_rad_s[%d] not finite", j);
    /* the measured outputs enter the history in any case */
    const double meas[2] = {in->beta_rad, in->yaw_rate_rad_s};
    for (int o = 0; o < 2; o++) {
        d->y[o][2] = d->y[o][1];
        d->y[o][1] = d->y[o][0];
        d->y[o][0] = meas[o];
    }
    int idx = ctl_dyn_schedule_index(s, in->speed_m_s);
    if (idx < 0) {
        out->qp.status = DBW_E_RANGE;
        d->du_prev = 0.0;
        return dbw_error_set(
            err, DBW_E_RANGE,
            "dyn: speed %.3g m/s below the dynamic minimum %.3g m/s: use the kinematic loop only",
            in->speed_m_s, c.speed_min_m_s);
    }
    const dyn_point &p = s->pt[idx];
    const ctl::GpcCore &core = p.core;
    const int nb = c.n2_beta, nyw = c.n2_yaw, ny = nb + nyw, nu = c.nu;
    const double *Kd = core.K.data(); /* row-major nu x ny; no per-element assertions */
    uint64_t fl = 0;
    /* free response: y(k+j) = (1 - a1) y(k+j-1) + (a1 - a2) y(k+j-2) + a2 y(k+j-3)
     *                         + b1 du(k+j-1) + b2 du(k+j-2), future du = 0 */
    const double c1 = 1.0 - p.a1, c2 = p.a1 - p.a2, c3 = p.a2;
    for (int o = 0; o < 2; o++) {
        const int n2 = o ? nyw : nb, off = o ? nb : 0;
        const double *ref = o ? in->yaw_ref_rad_s : in->beta_ref_rad;
        double y0 = d->y[o][0], y1 = d->y[o][1], y2 = d->y[o][2];
        for (int j = 1; j <= n2; j++) {
            double yn = c1 * y0 + c2 * y1 + c3 * y2 + (j == 1 ? p.b[o][1] * d->du_prev : 0.0);
            y2 = y1;
            y1 = y0;
            y0 = yn;
            d->e[off + j - 1] = ref[j - 1] - yn;
        }
        fl += 7u * (uint64_t)n2 + 2;
    }
    double du0;
    if (!c.constrained) {
        double t = 0.0;
        for (int j = 0; j < ny; j++)
            t += Kd[(size_t)(0) * (size_t)ny + (size_t)(j)] * d->e[j];
        du0 = t;
        fl += 2u * (uint64_t)ny;
        out->qp.status = DBW_OK;
        out->qp.unconstrained_feasible = 1;
    } else {
        for (int i = 0; i < nu; i++) {
            double t = 0.0;
            for (int j = 0; j < ny; j++)
                t += Kd[(size_t)(i) * (size_t)ny + (size_t)(j)] * d->e[j];
            d->xunc[i] = t;
            d->lb[i] = -c.steer_step_max_rad;
            d->ub[i] = c.steer_step_max_rad;
            d->lbA[i] = -c.steer_max_rad - d->u_prev;
            d->ubA[i] = c.steer_max_rad - d->u_prev;
        }
        fl += 2u * (uint64_t)nu * (uint64_t)ny;
        ctl::QpIn q;
        q.n = nu;
        q.g = nullptr; /* not needed: the start point x_unc = K e is given */
        q.lb = d->lb;
        q.ub = d->ub;
        q.rows = ctl::Rows::Cumsum;
        q.m = nu;
        q.lbA = d->lbA;
        q.ubA = d->ubA;
        q.x_unc = d->xunc;
        dbw_status_t st = d->qp.solve(core.J0, q, d->du, nullptr, nullptr, &out->qp, err);
        fl += out->qp.flops;
        if (st != DBW_OK) {
            d->du_prev = 0.0;
            out->flops = fl;
            return st;
        }
        du0 = d->du[0];
    }
    double delta = d->u_prev + du0;
    out->flops = fl + 1;
    out->grid_index = idx;
    out->grid_speed_m_s = p.v;
    if (!std::isfinite(delta)) {
        out->qp.status = DBW_E_NUMERIC;
        d->du_prev = 0.0;
        return dbw_error_set(err, DBW_E_NUMERIC, "dyn: non-finite steering");
    }
    out->steer_rad = delta;
    out->steer_step_rad = du0;
    d->du_prev = du0;
    d->u_prev = delta;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_dyn_refs_from_plan(const struct ctl_vehicle_params *vp, double vf_m_s,
                                               const double *plan, int n_plan, double kin_sample_s,
                                               double dyn_sample_s, double *beta_ref, int n_beta,
                                               double *yaw_ref, int n_yaw)
{
    if (!vp || !plan || n_plan < 1 || (n_beta > 0 && !beta_ref) || (n_yaw > 0 && !yaw_ref) ||
        n_beta < 0 || n_yaw < 0)
        return DBW_E_INVALID_ARG;
    if (!std::isfinite(vf_m_s) || !(kin_sample_s > 0) || !(dyn_sample_s > 0) ||
        !(vp->kin_length_m > 0))
        return DBW_E_RANGE;
    const double L = vp->kin_length_m, dr = vp->cg_to_rear_m;
    int n = n_beta > n_yaw ? n_beta : n_yaw;
    for (int j = 0; j < n; j++) {
        /* the command of kinematic sample i acts over [i T, (i+1) T) */
        double t = j * dyn_sample_s;
        int i = (int)std::floor(t / kin_sample_s + 1e-9);
        if (i >= n_plan)
            i = n_plan - 1;
        double delta = plan[i];
        if (!std::isfinite(delta))
            return DBW_E_INVALID_ARG;
        if (j < n_beta)
            beta_ref[j] = std::atan(dr * std::tan(delta) / L);
        if (j < n_yaw)
            yaw_ref[j] = vf_m_s / L * std::sin(delta);
    }
    return DBW_OK;
}
