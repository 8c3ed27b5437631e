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
/* Guess-and-verify start: the point from the guessed active set is accepted
 * when no constraint is violated by more than kWarmFeasTol (absolute: 1e-9
 * rad of steering in the LGPC) and no multiplier is below -kWarmDualTol
 * times the largest one; each round adds the most violated constraint or
 * drops the most negative multiplier, at most kWarmRounds rounds, then the
 * cold start (exact, with its own bound). */
constexpr double kWarmFeasTol = 1e-9;
constexpr double kWarmDualTol = 1e-9;
constexpr int kWarmRounds = 6;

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

/* The most violated constraint not in the active set at x_: its id and
 * value (n' x - b) in sp, or -1 when none is below thresh (< 0). */
int QpSolver::most_violated(double thresh, double &sp)
{
    const int n = n_;
    const QpIn &in = *in_;
    int p = -1;
    sp = thresh;
    double rowbuf[MMAX];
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
            double acc = 0.0;
            for (int j = 0; j < m_; j++) {
                acc += x_[j];
                rowbuf[j] = acc;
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
                double acc = 0.0;
                for (int i = 0; i < n; i++)
                    acc += a[i] * x_[i];
                rowbuf[j] = acc;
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
    return p;
}

/* The guess for this solve, from the remembered active set (mode Same) or
 * that set moved one step along the horizon (Shift), as ids of the
 * n' x >= b form: only constraints of this problem with a finite side, one
 * side of each, at most n. */
int QpSolver::make_guess(int *ids, Warm mode) const
{
    const int n = n_;
    int k = 0;
    if (mode == Warm::Off)
        return 0;
    auto push = [&](const ActRec &r, int idx) {
        const int lim = r.row ? m_ : n;
        if (idx < 0 || idx >= lim || k >= n)
            return;
        const int id = r.row ? 2 * n + 2 * idx + r.side : 2 * idx + r.side;
        if (!has_side(id))
            return;
        for (int b = 0; b < k; b++)
            if ((ids[b] >> 1) == (id >> 1))
                return;
        ids[k++] = id;
    };
    for (int a = 0; a < last_n_; a++)
        push(last_[a], mode == Warm::Shift ? last_[a].index - 1 : last_[a].index);
    if (mode == Warm::Shift) /* the last entry of the horizon keeps its state */
        for (int a = 0; a < last_n_; a++)
            if (last_[a].index == (last_[a].row ? m_ : n) - 1)
                push(last_[a], last_[a].index);
    return k;
}

void QpCache::copy_from(const QpCache &o)
{
    n = o.n;
    m = o.m;
    rows = o.rows;
    if (o.n < 0)
        return;
    const size_t nv = (size_t)o.n + (size_t)o.m;
    std::memcpy(W, o.W, sizeof(double) * nv * (size_t)o.n);
    std::memcpy(G, o.G, sizeof(double) * nv * nv);
}

/* For every constraint normal a_v, y = J0' a_v (J0 upper triangular,
 * column-major: J0(i, t) at J0d[t n + i]), then W(:, v) = J0 y = H^-1 a_v;
 * the Gram row u is a_v' W(:, u) for the boxes (W's entries) and the rows
 * (their structure applied to W(:, u)). */
void qp_cache_build(const MatN &J0, int n, Rows rows, int m, QpCache &c, uint64_t *flops)
{
    c.n = -1;
    if (n < 1 || n > NMAX || m < 0 || m > NMAX || rows == Rows::Dense ||
        (rows == Rows::None && m != 0) || ((rows == Rows::Cumsum || rows == Rows::Diff) && m > n))
        return;
    const int nv = n + m;
    const double *J0d = J0.data();
    uint64_t fl = 0;
    double y[NMAX], run[NMAX];
    for (int t = 0; t < n; t++)
        run[t] = 0.0;
    for (int v = 0; v < nv; v++) {
        if (v < n) { /* the box e_v */
            for (int t = 0; t < n; t++)
                y[t] = J0d[(size_t)t * (size_t)n + (size_t)v];
        } else if (rows == Rows::Cumsum) { /* e_0 + .. + e_j: a running sum */
            const int j = v - n;
            for (int t = 0; t < n; t++) {
                run[t] += J0d[(size_t)t * (size_t)n + (size_t)j];
                y[t] = run[t];
            }
            fl += (uint64_t)n;
        } else { /* Diff: e_j - e_{j-1} */
            const int j = v - n;
            for (int t = 0; t < n; t++)
                y[t] = J0d[(size_t)t * (size_t)n + (size_t)j] -
                       (j > 0 ? J0d[(size_t)t * (size_t)n + (size_t)(j - 1)] : 0.0);
            fl += (uint64_t)n;
        }
        double *w = &c.W[(size_t)v * (size_t)n];
        for (int i = 0; i < n; i++) { /* w = J0 y, J0 upper triangular */
            double acc = 0.0;
            for (int t = i; t < n; t++)
                acc += J0d[(size_t)t * (size_t)n + (size_t)i] * y[t];
            w[i] = acc;
        }
        fl += (uint64_t)n * (uint64_t)(n + 1);
    }
    for (int u = 0; u < nv; u++) {
        const double *w = &c.W[(size_t)u * (size_t)n];
        double *g = &c.G[(size_t)u * (size_t)nv];
        for (int v = 0; v < n; v++)
            g[v] = w[v];
        double acc = 0.0;
        for (int j = 0; j < m; j++) {
            if (rows == Rows::Cumsum) {
                acc += w[j];
                g[n + j] = acc;
            } else {
                g[n + j] = w[j] - (j > 0 ? w[j - 1] : 0.0);
            }
        }
        fl += (uint64_t)m;
    }
    c.n = n;
    c.m = m;
    c.rows = rows;
    if (flops)
        *flops += fl;
}

/* Gather the Gram entries of rows j0 .. k-1 of guess_ into M_ and factor
 * them in place (lower Cholesky; rows 0 .. j0-1 are factored already and do
 * not depend on later rows); false when the set is (numerically)
 * dependent. */
bool QpSolver::gather_factor(int j0, int k)
{
    const int n = n_;
    auto nv = [n](int id) { return id < 2 * n ? id >> 1 : n + ((id - 2 * n) >> 1); };
    const int nvt = n + m_; /* the Gram matrix's row length */
    for (int a = j0; a < k; a++) {
        const int va = nv(guess_[a]);
        const double sa = (guess_[a] & 1) ? -1.0 : 1.0;
        for (int b = 0; b <= a; b++) {
            const double sb = (guess_[b] & 1) ? -1.0 : 1.0;
            M_[(size_t)a * NMAX + (size_t)b] =
                sa * sb * cache_->G[(size_t)va * (size_t)nvt + (size_t)nv(guess_[b])];
        }
    }
    for (int j = j0; j < k; j++)
        if (!factor_row(j))
            return false;
    return true;
}

/* Row j of the Cholesky factor of M_ (rows 0 .. j-1 factored, M_'s row j
 * gathered): C(j, 0 .. j) in place. false: dependent. */
bool QpSolver::factor_row(int j)
{
    double *cj = &M_[(size_t)j * NMAX];
    double d = cj[j];
    const double mjj = d;
    for (int b = 0; b < j; b++) {
        const double *cb = &M_[(size_t)b * NMAX];
        double t = cj[b];
        for (int p = 0; p < b; p++)
            t -= cj[p] * cb[p];
        t /= cb[b];
        cj[b] = t;
        d -= t * t;
    }
    flops_ += (uint64_t)j * (uint64_t)(j + 2);
    if (!(d > 1e-12 * mjj) || !finite(d))
        return false;
    cj[j] = std::sqrt(d);
    return true;
}

/* Guess-and-verify start from the k constraints in guess_ (x_ holds the
 * unconstrained minimiser x_u; the cache is built). The point that makes
 * them active,
 *   x = x_u + H^-1 N lam,  (N' H^-1 N) lam = b - N' x_u,
 * with N' H^-1 N gathered from the cache (C C' = it, Cholesky) and
 * H^-1 N = W's columns. It is the solution when it violates no constraint
 * and lam >= 0 (the KKT conditions of a strictly convex QP, which has one
 * solution). Otherwise the round drops the most negative multiplier (and
 * factors again) or adds the most violated constraint (one more row of the
 * factor), at most kWarmRounds rounds. True: x_, act_ and u_ hold the
 * solution and its q_out active constraints (is_act_ unset); false: the
 * caller starts cold. rounds counts the solves made. */
bool QpSolver::try_guess(int k, int &q_out, int &rounds)
{
    const int n = n_;
    auto nv = [n](int id) { return id < 2 * n ? id >> 1 : n + ((id - 2 * n) >> 1); };
    const int nvt = n + m_; /* the Gram matrix's row length */
    double xu[NMAX];
    for (int i = 0; i < n; i++)
        xu[i] = x_[i];
    /* rows of M_ factored for the same leading constraints in the previous
     * solve stay valid (the Gram matrix is the cache's) */
    int j0 = 0;
    while (j0 < k && j0 < fact_k_ && fact_ids_[j0] == guess_[j0])
        j0++;
    fact_k_ = 0;
    if (!gather_factor(j0, k))
        return false;
    /* the rows' values at x_u, once (normal_dot of a cumulative-sum row is O(n)) */
    double rowu[MMAX];
    for (int j = 0; j < m_; j++) {
        switch (in_->rows) {
        case Rows::Cumsum: rowu[j] = (j > 0 ? rowu[j - 1] : 0.0) + xu[j]; break;
        case Rows::Diff: rowu[j] = xu[j] - (j > 0 ? xu[j - 1] : 0.0); break;
        case Rows::Dense:
        case Rows::None: rowu[j] = 0.0; break; /* not cached (see solve) */
        }
    }
    auto value_u = [&](int id) { /* n_id' x_u */
                                 const double sg = (id & 1) ? -1.0 : 1.0;
                                 return sg * (id < 2 * n ? xu[id >> 1] : rowu[(id - 2 * n) >> 1]);
    };
    for (rounds = 0; rounds < kWarmRounds;) {
        rounds++;
        /* lam = C'^-1 C^-1 (b - N' x_u) */
        for (int a = 0; a < k; a++) { /* C y = r (rows of C contiguous) */
            const double *ca = &M_[(size_t)a * NMAX];
            double t = bound(guess_[a]) - value_u(guess_[a]);
            for (int p = 0; p < a; p++)
                t -= ca[p] * lam_[p];
            lam_[a] = t / ca[a];
        }
        for (int a = k - 1; a >= 0; a--) { /* C' lam = y, by rows of C */
            const double *ca = &M_[(size_t)a * NMAX];
            const double la = lam_[a] / ca[a];
            lam_[a] = la;
            for (int p = 0; p < a; p++)
                lam_[p] -= ca[p] * la;
        }
        flops_ += 2u * (uint64_t)k * (uint64_t)(k + 1) + (uint64_t)k;
        double lmax = 1.0;
        for (int a = 0; a < k; a++) {
            if (!finite(lam_[a]))
                return false;
            lmax = std::fmax(lmax, std::fabs(lam_[a]));
        }
        int neg = -1;
        double lmin = -kWarmDualTol * lmax;
        for (int a = 0; a < k; a++)
            if (lam_[a] < lmin) {
                lmin = lam_[a];
                neg = a;
            }
        if (neg >= 0) { /* not active at the solution: drop it, factor its rows on again */
            for (int a = neg; a + 1 < k; a++)
                guess_[a] = guess_[a + 1];
            k--;
            if (!gather_factor(neg, k))
                return false;
            continue;
        }
        /* x = x_u + sum_a lam_a s_a W(:, v_a) */
        for (int i = 0; i < n; i++)
            x_[i] = xu[i];
        for (int a = 0; a < k; a++) {
            const double c = (guess_[a] & 1) ? -lam_[a] : lam_[a];
            const double *w = &cache_->W[(size_t)nv(guess_[a]) * (size_t)n];
            for (int i = 0; i < n; i++)
                x_[i] += c * w[i];
        }
        flops_ += 2u * (uint64_t)n * (uint64_t)k;
        double sp = 0.0;
        const int p = most_violated(-kWarmFeasTol, sp);
        if (p < 0) {
            for (int a = 0; a < k; a++) {
                act_[a] = guess_[a];
                u_[a] = std::fmax(lam_[a], 0.0);
                fact_ids_[a] = guess_[a];
            }
            fact_k_ = k;
            q_out = k;
            return true;
        }
        if (k >= n)
            return false;
        /* add p: one more row of M and of its factor */
        guess_[k] = p;
        const int vp = nv(p);
        const double sgp = (p & 1) ? -1.0 : 1.0;
        for (int b = 0; b <= k; b++) {
            const double sb = (guess_[b] & 1) ? -1.0 : 1.0;
            M_[(size_t)k * NMAX + (size_t)b] =
                sgp * sb * cache_->G[(size_t)vp * (size_t)nvt + (size_t)nv(guess_[b])];
        }
        if (!factor_row(k))
            return false;
        k++;
    }
    return false;
}

/* Remember the k active constraints ids (for the next solve's guess). */
void QpSolver::remember(const int *ids, int k)
{
    const int n = n_;
    last_n_ = 0;
    for (int a = 0; a < k && last_n_ < NMAX; a++) {
        const int id = ids[a];
        ActRec r;
        r.side = (unsigned char)(id & 1);
        if (id < 2 * n) {
            r.row = 0;
            r.index = (short)(id >> 1);
        } else {
            r.row = 1;
            r.index = (short)((id - 2 * n) >> 1);
        }
        last_[last_n_++] = r;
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

    /* the warm start: the guessed active set, verified (try_guess); when the
     * guess of the solver's mode is rejected, that of the other mode (Same
     * <-> Shift), then the cold start */
    int q = 0;
    bool solved = false;
    double sp0 = 0.0;
    /* the warm start needs the cache: structured rows (or none) only */
    const bool cacheable =
        in.rows == Rows::None || in.rows == Rows::Cumsum || in.rows == Rows::Diff;
    if (warm_ != Warm::Off && cacheable && last_n_ > 0 && most_violated(-kFeasTol, sp0) >= 0) {
        /* the cache for this J0: the caller's when it fits, else our own */
        if (cn_ != n || cm_ != m_ || crows_ != in.rows ||
            (in.factor_id != 0
                 ? in.factor_id != cid_
                 : std::memcmp(Jc_, J0.data(), sizeof(double) * (size_t)n * (size_t)n) != 0)) {
            std::memcpy(Jc_, J0.data(), sizeof(double) * (size_t)n * (size_t)n);
            cn_ = n;
            cm_ = m_;
            crows_ = in.rows;
            cid_ = in.factor_id;
            own_built_ = false;
            fact_k_ = 0; /* M_'s factor was of the old Gram matrix */
        }
        if (in.cache && in.cache->n == n && in.cache->m == m_ && in.cache->rows == in.rows) {
            cache_ = in.cache;
        } else {
            if (!own_built_) {
                qp_cache_build(J0, n, in.rows, m_, own_, &flops_);
                own_built_ = true;
                info->cache_built = 1;
            }
            cache_ = &own_;
        }
        double xsave[NMAX];
        for (int i = 0; i < n; i++)
            xsave[i] = x_[i];
        const Warm modes[2] = {warm_, warm_ == Warm::Same ? Warm::Shift : Warm::Same};
        for (int t = 0; t < 2 && !solved; t++) {
            const int k_guess = make_guess(guess_, modes[t]);
            if (k_guess == 0)
                continue;
            int rounds = 0;
            solved = try_guess(k_guess, q, rounds);
            info->warm_start = solved ? CTL_QP_START_GUESS : CTL_QP_START_GUESS_REJECTED;
            info->warm_rounds += rounds;
            if (!solved) {
                q = 0;
                for (int i = 0; i < n; i++)
                    x_[i] = xsave[i];
                for (int i = 0; i <= NMAX; i++) {
                    act_[i] = -1;
                    u_[i] = 0.0;
                }
            }
        }
    }
    last_n_ = 0;           /* remembered again only by a successful solve */
    bool jr_ready = false; /* J_ = J0, R_ = 0: made at the first addition */

    double r_norm = 1.0;
    bool first = true;
    while (!solved) {
        /* Step 1: most violated inactive constraint (all values in one pass). */
        double sp = 0.0;
        int p = most_violated(-kFeasTol, sp);
        if (first) {
            info->unconstrained_feasible = (p < 0);
            first = false;
        }
        if (p < 0)
            break; /* optimal */
        if (iters >= limit)
            return fail(info, err, DBW_E_NUMERIC, CTL_QP_MAX_ITER, "iteration bound reached",
                        iters);
        if (!jr_ready) {
            J_ = J0;
            R_.setZero(n, n);
            jr_ready = true;
        }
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
    if (warm_ != Warm::Off)
        remember(act_, q);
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
    /* the previous solve's H (checked, J0 its factor) and A (checked, rows
     * its structure), row-major as the caller gave them */
    double Hc[ctl::NMAX * ctl::NMAX];
    double Ac[ctl::MMAX * ctl::NMAX];
    int n = 0, m = 0;
    bool have_factor = false, have_rows = false;
    ctl::Rows rows = ctl::Rows::None;
    uint64_t factor_id = 0; /* counts the factors made: names J0 for the solver's cache */
    /* the warm-start cache ctl_qp_prepare built, for factor cache_id (0: none) */
    ctl::QpCache cache;
    uint64_t cache_id = 0;
};

/* The structure of A (m x n, row-major): Cumsum or Diff when it is exactly
 * that pattern with m = n, else Dense. */
static ctl::Rows rows_of(const double *A, int m, int n)
{
    if (m != n)
        return ctl::Rows::Dense;
    bool cum = true, diff = true;
    for (int j = 0; j < m && (cum || diff); j++)
        for (int i = 0; i < n; i++) {
            const double a = A[(size_t)j * (size_t)n + (size_t)i];
            cum = cum && a == (i <= j ? 1.0 : 0.0);
            diff = diff && a == (i == j ? 1.0 : i == j - 1 ? -1.0 : 0.0);
        }
    return cum ? ctl::Rows::Cumsum : diff ? ctl::Rows::Diff : ctl::Rows::Dense;
}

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

extern "C" void ctl_qp_set_warm(struct ctl_qp *qp, enum ctl_qp_warm mode)
{
    if (!qp)
        return;
    qp->solver.set_warm(mode == CTL_QP_WARM_SAME    ? ctl::Warm::Same
                        : mode == CTL_QP_WARM_SHIFT ? ctl::Warm::Shift
                                                    : ctl::Warm::Off);
    qp->solver.forget();
}

/* H and A of p into qp: when they are the previous call's (bit for bit)
 * nothing is done (already checked, H factorised, A's structure known);
 * else checked (finite, H symmetric), H factorised (a new factor_id) and
 * A's structure found. n, m and the pointers are checked by the caller. */
static dbw_status_t take_HA(struct ctl_qp *qp, const struct ctl_qp_problem *p, uint64_t *fl,
                            struct ctl_qp_info *info, struct dbw_error *err)
{
    const int n = p->n, m = p->m;
    const size_t hn = sizeof(double) * (size_t)n * (size_t)n,
                 an = sizeof(double) * (size_t)m * (size_t)n;
    const bool same_H = qp->have_factor && qp->n == n && std::memcmp(qp->Hc, p->H, hn) == 0;
    const bool same_A =
        qp->have_rows && qp->n == n && qp->m == m && (m == 0 || std::memcmp(qp->Ac, p->A, an) == 0);
    if (!same_H)
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double h = p->H[i * n + j];
                if (!std::isfinite(h))
                    return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: H[%d][%d] not finite", i, j);
                if (std::fabs(h - p->H[j * n + i]) > 1e-9 * (1.0 + std::fabs(h)))
                    return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: H not symmetric at [%d][%d]",
                                         i, j);
            }
    if (!same_A)
        for (int j = 0; j < m; j++)
            for (int i = 0; i < n; i++)
                if (!std::isfinite(p->A[j * n + i]))
                    return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: A[%d][%d] not finite", j, i);
    if (!same_H) {
        qp->have_factor = false;
        qp->H.resize(n, n);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                qp->H(i, j) = p->H[i * n + j];
        if (!ctl::qp_factor(qp->H, n, qp->J0, fl)) {
            info->status = DBW_E_NUMERIC;
            info->reason = CTL_QP_NOT_CONVEX;
            return dbw_error_set(err, DBW_E_NUMERIC, "qp: H is not positive definite");
        }
        std::memcpy(qp->Hc, p->H, hn);
        qp->have_factor = true;
        qp->factor_id++;
    }
    if (!same_A) {
        qp->rows = m > 0 ? rows_of(p->A, m, n) : ctl::Rows::None;
        if (m > 0)
            std::memcpy(qp->Ac, p->A, an);
        qp->have_rows = true;
        qp->cache_id = 0; /* the cache was of the old rows */
    }
    qp->n = n;
    qp->m = m;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_qp_prepare(struct ctl_qp *qp, const struct ctl_qp_problem *p,
                                       uint64_t *flops, struct dbw_error *err)
{
    if (!qp || !p)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: NULL argument");
    const int n = p->n, m = p->m;
    if (n < 1 || n > ctl::NMAX)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: n = %d outside [1, %d]", n, ctl::NMAX);
    if (m < 0 || m > ctl::MMAX)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: m = %d outside [0, %d]", m, ctl::MMAX);
    if (!p->H || (m > 0 && !p->A))
        return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: NULL H or A");
    ctl_qp_info info;
    uint64_t fl = 0;
    dbw_status_t st = take_HA(qp, p, &fl, &info, err);
    if (st != DBW_OK)
        return st;
    if (qp->cache_id != qp->factor_id) {
        ctl::qp_cache_build(qp->J0, n, qp->rows, m, qp->cache, &fl);
        qp->cache_id = qp->cache.n == n ? qp->factor_id : 0; /* dense rows: no cache */
    }
    if (flops)
        *flops = fl;
    return DBW_OK;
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
        if (!std::isfinite(p->g[i]))
            return dbw_error_set(err, DBW_E_INVALID_ARG, "qp: g[%d] not finite", i);
        if (p->lb && (std::isnan(p->lb[i]) || std::isnan(p->ub[i]) || !(p->lb[i] < p->ub[i]) ||
                      p->lb[i] == HUGE_VAL || p->ub[i] == -HUGE_VAL))
            return dbw_error_set(err, DBW_E_RANGE, "qp: box %d: need lb < ub, got [%g, %g]", i,
                                 p->lb[i], p->ub[i]);
    }
    for (int j = 0; j < m; j++)
        if (std::isnan(p->lbA[j]) || std::isnan(p->ubA[j]) || !(p->lbA[j] < p->ubA[j]) ||
            p->lbA[j] == HUGE_VAL || p->ubA[j] == -HUGE_VAL)
            return dbw_error_set(err, DBW_E_RANGE, "qp: row %d: need lbA < ubA, got [%g, %g]", j,
                                 p->lbA[j], p->ubA[j]);
    uint64_t fl = 0;
    dbw_status_t st0 = take_HA(qp, p, &fl, info, err);
    if (st0 != DBW_OK)
        return st0;
    ctl::QpIn in;
    in.n = n;
    in.g = p->g;
    in.lb = p->lb;
    in.ub = p->ub;
    in.rows = qp->rows;
    in.factor_id = qp->factor_id;
    in.cache = qp->cache_id == qp->factor_id ? &qp->cache : nullptr; /* ctl_qp_prepare's */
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
