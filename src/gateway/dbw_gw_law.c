/* dbw_gw_law.c: double-buffered control law (see dbw_gw_law.h). */
#include "gateway/dbw_gw_law.h"

#include <math.h>
#include <string.h>

double dbw_gw_law_checksum(const struct ctl_lgpc_law *law)
{
    double k[2 * CTL_HORIZON_MAX];
    int n = 0;
    if (ctl_lgpc_law_gain(law, k, 2 * CTL_HORIZON_MAX, &n) != DBW_OK)
        return NAN;
    double s = 0.0;
    for (int i = 0; i < n; i++)
        s += k[i] * (double)(i + 1);
    return s;
}

static dbw_status_t design(struct dbw_gw_law *l, unsigned i, double v, struct dbw_error *err)
{
    dbw_status_t st = ctl_lgpc_law_design(l->slot[i].law, &l->cfg, v, err);
    if (st != DBW_OK)
        return st;
    l->slot[i].speed_m_s = ctl_lgpc_law_speed(l->slot[i].law);
    l->slot[i].checksum = dbw_gw_law_checksum(l->slot[i].law);
    return DBW_OK;
}

dbw_status_t dbw_gw_law_init(struct dbw_gw_law *l, const struct ctl_lgpc_config *cfg, double vf_m_s,
                             dbw_gw_lock_fn lock, void *lock_ctx, struct dbw_error *err)
{
    memset(l, 0, sizeof *l);
    if (!cfg || !lock)
        return dbw_error_set(err, DBW_E_INVALID_ARG, "law: NULL config or lock");
    l->cfg = *cfg;
    l->lock = lock;
    l->lock_ctx = lock_ctx;
    for (int i = 0; i < 2; i++) {
        l->slot[i].law = ctl_lgpc_law_create();
        if (!l->slot[i].law) {
            dbw_gw_law_destroy(l);
            return dbw_error_set(err, DBW_E_NOMEM, "law: out of memory");
        }
    }
    dbw_status_t st = design(l, 0, vf_m_s, err);
    if (st != DBW_OK) {
        dbw_gw_law_destroy(l);
        return st;
    }
    l->version = l->slot[0].version = 1;
    l->active = 0;
    return DBW_OK;
}

void dbw_gw_law_destroy(struct dbw_gw_law *l)
{
    for (int i = 0; i < 2; i++) {
        ctl_lgpc_law_destroy(l->slot[i].law);
        l->slot[i].law = NULL;
    }
}

dbw_status_t dbw_gw_law_redesign(struct dbw_gw_law *l, double vf_m_s, struct dbw_error *err)
{
    /* only J2 changes `active`, so reading it here without the lock is the
     * writer reading its own variable */
    unsigned spare = 1u - __atomic_load_n(&l->active, __ATOMIC_ACQUIRE);
    dbw_status_t st = design(l, spare, vf_m_s, err);
    if (st != DBW_OK) {
        l->failures++;
        return st;
    }
    st = l->lock(l->lock_ctx, true, err);
    if (st != DBW_OK) {
        l->failures++;
        return st;
    }
    l->slot[spare].version = l->version + 1;
    l->version = l->slot[spare].version;
    __atomic_store_n(&l->active, spare, __ATOMIC_RELEASE);
    st = l->lock(l->lock_ctx, false, err);
    l->designs++;
    return st;
}

dbw_status_t dbw_gw_law_fetch(struct dbw_gw_law *l, struct ctl_kin_stage *k, uint64_t *seen,
                              bool *copied, struct dbw_gw_law_slot *stamp, struct dbw_error *err)
{
    *copied = false;
    dbw_status_t st = l->lock(l->lock_ctx, true, err);
    if (st != DBW_OK)
        return st;
    dbw_status_t cs = DBW_OK;
    if (l->version != *seen) {
        const struct dbw_gw_law_slot *s = &l->slot[l->active];
        cs = ctl_kin_stage_set_law(k, s->law, err);
        if (cs == DBW_OK) {
            *seen = l->version;
            *copied = true;
            if (stamp)
                *stamp = *s;
        }
    }
    st = l->lock(l->lock_ctx, false, cs == DBW_OK ? err : NULL);
    return cs != DBW_OK ? cs : st;
}

dbw_status_t dbw_gw_law_copy_active(struct dbw_gw_law *l, struct ctl_lgpc_law *dst,
                                    struct dbw_gw_law_slot *stamp, struct dbw_error *err)
{
    dbw_status_t st = l->lock(l->lock_ctx, true, err);
    if (st != DBW_OK)
        return st;
    const struct dbw_gw_law_slot *s = &l->slot[l->active];
    ctl_lgpc_law_copy(dst, s->law);
    if (stamp)
        *stamp = *s;
    return l->lock(l->lock_ctx, false, err);
}
