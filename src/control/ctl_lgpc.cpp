/* ctl_lgpc.cpp: the kinematic LGPC of Raffo et al. (17)-(21): a GPC with two
 * outputs (yL, theta) and one input (delta) on the CARIMA form (19) of the
 * local model (6), designed per speed (J2) and stepped per sample (tau1),
 * unconstrained (the gain row k of (21)) or exactly constrained (dense QP,
 * Goldfarb-Idnani, ctl_qp.cpp), with optional delay compensation (steering
 * delay and lag in the prediction model, ctl_delay.cpp).
 *
 * Model. (6) gives yL(k+1) = yL(k) + vf T delta(k) and theta(k+1) = theta(k)
 * + (vf T / L) delta(k): y = b z^-1 / (1 - z^-1) delta with b_y = vf T,
 * b_theta = vf T / L. With the noise model e / (1 - z^-1) of (19) the optimal
 * j-step predictor is y^(k+j) = y(k) + b sum_{i<j} delta(k+i), i.e.
 *   free response  f(k+j) = y(k) + j b delta(k-1)            (du = 0)
 *   step response  g_j    = j b                               (G(j, c) = g_{j-c})
 * With delay compensation delta is replaced by the modelled actual steering
 * s(k) = a s(k-1) + (1 - a) u(k - d) (ctl.h), so g_j = b sum_{i<j} h_i with
 * h_i = 0 for i < d, 1 - a^(i-d+1) after, and f runs that model forward from
 * the actual steering through the commands still in the delay ring. */
#include <cmath>
#include <cstring>
#include <new>

#include "control/ctl_internal.hpp"
#include "control/ctl_qp.hpp"

namespace
{

using ctl::GpcCore;
using ctl::NMAX;
using ctl::YMAX;

struct lgpc_sizes {
    int n2y, n2t, ny, nu, nmax;
};

} // namespace

struct ctl_lgpc_law {
    int designed = 0;
    ctl_lgpc_config cfg{};
    double vf = NAN;
    double b_y = 0, b_t = 0; /* vf T, vf T / L */
    double lag_a = 0;        /* steering lag pole (delay_comp) */
    int delay_n = 0;         /* steering delay in samples (delay_comp) */
    GpcCore core;
    /* the QP's warm-start cache of core.J0 (constrained with a warm mode:
     * built by the design, in J2, not in tau1's first solve; else n = -1) */
    ctl::QpCache qc;
    /* Where ctl_lgpc_law_design builds before it publishes (allocated with
     * the handle, so a redesign allocates nothing); NULL in a scratch. */
    ctl_lgpc_law *scratch = nullptr;
};

struct ctl_lgpc {
    double u_prev = 0.0;  /* delta(k-1): the last command */
    ctl_steer_model sm{}; /* commands not yet acted on + modelled actual steering */
    ctl::QpSolver qp;
    double e[YMAX];
    double xunc[NMAX], lb[NMAX], ub[NMAX], lbA[NMAX], ubA[NMAX], du[NMAX];
    int qp_valid = 0; /* the arrays above hold the last constrained step's QP */
};

namespace
{

dbw_status_t check_cfg(const ctl_lgpc_config *c, dbw_error *err)
{
    if (!c)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL config");
    if (c->n2_y < 1 || c->n2_y > CTL_HORIZON_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: n2_y = %d outside [1, %d]", c->n2_y,
                             CTL_HORIZON_MAX);
    if (c->n2_theta < 0 || c->n2_theta > CTL_HORIZON_MAX)
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: n2_theta = %d outside [0, %d]", c->n2_theta,
                             CTL_HORIZON_MAX);
    int n2max = c->n2_y > c->n2_theta ? c->n2_y : c->n2_theta;
    if (c->nu < 1 || c->nu > n2max)
        return dbw_error_set(err, DBW_E_RANGE,
                             "lgpc: nu = %d outside [1, max(n2_y, n2_theta) = %d]", c->nu, n2max);
    if (!std::isfinite(c->q_y) || c->q_y < 0)
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: q_y = %g must be finite and >= 0", c->q_y);
    if (!std::isfinite(c->q_theta) || c->q_theta < 0)
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: q_theta = %g must be finite and >= 0",
                             c->q_theta);
    if (c->q_y == 0 && (c->q_theta == 0 || c->n2_theta == 0))
        return dbw_error_set(err, DBW_E_RANGE,
                             "lgpc: no output is weighted (q_y = 0 and no theta term)");
    if (!std::isfinite(c->r) || !(c->r > 0))
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: r = %g must be > 0", c->r);
    if (!std::isfinite(c->sample_s) || !(c->sample_s > 0) || c->sample_s > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: sample_s = %g outside (0, 1]", c->sample_s);
    if (!std::isfinite(c->length_m) || !(c->length_m > 0))
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: length_m = %g must be > 0", c->length_m);
    if (c->constrained) {
        if (!std::isfinite(c->steer_max_rad) || !(c->steer_max_rad > 0))
            return dbw_error_set(err, DBW_E_RANGE, "lgpc: steer_max_rad = %g must be > 0",
                                 c->steer_max_rad);
        if (!std::isfinite(c->steer_step_max_rad) || !(c->steer_step_max_rad > 0))
            return dbw_error_set(err, DBW_E_RANGE, "lgpc: steer_step_max_rad = %g must be > 0",
                                 c->steer_step_max_rad);
    }
    const long long warm = ctl_detail::enum_raw(c->qp_warm); // any int from C
    if (warm != CTL_QP_WARM_OFF && warm != CTL_QP_WARM_SAME && warm != CTL_QP_WARM_SHIFT)
        return dbw_error_set(err, DBW_E_RANGE,
                             "lgpc: qp_warm = %lld must be 0 (off), 1 (same) or 2 (shift)", warm);
    if (c->delay_comp) {
        ctl_steer_model m;
        dbw_error e2;
        if (ctl_steer_model_init(&m, c->sample_s, c->steer_lag_s, c->steer_delay_s, 0.0, &e2) !=
            DBW_OK)
            return dbw_error_set(err, DBW_E_RANGE, "lgpc: %s", e2.msg);
    }
    return DBW_OK;
}

/* Operations of the free response + error + gain row (unconstrained step). */
uint64_t flops_free(const ctl_lgpc_config &c, int delay_comp)
{
    int n2max = c.n2_y > c.n2_theta ? c.n2_y : c.n2_theta;
    uint64_t ny = (uint64_t)(c.n2_y + c.n2_theta);
    uint64_t f = delay_comp ? 5u * (uint64_t)n2max + ny : ny + 2; /* recursion */
    return f;
}

uint64_t flops_unc(const ctl_lgpc_config &c, int delay_comp)
{
    uint64_t ny = (uint64_t)(c.n2_y + c.n2_theta);
    return flops_free(c, delay_comp) + ny /* e = yr - f */ + 2u * ny /* k e */ + 1 /* delta += */;
}

/* f (ny) for the law and the controller's state; e = yr - f. */
void free_response(const ctl_lgpc *c, const ctl_lgpc_law *law, const ctl_lgpc_input *in, double *f)
{
    const ctl_lgpc_config &cfg = law->cfg;
    const int n2y = cfg.n2_y, n2t = cfg.n2_theta;
    const double u = c->u_prev;
    if (!cfg.delay_comp) {
        double dy = law->b_y * u, dt = law->b_t * u;
        double y = in->y_m, t = in->theta_rad;
        for (int j = 0; j < n2y; j++)
            f[j] = (y += dy);
        for (int j = 0; j < n2t; j++)
            f[n2y + j] = (t += dt);
        return;
    }
    const int n2max = n2y > n2t ? n2y : n2t;
    const double a = law->lag_a;
    double s = (in->has_steer_measured) ? in->steer_measured_rad : c->sm.steer_rad;
    double y = in->y_m, t = in->theta_rad;
    for (int j = 0; j < n2max; j++) {
        double acting = ctl_steer_model_pending(&c->sm, j, u);
        s = a * s + (1.0 - a) * acting;
        y += law->b_y * s;
        t += law->b_t * s;
        if (j < n2y)
            f[j] = y;
        if (j < n2t)
            f[n2y + j] = t;
    }
}

dbw_status_t check_input(const ctl_lgpc_law *law, const ctl_lgpc_input *in, dbw_error *err)
{
    if (!in)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL input");
    if (!std::isfinite(in->y_m) || !std::isfinite(in->theta_rad))
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "lgpc: local state (y %g, theta %g) not finite", in->y_m,
                             in->theta_rad);
    if (!in->y_ref_m)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL y_ref_m");
    if (law->cfg.n2_theta > 0 && !in->theta_ref_rad)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL theta_ref_rad with n2_theta = %d",
                             law->cfg.n2_theta);
    for (int j = 0; j < law->cfg.n2_y; j++)
        if (!std::isfinite(in->y_ref_m[j]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: y_ref_m[%d] not finite", j);
    for (int j = 0; j < law->cfg.n2_theta; j++)
        if (!std::isfinite(in->theta_ref_rad[j]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: theta_ref_rad[%d] not finite", j);
    if (in->has_steer_measured && !std::isfinite(in->steer_measured_rad))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: steer_measured_rad not finite");
    return DBW_OK;
}

/* Keep the controller's steering model in the law's shape (after a law swap
 * with other delay/lag): the ring is refilled with the last command. */
void sync_steer_model(ctl_lgpc *c, const ctl_lgpc_law *law)
{
    if (c->sm.delay_n == law->delay_n && c->sm.lag_a == law->lag_a)
        return;
    c->sm.delay_n = law->delay_n;
    c->sm.lag_a = law->lag_a;
    c->sm.head = 0;
    for (int i = 0; i < CTL_DELAY_MAX; i++)
        c->sm.ring[i] = c->u_prev;
}

} // namespace

/* ---- configuration and law -------------------------------------------- */

extern "C" void ctl_lgpc_config_default(struct ctl_lgpc_config *cfg,
                                        const struct ctl_vehicle_params *vp, double sample_s)
{
    if (!cfg)
        return;
    std::memset(cfg, 0, sizeof *cfg);
    cfg->n2_y = 30;
    cfg->n2_theta = 30;
    cfg->nu = 30;
    cfg->q_y = 1.0;
    cfg->q_theta = 1.0;
    cfg->r = 10.0;
    cfg->sample_s = sample_s;
    cfg->length_m = vp ? vp->kin_length_m : 1.0;
    cfg->constrained = 1;
    cfg->steer_max_rad = vp ? vp->steer_max_rad : 0.5;
    cfg->steer_step_max_rad = (vp ? vp->steer_rate_max_rad_s : 0.5) * sample_s;
    cfg->delay_comp = 0;
    cfg->steer_lag_s = vp ? vp->steer_lag_s : 0.0;
    cfg->steer_delay_s = vp ? vp->steer_delay_s : 0.0;
    cfg->qp_max_iter = 0;
    cfg->qp_warm = CTL_QP_WARM_SAME;
}

extern "C" struct ctl_lgpc_law *ctl_lgpc_law_create(void)
{
    ctl_lgpc_law *law = new (std::nothrow) ctl_lgpc_law();
    if (!law)
        return nullptr;
    law->scratch = new (std::nothrow) ctl_lgpc_law();
    if (!law->scratch) {
        delete law;
        return nullptr;
    }
    return law;
}

extern "C" void ctl_lgpc_law_destroy(struct ctl_lgpc_law *law)
{
    if (!law)
        return;
    delete law->scratch;
    delete law;
}

extern "C" dbw_status_t ctl_lgpc_law_design(struct ctl_lgpc_law *law,
                                            const struct ctl_lgpc_config *cfg, double vf_m_s,
                                            struct dbw_error *err)
{
    if (!law)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL law");
    dbw_status_t st = check_cfg(cfg, err);
    if (st != DBW_OK)
        return st;
    if (!std::isfinite(vf_m_s) || !(vf_m_s > 0))
        return dbw_error_set(err, DBW_E_RANGE, "lgpc: design speed %g m/s must be > 0", vf_m_s);
    const int n2y = cfg->n2_y, n2t = cfg->n2_theta, ny = n2y + n2t, nu = cfg->nu;
    const double T = cfg->sample_s;
    double a = 0.0;
    int d = 0;
    if (cfg->delay_comp) {
        ctl_steer_model m;
        ctl_steer_model_init(&m, T, cfg->steer_lag_s, cfg->steer_delay_s, 0.0, nullptr);
        a = m.lag_a;
        d = m.delay_n;
    }
    const double b_y = vf_m_s * T, b_t = vf_m_s * T / cfg->length_m;
    /* S(m) = sum_{i<m} h_i, h_i the actual steering i samples after a unit
     * step of the command (h = 1 without the drive model). */
    double S[CTL_HORIZON_MAX + 1];
    S[0] = 0.0;
    double ap = 1.0;
    for (int i = 0; i < CTL_HORIZON_MAX; i++) {
        double h = 1.0;
        if (cfg->delay_comp) {
            if (i < d) {
                h = 0.0;
            } else {
                ap *= a;
                h = 1.0 - ap;
            }
        }
        S[i + 1] = S[i] + h;
    }
    /* Build in the handle's scratch law (made with it: no allocation
     * here), publish only on success. */
    static_assert(sizeof(double) == 8, "double");
    ctl_lgpc_law *tmp = law->scratch;
    if (!tmp)
        return dbw_error_set(err, DBW_E_INTERNAL, "lgpc: law handle without scratch");
    tmp->designed = 0;
    GpcCore &core = tmp->core;
    core.ny = ny;
    core.nu = nu;
    core.G.setZero(ny, nu);
    double q[YMAX];
    for (int j = 0; j < n2y; j++) {
        q[j] = cfg->q_y;
        for (int c = 0; c <= j && c < nu; c++)
            core.G(j, c) = b_y * S[j + 1 - c];
    }
    for (int j = 0; j < n2t; j++) {
        q[n2y + j] = cfg->q_theta;
        for (int c = 0; c <= j && c < nu; c++)
            core.G(n2y + j, c) = b_t * S[j + 1 - c];
    }
    if (!core.design(q, cfg->r)) {
        return dbw_error_set(err, DBW_E_NUMERIC,
                             "lgpc: G' Qb G + Rb not positive definite at %g m/s (r = %g)", vf_m_s,
                             cfg->r);
    }
    tmp->qc.n = -1;
    if (cfg->constrained && cfg->qp_warm != CTL_QP_WARM_OFF)
        ctl::qp_cache_build(core.J0, nu, ctl::Rows::Cumsum, nu, tmp->qc, nullptr);
    tmp->cfg = *cfg;
    tmp->vf = vf_m_s;
    tmp->b_y = b_y;
    tmp->b_t = b_t;
    tmp->lag_a = a;
    tmp->delay_n = d;
    tmp->designed = 1;
    ctl_lgpc_law_copy(law, tmp);
    return DBW_OK;
}

extern "C" void ctl_lgpc_law_copy(struct ctl_lgpc_law *dst, const struct ctl_lgpc_law *src)
{
    if (!dst || !src || dst == src)
        return;
    dst->designed = 0;
    dst->cfg = src->cfg;
    dst->vf = src->vf;
    dst->b_y = src->b_y;
    dst->b_t = src->b_t;
    dst->lag_a = src->lag_a;
    dst->delay_n = src->delay_n;
    if (src->designed) {
        dst->core.copy_from(src->core);
        dst->qc.copy_from(src->qc);
    }
    dst->designed = src->designed;
}

extern "C" int ctl_lgpc_law_valid_for(const struct ctl_lgpc_law *law, double vf_m_s, double tol_m_s)
{
    if (!law || !law->designed || !std::isfinite(vf_m_s) || !std::isfinite(tol_m_s))
        return 0;
    return std::fabs(vf_m_s - law->vf) <= tol_m_s;
}

extern "C" double ctl_lgpc_law_speed(const struct ctl_lgpc_law *law)
{
    return (law && law->designed) ? law->vf : NAN;
}

extern "C" void ctl_lgpc_law_config(const struct ctl_lgpc_law *law, struct ctl_lgpc_config *cfg)
{
    if (!cfg)
        return;
    if (!law || !law->designed)
        std::memset(cfg, 0, sizeof *cfg);
    else
        *cfg = law->cfg;
}

extern "C" dbw_status_t ctl_lgpc_law_gain(const struct ctl_lgpc_law *law, double *k, size_t cap,
                                          int *n)
{
    if (!law || !k || !n)
        return DBW_E_INVALID_ARG;
    if (!law->designed)
        return DBW_E_STATE;
    int ny = law->core.ny;
    if (cap < (size_t)ny)
        return DBW_E_RANGE;
    for (int j = 0; j < ny; j++)
        k[j] = law->core.K(0, j);
    *n = ny;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_lgpc_law_step_matrix(const struct ctl_lgpc_law *law, double *G,
                                                 size_t cap, int *rows, int *cols)
{
    if (!law || !G || !rows || !cols)
        return DBW_E_INVALID_ARG;
    if (!law->designed)
        return DBW_E_STATE;
    int ny = law->core.ny, nu = law->core.nu;
    if (cap < (size_t)ny * (size_t)nu)
        return DBW_E_RANGE;
    for (int j = 0; j < ny; j++)
        for (int c = 0; c < nu; c++)
            G[j * nu + c] = law->core.G(j, c);
    *rows = ny;
    *cols = nu;
    return DBW_OK;
}

extern "C" uint64_t ctl_lgpc_flops_unconstrained(const struct ctl_lgpc_config *cfg)
{
    return cfg ? flops_unc(*cfg, cfg->delay_comp) : 0;
}

/* ---- per-loop state and step --------------------------------------------- */

extern "C" struct ctl_lgpc *ctl_lgpc_create(void)
{
    ctl_lgpc *c = new (std::nothrow) ctl_lgpc();
    if (c)
        ctl_lgpc_reset(c, 0.0);
    return c;
}

extern "C" void ctl_lgpc_destroy(struct ctl_lgpc *c)
{
    delete c;
}

extern "C" void ctl_lgpc_reset(struct ctl_lgpc *c, double steer_rad)
{
    if (!c)
        return;
    if (!std::isfinite(steer_rad))
        steer_rad = 0.0;
    c->u_prev = steer_rad;
    c->qp.forget(); /* a new start: no active set to guess from */
    c->qp_valid = 0;
    c->sm.steer_rad = steer_rad;
    c->sm.head = 0;
    for (int i = 0; i < CTL_DELAY_MAX; i++)
        c->sm.ring[i] = steer_rad;
}

extern "C" dbw_status_t ctl_lgpc_step(struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                                      const struct ctl_lgpc_input *in, struct ctl_lgpc_output *out,
                                      struct dbw_error *err)
{
    if (!c || !law || !out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL argument");
    out->steer_rad = c->u_prev;
    out->steer_step_rad = 0.0;
    out->n_plan = 0;
    out->flops = 0;
    std::memset(&out->qp, 0, sizeof out->qp);
    out->qp.status = DBW_E_STATE;
    if (!law->designed)
        return dbw_error_set(err, DBW_E_STATE, "lgpc: law not designed");
    dbw_status_t st = check_input(law, in, err);
    if (st != DBW_OK) {
        out->qp.status = st;
        return st;
    }
    sync_steer_model(c, law);
    const ctl_lgpc_config &cfg = law->cfg;
    const GpcCore &core = law->core;
    const int ny = core.ny, nu = core.nu, n2y = cfg.n2_y;
    const double *Kd = core.K.data(); /* row-major nu x ny; no per-element assertions */
    double *e = c->e;
    free_response(c, law, in, e);
    for (int j = 0; j < n2y; j++)
        e[j] = in->y_ref_m[j] - e[j];
    for (int j = 0; j < cfg.n2_theta; j++)
        e[n2y + j] = in->theta_ref_rad[j] - e[n2y + j];
    uint64_t fl = flops_free(cfg, cfg.delay_comp) + (uint64_t)ny;

    double du0;
    bool plan = false;
    if (!cfg.constrained) {
        double s = 0.0;
        for (int j = 0; j < ny; j++)
            s += Kd[(size_t)(0) * (size_t)ny + (size_t)(j)] * e[j];
        du0 = s;
        fl += 2u * (uint64_t)ny + 1;
        out->qp.status = DBW_OK;
        out->qp.reason = CTL_QP_SOLVED;
        out->qp.unconstrained_feasible = 1;
        if (in->want_plan) {
            for (int i = 0; i < nu; i++) {
                double t = 0.0;
                for (int j = 0; j < ny; j++)
                    t += Kd[(size_t)(i) * (size_t)ny + (size_t)(j)] * e[j];
                c->du[i] = t;
            }
            c->du[0] = du0;
            fl += 2u * (uint64_t)(nu - 1) * (uint64_t)ny;
            plan = true;
        }
    } else {
        /* x_unc = K e (the analytic solution), g = -G'Q e */
        for (int i = 0; i < nu; i++) {
            double t = 0.0;
            for (int j = 0; j < ny; j++)
                t += Kd[(size_t)(i) * (size_t)ny + (size_t)(j)] * e[j];
            c->xunc[i] = t;
            c->lb[i] = -cfg.steer_step_max_rad;
            c->ub[i] = cfg.steer_step_max_rad;
            c->lbA[i] = -cfg.steer_max_rad - c->u_prev;
            c->ubA[i] = cfg.steer_max_rad - c->u_prev;
        }
        fl += 2u * (uint64_t)nu * (uint64_t)ny + 2;
        c->qp_valid = 1;
        ctl::QpIn q;
        q.n = nu;
        q.g = nullptr; /* not needed: the start point x_unc = K e is given */
        q.lb = c->lb;
        q.ub = c->ub;
        q.rows = ctl::Rows::Cumsum;
        q.m = nu;
        q.lbA = c->lbA;
        q.ubA = c->ubA;
        q.x_unc = c->xunc;
        q.cache = &law->qc; /* built with the law (J2) */
        c->qp.set_max_iter(cfg.qp_max_iter);
        c->qp.set_warm(cfg.qp_warm == CTL_QP_WARM_SHIFT  ? ctl::Warm::Shift
                       : cfg.qp_warm == CTL_QP_WARM_SAME ? ctl::Warm::Same
                                                         : ctl::Warm::Off);
        st = c->qp.solve(core.J0, q, c->du, nullptr, nullptr, &out->qp, err);
        fl += out->qp.flops;
        if (st != DBW_OK) {
            out->flops = fl;
            return st; /* out: previous command, d_delta = 0 */
        }
        du0 = c->du[0];
        plan = true;
        fl += 1;
    }
    double delta = c->u_prev + du0;
    if (!std::isfinite(delta) || !std::isfinite(du0)) {
        out->qp.status = DBW_E_NUMERIC;
        out->qp.reason = CTL_QP_NAN;
        out->flops = fl;
        return dbw_error_set(err, DBW_E_NUMERIC, "lgpc: non-finite steering (d_delta %g)", du0);
    }
    if (plan) {
        double u = c->u_prev;
        for (int i = 0; i < nu; i++) {
            u += c->du[i];
            if (!std::isfinite(u)) {
                out->flops = fl;
                return dbw_error_set(err, DBW_E_NUMERIC, "lgpc: non-finite plan at %d", i);
            }
            out->steer_plan_rad[i] = u;
        }
        out->n_plan = nu;
    }
    out->steer_rad = delta;
    out->steer_step_rad = du0;
    out->flops = fl;
    if (in->has_steer_measured)
        c->sm.steer_rad = in->steer_measured_rad;
    ctl_steer_model_push(&c->sm, delta);
    c->u_prev = delta;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_lgpc_qp(const struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                                    const struct ctl_lgpc_input *in, struct ctl_qp_buffers *buf,
                                    struct ctl_qp_problem *p, struct dbw_error *err)
{
    if (!c || !law || !buf || !p)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL argument");
    if (!law->designed)
        return dbw_error_set(err, DBW_E_STATE, "lgpc: law not designed");
    dbw_status_t st = check_input(law, in, err);
    if (st != DBW_OK)
        return st;
    /* The free response needs the controller's model in the law's shape. */
    ctl_lgpc *cc = new (std::nothrow) ctl_lgpc(*c);
    if (!cc)
        return dbw_error_set(err, DBW_E_NOMEM, "lgpc: no memory");
    sync_steer_model(cc, law);
    const ctl_lgpc_config &cfg = law->cfg;
    const GpcCore &core = law->core;
    const int ny = core.ny, nu = core.nu, n2y = cfg.n2_y;
    double e[YMAX];
    free_response(cc, law, in, e);
    for (int j = 0; j < n2y; j++)
        e[j] = in->y_ref_m[j] - e[j];
    for (int j = 0; j < cfg.n2_theta; j++)
        e[n2y + j] = in->theta_ref_rad[j] - e[n2y + j];
    double smax = cfg.constrained ? cfg.steer_max_rad : HUGE_VAL;
    double dmax = cfg.constrained ? cfg.steer_step_max_rad : HUGE_VAL;
    for (int i = 0; i < nu; i++) {
        double h = 0.0;
        for (int j = 0; j < ny; j++)
            h += core.GtQ(i, j) * e[j];
        buf->g[i] = -h;
        buf->lb[i] = -dmax;
        buf->ub[i] = dmax;
        buf->lbA[i] = -smax - cc->u_prev;
        buf->ubA[i] = smax - cc->u_prev;
        for (int k = 0; k < nu; k++) {
            buf->H[i * nu + k] = core.H(i, k);
            buf->A[i * nu + k] = (k <= i) ? 1.0 : 0.0;
        }
    }
    delete cc;
    *p = ctl_qp_problem{nu, nu, buf->H, buf->g, buf->lb, buf->ub, buf->A, buf->lbA, buf->ubA};
    return DBW_OK;
}

extern "C" dbw_status_t ctl_lgpc_last_qp(const struct ctl_lgpc *c, const struct ctl_lgpc_law *law,
                                         struct ctl_qp_buffers *buf, struct ctl_qp_problem *p,
                                         struct dbw_error *err)
{
    if (!c || !law || !buf || !p)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "lgpc: NULL argument");
    if (!c->qp_valid || !law->designed || !law->cfg.constrained)
        return dbw_error_set(err, DBW_E_STATE, "lgpc: no constrained step since the last reset");
    const GpcCore &core = law->core;
    const int ny = core.ny, nu = core.nu;
    for (int i = 0; i < nu; i++) {
        double h = 0.0;
        for (int j = 0; j < ny; j++)
            h += core.GtQ(i, j) * c->e[j];
        buf->g[i] = -h;
        buf->lb[i] = c->lb[i];
        buf->ub[i] = c->ub[i];
        buf->lbA[i] = c->lbA[i];
        buf->ubA[i] = c->ubA[i];
        for (int k = 0; k < nu; k++) {
            buf->H[i * nu + k] = core.H(i, k);
            buf->A[i * nu + k] = (k <= i) ? 1.0 : 0.0;
        }
    }
    *p = ctl_qp_problem{nu, nu, buf->H, buf->g, buf->lb, buf->ub, buf->A, buf->lbA, buf->ubA};
    return DBW_OK;
}
