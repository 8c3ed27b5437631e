/* ctl_qp.cpp: dense strictly convex QP by the Goldfarb-Idnani dual active-set
 * method (Math. Programming 27, 1983), in the product form of QuadProg
 * (J = L^-T Q, R upper triangular), for two-sided box and row bounds.
 *
 * The method starts at the unconstrained minimiser -H^-1 g and adds the most
 * violated constraint each iteration (dropping those whose multiplier would
 * turn negative), so "the unconstrained solution is feasible" is its first
 * test and costs one pass over the constraints. Each iteration is O(n^2);
 * the Hessian factor J0 is computed once per law (LGPC) or once per sample
 * (E-SSPC, public ctl_qp_solve). No allocation: all storage is fixed-size
 * inside the solver object. */
#include "control/ctl_qp.hpp"

#include <cmath>
#include <cstring>
#include <new>

namespace ctl
{

namespace
{
constexpr double kInf = HUGE_VAL;
/* A constraint counts as violated below -kFeasTol (absolute; the LGPC's
 * bounds are O(0.01 .. 1)). */
constexpr double kFeasTol = 1e-11;
constexpr double kEps = 2.220446049250313e-16;

inline bool finite(double v)
{
    return std::isfinite(v);
}
} // namespace

bool qp_factor(const MatN &H, int n, MatN &J0, uint64_t *flops)
{
    /* Cholesky in place of a lower triangle L (column-major). */
    MatN L;
    L.setZero(n, n);
    double *Ld = L.data();
    const double *Hd = H.data();
    uint64_t fl = 0;
    for (int j = 0; j < n; j++) {
        double s = Hd[(size_t)(j) * (size_t)H.rows() + (size_t)(j)];
        for (int k = 0; k < j; k++)
            s -= Ld[(size_t)(k) * (size_t)n + (size_t)(j)] *
                 Ld[(size_t)(k) * (size_t)n + (size_t)(j)];
        fl += 2u * (uint64_t)j + 1;
        if (!(s > 0.0) || !finite(s))
            return false;
        double ljj = std::sqrt(s);
        Ld[(size_t)(j) * (size_t)n + (size_t)(j)] = ljj;
        for (int i = j + 1; i < n; i++) {
            double t = Hd[(size_t)(j) * (size_t)H.rows() + (size_t)(i)];
            for (int k = 0; k < j; k++)
                t -= Ld[(size_t)(k) * (size_t)n + (size_t)(i)] *
                     Ld[(size_t)(k) * (size_t)n + (size_t)(j)];
            Ld[(size_t)(j) * (size_t)n + (size_t)(i)] = t / ljj;
        }
        fl += (uint64_t)(n - j - 1) * (2u * (uint64_t)j + 1);
    }
    /* Reject a numerically singular factor (condition beyond ~1e14). */
    double dmax = 0, dmin = kInf;
    for (int j = 0; j < n; j++) {
        dmax = std::fmax(dmax, Ld[(size_t)(j) * (size_t)n + (size_t)(j)]);
        dmin = std::fmin(dmin, Ld[(size_t)(j) * (size_t)n + (size_t)(j)]);
    }
    if (n > 0 && dmin < 1e-7 * dmax)
        return false;
    /* J0 = L^-T: solve L' J0 = I column by column (J0 upper triangular). */
    J0.setZero(n, n);
    double *J0d = J0.data();
    for (int c = 0; c < n; c++) {
        /* column c of L^-T = row c of L^-1; L^-1 lower triangular: solve
         * L w = e_c, then J0d[(size_t)(c) * (size_t)n + (size_t)(:)]' ... use J0 = (L^-1)':
         * J0d[(size_t)(c) * (size_t)n + (size_t)(i)] = Linv(c, i). */
        /* w = L^-1 e_c has w_i = 0 for i < c. */
        double w[NMAX];
        for (int i = 0; i < c; i++)
            w[i] = 0.0;
        w[c] = 1.0 / Ld[(size_t)(c) * (size_t)n + (size_t)(c)];
        for (int i = c + 1; i < n; i++) {
            double t = 0.0;
            for (int k = c; k < i; k++)
                t -= Ld[(size_t)(k) * (size_t)n + (size_t)(i)] * w[k];
            w[i] = t / Ld[(size_t)(i) * (size_t)n + (size_t)(i)];
        }
        fl += 1 + (uint64_t)(n - c - 1) * (uint64_t)(n - c) + (uint64_t)(n - c - 1);
        /* Linv(:, c) = w, so J0d[(size_t)(i) * (size_t)n + (size_t)(c)] = Linv(i, c) = w_i. */
        for (int i = c; i < n; i++)
            J0d[(size_t)(i) * (size_t)n + (size_t)(c)] = w[i];
    }
    if (flops)
        *flops += fl;
    return true;
}

bool QpSolver::has_side(int id) const
{
    if (id < 2 * n_) {
        int i = id >> 1;
        return (id & 1) ? finite(in_->ub[i]) : finite(in_->lb[i]);
    }
    int j = (id - 2 * n_) >> 1;
    return (id & 1) ? finite(in_->ubA[j]) : finite(in_->lbA[j]);
}

double QpSolver::bound(int id) const
{
    if (id < 2 * n_) {
        int i = id >> 1;
        return (id & 1) ? -in_->ub[i] : in_->lb[i];
    }
    int j = (id - 2 * n_) >> 1;
    return (id & 1) ? -in_->ubA[j] : in_->lbA[j];
}

double QpSolver::normal_dot(int id, const double *v) const
{
    double sgn = (id & 1) ? -1.0 : 1.0;
    if (id < 2 * n_)
        return sgn * v[id >> 1];
    int j = (id - 2 * n_) >> 1;
    double s = 0.0;
    switch (in_->rows) {
    case Rows::Cumsum:
        for (int i = 0; i <= j; i++)
            s += v[i];
        break;
    case Rows::Diff: s = v[j] - (j > 0 ? v[j - 1] : 0.0); break;
    case Rows::Dense: {
        const double *a = in_->A + (size_t)j * (size_t)n_;
        for (int i = 0; i < n_; i++)
            s += a[i] * v[i];
        break;
    }
    case Rows::None: break;
    }
    return sgn * s;
}

double QpSolver::value(int id) const
{
    return normal_dot(id, x_) - bound(id);
}

void QpSolver::normal_dot_J(int id)
{
    const int n = n_;
    double sgn = (id & 1) ? -1.0 : 1.0;
    if (id < 2 * n) {
        int i = id >> 1;
        for (int k = 0; k < n; k++)
            d_[k] = sgn * Jm(i, k);
        flops_ += (uint64_t)n;
        return;
    }
    int j = (id - 2 * n) >> 1;
    switch (in_->rows) {
    case Rows::Cumsum:
        for (int k = 0; k < n; k++) {
            double s = 0.0;
            for (int i = 0; i <= j; i++)
                s += Jm(i, k);
            d_[k] = sgn * s;
        }
        flops_ += (uint64_t)n * (uint64_t)(j + 1);
        break;
    case Rows::Diff:
        for (int k = 0; k < n; k++)
            d_[k] = sgn * (Jm(j, k) - (j > 0 ? Jm(j - 1, k) : 0.0));
        flops_ += 2u * (uint64_t)n;
        break;
    case Rows::Dense: {
        const double *a = in_->A + (size_t)j * (size_t)n;
        for (int k = 0; k < n; k++) {
            double s = 0.0;
            for (int i = 0; i < n; i++)
                s += a[i] * Jm(i, k);
            d_[k] = sgn * s;
        }
        flops_ += 2u * (uint64_t)n * (uint64_t)n;
        break;
    }
    case Rows::None: break;
    }
}

/* Append the constraint whose d_ = J' n was computed: Givens rotations zero
 * d_[q+1 .. n-1], applied to J's columns; R gets column q = d_[0 .. q]. */
bool QpSolver::add_constraint(int q, double &r_norm)
{
    const int n = n_;
    for (int j = n - 1; j >= q + 1; j--) {
        double cc = d_[j - 1], ss = d_[j];
        double h = std::hypot(cc, ss);
        if (h < kEps * 1e-3)
            continue;
        d_[j] = 0.0;
        ss /= h;
        cc /= h;
        if (cc < 0.0) {
            cc = -cc;
            ss = -ss;
            d_[j - 1] = -h;
        } else {
            d_[j - 1] = h;
        }
        double xny = ss / (1.0 + cc);
        for (int k = 0; k < n; k++) {
            double t1 = Jm(k, j - 1), t2 = Jm(k, j);
            Jm(k, j - 1) = t1 * cc + t2 * ss;
            Jm(k, j) = xny * (t1 + Jm(k, j - 1)) - t2;
        }
        flops_ += 10 + 6u * (uint64_t)n;
    }
    for (int i = 0; i <= q; i++)
        Rm(i, q) = d_[i];
    if (std::fabs(d_[q]) <= 1e-12 * r_norm)
        return false;
    r_norm = std::fmax(r_norm, std::fabs(d_[q]));
    return true;
}

/* Remove the active constraint at position pos (of q active; u_[q] holds the
 * candidate's multiplier and moves down with the rest); restore R upper
 * triangular by Givens rotations, applied to J's columns too. */
void QpSolver::delete_constraint(int pos, int q)
{
    const int n = n_;
    for (int i = pos; i < q - 1; i++) {
        act_[i] = act_[i + 1];
        u_[i] = u_[i + 1];
        for (int j = 0; j < n; j++)
            Rm(j, i) = Rm(j, i + 1);
    }
    act_[q - 1] = -1;
    u_[q - 1] = u_[q];
    u_[q] = 0.0;
    for (int j = 0; j < n; j++)
        Rm(j, q - 1) = 0.0;
    int nq = q - 1;
    for (int j = pos; j < nq; j++) {
        double cc = Rm(j, j), ss = Rm(j + 1, j);
        double h = std::hypot(cc, ss);
        if (h < kEps * 1e-3)
            continue;
        cc /= h;
        ss /= h;
        Rm(j + 1, j) = 0.0;
        if (cc < 0.0) {
            Rm(j, j) = -h;
            cc = -cc;
            ss = -ss;
        } else {
            Rm(j, j) = h;
        }
        double xny = ss / (1.0 + cc);
        for (int k = j + 1; k < nq; k++) {
            double t1 = Rm(j, k), t2 = Rm(j + 1, k);
            Rm(j, k) = t1 * cc + t2 * ss;
            Rm(j + 1, k) = xny * (t1 + Rm(j, k)) - t2;
        }
        for (int k = 0; k < n; k++) {
            double t1 = Jm(k, j), t2 = Jm(k, j + 1);
            Jm(k, j) = t1 * cc + t2 * ss;
            Jm(k, j + 1) = xny * (Jm(k, j) + t1) - t2;
        }
        flops_ += 10 + 6u * (uint64_t)(nq - j - 1) + 6u * (uint64_t)n;
    }
}

static dbw_status_t fail(ctl_qp_info *info, dbw_error *err, dbw_status_t st, ctl_qp_reason reason,
                         const char *msg, int iters)
{
    info->status = st;
    info->reason = reason;
    info->iterations = iters;
    return dbw_error_set(err, st, "qp: %s", msg);
}

dbw_status_t QpSolver::solve(const MatN &J0, const QpIn &in, double *x, double *lam_box,
                             double *lam_A, ctl_qp_info *info, dbw_error *err)
{
    ctl_qp_info dummy;
    if (!info)
        info = &dummy;
    std::memset(info, 0, sizeof *info);
    n_ = in.n;
    m_ = (in.rows == Rows::None) ? 0 : in.m;
    in_ = &in;
    flops_ = 0;
    const int n = n_;
    if (n < 1 || n > NMAX || m_ < 0 || m_ > MMAX || (!in.g && !in.x_unc) || !x ||
        (in.rows != Rows::None && (!in.lbA || !in.ubA)) || (in.rows == Rows::Dense && !in.A) ||
        ((in.rows == Rows::Cumsum || in.rows == Rows::Diff) && m_ != n) ||
        ((in.lb == nullptr) != (in.ub == nullptr)))
        return fail(info, err, DBW_E_INVALID_ARG, CTL_QP_BAD_INPUT, "bad sizes or NULL data", 0);
    int iters = 0;
    int limit = max_iter_ > 0 ? max_iter_ : 4 * (n + 2 * m_) + 10;

    /* Unconstrained minimiser x = -J0 J0' g (or the caller's). */
    const double *J0d = J0.data();
    J_ = J0;
    R_.setZero(n, n);
    if (in.x_unc) {
        for (int i = 0; i < n; i++)
            x_[i] = in.x_unc[i];
    } else {
        double w[NMAX];
        for (int k = 0; k < n; k++) { /* w = J0' g, J0 upper: column k has rows 0..k */
            double s = 0.0;
            for (int i = 0; i <= k; i++)
                s += J0d[(size_t)(k) * (size_t)n + (size_t)(i)] * in.g[i];
            w[k] = s;
        }
        for (int i = 0; i < n; i++) { /* x = -J0 w, row i has columns i..n-1 */
            double s = 0.0;
            for (int k = i; k < n; k++)
                s += J0d[(size_t)(k) * (size_t)n + (size_t)(i)] * w[k];
            x_[i] = -s;
        }
        flops_ += 2u * (uint64_t)n * (uint64_t)(n + 1);
    }
    for (int i = 0; i <= NMAX; i++) {
        act_[i] = -1;
        u_[i] = 0.0;
    }
    std::memset(is_act_, 0, sizeof is_act_);
    for (int i = 0; i < n; i++)
        if (!finite(x_[i]))
            return fail(info, err, DBW_E_NUMERIC, CTL_QP_NAN, "unconstrained minimiser not finite",
                        0);

    double r_norm = 1.0;
    int q = 0;
    bool first = true;
    double rowbuf[MMAX];
    for (;;) {
        /* Step 1: most violated inactive constraint (all values in one pass). */
        int p = -1;
        double sp = -kFeasTol;
        if (in.lb) {
            for (int i = 0; i < n; i++) {
                double lo = x_[i] - in.lb[i], hi = in.ub[i] - x_[i];
                if (lo < sp && !is_act_[2 * i]) {
                    sp = lo;
                    p = 2 * i;
                }
                if (hi < sp && !is_act_[2 * i + 1]) {
                    sp = hi;
                    p = 2 * i + 1;
                }
            }
            flops_ += 2u * (uint64_t)n;
        }
        if (m_ > 0) {
            switch (in.rows) {
            case Rows::Cumsum: {
                double s = 0.0;
                for (int j = 0; j < m_; j++) {
                    s += x_[j];
                    rowbuf[j] = s;
                }
                break;
            }
            case Rows::Diff:
                for (int j = 0; j < m_; j++)
                    rowbuf[j] = x_[j] - (j > 0 ? x_[j - 1] : 0.0);
                break;
            case Rows::Dense:
                for (int j = 0; j < m_; j++) {
                    const double *a = in.A + (size_t)j * (size_t)n;
                    double s = 0.0;
                    for (int i = 0; i < n; i++)
                        s += a[i] * x_[i];
                    rowbuf[j] = s;
                }
                flops_ += 2u * (uint64_t)m_ * (uint64_t)n;
                break;
            case Rows::None: break;
            }
            flops_ += 3u * (uint64_t)m_;
            for (int j = 0; j < m_; j++) {
                int id = 2 * n + 2 * j;
                double lo = rowbuf[j] - in.lbA[j], hi = in.ubA[j] - rowbuf[j];
                if (lo < sp && !is_act_[id]) {
                    sp = lo;
                    p = id;
                }
                if (hi < sp && !is_act_[id + 1]) {
                    sp = hi;
                    p = id + 1;
                }
            }
        }
        if (first) {
            info->unconstrained_feasible = (p < 0);
            first = false;
        }
        if (p < 0)
            break; /* optimal */
        if (iters >= limit)
            return fail(info, err, DBW_E_NUMERIC, CTL_QP_MAX_ITER, "iteration bound reached",
                        iters);
        u_[q] = 0.0;
        double s_p = sp;

        for (;;) { /* Step 2: add constraint p (possibly after removals) */
            normal_dot_J(p);
            /* z = J(:, q:n) d(q:n), as column updates (contiguous) */
            for (int i = 0; i < n; i++)
                z_[i] = 0.0;
            for (int k = q; k < n; k++) {
                const double dk = d_[k];
                const double *col = &Jm(0, k);
                for (int i = 0; i < n; i++)
                    z_[i] += col[i] * dk;
            }
            flops_ += 2u * (uint64_t)n * (uint64_t)(n - q);
            /* r = R(0:q, 0:q)^-1 d(0:q) */
            for (int i = q - 1; i >= 0; i--) {
                double s = d_[i];
                for (int k = i + 1; k < q; k++)
                    s -= Rm(i, k) * r_[k];
                r_[i] = s / Rm(i, i);
            }
            flops_ += (uint64_t)q * (uint64_t)q + (uint64_t)q;
            /* partial step length t1 (dual), full step length t2 (primal) */
            double t1 = kInf;
            int l = -1;
            for (int k = 0; k < q; k++) {
                if (r_[k] > 0.0) {
                    double tk = u_[k] / r_[k];
                    if (tk < t1) {
                        t1 = tk;
                        l = k;
                    }
                }
            }
            double zn = normal_dot(p, z_);
            double dd = 0.0;
            for (int k = 0; k < n; k++)
                dd += d_[k] * d_[k];
            flops_ += 4u * (uint64_t)n + (uint64_t)q;
            double t2 = (zn > 1e-14 * dd) ? -s_p / zn : kInf;
            double t = std::fmin(t1, t2);
            if (!(t < kInf)) {
                info->active_set_size = q;
                return fail(info, err, DBW_E_INFEASIBLE, CTL_QP_INFEASIBLE,
                            "constraints infeasible (no step can satisfy the violated one)", iters);
            }
            if (!finite(t))
                return fail(info, err, DBW_E_NUMERIC, CTL_QP_NAN, "step length not finite", iters);
            if (!(t2 < kInf)) {
                /* dual step only, then drop constraint l */
                for (int k = 0; k < q; k++)
                    u_[k] -= t * r_[k];
                u_[q] += t;
                is_act_[act_[l]] = 0;
                delete_constraint(l, q);
                q--;
                iters++;
                flops_ += 2u * (uint64_t)q;
                if (iters >= limit)
                    return fail(info, err, DBW_E_NUMERIC, CTL_QP_MAX_ITER,
                                "iteration bound reached", iters);
                continue;
            }
            /* primal and dual step */
            for (int i = 0; i < n; i++)
                x_[i] += t * z_[i];
            for (int k = 0; k < q; k++)
                u_[k] -= t * r_[k];
            u_[q] += t;
            flops_ += 2u * (uint64_t)n + 2u * (uint64_t)q;
            iters++;
            if (t2 <= t1) {
                /* full step: p becomes active */
                if (!add_constraint(q, r_norm)) {
                    info->active_set_size = q;
                    return fail(info, err, DBW_E_NUMERIC, CTL_QP_DEPENDENT,
                                "active constraints numerically dependent", iters);
                }
                act_[q] = p;
                is_act_[p] = 1;
                q++;
                break;
            }
            /* partial step: drop l, recompute the candidate's value, retry */
            is_act_[act_[l]] = 0;
            delete_constraint(l, q);
            q--;
            s_p = value(p);
            flops_ += 2u * (uint64_t)n;
            if (iters >= limit)
                return fail(info, err, DBW_E_NUMERIC, CTL_QP_MAX_ITER, "iteration bound reached",
                            iters);
        }
    }
    for (int i = 0; i < n; i++) {
        if (!finite(x_[i]))
            return fail(info, err, DBW_E_NUMERIC, CTL_QP_NAN, "solution not finite", iters);
        x[i] = x_[i];
    }
    if (lam_box)
        for (int i = 0; i < n; i++)
            lam_box[i] = 0.0;
    if (lam_A)
        for (int j = 0; j < m_; j++)
            lam_A[j] = 0.0;
    for (int k = 0; k < q; k++) {
        int id = act_[k];
        double lam = (id & 1) ? u_[k] : -u_[k];
        if (id < 2 * n) {
            if (lam_box)
                lam_box[id >> 1] = lam;
        } else if (lam_A) {
            lam_A[(id - 2 * n) >> 1] = lam;
        }
    }
    info->status = DBW_OK;
    info->reason = CTL_QP_SOLVED;
    info->active_set_size = q;
    info->iterations = iters;
    info->flops = flops_;
    return DBW_OK;
}

bool GpcCore::design(const double *q, double r)
{
    H.setZero(nu, nu);
    GtQ.resize(nu, ny);
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < ny; j++)
            GtQ(i, j) = G(j, i) * q[j];
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nu; j++) {
            double s = 0.0;
            for (int t = 0; t < ny; t++)
                s += GtQ(i, t) * G(t, j);
            H(i, j) = s;
        }
    for (int i = 0; i < nu; i++)
        H(i, i) += r;
    if (!qp_factor(H, nu, J0, nullptr))
        return false;
    /* K = H^-1 G'Q = J0 J0' G'Q */
    K.resize(nu, ny);
    for (int c = 0; c < ny; c++) {
        double w[NMAX];
        for (int k = 0; k < nu; k++) {
            double s = 0.0;
            for (int i = 0; i <= k; i++)
                s += J0(i, k) * GtQ(i, c);
            w[k] = s;
        }
        for (int i = 0; i < nu; i++) {
            double s = 0.0;
            for (int k = i; k < nu; k++)
                s += J0(i, k) * w[k];
            K(i, c) = s;
        }
    }
    for (int i = 0; i < nu; i++)
        for (int c = 0; c < ny; c++)
            if (!std::isfinite(K(i, c)))
                return false;
    return true;
}

void GpcCore::copy_from(const GpcCore &o)
{
    ny = o.ny;
    nu = o.nu;
    G = o.G;
    GtQ = o.GtQ;
    K = o.K;
    H = o.H;
    J0 = o.J0;
}

} // namespace ctl

/* ---- public C API ------------------------------------------------------- */

struct ctl_qp {
    ctl::QpSolver solver;
    ctl::MatN H, J0;
};

extern "C" struct ctl_qp *ctl_qp_create(void)
{
    return new (std::nothrow) ctl_qp();
}

extern "C" void ctl_qp_destroy(struct ctl_qp *qp)
{
    delete qp;
}

extern "C" void ctl_qp_set_max_iter(struct ctl_qp *qp, int max_iter)
{
    if (qp)
        qp->solver.set_max_iter(max_iter > 0 ? max_iter : 0);
}

extern "C" dbw_status_t ctl_qp_solve(struct ctl_qp *qp, const struct ctl_qp_problem *p, double *x,
                                     double *lam_box, double *lam_A, struct ctl_qp_info *info,
                                     struct dbw_error *err)
{
    ctl_qp_info dummy;
    if (!info)
        info = &dummy;
    std::memset(info, 0, sizeof *info);
    info->status = DBW_E_INVALID_ARG;
    info->reason = CTL_QP_BAD_INPUT;
    if (!qp || !p || !x)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: NULL argument");
    const int n = p->n, m = p->m;
    // n is checked before x is written: a caller's n out of range says
    // nothing about the size of its buffer (ASan: 50 writes before n = 51
    // was refused)
    if (n < 1 || n > ctl::NMAX)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: n = %d outside [1, %d]", n, ctl::NMAX);
    for (int i = 0; i < n; i++)
        x[i] = 0.0;
    if (m < 0 || m > ctl::MMAX)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: m = %d outside [0, %d]", m, ctl::MMAX);
    if (!p->H || !p->g || ((p->lb == nullptr) != (p->ub == nullptr)) ||
        (m > 0 && (!p->A || !p->lbA || !p->ubA)))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: NULL H, g, A or bounds");
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            double h = p->H[i * n + j];
            if (!std::isfinite(h))
                return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: H[%d][%d] not finite", i, j);
            if (std::fabs(h - p->H[j * n + i]) > 1e-9 * (1.0 + std::fabs(h)))
                return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: H not symmetric at [%d][%d]", i,
                                     j);
        }
        if (!std::isfinite(p->g[i]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: g[%d] not finite", i);
        if (p->lb && (std::isnan(p->lb[i]) || std::isnan(p->ub[i]) || !(p->lb[i] < p->ub[i]) ||
                      p->lb[i] == HUGE_VAL || p->ub[i] == -HUGE_VAL))
            return dbw_error_set(err, DBW_E_RANGE, "qp: box %d: need lb < ub, got [%g, %g]", i,
                                 p->lb[i], p->ub[i]);
    }
    for (int j = 0; j < m; j++) {
        for (int i = 0; i < n; i++)
            if (!std::isfinite(p->A[j * n + i]))
                return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: A[%d][%d] not finite", j, i);
        if (std::isnan(p->lbA[j]) || std::isnan(p->ubA[j]) || !(p->lbA[j] < p->ubA[j]) ||
            p->lbA[j] == HUGE_VAL || p->ubA[j] == -HUGE_VAL)
            return dbw_error_set(err, DBW_E_RANGE, "qp: row %d: need lbA < ubA, got [%g, %g]", j,
                                 p->lbA[j], p->ubA[j]);
    }
    qp->H.resize(n, n);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            qp->H(i, j) = p->H[i * n + j];
    uint64_t fl = 0;
    if (!ctl::qp_factor(qp->H, n, qp->J0, &fl)) {
        info->status = DBW_E_NUMERIC;
        info->reason = CTL_QP_NOT_CONVEX;
        return dbw_error_set(err, DBW_E_NUMERIC, "qp: H is not positive definite");
    }
    ctl::QpIn in;
    in.n = n;
    in.g = p->g;
    in.lb = p->lb;
    in.ub = p->ub;
    in.rows = m > 0 ? ctl::Rows::Dense : ctl::Rows::None;
    in.m = m;
    in.A = p->A;
    in.lbA = p->lbA;
    in.ubA = p->ubA;
    dbw_status_t st = qp->solver.solve(qp->J0, in, x, lam_box, lam_A, info, err);
    info->flops += fl;
    if (st != DBW_OK)
        for (int i = 0; i < n; i++)
            x[i] = 0.0;
    return st;
}
