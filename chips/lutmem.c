/*
** chips/lutmem.c -- the classification-LUT memory: lookup cost and download size.
** One memory per chipset (each chipset classifies its own blocks), so it scales
** with the chipsets as the paper's linear scaling needs.
*/
#include "chips/lutmem.h"

#include "sim/error.h"

#define LOFF(f) offsetof(lutmem_params, f)

static const cfg_param lutmem_params_table[] = {
    { "entries", CFG_U64, CFG_UNIT_NONE, LOFF(entries), 65536, 65536, 16777216, NULL,
      "classification LUT entries per chipset (a power of two); paper s5: at least 2^16" },
    { "clock", CFG_U64, CFG_UNIT_HZ, LOFF(clock_hz), 100e6, 1e6, 10e9, NULL,
      "LUT SRAM clock; assumption: synchronous SRAM at the volume chip's clock" },
    { "lookups_per_clock", CFG_U64, CFG_UNIT_NONE, LOFF(lookups_per_clock), 2, 1, 64, NULL,
      "LUT reads per clock (ports); assumption: one per voxel pipe, so the table keeps up with 200 M voxels/s" },
};

const cfg_section lutmem_section = {
    "lutmem", "the external classification-LUT memory beside each volume chipset",
    lutmem_params_table, sizeof lutmem_params_table / sizeof lutmem_params_table[0], sizeof(lutmem_params)
};

void lutmem_params_default(lutmem_params *p)
{
    cfg_section_defaults(&lutmem_section, p);
}

/* What the table's range cannot say: the table is indexed by whole bits. */
static bool lutmem_relations(const void *params, char *err, size_t errlen)
{
    const lutmem_params *p = params;
    if (p->entries & (p->entries - 1))
        return sim_errf(err, errlen, "lutmem.entries = %llu is not a power of two",
                        (unsigned long long)p->entries);
    return true;
}

/* Parameters only: the volume chipsets charge its lookups (volchip_set_lutmem). */
const sim_model lutmem_model = { "lutmem", &lutmem_section, lutmem_relations, NULL, NULL, NULL };

bool lutmem_params_check(const lutmem_params *p, char *err, size_t errlen)
{
    return sim_model_check(&lutmem_model, p, err, errlen);
}

uint64_t lutmem_entry_bytes(uint64_t lut_bits)
{
    return 4 * ((lut_bits + 7) / 8);
}

uint64_t lutmem_download_bytes(uint64_t n, uint64_t lut_bits)
{
    return n * lutmem_entry_bytes(lut_bits);
}

uint64_t lutmem_lookup_ps(const lutmem_params *p, uint64_t voxels)
{
    /* ceil(voxels / ports) clocks, each 1e12/clock ps, computed without drift. */
    unsigned __int128 clocks = (voxels + p->lookups_per_clock - 1) / p->lookups_per_clock;
    unsigned __int128 ps = (clocks * 1000000000000ull + p->clock_hz - 1) / p->clock_hz;
    return ps > UINT64_MAX ? UINT64_MAX : (uint64_t)ps;
}

double lutmem_lookups_per_s(const lutmem_params *p)
{
    return (double)p->clock_hz * (double)p->lookups_per_clock;
}
