/*
** chips/lutmem.h -- the external classification-LUT memory beside each volume
** chipset (paper s5: "some external memory is needed for the classification lookup
** table", at least 2^16 entries). The chip looks up one entry per voxel it
** classifies; the host downloads the table by DMA whenever the classification
** changes. The model gives the lookup time of a block (which can bound the chipset
** when the memory is slower than its voxel pipes) and the download size.
*/
#ifndef CHIPS_LUTMEM_H
#define CHIPS_LUTMEM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "sim/config.h"
#include "sim/model.h"

typedef struct lutmem_params {
    uint64_t entries;               /* table entries (a power of two, >= 65536) */
    uint64_t clock_hz;              /* SRAM clock */
    uint64_t lookups_per_clock;     /* ports */
} lutmem_params;

extern const cfg_section lutmem_section;
/* The LUT memory as a model (sim/model.h): parameters and their relations only. */
extern const sim_model lutmem_model;

void     lutmem_params_default(lutmem_params *p);
/* The table's ranges, then entries a power of two; the message names "lutmem.key". */
bool     lutmem_params_check(const lutmem_params *p, char *err, size_t errlen);
/* Bytes of one entry: four channels (RGBA) of lut_bits each, rounded up to bytes. */
uint64_t lutmem_entry_bytes(uint64_t lut_bits);
/* Bytes the host downloads for a table of n entries at lut_bits per channel. */
uint64_t lutmem_download_bytes(uint64_t n, uint64_t lut_bits);
/* Picoseconds of lookups for `voxels` classified voxels (one lookup each). */
uint64_t lutmem_lookup_ps(const lutmem_params *p, uint64_t voxels);
/* Sustained lookups per second of one LUT memory. */
double   lutmem_lookups_per_s(const lutmem_params *p);

#endif
