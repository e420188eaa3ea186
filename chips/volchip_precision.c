/*
** chips/volchip_precision.c -- the [precision] section: the bit widths of the
** volume chip's datapath and of the rasterizers' frame buffer, with each key's
** source, and the checks every draw makes of them (docs/datapath.md).
*/
#include <stddef.h>
#include "chips/volchip_datapath.h"
#include "sim/error.h"

static const cfg_param dp_prec_table[] = {
    { "voxel_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, voxel_bits), 16, 1, 16, NULL,
      "intensity bits used, the top bits of the data (more than the format has = all of them); "
      "assumption: the chip reads all 16 (paper s3: 8/12/16-bit data)" },
    { "gradient_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, gradient_bits), 18, 4, 18, NULL,
      "signed bits of each central-difference gradient component; 18 holds 16-bit differences "
      "exactly (assumption: exact, so LUT addresses match the float64 reference)" },
    { "normal_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, normal_bits), 18, 4, 20, NULL,
      "signed bits of each eye-space normal, light and half vector component (1.0 = 2^(n-2)); "
      "assumption: 2^-16 steps keep a shininess-128 highlight within 1 LSB of 8 bits" },
    { "lut_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, lut_bits), 16, 4, 16, NULL,
      "classification LUT entry bits per channel (colour and opacity-corrected alpha); assumption: "
      "16 keeps the error of 1% opacities over 100 samples < 0.1 LSB; 12 (VolumePro 500, "
      "hardware-facts.md) is a precision experiment" },
    { "light_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, light_bits), 16, 4, 20, NULL,
      "fraction bits of the lighting coefficients (N.L, specular, light colours, intensities; "
      "1.0 = 2^n, saturating at +-256); assumption: as lut_bits" },
    { "weight_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, weight_bits), 12, 1, 15, NULL,
      "trilinear weight fraction bits (1.0 = 2^w); assumption: 1/8192-voxel position error, "
      "< 0.05 LSB of 8 bits on a unit step" },
    { "color_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, color_bits), 16, 4, 16, NULL,
      "sample, accumulator and frame-buffer colour bits per channel (the precision blending works "
      "in); assumption: 16 meets 2 LSB / 48 dB against float64; the stock VISUALIZE-48XP has 8-bit "
      "colour planes (24-bit colour), so 8 is a precision experiment" },
    { "z_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, z_bits), 24, 8, 32, NULL,
      "depth buffer bits; the VISUALIZE-48XP's unified frame buffer keeps 24-bit z "
      "(assumption: the usual workstation z depth of 1997)" },
    { "subpixel_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, subpixel_bits), 16, 1, 16, NULL,
      "fraction bits of window x,y after the concentrator's float-to-fixed conversion; assumption: "
      "16 keeps triangle coverage identical to float64 except within 2^-17 px of an edge" },
    { "alpha_scale_bits", CFG_U64, CFG_UNIT_BITS, offsetof(dp_precision, alpha_scale_bits), 12, 0, 12, NULL,
      "most bits the corrected alpha and the associated colour (Q) are scaled up by when the sample "
      "distance d is below the LUT's reference distance d0: a per-draw exponent e = min(this, "
      "floor(log2(d0/d)), the largest that keeps every corrected alpha <= 1), undone in the blend "
      "(under and over compositing only); 0 = no scaling. Assumption: VolumePro 500 keeps 12-bit "
      "alpha beside 8-bit colour (hardware-facts.md) for the same reason, that small opacities need "
      "more fraction bits; 12 reaches d = 1/4096" },
};

const cfg_section dp_precision_section = {
    "precision", "bit widths of the volume chip datapath and the rasterizers' frame buffer (bit-true model)",
    dp_prec_table, sizeof dp_prec_table / sizeof dp_prec_table[0], sizeof(dp_precision)
};

void dp_precision_default(dp_precision *p)
{
    cfg_section_defaults(&dp_precision_section, p);
}

/* The table's ranges, by the one shared check; the widths have no relations. */
bool dp_precision_check(const dp_precision *p, char *err, size_t errlen)
{
    if (!p)
        return sim_errf(err, errlen, "precision: NULL");
    return cfg_section_check(&dp_precision_section, p, err, errlen);
}

raster_fb *dp_fb_create(const dp_precision *p, int w, int h, char *err, size_t errlen)
{
    if (!dp_precision_check(p, err, errlen))
        return NULL;
    return rfb_create(w, h, (int)p->color_bits, (int)p->z_bits, (int)p->subpixel_bits, err, errlen);
}
