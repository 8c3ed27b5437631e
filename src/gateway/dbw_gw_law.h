/* dbw_gw_law.h: the model and control-law memory (the paper's shared resource
 * "model"): a double buffer of LGPC laws written by J2 and read by tau1.
 *
 * J2 designs a new law into the INACTIVE slot outside any lock (O(Nu^3), in
 * the background server, preemptible), then publishes it by swapping the
 * active index under the model lock (a few instructions). tau1 takes the model
 * lock, and when the published version moved since its last copy, copies the
 * active law into its stage (ctl_kin_stage_set_law: no allocation) before
 * unlocking. The writer never touches the active slot and the reader copies
 * only under the lock, so no reader ever sees a half-written law.
 *
 * The lock is passed in (lock/unlock callbacks): in the daemon the PP mutex of
 * the resource (dbw_sched_lock), in tests any mutex. Each slot carries a stamp
 * (design speed, version, checksum of the gain row) so a test can verify
 * that a copied law is whole. Single writer (J2), any number of readers. */
#ifndef DBW_GW_LAW_H
#define DBW_GW_LAW_H

#include <stdbool.h>
#include <stdint.h>

#include "common/dbw_status.h"
#include "control/ctl.h"

typedef dbw_status_t (*dbw_gw_lock_fn)(void *ctx, bool lock, struct dbw_error *err);

struct dbw_gw_law_slot {
    struct ctl_lgpc_law *law;
    double speed_m_s; /* designed speed */
    uint64_t version; /* publication number */
    double checksum;  /* sum of the gain row (dbw_gw_law_checksum) */
};

struct dbw_gw_law {
    struct dbw_gw_law_slot slot[2];
    unsigned active;            /* index of the published slot (under the lock) */
    uint64_t version;           /* of the active slot (under the lock) */
    struct ctl_lgpc_config cfg; /* what every law is designed with */
    dbw_gw_lock_fn lock;
    void *lock_ctx;
    uint64_t designs, failures; /* J2's counters (writer only) */
};

/* Allocate both slots and design the first law for vf_m_s (start-up).
 * cfg: the stage's LGPC configuration (ctl_kin_stage_lgpc_config). */
dbw_status_t dbw_gw_law_init(struct dbw_gw_law *l, const struct ctl_lgpc_config *cfg, double vf_m_s,
                             dbw_gw_lock_fn lock, void *lock_ctx, struct dbw_error *err);
void dbw_gw_law_destroy(struct dbw_gw_law *l);

/* J2: design a law for vf_m_s into the inactive slot (no lock held), then
 * publish it (index swap under the lock). On a design failure nothing is
 * published. */
dbw_status_t dbw_gw_law_redesign(struct dbw_gw_law *l, double vf_m_s, struct dbw_error *err);

/* tau1: under the lock, when the active version differs from *seen, copy the
 * active law into the stage (and its stamp into *stamp if not NULL) and set
 * *seen. DBW_OK also when nothing changed (*copied = false). */
dbw_status_t dbw_gw_law_fetch(struct dbw_gw_law *l, struct ctl_kin_stage *k, uint64_t *seen,
                              bool *copied, struct dbw_gw_law_slot *stamp, struct dbw_error *err);

/* tau1 for tests: copy the active law into dst (preallocated) under the lock,
 * with its stamp. */
dbw_status_t dbw_gw_law_copy_active(struct dbw_gw_law *l, struct ctl_lgpc_law *dst,
                                    struct dbw_gw_law_slot *stamp, struct dbw_error *err);

/* Sum of the gain row of law (NaN when empty). Pure. */
double dbw_gw_law_checksum(const struct ctl_lgpc_law *law);

#endif
