// ctl_path.cpp: reference path (spline + dense arc-length table), windowed
// nearest-point projection, abs2Local and the Pure-Pursuit approaching path
// (the paper's Reference Trajectory Supervisor-Generator). All allocation is
// in ctl_path_create and ctl_path_create_capacity; every other call
// (ctl_path_rebuild too) is bounded and allocation-free.
#include "control/ctl.h"

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "control/ctl_internal.hpp"

using ctl_detail::clamp;
using ctl_detail::is_fin;
using ctl_detail::wrap_pi;

struct ctl_path {
    size_t n; // dense samples (0: empty, a capacity path before its first rebuild)
    int has_speed;
    double length_m;
    ctl_path_config cfg;
    size_t points_max, samples_max; // capacity (ctl_path_create: exactly its path)
    double *s, *x, *y, *h, *k, *v;  // one block, samples_max each
    double *work;                   // the same block: the spline's 7 arrays of points_max
};

namespace
{

constexpr size_t kMaxDense = CTL_PATH_SAMPLES_MAX;
constexpr double kMinChord_m = 1e-6;
constexpr size_t kSampleArrays = 6; // s, x, y, h, k, v
constexpr size_t kWorkArrays = 7;   // fill()'s t, fx, fy, Mx, My and the solver's c, d

// Natural cubic spline second derivatives M for values f at knots t (n >= 3).
// Work arrays c (n) and d (n) are caller-provided. Thomas algorithm.
void spline_second_derivs(const double *t, const double *f, size_t n, double *M, double *c,
                          double *d)
{
    M[0] = M[n - 1] = 0.0;
    if (n < 3)
        return;
    // Interior equations i = 1..n-2: h0 M[i-1] + 2(h0 + h1) M[i] + h1 M[i+1] = r
    size_t m = n - 2;
    for (size_t j = 0; j < m; j++) {
        size_t i = j + 1;
        double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
        double a = h0, b = 2.0 * (h0 + h1), cc = h1;
        double r = 6.0 * ((f[i + 1] - f[i]) / h1 - (f[i] - f[i - 1]) / h0);
        if (j == 0) {
            c[j] = cc / b;
            d[j] = r / b;
        } else {
            double den = b - a * c[j - 1];
            c[j] = cc / den;
            d[j] = (r - a * d[j - 1]) / den;
        }
    }
    M[m] = d[m - 1];
    for (size_t j = m - 1; j-- > 0;)
        M[j + 1] = d[j] - c[j] * M[j + 2];
}

// Evaluate spline segment [t0, t1] with values f0, f1 and second derivatives
// M0, M1 at t: value, first and second derivative.
// First derivative of the spline piece [t0, t1] at t (spline_eval's fd).
double spline_deriv(double t0, double t1, double f0, double f1, double M0, double M1, double t)
{
    double h = t1 - t0;
    double a = (t1 - t) / h, b = (t - t0) / h;
    return (f1 - f0) / h + (-(3.0 * a * a - 1.0) * M0 + (3.0 * b * b - 1.0) * M1) * h / 6.0;
}

void spline_eval(double t0, double t1, double f0, double f1, double M0, double M1, double t,
                 double *f, double *fd, double *fdd)
{
    double h = t1 - t0;
    double a = (t1 - t) / h, b = (t - t0) / h;
    *f = a * f0 + b * f1 + ((a * a * a - a) * M0 + (b * b * b - b) * M1) * h * h / 6.0;
    *fd = spline_deriv(t0, t1, f0, f1, M0, M1, t);
    *fdd = a * M0 + b * M1;
}

// Index i of the dense segment [i, i+1] that holds s (clamped).
size_t seg_of(const ctl_path *p, double s)
{
    if (s <= p->s[0])
        return 0;
    if (s >= p->s[p->n - 1])
        return p->n - 2;
    size_t lo = 0, hi = p->n - 1; // s[lo] <= s < s[hi]
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (p->s[mid] <= s)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

void point_on_seg(const ctl_path *p, size_t i, double u, ctl_path_point *out)
{
    auto lerp = [u](double a, double b) { return a + (b - a) * u; };
    out->s_m = lerp(p->s[i], p->s[i + 1]);
    out->x_m = lerp(p->x[i], p->x[i + 1]);
    out->y_m = lerp(p->y[i], p->y[i + 1]);
    out->heading_rad = lerp(p->h[i], p->h[i + 1]);
    out->curvature_1_m = lerp(p->k[i], p->k[i + 1]);
    out->speed_m_s = lerp(p->v[i], p->v[i + 1]);
}

// Point at any s, extrapolated straight along the end headings outside
// [0, length]; *past_end set when s > length.
void point_ext(const ctl_path *p, double s, ctl_path_point *out, int *past_end)
{
    if (s > p->length_m) {
        ctl_path_point_at(p, p->length_m, out);
        double e = s - p->length_m;
        out->x_m += e * std::cos(out->heading_rad);
        out->y_m += e * std::sin(out->heading_rad);
        out->s_m = s;
        out->curvature_1_m = 0.0;
        *past_end = 1;
        return;
    }
    ctl_path_point_at(p, s, out);
}

bool pose_ok(const ctl_pose *q)
{
    return q && is_fin(q->x_m) && is_fin(q->y_m) && is_fin(q->theta_rad);
}

} // namespace

extern "C" void ctl_path_config_default(struct ctl_path_config *cfg)
{
    cfg->ds_m = 0.05;
    cfg->window_back_m = 2.0;
    cfg->window_fwd_m = 6.0;
}

namespace
{

// Every check of ctl_path_create / ctl_path_rebuild on the arguments, before
// anything is written: the config (defaults for NULL) into *cfg and the dense
// sample count into *total (the chord parameter t and the segment counts
// exactly as fill() has them).
dbw_status_t check_input(const struct ctl_waypoint *wp, size_t n, int has_speed,
                         const struct ctl_path_config *cfg_in, ctl_path_config *cfg, size_t *total,
                         struct dbw_error *err)
{
    if (!wp)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: waypoints NULL");
    if (n < 2)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: %zu waypoint(s), need at least 2", n);
    ctl_path_config_default(cfg);
    if (cfg_in)
        *cfg = *cfg_in;
    if (!is_fin(cfg->ds_m) || !(cfg->ds_m > 0.0) || cfg->ds_m > 1.0)
        return dbw_error_set(err, DBW_E_RANGE, "path: ds_m = %g outside (0, 1]", cfg->ds_m);
    if (!is_fin(cfg->window_back_m) || !(cfg->window_back_m >= 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "path: window_back_m = %g must be >= 0",
                             cfg->window_back_m);
    if (!is_fin(cfg->window_fwd_m) || !(cfg->window_fwd_m > 0.0))
        return dbw_error_set(err, DBW_E_RANGE, "path: window_fwd_m = %g must be > 0",
                             cfg->window_fwd_m);
    for (size_t i = 0; i < n; i++) {
        if (!is_fin(wp[i].x_m) || !is_fin(wp[i].y_m))
            return dbw_error_set(err, DBW_E_RANGE, "path: waypoint %zu: non-finite coordinate", i);
        if (has_speed && (!is_fin(wp[i].speed_m_s) || wp[i].speed_m_s < 0.0))
            return dbw_error_set(err, DBW_E_RANGE, "path: waypoint %zu: speed %g not finite >= 0",
                                 i, wp[i].speed_m_s);
        if (i > 0 && std::hypot(wp[i].x_m - wp[i - 1].x_m, wp[i].y_m - wp[i - 1].y_m) < kMinChord_m)
            return dbw_error_set(err, DBW_E_RANGE,
                                 "path: waypoint %zu repeats waypoint %zu (%g, %g)", i, i - 1,
                                 wp[i].x_m, wp[i].y_m);
    }
    double tc = 0.0, total_d = 1.0;
    for (size_t i = 0; i + 1 < n; i++) {
        double tn = tc + std::hypot(wp[i + 1].x_m - wp[i].x_m, wp[i + 1].y_m - wp[i].y_m);
        double m = std::ceil((tn - tc) / cfg->ds_m);
        total_d += m < 1.0 ? 1.0 : m;
        tc = tn;
    }
    if (!(total_d <= (double)kMaxDense))
        return dbw_error_set(err, DBW_E_RANGE, "path resamples to %.0f samples: the limit is %zu",
                             total_d, kMaxDense);
    *total = (size_t)total_d;
    return DBW_OK;
}

// The path object with room for points_max waypoints (the spline's work
// arrays) and samples_max dense samples: two allocations, all there is. Empty
// (n = 0) until fill().
ctl_path *alloc_path(size_t points_max, size_t samples_max)
{
    ctl_path *p = static_cast<ctl_path *>(std::calloc(1, sizeof(ctl_path)));
    double *blk = static_cast<double *>(
        std::malloc(sizeof(double) * (samples_max * kSampleArrays + points_max * kWorkArrays)));
    if (!p || !blk) {
        std::free(p);
        std::free(blk);
        return nullptr;
    }
    p->points_max = points_max;
    p->samples_max = samples_max;
    p->s = blk;
    p->x = blk + samples_max;
    p->y = blk + 2 * samples_max;
    p->h = blk + 3 * samples_max;
    p->k = blk + 4 * samples_max;
    p->v = blk + 5 * samples_max;
    p->work = blk + kSampleArrays * samples_max;
    return p;
}

// Sample the waypoints (checked by check_input, total of its count, within
// p's capacity) into p in place: no allocation. On failure p is left empty.
dbw_status_t fill(ctl_path *p, const struct ctl_waypoint *wp, size_t n, int has_speed,
                  const ctl_path_config &cfg, size_t total, struct dbw_error *err)
{
    // Chord parameter, spline of x(t) and y(t).
    double *tmp = p->work;
    double *t = tmp, *fx = tmp + n, *fy = tmp + 2 * n, *Mx = tmp + 3 * n, *My = tmp + 4 * n,
           *wc = tmp + 5 * n, *wd = tmp + 6 * n;
    t[0] = 0.0;
    for (size_t i = 0; i < n; i++) {
        fx[i] = wp[i].x_m;
        fy[i] = wp[i].y_m;
        if (i > 0)
            t[i] = t[i - 1] + std::hypot(fx[i] - fx[i - 1], fy[i] - fy[i - 1]);
    }
    spline_second_derivs(t, fx, n, Mx, wc, wd);
    spline_second_derivs(t, fy, n, My, wc, wd);

    p->n = 0; // empty while the samples are rewritten
    p->has_speed = has_speed ? 1 : 0;
    p->cfg = cfg;

    auto eval = [&](size_t i, double tt, double *X, double *Y, double *H, double *K,
                    double *speed_out, double *ds_dt) {
        double xd, xdd, yd, ydd;
        spline_eval(t[i], t[i + 1], fx[i], fx[i + 1], Mx[i], Mx[i + 1], tt, X, &xd, &xdd);
        spline_eval(t[i], t[i + 1], fy[i], fy[i + 1], My[i], My[i + 1], tt, Y, &yd, &ydd);
        double sp2 = xd * xd + yd * yd;
        *ds_dt = std::sqrt(sp2);
        *H = std::atan2(yd, xd);
        *K = sp2 > 1e-18 ? (xd * ydd - yd * xdd) / (sp2 * *ds_dt) : 0.0;
        double u = (tt - t[i]) / (t[i + 1] - t[i]);
        *speed_out =
            has_speed ? wp[i].speed_m_s + (wp[i + 1].speed_m_s - wp[i].speed_m_s) * u : 0.0;
    };

    // |r'(t)| alone (the Simpson nodes): eval's ds_dt (the same spline_deriv),
    // without the heading, curvature and speed eval also computes.
    auto speed_at = [&](size_t i, double tt) {
        double xd = spline_deriv(t[i], t[i + 1], fx[i], fx[i + 1], Mx[i], Mx[i + 1], tt);
        double yd = spline_deriv(t[i], t[i + 1], fy[i], fy[i + 1], My[i], My[i + 1], tt);
        return std::sqrt(xd * xd + yd * yd);
    };

    size_t j = 0;
    double sacc = 0.0, hprev = 0.0, sd_prev = 0.0;
    for (size_t i = 0; i + 1 < n; i++) {
        double hseg = t[i + 1] - t[i];
        size_t m = (size_t)std::ceil(hseg / cfg.ds_m);
        if (m < 1)
            m = 1;
        for (size_t q = (i == 0 ? 0 : 1); q <= m; q++) {
            double tt = t[i] + hseg * (double)q / (double)m;
            if (q == m)
                tt = t[i + 1];
            double X, Y, H, K, V, sd;
            eval(i, tt, &X, &Y, &H, &K, &V, &sd);
            if (j > 0) {
                // Arc length of the sub-interval by Simpson's rule on |r'(t)|.
                // Inside a segment its start node is the previous sample's
                // (the same t on the same spline piece: the same value).
                double ta = t[i] + hseg * (double)(q - 1) / (double)m;
                double d0 = q >= 2 ? sd_prev : speed_at(i, ta);
                double dm = speed_at(i, 0.5 * (ta + tt));
                double d1 = sd;
                sacc += (tt - ta) / 6.0 * (d0 + 4.0 * dm + d1);
                H = hprev + wrap_pi(H - hprev); // unwrap
            }
            sd_prev = sd;
            if (!is_fin(X) || !is_fin(Y) || !is_fin(H) || !is_fin(K) || !is_fin(sacc))
                return dbw_error_set(err, DBW_E_NUMERIC,
                                     "path: non-finite sample near waypoint %zu", i);
            if (j >= total) // check_input's count is this loop's: a broken invariant
                return dbw_error_set(err, DBW_E_INTERNAL, "path: more than %zu samples", total);
            p->s[j] = sacc;
            p->x[j] = X;
            p->y[j] = Y;
            p->h[j] = H;
            p->k[j] = K;
            p->v[j] = V;
            hprev = H;
            j++;
        }
    }
    if (j != total)
        return dbw_error_set(err, DBW_E_INTERNAL, "path: %zu samples, expected %zu", j, total);
    p->length_m = p->s[total - 1];
    p->n = total;
    return DBW_OK;
}

} // namespace

extern "C" dbw_status_t ctl_path_create(const struct ctl_waypoint *wp, size_t n, int has_speed,
                                        const struct ctl_path_config *cfg_in, struct ctl_path **out,
                                        struct dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: out is NULL");
    *out = nullptr;
    ctl_path_config cfg;
    size_t total = 0;
    dbw_status_t st = check_input(wp, n, has_speed, cfg_in, &cfg, &total, err);
    if (st != DBW_OK)
        return st;
    ctl_path *p = alloc_path(n, total);
    if (!p)
        return dbw_error_set(err, DBW_E_NOMEM, "path: no memory for %zu samples", total);
    st = fill(p, wp, n, has_speed, cfg, total, err);
    if (st != DBW_OK) {
        ctl_path_destroy(p);
        return st;
    }
    *out = p;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_path_create_capacity(size_t points_max, size_t samples_max,
                                                 struct ctl_path **out, struct dbw_error *err)
{
    if (!out)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path: out is NULL");
    *out = nullptr;
    if (points_max < 2)
        return dbw_error_set(err, DBW_E_INVALID_ARG,
                             "path capacity: %zu waypoint(s), a path needs at least 2", points_max);
    if (samples_max < 2 || samples_max > kMaxDense)
        return dbw_error_set(err, DBW_E_RANGE, "path capacity: %zu samples outside [2, %zu]",
                             samples_max, kMaxDense);
    ctl_path *p = alloc_path(points_max, samples_max);
    if (!p)
        return dbw_error_set(err, DBW_E_NOMEM,
                             "path capacity: no memory for %zu waypoints and %zu samples",
                             points_max, samples_max);
    *out = p;
    return DBW_OK;
}

extern "C" dbw_status_t ctl_path_rebuild(struct ctl_path *path, const struct ctl_waypoint *wp,
                                         size_t n, int has_speed,
                                         const struct ctl_path_config *cfg_in,
                                         struct dbw_error *err)
{
    if (!path)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "path rebuild: path is NULL");
    ctl_path_config cfg;
    size_t total = 0;
    dbw_status_t st = check_input(wp, n, has_speed, cfg_in, &cfg, &total, err);
    if (st != DBW_OK)
        return st;
    if (n > path->points_max)
        return dbw_error_set(err, DBW_E_RANGE,
                             "path: %zu waypoints: this path holds at most %zu (unchanged)", n,
                             path->points_max);
    if (total > path->samples_max)
        return dbw_error_set(err, DBW_E_RANGE,
                             "path resamples to %zu samples: this path holds at most %zu "
                             "(unchanged)",
                             total, path->samples_max);
    return fill(path, wp, n, has_speed, cfg, total, err);
}

extern "C" void ctl_path_destroy(struct ctl_path *path)
{
    if (!path)
        return;
    std::free(path->s);
    std::free(path);
}

extern "C" size_t ctl_path_sample_count(const struct ctl_path *path)
{
    return path->n;
}

extern "C" void ctl_path_sample(const struct ctl_path *path, size_t i, struct ctl_path_point *out)
{
    out->s_m = path->s[i];
    out->x_m = path->x[i];
    out->y_m = path->y[i];
    out->heading_rad = path->h[i];
    out->curvature_1_m = path->k[i];
    out->speed_m_s = path->v[i];
}

extern "C" double ctl_path_length_m(const struct ctl_path *path)
{
    return path->length_m;
}

extern "C" int ctl_path_has_speed(const struct ctl_path *path)
{
    return path->has_speed;
}

extern "C" void ctl_path_point_at(const struct ctl_path *p, double s_m, struct ctl_path_point *out)
{
    double s = clamp(is_fin(s_m) ? s_m : 0.0, 0.0, p->length_m);
    size_t i = seg_of(p, s);
    double len = p->s[i + 1] - p->s[i];
    double u = len > 0.0 ? clamp((s - p->s[i]) / len, 0.0, 1.0) : 0.0;
    point_on_seg(p, i, u, out);
    out->s_m = s;
}

extern "C" void ctl_path_tracker_reset(struct ctl_path_tracker *t)
{
    t->s_m = 0.0;
    t->initialised = 0;
}

extern "C" dbw_status_t ctl_path_project(const struct ctl_path *p, struct ctl_path_tracker *t,
                                         double x_m, double y_m, struct ctl_path_proj *out)
{
    if (!p || !t || !out || !is_fin(x_m) || !is_fin(y_m))
        return DBW_E_INVALID_ARG;
    size_t i0 = 0, i1 = p->n - 2;
    if (t->initialised && is_fin(t->s_m)) {
        i0 = seg_of(p, t->s_m - p->cfg.window_back_m);
        i1 = seg_of(p, t->s_m + p->cfg.window_fwd_m);
    }
    double best = INFINITY, best_u = 0.0, best_cross = 0.0;
    size_t best_i = i0;
    for (size_t i = i0; i <= i1; i++) {
        double ax = p->x[i], ay = p->y[i];
        double dx = p->x[i + 1] - ax, dy = p->y[i + 1] - ay;
        double l2 = dx * dx + dy * dy;
        double u = l2 > 0.0 ? clamp(((x_m - ax) * dx + (y_m - ay) * dy) / l2, 0.0, 1.0) : 0.0;
        double px = ax + u * dx, py = ay + u * dy;
        double d2 = (x_m - px) * (x_m - px) + (y_m - py) * (y_m - py);
        if (d2 < best) {
            best = d2;
            best_i = i;
            best_u = u;
            best_cross = dx * (y_m - ay) - dy * (x_m - ax);
        }
    }
    point_on_seg(p, best_i, best_u, &out->pt);
    double dist = std::sqrt(best);
    out->dist_m = dist;
    out->lateral_m = best_cross >= 0.0 ? dist : -dist;
    out->at_end = (best_i == p->n - 2 && best_u >= 1.0) ? 1 : 0;
    t->s_m = out->pt.s_m;
    t->initialised = 1;
    return DBW_OK;
}

extern "C" void ctl_abs2local(const struct ctl_pose *veh, const struct ctl_pose *w,
                              struct ctl_pose *out)
{
    const double c = std::cos(veh->theta_rad), s = std::sin(veh->theta_rad);
    const double dx = w->x_m - veh->x_m, dy = w->y_m - veh->y_m;
    const double th = wrap_pi(w->theta_rad - veh->theta_rad);
    out->x_m = c * dx + s * dy;
    out->y_m = -s * dx + c * dy;
    out->theta_rad = th;
}

extern "C" void ctl_local2abs(const struct ctl_pose *veh, const struct ctl_pose *l,
                              struct ctl_pose *out)
{
    const double c = std::cos(veh->theta_rad), s = std::sin(veh->theta_rad);
    const double lx = l->x_m, ly = l->y_m;
    const double th = wrap_pi(l->theta_rad + veh->theta_rad);
    out->x_m = veh->x_m + c * lx - s * ly;
    out->y_m = veh->y_m + s * lx + c * ly;
    out->theta_rad = th;
}

extern "C" dbw_status_t ctl_path_reference(const struct ctl_path *p, struct ctl_path_tracker *t,
                                           const struct ctl_pose *veh, double vf_m_s, double T_s,
                                           int n2, const struct ctl_lookahead *la,
                                           struct ctl_local_ref *out)
{
    if (!p || !t || !la || !out || !pose_ok(veh))
        return DBW_E_INVALID_ARG;
    if (!is_fin(vf_m_s) || vf_m_s < 0.0 || !is_fin(T_s) || !(T_s > 0.0) || n2 < 1 ||
        n2 > CTL_HORIZON_MAX)
        return DBW_E_RANGE;
    if (!is_fin(la->ld0_m) || !is_fin(la->k_lat) || !is_fin(la->ld_min_m) ||
        !is_fin(la->ld_max_m) || !(la->ld_min_m > 0.0) || la->ld_max_m < la->ld_min_m ||
        la->k_lat < 0.0)
        return DBW_E_RANGE;

    ctl_path_proj proj;
    dbw_status_t st = ctl_path_project(p, t, veh->x_m, veh->y_m, &proj);
    if (st != DBW_OK)
        return st;
    const double e = proj.dist_m;
    const double ld = clamp(la->ld0_m + la->k_lat * e, la->ld_min_m, la->ld_max_m);

    // Lookahead point: first point ahead of the projection at distance >= Ld,
    // refined on its dense segment; bounded march of 4 Ld_max of arc length.
    int past_end = 0;
    auto dist_at = [&](double xx, double yy) { return std::hypot(xx - veh->x_m, yy - veh->y_m); };
    double s_look;
    if (e >= ld) {
        s_look = proj.pt.s_m;
    } else {
        const double s_lim = proj.pt.s_m + 4.0 * la->ld_max_m;
        size_t i = seg_of(p, proj.pt.s_m);
        double s_prev = proj.pt.s_m, d_prev = e;
        s_look = -1.0;
        while (true) {
            size_t j = i + 1; // next dense sample
            if (j >= p->n)
                break;
            double dj = dist_at(p->x[j], p->y[j]);
            if (dj >= ld) {
                // distance grows from d_prev to dj over [s_prev, s[j]]: bisection
                double a = s_prev, b = p->s[j];
                for (int it = 0; it < 40; it++) {
                    double mid = 0.5 * (a + b);
                    ctl_path_point q;
                    ctl_path_point_at(p, mid, &q);
                    if (dist_at(q.x_m, q.y_m) >= ld)
                        b = mid;
                    else
                        a = mid;
                }
                s_look = b;
                break;
            }
            s_prev = p->s[j];
            d_prev = dj;
            i = j;
            if (s_prev >= s_lim) {
                s_look = s_prev;
                break;
            }
        }
        (void)d_prev;
        if (s_look < 0.0) {
            // Past the end: along the straight extension, |end + u h - veh| = Ld.
            ctl_path_point q;
            ctl_path_point_at(p, p->length_m, &q);
            double hx = std::cos(q.heading_rad), hy = std::sin(q.heading_rad);
            double rx = q.x_m - veh->x_m, ry = q.y_m - veh->y_m;
            double bq = rx * hx + ry * hy, cq = rx * rx + ry * ry - ld * ld;
            double disc = bq * bq - cq;
            double u = disc > 0.0 ? -bq + std::sqrt(disc) : 0.0;
            s_look = p->length_m + (u > 0.0 ? u : 0.0);
            past_end = s_look > p->length_m ? 1 : 0;
        }
    }
    ctl_path_point lp;
    point_ext(p, s_look, &lp, &past_end);
    ctl_pose lw{lp.x_m, lp.y_m, lp.heading_rad}, ll;
    ctl_abs2local(veh, &lw, &ll);

    // Pure-pursuit arc tangent to the body axis through the lookahead point.
    const double c = std::hypot(ll.x_m, ll.y_m);
    double kappa = 0.0, arc_len = 0.0;
    if (c > 1e-9) {
        double alpha = std::atan2(ll.y_m, ll.x_m); // tangent-chord angle = half central angle
        const double amax = ctl_detail::kPi - 1e-6;
        if (std::fabs(alpha) > amax)
            alpha = std::copysign(amax, alpha);
        kappa = 2.0 * std::sin(alpha) / c;
        arc_len = c / ctl_detail::sinc(alpha); // R * central angle = c alpha / sin(alpha)
    }

    out->n = n2;
    double th_prev = 0.0;
    for (int j = 0; j < n2; j++) {
        const double sj = (double)(j + 1) * vf_m_s * T_s;
        double xl, yl, thl;
        if (sj <= arc_len) {
            const double ks = kappa * sj;
            xl = sj * ctl_detail::sinc(ks);
            yl = sj * ctl_detail::cosc(ks);
            thl = ks;
        } else {
            ctl_path_point q;
            point_ext(p, s_look + (sj - arc_len), &q, &past_end);
            ctl_pose qw{q.x_m, q.y_m, q.heading_rad}, ql;
            ctl_abs2local(veh, &qw, &ql);
            xl = ql.x_m;
            yl = ql.y_m;
            thl = th_prev + wrap_pi(ql.theta_rad - th_prev); // continuous along the horizon
        }
        out->xL_m[j] = xl;
        out->yL_m[j] = yl;
        out->theta_rad[j] = thl;
        th_prev = thl;
        if (!is_fin(xl) || !is_fin(yl) || !is_fin(thl))
            return DBW_E_NUMERIC;
    }
    for (int j = n2; j < CTL_HORIZON_MAX; j++)
        out->xL_m[j] = out->yL_m[j] = out->theta_rad[j] = 0.0;
    out->proj = proj;
    out->lookahead_m = ld;
    out->look_local = ll;
    out->arc_curvature_1_m = kappa;
    out->arc_length_m = arc_len;
    out->past_end = past_end;
    if (!is_fin(kappa) || !is_fin(arc_len) || !is_fin(ll.x_m) || !is_fin(ll.y_m))
        return DBW_E_NUMERIC;
    return DBW_OK;
}
