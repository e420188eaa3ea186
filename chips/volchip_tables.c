/*
** chips/volchip_tables.c -- a draw's state compiled into fixed-point tables: the
** voxel and field set-up, the classification LUT at lut_bits with corrected
** alpha, the transparent-intensity table, the lighting constants and the
** specular table (docs/datapath.md, steps 3 and 4).
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "chips/volchip_fixed.h"
#include "api/vx_math.h"
#include "sim/error.h"

/* The alpha exponent e of a draw (docs/datapath.md, "Small sample distances"): Q
** holds (c a', a') 2^e. 0 unless the blend is under or over compositing and d < d0;
** else the largest e <= alpha_scale_bits with (d/d0) 2^e <= 1 and every corrected
** alpha a' 2^e <= 1, so that no entry saturates. Decided by exact comparisons of
** doubles scaled by powers of two. */
static int alpha_exponent(const dp_ctx *x, double expo, int *wanted)
{
    const vx_state *s = x->s;
    int cap = (int)x->p.alpha_scale_bits;
    *wanted = 0;
    if (cap == 0 || !(expo < 1.0) || (x->mode != DP_M_UNDER && x->mode != DP_M_OVER))
        return 0;
    /* What the distance alone asks for; a LUT entry near opacity 1 may cut it short. */
    while (*wanted < cap && ldexp(expo, *wanted + 1) <= 1.0)
        ++*wanted;
    double amax = 0.0;
    for (int e = 0; e < s->lut_size; e++) {
        double a = 1.0 - pow(1.0 - (double)s->lut[4 * (size_t)e + 3], expo);
        a = !(a > 0) ? 0 : a > 1 ? 1 : a;
        amax = a > amax ? a : amax;
    }
    int e = 0;
    while (e < cap && ldexp(expo, e + 1) <= 1.0 && ldexp(amax, e + 1) <= 1.0)
        e++;
    return e;
}

bool dp_build_tables(dp_ctx *x, char *err, size_t errlen)
{
    const vx_state *s = x->s;
    const dp_precision *p = &x->p;
    /* voxels */
    x->vb = (int)p->voxel_bits < s->bits ? (int)p->voxel_bits : s->bits;
    x->in_shift = s->bits - x->vb;
    x->vmask = s->bits == 12 ? 0x0fff : 0xffff;
    x->maxval = ldexp(1.0, x->vb) - 1.0;
    size_t nv = (size_t)1 << x->vb;
    x->ftab = sim_malloc(nv * sizeof *x->ftab);
    if (!x->ftab)
        goto oom;
    for (size_t v = 0; v < nv; v++)
        x->ftab[v] = (double)v / x->maxval;        /* f = raw / (2^bits - 1), as the reference */
    /* fields: intensity and index are left-aligned shifts, the gradient quantizer is
    ** the spec's float64 formula (so LUT addresses equal the reference's) */
    const vx_field *fi = &s->field[VX_FIELD_INTENSITY], *fg = &s->field[VX_FIELD_GRADIENT];
    const vx_field *fx = &s->field[VX_FIELD_INDEX];
    if (fi->width > 0) {
        x->fi_rs = fi->width <= x->vb ? x->vb - fi->width : 0;
        x->fi_ls = fi->width > x->vb ? fi->width - x->vb : 0;
    } else {
        x->fi_rs = 31;
        x->fi_ls = 0;
    }
    x->fi_sh = fi->shift;
    x->fg_w = fg->width;
    x->fg_sh = fg->shift;
    x->gtop = fg->width > 0 ? ldexp(1.0, fg->width) - 1.0 : 0.0;
    if (fx->width > 0 && s->has_index) {
        x->fx_rs = fx->width <= 8 ? 8 - fx->width : 0;
        x->fx_ls = fx->width > 8 ? fx->width - 8 : 0;
    } else {
        x->fx_rs = 31;
        x->fx_ls = 0;
    }
    x->fx_sh = fx->width > 0 ? fx->shift : 0;
    x->gscale = s->gradient_scale;
    x->geps = s->gradient_epsilon;
    bool need_grad = fg->width > 0 || s->lighting;
    x->grad_drop = (x->vb + 2) > (int)p->gradient_bits ? x->vb + 2 - (int)p->gradient_bits : 0;
    x->gmode = !need_grad ? DP_G_NONE : x->grad_drop == 0 ? DP_G_EXACT : DP_G_QUANT;

    /* LUT at lut_bits: straight colour and opacity-corrected alpha (the host corrects
    ** the table when it downloads it, in float64) */
    x->SC = ((int64_t)1 << p->lut_bits) - 1;
    x->SF = ((int64_t)1 << p->color_bits) - 1;
    x->inv_SC2 = 1.0 / ((double)x->SC * (double)x->SC);
    x->same_bits = p->lut_bits == p->color_bits;
    x->inv_SC = 1.0 / (double)x->SC;
    x->lutq = sim_malloc((size_t)s->lut_size * sizeof *x->lutq);
    if (!x->lutq)
        goto oom;
    double SCd = (double)x->SC;
    double expo = s->sample_distance / s->lut_ref_distance;
    x->aexp = alpha_exponent(x, expo, &x->aexp_wanted);
    for (int e = 0; e < s->lut_size; e++) {
        const float *L = s->lut + 4 * (size_t)e;
        /* pow(y, 1) is y exactly (a correctly rounded pow), so d == d0 needs no call */
        double a = 1.0 - (expo == 1.0 ? 1.0 - (double)L[3] : pow(1.0 - (double)L[3], expo));
        uint64_t q[4];
        for (int ch = 0; ch < 3; ch++) {
            double v = L[ch];
            v = v < 0 ? 0 : v > 1 ? 1 : v;
            q[ch] = (uint64_t)floor(v * SCd + 0.5);
        }
        a = !(a > 0) ? 0 : a > 1 ? 1 : a;
        q[3] = (uint64_t)floor(ldexp(a, x->aexp) * SCd + 0.5);     /* exact scaling by 2^aexp */
        x->lutq[e] = pack4(q[0], q[1], q[2], q[3]);
    }
    /* intensity values whose every reachable entry is transparent (fields disjoint);
    ** otherwise a one-entry table that never skips */
    x->int_zero_mask = 0;
    x->int_zero = sim_calloc(1, 1);
    x->zero_row = sim_calloc((size_t)x->g.B + 2, 1);
    if (!x->int_zero || !x->zero_row)
        goto oom;
    if (fi->width <= 20) {
        uint64_t mi = fi->width > 0 ? (((uint64_t)1 << fi->width) - 1) << fi->shift : 0;
        uint64_t mg = fg->width > 0 ? (((uint64_t)1 << fg->width) - 1) << fg->shift : 0;
        uint64_t mx = fx->width > 0 ? (((uint64_t)1 << fx->width) - 1) << fx->shift : 0;
        if (!(mi & mg) && !(mi & mx) && !(mg & mx)) {
            uint32_t nz = fi->width > 0 ? 1u << fi->width : 1u;
            free(x->int_zero);
            x->int_zero = sim_malloc(nz);
            if (!x->int_zero)
                goto oom;
            x->int_zero_mask = nz - 1;
            memset(x->int_zero, 1, nz);
            for (int e = 0; e < s->lut_size; e++)
                if (x->lutq[e] >> 48)
                    x->int_zero[fi->width > 0 ? ((uint64_t)e & mi) >> fi->shift : 0] = 0;
        }
    }
    /* lighting */
    x->lmode = DP_L_NONE;
    if (s->lighting) {
        /* lighting coefficients and unit vectors have headroom (saturate at +-256, |v| <= 1),
        ** so 1.0 is a power of two and every lighting rounding is a shift */
        x->lb = (int)p->light_bits;
        x->SL = (int64_t)1 << x->lb;
        x->nb2 = (int)p->normal_bits - 2;
        x->SN = (int64_t)1 << x->nb2;
        x->dSN = (double)x->SN;
        if (!vx_mat_normal_matrix(x->nm, s->modelview))
            memset(x->nm, 0, sizeof x->nm);
        size_t ns = ((size_t)1 << DP_SPEC_BITS) + 2;
        x->spec = sim_malloc(ns * sizeof *x->spec);
        if (!x->spec)
            goto oom;
        for (size_t i = 0; i <= ((size_t)1 << DP_SPEC_BITS); i++) {
            double v = pow(ldexp((double)i, -DP_SPEC_BITS), s->mat_shininess);
            x->spec[i] = (uint32_t)floor(v * (double)x->SL + 0.5);
        }
        x->spec[ns - 1] = x->spec[ns - 2];
        bool fast = !s->local_viewer;
        x->nlights = 0;
        for (int l = 0; l < VX_NUM_LIGHTS; l++) {
            const vx_light *lt = &s->light[l];
            if (!lt->enabled)
                continue;
            dp_light_fx *f = &x->lt[x->nlights++];
            memset(f, 0, sizeof *f);
            f->positional = lt->position[3] != 0.0;
            if (f->positional)
                fast = false;
            memcpy(f->pos, lt->position, sizeof f->pos);
            memcpy(f->att, lt->attenuation, sizeof f->att);
            for (int ch = 0; ch < 3; ch++) {
                f->amb[ch] = quant_frac(lt->ambient[ch], x->SL, DP_KSAT);
                f->dif[ch] = quant_frac(lt->diffuse[ch], x->SL, DP_KSAT);
                f->spc[ch] = quant_frac(lt->specular[ch] * s->mat_specular[ch], x->SL, DP_KSAT);
            }
            if (!f->positional) {
                double L[3] = { lt->position[0], lt->position[1], lt->position[2] };
                vx_normalize3(L);
                memcpy(f->Ld, L, sizeof L);
                double H[3] = { L[0], L[1], L[2] + 1.0 };
                vx_normalize3(H);
                quant_vec(L, x->dSN, f->L);
                quant_vec(H, x->dSN, f->H);
            }
        }
        for (int ch = 0; ch < 3; ch++) {
            x->em[ch] = quant_frac(s->mat_emission[ch], x->SC, DP_KSAT);
            x->lma[ch] = quant_frac(s->light_model_ambient[ch], x->SL, DP_KSAT);
        }
        for (int ch = 0; ch < 3; ch++) {
            x->kad0[ch] = x->lma[ch] * x->SL;
            for (int l = 0; l < x->nlights; l++)
                x->kad0[ch] += x->lt[l].amb[ch] * x->SL;
        }
        x->lmode = fast ? DP_L_FAST : DP_L_GENERAL;
    }
    return true;
oom:
    return sim_errf(err, errlen, "volchip: out of memory for the classification tables");
}
