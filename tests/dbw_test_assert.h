/* dbw_test_assert.h: cmocka asserts that say what they saw (issue 14).
 *
 * Include after <cmocka.h>. A failure prints both values (and, for a status,
 * its name and the reason), not only "Failure!", as TAP comment lines ("# ")
 * on stdout just before cmocka's "not ok":
 *
 *   assert_near(a, b, tol)          fabs(a - b) <= tol  (NaN fails; a - b is
 *   assert_near_lt(a, b, tol)       fabs(a - b) <  tol   computed in the types of a and b, as
 * written) assert_status(st, want)         st == want; prints both as value and name
 *   assert_status_err(st, want, e)  the same, and e->msg (struct dbw_error *)
 *                                   when st is a failure
 */
#ifndef DBW_TEST_ASSERT_H
#define DBW_TEST_ASSERT_H

#include <math.h>

#include "common/dbw_status.h"

#define dbw_assert_near_(a, b, tol, op, opname)                                                    \
    do {                                                                                           \
        const __typeof__(a) a_ = (a);                                                              \
        const __typeof__(b) b_ = (b);                                                              \
        const double d_ = fabs(a_ - b_), t_ = (double)(tol);                                       \
        if (!(d_ op t_)) {                                                                         \
            print_message("# %s = %.17g\n# %s = %.17g\n# |difference| = %.6g, want " opname        \
                          " %.6g (%s)\n",                                                          \
                          #a, (double)a_, #b, (double)b_, d_, t_, #tol);                           \
            _fail(__FILE__, __LINE__);                                                             \
        }                                                                                          \
    } while (0)

#define assert_near(a, b, tol) dbw_assert_near_(a, b, tol, <=, "<=")
#define assert_near_lt(a, b, tol) dbw_assert_near_(a, b, tol, <, "<")

#define assert_status(st, want)                                                                    \
    do {                                                                                           \
        const dbw_status_t s_ = (dbw_status_t)(st), w_ = (dbw_status_t)(want);                     \
        if (s_ != w_) {                                                                            \
            print_message("# %s = %d (%s), want %s = %d (%s)\n", #st, (int)s_,                     \
                          dbw_status_name(s_), #want, (int)w_, dbw_status_name(w_));               \
            _fail(__FILE__, __LINE__);                                                             \
        }                                                                                          \
    } while (0)

#define assert_status_err(st, want, e)                                                             \
    do {                                                                                           \
        const dbw_status_t s_ = (dbw_status_t)(st), w_ = (dbw_status_t)(want);                     \
        const struct dbw_error *e_ = (e);                                                          \
        if (s_ != w_) {                                                                            \
            print_message("# %s = %d (%s), want %s = %d (%s)\n", #st, (int)s_,                     \
                          dbw_status_name(s_), #want, (int)w_, dbw_status_name(w_));               \
            if (s_ != DBW_OK && e_->status == s_)                                                  \
                print_message("# reason: %.255s\n", e_->msg);                                      \
            _fail(__FILE__, __LINE__);                                                             \
        }                                                                                          \
    } while (0)

#endif
