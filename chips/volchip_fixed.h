/*
** chips/volchip_fixed.h -- the datapath's fixed-point arithmetic: the roundings
** of docs/datapath.md ("Notation") as static inline functions, so the hot loops
** of every module inline them. Private to chips/volchip_*.c.
*/
#ifndef CHIPS_VOLCHIP_FIXED_H
#define CHIPS_VOLCHIP_FIXED_H

#include <math.h>
#include <stdint.h>

/* The hot loops call this static copy: the exported one may be interposed (-fPIC),
** so the compiler would never inline it. */
static inline uint64_t rdiv_pow2m1(uint64_t x, int F)
{
    /* floor(y / (2^F-1)) = (y + (y >> F) + 1) >> F for y <= M(M+1)-1, with y = x + (M-1)/2 */
    uint64_t y = x + ((1ull << (F - 1)) - 1);
    return (y + (y >> F) + 1) >> F;
}

/* floor(x / m + 1/2) for any int64 x (|x| < 2^61) and m > 0: a float64 estimate,
** then exact integer correction (so the result is the true rounded quotient). */
static inline int64_t rdiv_s(int64_t x, int64_t m, double inv_m)
{
    double t = (double)x * inv_m + 0.5;
    int64_t q = (int64_t)t;
    if ((double)q > t)
        q--;
    int64_t r = 2 * (x - q * m) + m;     /* in [0, 2m) for the right q */
    if (r < 0)
        q--;
    else if (r >= 2 * m)
        q++;
    return q;
}

/* floor(x / 2^sh + 1/2) for any |x| < 2^61: shifts of a value made non-negative by a
** multiple of 2^sh, so no implementation-defined shift of a negative number. */
static inline int64_t rshift_round(int64_t x, int sh)
{
    const int64_t off = (int64_t)1 << 61;
    return ((x + ((int64_t)1 << (sh - 1)) + off) >> sh) - (off >> sh);
}

/* x * 2^-sh, rounded (sh > 0) or exact (sh <= 0): a change of fixed-point scale. */
static inline int64_t rescale(int64_t x, int sh)
{
    return sh > 0 ? rshift_round(x, sh) : x * ((int64_t)1 << -sh);
}

/* floor(v + 1/2) of a double with |v| < 2^40 */
static inline int64_t round_d(double v)
{
    const double off = 1099511627776.0;        /* 2^40 */
    return (int64_t)(v + 0.5 + off) - (int64_t)off;
}

/* v saturated to [-lim, lim]. */
static inline int64_t sat_i64(int64_t v, int64_t lim)
{
    return v > lim ? lim : v < -lim ? -lim : v;
}

/* Four 16-bit channels (r, g, b, a) in one 64-bit word, r lowest. */
static inline uint64_t pack4(uint64_t r, uint64_t g, uint64_t b, uint64_t a)
{
    return r | (g << 16) | (b << 32) | (a << 48);
}

/* A lighting constant: floor(v * one + 1/2), saturated at +-sat. */
static inline int64_t quant_frac(double v, int64_t one, double sat)
{
    double x = v * (double)one;
    double lim = sat * (double)one;
    if (!(x <= lim)) x = lim;               /* also NaN */
    if (x < -lim) x = -lim;
    return round_d(x);
}

/* A unit vector's components at normal_bits: floor(v * 2^nb2 + 1/2). */
static inline void quant_vec(const double v[3], double SN, int64_t out[3])
{
    /* a unit vector's components lie in [-1, 1]; clamped, so a vector left
    ** un-normalised (infinite: a light at a far eye position) saturates and a NaN
    ** reads 0, where the conversion would be undefined */
    for (int c = 0; c < 3; c++)
        out[c] = round_d((v[c] > 1 ? 1 : v[c] < -1 ? -1 : v[c] == v[c] ? v[c] : 0) * SN);
}

/* 1/v when v is a power of two (then x/v == x*(1/v) exactly), else 0 */
static inline double pow2_recip(double v)
{
    int e;
    double m = frexp(v, &e);
    return m == 0.5 ? 1.0 / v : 0.0;
}

#endif
