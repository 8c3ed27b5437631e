/* ctl_qp.hpp: internal C++ interface of the dense QP solver (Goldfarb-Idnani
 * dual active set) and of the GPC core shared by the kinematic LGPC and the
 * dynamic GPC. Not part of the public API (ctl.h). Fixed maximum sizes
 * everywhere: nothing here allocates after construction. */
#ifndef DBW_CTL_QP_HPP
#define DBW_CTL_QP_HPP

#include <Eigen/Core>
#include <cstdint>

#include "control/ctl.h"

namespace ctl
{

constexpr int NMAX = CTL_HORIZON_MAX;     /* QP variables, control horizon */
constexpr int MMAX = CTL_QP_ROWS_MAX;     /* general rows */
constexpr int YMAX = 2 * CTL_HORIZON_MAX; /* stacked outputs of a 2-output GPC */

using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, NMAX, NMAX>;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, NMAX, 1>;
using VecY = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, YMAX, 1>;
using MatYN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, YMAX, NMAX>;
using MatNY = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, NMAX, YMAX>;

/* Structure of the general rows of a QP. */
enum class Rows {
    None,   /* m = 0 */
    Dense,  /* A given row-major, m x n */
    Cumsum, /* row j = [1 .. 1 (j + 1 ones), 0 ..], m = n: cumulative sums */
    Diff,   /* row 0 = e0, row j = e_j - e_{j-1}, m = n: differences */
};

/* The warm-start cache of a factor J0 and a structure of the rows: for every
 * constraint normal a_v (v < n: the box e_v; v >= n: general row v - n),
 * W(:, v) = H^-1 a_v and the Gram matrix a_v' H^-1 a_u, so the matrix of
 * any guessed active set is gathered, not computed. Compact: W row v at
 * W[v * n], Gram row u at G[u * (n + m)]. n < 0: not built. Built by
 * qp_cache_build (O((n + m) n^2)); the solver builds its own when the
 * caller gives none (QpIn.cache), the LGPC law builds it with the law (J2). */
struct QpCache {
    static constexpr int kNV = 2 * NMAX;
    int n = -1, m = -1;
    Rows rows = Rows::None;
    double W[kNV * NMAX];
    double G[kNV * kNV];
    /* copy the used part only (a law copy under the model lock) */
    void copy_from(const QpCache &o);
};

/* Build c for the factor J0 (n x n, of qp_factor) and rows None, Cumsum or
 * Diff with m rows (a Dense structure leaves c unbuilt: c.n = -1). Adds its
 * operations to *flops (may be nullptr). Allocates nothing. */
void qp_cache_build(const MatN &J0, int n, Rows rows, int m, QpCache &c, uint64_t *flops);

struct QpIn {
    int n = 0;
    const double *g = nullptr;  /* n; may be nullptr when x_unc is given (the dual
                                 * method needs g only for the start point) */
    const double *lb = nullptr; /* n or nullptr (no box) */
    const double *ub = nullptr;
    Rows rows = Rows::None;
    int m = 0;
    const double *A = nullptr;   /* Dense only, row-major m x n */
    const double *lbA = nullptr; /* m */
    const double *ubA = nullptr;
    const double *x_unc = nullptr; /* optional: the unconstrained minimiser -H^-1 g, if known */
    /* optional: nonzero names the factor J0 for this solver (a new value for
     * every new factor), so the warm-start cache need not compare J0 with
     * its copy; 0: compared */
    uint64_t factor_id = 0;
    /* optional: the warm-start cache of this J0 and these rows, built beside
     * the factor (qp_cache_build; the LGPC law's, made in J2): the solver
     * uses it instead of building its own in the step when n, m and rows
     * match; the caller promises it was built from this J0 */
    const QpCache *cache = nullptr;
};

/* Cholesky H = L L' and J0 = L^-T (upper triangular), n <= NMAX. Returns false
 * if H is not (numerically) positive definite. Adds its operations to *flops. */
bool qp_factor(const MatN &H, int n, MatN &J0, uint64_t *flops);

/* Where a solve starts (ctl.h, enum ctl_qp_warm): Off, the unconstrained
 * minimiser only; Same, the previous solve's active set as a guess; Shift,
 * that set moved one step along a receding horizon (box i and row j of the
 * previous sample are box i-1 and row j-1 now; the last entry keeps its
 * state). */
enum class Warm { Off, Same, Shift };

/* One remembered active constraint, by structure (valid across sizes). */
struct ActRec {
    unsigned char row;  /* 0: box, 1: general row */
    unsigned char side; /* 0: lower bound active, 1: upper */
    short index;        /* variable (box) or row */
};

/* Dual active-set workspace. */
class QpSolver
{
  public:
    void set_max_iter(int it)
    {
        max_iter_ = it;
    }
    void set_warm(Warm w)
    {
        warm_ = w;
    }
    /* Forget the remembered active set (the next solve starts cold). */
    void forget()
    {
        last_n_ = 0;
    }
    /* Solve with the factor J0 of H (from qp_factor). x: n; lam_box: n,
     * lam_A: m (may be nullptr). info always filled. With a warm mode and a
     * remembered active set, first the guess-and-verify start (try_guess)
     * from the mode's guess, then from the other mode's; when neither
     * verifies, the cold dual active set from the unconstrained minimiser.
     * The active set of a successful solve is remembered for the next one. */
    dbw_status_t solve(const MatN &J0, const QpIn &in, double *x, double *lam_box, double *lam_A,
                       ctl_qp_info *info, dbw_error *err);

  private:
    int n_ = 0, m_ = 0;
    const QpIn *in_ = nullptr;
    int max_iter_ = 0;
    Warm warm_ = Warm::Off;
    ActRec last_[NMAX];
    int last_n_ = 0;
    /* warm-start cache: the one in use (the caller's QpIn.cache, or own_
     * built from J0 by qp_cache_build) and the factor it is for: a copy of J0
     * (Jc_) or its factor_id (cid_), the sizes and structure */
    QpCache own_;
    bool own_built_ = false; /* own_ was built for Jc_ */
    const QpCache *cache_ = &own_;
    double Jc_[NMAX * NMAX];
    int cn_ = -1, cm_ = -1;
    Rows crows_ = Rows::None;
    uint64_t cid_ = 0; /* the factor_id it was built for (0: none given) */
    /* guess-and-verify scratch: the gathered Gram matrix of the guess and
     * its Cholesky factor C (lower triangle, row-major: C(a, b) at
     * M_[a * NMAX + b]) */
    double M_[NMAX * NMAX];
    double lam_[NMAX];
    int guess_[NMAX];
    int fact_ids_[NMAX]; /* the constraints whose Gram rows M_ holds factored */
    int fact_k_ = 0;
    MatN J_, R_;
    double x_[NMAX], z_[NMAX], d_[NMAX], r_[NMAX];
    /* element access of J_ and R_ (column-major, leading dimension n_)
     * without Eigen's per-coefficient range assertions on the hot path */
    double &Jm(int i, int k)
    {
        return J_.data()[(size_t)k * (size_t)n_ + (size_t)i];
    }
    double &Rm(int i, int k)
    {
        return R_.data()[(size_t)k * (size_t)n_ + (size_t)i];
    }
    double u_[NMAX + 1];
    int act_[NMAX + 1]; /* active constraint ids, in order */
    unsigned char is_act_[2 * NMAX + 2 * MMAX];
    uint64_t flops_ = 0;

    bool has_side(int id) const;
    double bound(int id) const;                       /* b of n' x >= b */
    double value(int id) const;                       /* n' x - b at x_ */
    void normal_dot_J(int id);                        /* d_ = J_' n */
    double normal_dot(int id, const double *v) const; /* n' v */
    bool add_constraint(int q, double &r_norm);
    void delete_constraint(int pos, int q);
    int most_violated(double thresh, double &sp);
    int make_guess(int *ids, Warm mode) const;
    bool gather_factor(int j0, int k);
    bool factor_row(int j);
    bool try_guess(int k, int &q_out, int &rounds);
    void remember(const int *ids, int k);
};

/* GPC core for one input and stacked outputs: prediction y^ = G du + f.
 * design() builds H = G' Q G + r I, G' Q, K = H^-1 G' Q (k = its first row)
 * and J0. */
struct GpcCore {
    int ny = 0, nu = 0;
    MatYN G;
    MatNY GtQ, K;
    MatN H, J0;

    /* G must be filled (ny x nu) before; q has ny weights. */
    bool design(const double *q, double r);
    void copy_from(const GpcCore &o);
};

/* Flop accounting conventions: a multiply-add = 2, +,-,*,/ = 1, sqrt = 1,
 * sin/cos/atan/exp = 1 each (the paper's Table I style counts). */

} // namespace ctl

#endif
