/*
** chips/volchip_row.c -- steps 2-5 for a row of voxels: gradient, classification
** (LUT), lighting and the associated colour Q, specialised outside the loop by
** gradient mode, lighting mode and lut_bits == color_bits. The lighting unit is
** here too: its fast path must inline into the row loop.
*/
#include <math.h>
#include <string.h>
#include "chips/volchip_ctx.h"
#include "chips/volchip_fixed.h"
#include "api/vx_math.h"

static inline uint32_t spec_lookup(const dp_ctx *x, int64_t nh)
{
    int64_t lim = (int64_t)1 << (DP_SPEC_BITS + DP_SPEC_FRAC);
    /* max(N.H, 0) at DP_SPEC_BITS + DP_SPEC_FRAC fraction bits: nh / 2^(2 nb2) rounded */
    int64_t t = rescale(nh, 2 * x->nb2 - (DP_SPEC_BITS + DP_SPEC_FRAC));
    t = t < 0 ? 0 : t > lim ? lim : t;
    int64_t i = t >> DP_SPEC_FRAC, f = t & ((1 << DP_SPEC_FRAC) - 1);
    return (uint32_t)(((int64_t)x->spec[i] * ((1 << DP_SPEC_FRAC) - f) + (int64_t)x->spec[i + 1] * f +
                       (1 << (DP_SPEC_FRAC - 1))) >> DP_SPEC_FRAC);
}

static inline int64_t dot3i(const int64_t a[3], const int64_t b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The normal unit: N = round(2^nb2 * NM(-g) / |NM(-g)|); zero at or below the
** gradient epsilon (ambient and emission only, never a NaN). */
static inline void normal_q(const dp_ctx *x, const double g[3], double gmag, int64_t N[3])
{
    N[0] = N[1] = N[2] = 0;
    if (gmag > x->geps) {
        const double *m = x->nm;
        double n0 = -(m[0] * g[0] + m[1] * g[1] + m[2] * g[2]);
        double n1 = -(m[3] * g[0] + m[4] * g[1] + m[5] * g[2]);
        double n2 = -(m[6] * g[0] + m[7] * g[1] + m[8] * g[2]);
        double len2 = n0 * n0 + n1 * n1 + n2 * n2;
        if (len2 > 0 && isfinite(len2)) {
            double inv = x->dSN / sqrt(len2);       /* normalise and scale: one reciprocal */
            N[0] = round_d(n0 * inv);
            N[1] = round_d(n1 * inv);
            N[2] = round_d(n2 * inv);
        }
    }
}

/* The per-draw constants of light_fast, copied to the stack once per row: stores of
** Q (uint64_t) could otherwise alias the context's int64_t fields, forcing reloads. */
typedef struct dp_lfast {
    bool            two_side;
    int             nlights, shd, lb, ssh;
    int64_t         SL, SC, lim, kad0[3], emSL[3];
    int64_t         L[VX_NUM_LIGHTS][3], H[VX_NUM_LIGHTS][3];
    int64_t         dif[VX_NUM_LIGHTS][3], spc[VX_NUM_LIGHTS][3];
    const uint32_t *spec;
} dp_lfast;

static void lfast_init(const dp_ctx *x, dp_lfast *k)
{
    k->two_side = x->s->two_side;
    k->nlights = x->nlights;
    k->shd = 2 * x->nb2 - x->lb;
    k->lb = x->lb;
    k->ssh = 2 * x->nb2 - (DP_SPEC_BITS + DP_SPEC_FRAC);
    k->SL = x->SL;
    k->SC = x->SC;
    k->lim = (int64_t)(DP_KSAT * (double)x->SL);
    k->spec = x->spec;
    for (int ch = 0; ch < 3; ch++) {
        k->kad0[ch] = x->kad0[ch];
        k->emSL[ch] = x->em[ch] * x->SL;
    }
    for (int l = 0; l < x->nlights; l++)
        for (int ch = 0; ch < 3; ch++) {
            k->L[l][ch] = x->lt[l].L[ch];
            k->H[l][ch] = x->lt[l].H[ch];
            k->dif[l][ch] = x->lt[l].dif[ch];
            k->spc[l][ch] = x->lt[l].spc[ch];
        }
}

/* spec_lookup with the constants of k */
static inline uint32_t spec_lookup_k(const dp_lfast *k, int64_t nh)
{
    int64_t lim = (int64_t)1 << (DP_SPEC_BITS + DP_SPEC_FRAC);
    int64_t t = rescale(nh, k->ssh);
    t = t < 0 ? 0 : t > lim ? lim : t;
    int64_t i = t >> DP_SPEC_FRAC, f = t & ((1 << DP_SPEC_FRAC) - 1);
    return (uint32_t)(((int64_t)k->spec[i] * ((1 << DP_SPEC_FRAC) - f) + (int64_t)k->spec[i + 1] * f +
                       (1 << (DP_SPEC_FRAC - 1))) >> DP_SPEC_FRAC);
}

/* Step 4 for directional lights and an infinite viewer (V = (0,0,1), so L and H are
** per-draw constants), every intermediate in a register. */
static inline __attribute__((always_inline))
void light_fast_k(const dp_lfast *k, const int64_t N[3], const int64_t crgb[3], int64_t out[3])
{
    int64_t N0 = N[0], N1 = N[1], N2 = N[2];
    if (k->two_side && N2 < 0) {
        N0 = -N0; N1 = -N1; N2 = -N2;
    }
    const int64_t SL = k->SL;
    const int shd = k->shd;
    int64_t k0 = k->kad0[0], k1 = k->kad0[1], k2 = k->kad0[2], s0 = 0, s1 = 0, s2 = 0;
    for (int l = 0; l < k->nlights; l++) {
        int64_t nl = N0 * k->L[l][0] + N1 * k->L[l][1] + N2 * k->L[l][2];
        if (nl <= 0)
            continue;                   /* back-facing: no diffuse, no specular */
        int64_t nh = N0 * k->H[l][0] + N1 * k->H[l][1] + N2 * k->H[l][2];
        int64_t dq = rescale(nl, shd);
        dq = dq > SL ? SL : dq;
        int64_t sq = spec_lookup_k(k, nh);
        k0 += dq * k->dif[l][0]; k1 += dq * k->dif[l][1]; k2 += dq * k->dif[l][2];
        s0 += sq * k->spc[l][0]; s1 += sq * k->spc[l][1]; s2 += sq * k->spc[l][2];
    }
    const int64_t lim = k->lim;
    const int lb = k->lb;
    int64_t kk[3] = { k0, k1, k2 }, ss[3] = { s0, s1, s2 };
    for (int ch = 0; ch < 3; ch++) {
        int64_t kad = sat_i64(rshift_round(kk[ch], lb), lim);
        int64_t ks = sat_i64(rshift_round(ss[ch], lb), lim);
        int64_t c = rshift_round(k->emSL[ch] + crgb[ch] * kad + ks * k->SC, lb);
        out[ch] = c < 0 ? 0 : c > k->SC ? k->SC : c;
    }
}

static void light_fast(const dp_ctx *x, const int64_t N[3], const int64_t crgb[3], int64_t out[3])
{
    dp_lfast k;
    lfast_init(x, &k);
    light_fast_k(&k, N, crgb, out);
}

/* Step 4 in fixed point: colour c (lut_bits) of a voxel with straight colour crgb,
** gradient g (|g| = gmag) at voxel (i,j,k). */
static void shade_voxel(const dp_ctx *x, const double g[3], double gmag, int i, int j, int k,
                        const int64_t crgb[3], int64_t out[3])
{
    int64_t N[3];
    normal_q(x, g, gmag, N);
    if (x->lmode == DP_L_FAST) {
        light_fast(x, N, crgb, out);
        return;
    }
    const vx_state *s = x->s;
    int64_t Kad[3], Ks[3];
    for (int ch = 0; ch < 3; ch++) {
        Kad[ch] = x->lma[ch] * x->SL;           /* light_bits^2 scale */
        Ks[ch] = 0;
    }
    int64_t SL = x->SL;
    {
        /* local viewer or positional lights: the vector unit delivers V, L, H and the
        ** attenuation per voxel, each correctly rounded (computed here in float64) */
        double obj[4] = { i * s->spacing[0], j * s->spacing[1], k * s->spacing[2], 1.0 }, pe[4];
        vx_mat_apply(s->modelview, obj, pe);
        double V[3] = { 0.0, 0.0, 1.0 };
        if (s->local_viewer) {
            V[0] = -pe[0]; V[1] = -pe[1]; V[2] = -pe[2];
            vx_normalize3(V);
        }
        int64_t Vq[3];
        quant_vec(V, x->dSN, Vq);
        if (s->two_side && dot3i(N, Vq) < 0) {
            N[0] = -N[0]; N[1] = -N[1]; N[2] = -N[2];
        }
        for (int l = 0; l < x->nlights; l++) {
            const dp_light_fx *f = &x->lt[l];
            double L[3], att = 1.0;
            if (!f->positional) {
                memcpy(L, f->Ld, sizeof L);
            } else {
                for (int a = 0; a < 3; a++)
                    L[a] = f->pos[a] / f->pos[3] - pe[a];
                double dist = vx_normalize3(L);
                double den = f->att[0] + f->att[1] * dist + f->att[2] * dist * dist;
                att = den > 0 ? 1.0 / den : 1.0;
            }
            double H[3] = { L[0] + V[0], L[1] + V[1], L[2] + V[2] };
            vx_normalize3(H);
            int64_t Lq[3], Hq[3];
            quant_vec(L, x->dSN, Lq);
            quant_vec(H, x->dSN, Hq);
            int64_t nl = dot3i(N, Lq);
            int64_t dq = 0, sq = 0;
            if (nl > 0) {
                dq = rescale(nl, 2 * x->nb2 - x->lb);
                if (dq > SL)
                    dq = SL;
                sq = spec_lookup(x, dot3i(N, Hq));
            }
            if (!f->positional) {
                for (int ch = 0; ch < 3; ch++) {
                    Kad[ch] += f->amb[ch] * SL + dq * f->dif[ch];
                    Ks[ch] += sq * f->spc[ch];
                }
            } else {
                int64_t aq = quant_frac(att, SL, DP_KSAT);
                for (int ch = 0; ch < 3; ch++) {
                    int64_t ta = rshift_round(f->amb[ch] * SL + dq * f->dif[ch], x->lb);
                    int64_t ts = rshift_round(sq * f->spc[ch], x->lb);
                    Kad[ch] += aq * ta;
                    Ks[ch] += aq * ts;
                }
            }
        }
    }
    int64_t lim = (int64_t)(DP_KSAT * (double)SL);
    for (int ch = 0; ch < 3; ch++) {
        int64_t kad = sat_i64(rshift_round(Kad[ch], x->lb), lim);
        int64_t ks = sat_i64(rshift_round(Ks[ch], x->lb), lim);
        int64_t c = rshift_round(x->em[ch] * SL + crgb[ch] * kad + ks * x->SC, x->lb);
        out[ch] = c < 0 ? 0 : c > x->SC ? x->SC : c;
    }
}

/* One axis's gradient (step 2) at row offset i: central difference inside, one-sided
** at the faces; hi/lo are the rows (or the row itself) and div the divisor. */
static inline double grad_comp(const double *ftab, const uint16_t *hi, const uint16_t *lo, size_t i,
                               double div, double mul)
{
    double dfv = ftab[hi[i]] - ftab[lo[i]];
    /* a division by a power of two is exactly a multiplication by its reciprocal */
    return mul != 0.0 ? dfv * mul : dfv / div;
}

/* The same from rounded integer differences (gradient_bits < exact). */
static inline double grad_comp_q(const dp_ctx *x, const uint16_t *hi, const uint16_t *lo, size_t i,
                                 bool onesided, double sp)
{
    int64_t d = (int64_t)hi[i] - (int64_t)lo[i];
    if (onesided)
        d *= 2;                         /* units of 1/(2 sp maxval) on every voxel */
    int64_t unit = (int64_t)1 << x->grad_drop;
    int64_t q = d >= 0 ? (d + unit / 2) >> x->grad_drop : -((-d + unit / 2) >> x->grad_drop);
    return (double)(q * unit) / (2.0 * sp * x->maxval);
}

/* Step 5: associated colour, rounded once to color_bits: c*a*SF / SC^2. */
static inline __attribute__((always_inline))
uint64_t assoc(const dp_ctx *x, const int64_t c[3], int64_t a, const int same)
{
    if (same) {                         /* c*a*SF/SC^2 = c*a/SC, by shifts */
        int F = (int)x->p.color_bits;
        return pack4(rdiv_pow2m1((uint64_t)(c[0] * a), F), rdiv_pow2m1((uint64_t)(c[1] * a), F),
                     rdiv_pow2m1((uint64_t)(c[2] * a), F), (uint64_t)a);
    }
    uint64_t q[4];
    for (int ch = 0; ch < 3; ch++)
        q[ch] = (uint64_t)rdiv_s(c[ch] * a * x->SF, x->SC * x->SC, x->inv_SC2);
    q[3] = (uint64_t)rdiv_s(a * x->SF, x->SC, x->inv_SC);
    return pack4(q[0], q[1], q[2], q[3]);
}

static inline __attribute__((always_inline))
void classify_row_t(dp_ctx *x, const dp_rowctx *rc, const int gmode, const int lmode, const int same)
{
    const vx_state *s = x->s;
    int nx = x->n[0];
    double dx2 = 2.0 * s->spacing[0], dx1 = s->spacing[0];
    double mx2 = pow2_recip(dx2), mx1 = pow2_recip(dx1);
    /* the context's fields in locals: the stores of Q could alias them, forcing reloads */
    const double *ftab = x->ftab;
    const uint64_t *lutq = x->lutq;
    const uint8_t *int_zero = x->int_zero;
    const uint32_t int_zero_mask = x->int_zero_mask;
    const int fi_rs = x->fi_rs, fi_ls = x->fi_ls, fi_sh = x->fi_sh, fg_sh = x->fg_sh;
    const int fx_rs = x->fx_rs, fx_ls = x->fx_ls, fx_sh = x->fx_sh;
    const double gscale = x->gscale, gtop = x->gtop;
    const uint16_t *xr = rc->xr, *yp = rc->yp, *ym = rc->ym, *zp = rc->zp, *zm = rc->zm;
    const uint8_t *ir = rc->ir, *m = rc->m;
    uint64_t *out = rc->out;
    const int i0 = rc->i0, len = rc->len, xoff = rc->xoff;
    const double ydiv = rc->ydiv, ymul = rc->ymul, zdiv = rc->zdiv, zmul = rc->zmul;
    int nlit = 0;
    for (int ii = 0; ii < len; ii++) {
        int i = i0 + ii;
        size_t o = (size_t)(xoff + ii);
        uint64_t qv = 0;
        if (!m[ii])
            goto store;
        uint32_t r = xr[o];
        uint32_t qi = (r >> fi_rs) << fi_ls;
        if (int_zero[qi & int_zero_mask])
            goto store;
        uint32_t idx = qi << fi_sh;
        double g[3] = { 0, 0, 0 }, gmag = 0;
        if (gmode != DP_G_NONE) {
            if (gmode == DP_G_EXACT) {
                if (nx == 1)
                    g[0] = 0.0;
                else if (i == 0)
                    g[0] = grad_comp(ftab, xr + 1, xr, o, dx1, mx1);
                else if (i == nx - 1)
                    g[0] = grad_comp(ftab, xr, xr - 1, o, dx1, mx1);
                else
                    g[0] = grad_comp(ftab, xr + 1, xr - 1, o, dx2, mx2);
                g[1] = grad_comp(ftab, yp, ym, o, ydiv, ymul);
                g[2] = grad_comp(ftab, zp, zm, o, zdiv, zmul);
            } else {
                if (nx == 1)
                    g[0] = 0.0;
                else if (i == 0)
                    g[0] = grad_comp_q(x, xr + 1, xr, o, true, dx1);
                else if (i == nx - 1)
                    g[0] = grad_comp_q(x, xr, xr - 1, o, true, dx1);
                else
                    g[0] = grad_comp_q(x, xr + 1, xr - 1, o, false, dx1);
                g[1] = grad_comp_q(x, yp, ym, o, rc->y1s, s->spacing[1]);
                g[2] = grad_comp_q(x, zp, zm, o, rc->z1s, s->spacing[2]);
            }
            gmag = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
            double v = gmag * gscale;            /* gtop = 0 when the field is unused */
            v = !(v < 1.0) ? 1.0 : !(v > 0.0) ? 0.0 : v;
            idx |= (uint32_t)(v * gtop + 0.5) << fg_sh;
        }
        /* labels (a zero row without an index plane; fx_rs = 31 when the field is unused) */
        idx |= (((uint32_t)ir[o] >> fx_rs) << fx_ls) << fx_sh;
        uint64_t e = lutq[idx];
        int64_t a = (int64_t)(e >> 48);
        if (a == 0)
            goto store;
        if (lmode != DP_L_NONE) {
            /* lit later, in a second pass: the voxels' lighting chains then overlap */
            dp_thread *t = rc->t;
            t->lit_i[nlit] = ii;
            memcpy(t->lit_g + 3 * nlit, g, sizeof g);
            t->lit_gm[nlit] = gmag;
            t->lit_e[nlit] = e;
            nlit++;
            goto store;
        }
        {
            int64_t c[3] = { (int64_t)(e & 0xffff), (int64_t)((e >> 16) & 0xffff),
                             (int64_t)((e >> 32) & 0xffff) };
            qv = assoc(x, c, a, same);
        }
store:
        out[ii] = qv;
    }
    const dp_thread *t = rc->t;
    dp_lfast lk;
    if (lmode == DP_L_FAST && nlit > 0)
        lfast_init(x, &lk);
    if (lmode == DP_L_FAST)             /* the normals first: independent square roots pipeline */
        for (int n = 0; n < nlit; n++)
            normal_q(x, t->lit_g + 3 * n, t->lit_gm[n], t->lit_n + 3 * n);
    for (int n = 0; n < nlit; n++) {
        uint64_t e = t->lit_e[n];
        int64_t c[3] = { (int64_t)(e & 0xffff), (int64_t)((e >> 16) & 0xffff),
                         (int64_t)((e >> 32) & 0xffff) }, lit[3];
        if (lmode == DP_L_FAST)
            light_fast_k(&lk, t->lit_n + 3 * n, c, lit);
        else
            shade_voxel(x, t->lit_g + 3 * n, t->lit_gm[n], i0 + t->lit_i[n], rc->j, rc->k, c, lit);
        out[t->lit_i[n]] = assoc(x, lit, (int64_t)(e >> 48), same);
    }
}

/* The specialisations, one line each: gradient mode (DP_G_), lighting mode
** (DP_L_), lut_bits == color_bits (1: Q by shifts). Lighting needs a gradient,
** so DP_G_NONE appears only unlit: 14 of the 3 x 3 x 2 combinations exist. The
** instantiations, the set-up's table and the tests' names come from this list. */
#define DP_ROW_SPECS(X) \
    X(NONE , NONE   , 1) \
    X(NONE , NONE   , 0) \
    X(EXACT, NONE   , 1) \
    X(EXACT, NONE   , 0) \
    X(EXACT, FAST   , 1) \
    X(EXACT, FAST   , 0) \
    X(EXACT, GENERAL, 1) \
    X(EXACT, GENERAL, 0) \
    X(QUANT, NONE   , 1) \
    X(QUANT, NONE   , 0) \
    X(QUANT, FAST   , 1) \
    X(QUANT, FAST   , 0) \
    X(QUANT, GENERAL, 1) \
    X(QUANT, GENERAL, 0)

#define DP_ROW_FN(g, l, s) \
    static void row_##g##_##l##_##s(dp_ctx *x, const dp_rowctx *rc) \
    { classify_row_t(x, rc, DP_G_##g, DP_L_##l, s); }
DP_ROW_SPECS(DP_ROW_FN)
#undef DP_ROW_FN

typedef struct dp_row_spec {
    int         gmode, lmode, same;
    dp_row_fn   fn;
    const char *name;
} dp_row_spec;

#define DP_ROW_ROW(g, l, s) \
    { DP_G_##g, DP_L_##l, s, row_##g##_##l##_##s, "gradient=" #g " light=" #l " same_bits=" #s },
static const dp_row_spec dp_row_specs[] = { DP_ROW_SPECS(DP_ROW_ROW) };
#undef DP_ROW_ROW

#define DP_NROW ((int)(sizeof dp_row_specs / sizeof dp_row_specs[0]))

bool dp_row_select(dp_ctx *x)
{
    for (int i = 0; i < DP_NROW; i++) {
        const dp_row_spec *e = &dp_row_specs[i];
        if (e->gmode == x->gmode && e->lmode == x->lmode && e->same == (x->same_bits ? 1 : 0)) {
            x->classify_row = e->fn;
            x->classify_spec = i;
            return true;
        }
    }
    return false;
}

int dp_classify_spec_count(void)
{
    return DP_NROW;
}

const char *dp_classify_spec_name(int i)
{
    return i >= 0 && i < DP_NROW ? dp_row_specs[i].name : NULL;
}
