/* dbw_plant_rng.c: PCG32 (XSH RR) and Box-Muller. See dbw_plant_rng.h. */
#include "plant/dbw_plant_rng.h"

#include <math.h>

void dbw_plant_rng_seed(struct dbw_plant_rng *r, uint64_t seed, uint64_t stream)
{
    r->state = 0u;
    r->inc = (stream << 1u) | 1u;
    r->have_spare = 0;
    r->spare = 0.0;
    (void)dbw_plant_rng_u32(r);
    r->state += seed;
    (void)dbw_plant_rng_u32(r);
}

uint32_t dbw_plant_rng_u32(struct dbw_plant_rng *r)
{
    uint64_t old = r->state;
    r->state = old * UINT64_C(6364136223846793005) + r->inc;
    uint32_t xorshifted = (uint32_t)(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = (uint32_t)(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((-rot) & 31u));
}

double dbw_plant_rng_uniform(struct dbw_plant_rng *r)
{
    uint64_t hi = dbw_plant_rng_u32(r) >> 5; /* 27 bits */
    uint64_t lo = dbw_plant_rng_u32(r) >> 6; /* 26 bits */
    return (double)((hi << 26) | lo) * (1.0 / 9007199254740992.0);
}

double dbw_plant_rng_normal(struct dbw_plant_rng *r)
{
    if (r->have_spare) {
        r->have_spare = 0;
        return r->spare;
    }
    double u1 = dbw_plant_rng_uniform(r);
    double u2 = dbw_plant_rng_uniform(r);
    if (u1 < 1e-300)
        u1 = 1e-300;
    double mag = sqrt(-2.0 * log(u1));
    double ang = 2.0 * M_PI * u2;
    r->spare = mag * sin(ang);
    r->have_spare = 1;
    return mag * cos(ang);
}
