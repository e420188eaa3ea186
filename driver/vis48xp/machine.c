/*
** driver/vis48xp/machine.c -- the machine's sections, its configuration and its wiring
** (see machine.h). Each model owns its section; this file only lists them.
*/
#include "driver/vis48xp/machine.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "chips/volchip_datapath.h"
#include "driver/vis48xp/traversal.h"
#include "sim/error.h"

#define HOFF(f) offsetof(drv_host_params, f)
#define DOFF(f) offsetof(drv_driver_params, f)
#define ROFF(f) offsetof(drv_run_params, f)
#define US 1e6      /* picoseconds per microsecond */

static const cfg_param host_table[] = {
    { "clock", CFG_U64, CFG_UNIT_HZ, HOFF(clock_hz), 180e6, 1e6, 100e9, NULL,
      "host CPU clock; hardware-facts.md: HP C180, PA-8000 at 180 MHz" },
    { "irq_latency", CFG_U64, CFG_UNIT_TIME, HOFF(irq_latency_ps), 10 * US, 0, 1e12, NULL,
      "from a cache-miss interrupt to its handler running; assumption: 10 us (design default)" },
    { "irq_service", CFG_U64, CFG_UNIT_TIME, HOFF(irq_service_ps), 5 * US, 0, 1e12, NULL,
      "handler cost per interrupt (read miss status, return); assumption: 5 us (design default)" },
    { "irq_per_block", CFG_U64, CFG_UNIT_TIME, HOFF(irq_block_ps), 0.2 * US, 0, 1e12, NULL,
      "handler cost per block whose DMA it programs; assumption: 0.2 us (design default)" },
    { "cmd_cycles", CFG_U64, CFG_UNIT_CYCLES, HOFF(cmd_cycles), 90, 0, 1e9, NULL,
      "CPU cycles to build one block command (before its PIO write); assumption: 0.5 us at 180 MHz" },
    { "draw_cycles", CFG_U64, CFG_UNIT_CYCLES, HOFF(draw_cycles), 1800, 0, 1e12, NULL,
      "CPU cycles of per-draw setup (traversal order, state); assumption: 10 us at 180 MHz" },
    { "scan_rate", CFG_F64, CFG_UNIT_NONE, HOFF(scan_voxels_per_s), 60e6, 0, 1e12, NULL,
      "voxels/s of the host's empty-block scan, charged when a classification is new (0: free);"
      " assumption: about 3 cycles per voxel at 180 MHz" },
};

static const cfg_param driver_table[] = {
    { "block", CFG_U64, CFG_UNIT_NONE, DOFF(block), 32, 2, 256, NULL,
      "block edge in voxels (VX_BLOCK_SIZE); assumption: 32 (32 KiB 8-bit blocks, 512 fit the 16 MB cache)" },
    { "cmd_bytes", CFG_U64, CFG_UNIT_BYTES, DOFF(cmd_bytes), 16, 4, 4096, NULL,
      "PIO bytes per block command (block, host address, action, size); assumption" },
    { "state_bytes", CFG_U64, CFG_UNIT_BYTES, DOFF(state_bytes), 1024, 0, 1u << 20, NULL,
      "PIO bytes of rendering state per volume draw (matrices, lights, fragment state); assumption" },
    { "fifo_commands", CFG_U64, CFG_UNIT_NONE, DOFF(fifo_commands), 256, 1, 1u << 20, NULL,
      "board command queue in block commands (4 KiB of 16-byte commands); its residency checks are the"
      " miss lookahead; assumption: deep enough to cover a slab (128 blocks) of processing, so the next"
      " frame's misses keep the bus busy (reproduces the ~250 M voxels/s bus bound, paper s5)" },
    { "cmd_batch", CFG_U64, CFG_UNIT_NONE, DOFF(cmd_batch), 8, 1, 4096, NULL,
      "block commands per PIO write burst; assumption" },
    { "traversal", CFG_ENUM, CFG_UNIT_NONE, DOFF(traversal), DRV_TRAV_AUTO, 0, 2, DRV_TRAV_CHOICES,
      "slowest block axis: view (most view-parallel), cache (thinnest slab), auto (view unless its"
      " working set exceeds the cache); assumption, docs/driver.md" },
    { "empty_skip", CFG_BOOL, CFG_UNIT_NONE, DOFF(empty_skip), 1, 0, 1, NULL,
      "skip blocks whose voxels all classify to alpha 0; paper s4 (internal empty-block list)" },
    { "empty_lists", CFG_U64, CFG_UNIT_NONE, DOFF(empty_lists), 4, 1, 1024, NULL,
      "empty-block lists kept, one per classification; assumption" },
    { "host_page", CFG_U64, CFG_UNIT_BYTES, DOFF(host_page_bytes), 4096, 1, 1u << 30, NULL,
      "alignment of each block in host memory (DMA address of a block); assumption: page-aligned"
      " blocks (PA-RISC 4 KiB pages)" },
    { "pipeline", CFG_BOOL, CFG_UNIT_NONE, DOFF(pipeline), 1, 0, 1, NULL,
      "calls return once the host has issued their work, so the host (and the bus) work on the"
      " next draw or frame while the board finishes this one; false: every call runs to completion" },
};

static const cfg_param run_table[] = {
    { "image", CFG_BOOL, CFG_UNIT_NONE, ROFF(image), 1, 0, 1, NULL,
      "compute the bit-true image (false: timing only, work counted by the fast counter)" },
};

const cfg_section drv_host_section = {
    "host", "the host CPU that runs the driver",
    host_table, sizeof host_table / sizeof host_table[0], sizeof(drv_host_params)
};

const cfg_section drv_driver_section = {
    "driver", "the host driver's protocol with the volume board",
    driver_table, sizeof driver_table / sizeof driver_table[0], sizeof(drv_driver_params)
};

const cfg_section drv_run_section = {
    "run", "what a run computes",
    run_table, sizeof run_table / sizeof run_table[0], sizeof(drv_run_params)
};

static const cfg_section *machine_sections[16];
static size_t machine_nsections;

const cfg_section *const *drv_machine_sections(size_t *n)
{
    if (!machine_nsections) {
        size_t k = 0;
        machine_sections[k++] = &gsc_section;
        for (size_t i = 0; i < GEOM_NSECTIONS; i++)
            machine_sections[k++] = geom_sections[i];
        machine_sections[k++] = &raster_section;
        machine_sections[k++] = &texchip_section;
        machine_sections[k++] = &volchip_section;
        machine_sections[k++] = &lutmem_section;
        machine_sections[k++] = &dp_precision_section;
        machine_sections[k++] = &drv_host_section;
        machine_sections[k++] = &drv_driver_section;
        machine_sections[k++] = &drv_run_section;
        machine_nsections = k;
    }
    if (n)
        *n = machine_nsections;
    return machine_sections;
}

cfg *drv_machine_config(const char *base, const char *ini_path, const char *const *settings,
                        char *err, size_t errlen)
{
    size_t n;
    const cfg_section *const *secs = drv_machine_sections(&n);
    cfg *c = cfg_create(secs, n);
    if (!c) {
        sim_errf(err, errlen, "machine: cannot build the configuration registry");
        return NULL;
    }
    if (base && !cfg_load_string(c, base, "built-in", err, errlen)) {
        cfg_destroy(c);
        return NULL;
    }
    if (ini_path) {
        FILE *f = fopen(ini_path, "r");
        if (!f) {
            sim_errf(err, errlen, "machine description \"%s\": cannot read it (%s)", ini_path,
                    strerror(errno));
            cfg_destroy(c);
            return NULL;
        }
        fclose(f);
        if (!cfg_load_file(c, ini_path, err, errlen)) {
            cfg_destroy(c);
            return NULL;
        }
    }
    for (size_t i = 0; settings && settings[i]; i++)
        if (!cfg_set(c, settings[i], "setting", err, errlen)) {
            cfg_destroy(c);
            return NULL;
        }
    return c;
}

drv_machine *drv_machine_create(cfg *c, char *err, size_t errlen)
{
    if (!c) {
        sim_errf(err, errlen, "machine: no configuration");
        return NULL;
    }
    drv_machine *m = calloc(1, sizeof *m);
    if (!m) {
        cfg_destroy(c);
        sim_errf(err, errlen, "machine: out of memory");
        return NULL;
    }
    m->cfg = c;
    cfg_fill(c, gsc_section.name, &m->bus_p);
    cfg_fill(c, raster_section.name, &m->raster_p);
    cfg_fill(c, texchip_section.name, &m->tex_p);
    cfg_fill(c, volchip_section.name, &m->vol_p);
    cfg_fill(c, lutmem_section.name, &m->lut_p);
    cfg_fill(c, drv_host_section.name, &m->host);
    cfg_fill(c, drv_driver_section.name, &m->drv);
    cfg_fill(c, drv_run_section.name, &m->run);
    cfg_fill(c, dp_precision_section.name, &m->prec);
    if (!gsc_params_check(&m->bus_p, err, errlen) || !raster_params_check(&m->raster_p, err, errlen) ||
        !texchip_params_check(&m->tex_p, err, errlen) || !volchip_params_check(&m->vol_p, err, errlen) ||
        !dp_precision_check(&m->prec, err, errlen) || !lutmem_params_check(&m->lut_p, err, errlen))
        goto fail;
    m->k = sim_create();
    if (!m->k) {
        sim_errf(err, errlen, "machine: out of memory for the kernel");
        goto fail;
    }
    m->bus = gsc_create(m->k, &m->bus_p, "bus", err, errlen);
    if (!m->bus)
        goto fail;
    m->raster = raster_create(m->k, &m->raster_p, err, errlen);
    if (!m->raster)
        goto fail;
    m->geom = geom_create(m->k, m->bus, m->raster, c, err, errlen);
    if (!m->geom)
        goto fail;
    m->vol = volchip_create(m->k, &m->vol_p, NULL, m->raster, NULL, err, errlen);
    if (!m->vol)
        goto fail;
    volchip_set_lutmem(m->vol, &m->lut_p);
    return m;
fail:
    drv_machine_destroy(m);
    return NULL;
}

void drv_machine_destroy(drv_machine *m)
{
    if (!m)
        return;
    volchip_destroy(m->vol);
    texchip_destroy(m->tex);
    geom_destroy(m->geom);
    raster_destroy(m->raster);
    gsc_destroy(m->bus);
    sim_destroy(m->k);
    cfg_destroy(m->cfg);
    free(m);
}

texchip *drv_machine_texchip(drv_machine *m, uint64_t block_bytes, char *err, size_t errlen)
{
    if (m->tex && m->tex_block_bytes == block_bytes)
        return m->tex;
    texchip *t = texchip_create(m->k, &m->tex_p, block_bytes, err, errlen);
    if (!t)
        return NULL;
    texchip_destroy(m->tex);
    texchip_reset(t, sim_now(m->k));
    m->tex = t;
    m->tex_block_bytes = block_bytes;
    volchip_set_texchip(m->vol, t);
    return t;
}
