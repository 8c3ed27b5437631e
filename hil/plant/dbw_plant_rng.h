/* dbw_plant_rng.h: the emulator's own seeded PRNG (PCG32, O'Neill 2014) with
 * uniform and Gaussian draws. No libc rand(): a run is reproducible from its
 * seed on every platform. Each noise source owns one stream (seed, stream id),
 * so adding a draw to one sensor never shifts the noise of another. */
#ifndef DBW_PLANT_RNG_H
#define DBW_PLANT_RNG_H

#include <stdint.h>

struct dbw_plant_rng {
    uint64_t state;
    uint64_t inc;   /* odd: selects the stream */
    int have_spare; /* Box-Muller produces two normals per pair of draws */
    double spare;
};

/* Seed the generator: same (seed, stream) gives the same sequence. */
void dbw_plant_rng_seed(struct dbw_plant_rng *r, uint64_t seed, uint64_t stream);

/* Next 32 uniformly distributed bits. Hot, pure apart from r. */
uint32_t dbw_plant_rng_u32(struct dbw_plant_rng *r);

/* Uniform double in [0, 1) with 53 random bits. */
double dbw_plant_rng_uniform(struct dbw_plant_rng *r);

/* Standard normal N(0, 1) (Box-Muller, polar-free form, deterministic). */
double dbw_plant_rng_normal(struct dbw_plant_rng *r);

#endif
