/* What both call-sequence harnesses (fuzz_fmi2.c, fuzz_fmi3.c) share: the SplitMix64 stream that
 * makes a sequence reproducible from its seed, and the hostile values and step sizes it draws. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define MAX_VR 4096
#define MAX_STATES 8

static uint64_t rng_state;

static uint64_t next_u64(void) { /* SplitMix64 */
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
static unsigned below(unsigned n) { return n ? (unsigned)(next_u64() % n) : 0; }
static double uniform(void) { return (next_u64() >> 11) * 0x1.0p-53; }

static double random_value(void) {
    switch (below(14)) {
    case 0: return 0.0;
    case 1: return 1.0;
    case 2: return -1.0;
    case 3: return NAN;
    case 4: return INFINITY;
    case 5: return -INFINITY;
    case 6: return 1e300;
    case 7: return -1e300;
    case 8: return DBL_MAX;
    case 9: return 5e-324;
    case 10: return -DBL_MIN;
    default: return 4.0 * uniform() - 2.0;
    }
}

static double random_step(void) {
    switch (below(8)) {
    case 0: return 0.0;
    case 1: return -0.01;
    case 2: return NAN;
    case 3: return INFINITY;
    case 4: return 1e9;
    default: return 0.01;
    }
}

/* Damage a serialized FMU state in place, one way in four each: leave it, flip one bit, truncate
 * it, or overwrite it with noise. Returns the length to hand back to the unit. */
static size_t corrupt(unsigned char *buf, size_t size) {
    size_t used = size;
    unsigned how = below(4);
    if (how == 1) buf[below((unsigned)size)] ^= (unsigned char)(1u << below(8));
    if (how == 2) used = below((unsigned)size);
    if (how == 3) for (size_t i = 0; i < size; i++) buf[i] = (unsigned char)next_u64();
    return used;
}

#endif
