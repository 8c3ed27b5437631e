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
};

/* Cholesky H = L L' and J0 = L^-T (upper triangular), n <= NMAX. Returns false
 * if H is not (numerically) positive definite. Adds its operations to *flops. */
bool qp_factor(const MatN &H, int n, MatN &J0, uint64_t *flops);

/* Dual active-set workspace. */
class QpSolver
{
  public:
    void set_max_iter(int it)
    {
        max_iter_ = it;
    }
    /* Solve with the factor J0 of H (from qp_factor). x: n; lam_box: n,
     * lam_A: m (may be nullptr). info always filled. */
    dbw_status_t solve(const MatN &J0, const QpIn &in, double *x, double *lam_box, double *lam_A,
                       ctl_qp_info *info, dbw_error *err);

  private:
    int n_ = 0, m_ = 0;
    const QpIn *in_ = nullptr;
    int max_iter_ = 0;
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
