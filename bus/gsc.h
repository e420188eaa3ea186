/*
** bus/gsc.h -- HP's GSC bus (GSC-1X and GSC-2X), cycle-approximate at the
** transaction level. The sustained rates (about 240 MB/s DMA on GSC-2X, 142 MB/s
** DMA and 106 MB/s PIO on GSC-1X) come out of per-transaction overheads (address
** phase, DDR preamble, turnaround, page cost), never out of a constant stating them.
**
** Time is counted in clock edges (half clocks, a clock at twice the bus rate), so
** double-edge data is exact. A transaction costs, in edges:
**     2*addr_cycles + words*(2/edges) + preamble (edges == 2 only)
**   + 2*turnaround_cycles + 2*target_wait_cycles (+ 2*read_latency_cycles, PIO reads)
** A DMA (or board) transfer moves in bursts of dma_burst_bytes, aligned in the host
** address space, and pays 2*dma_page_cycles edges for each page it enters (the
** first one included: descriptor fetch / I/O TLB). PIO moves pio_write_bytes (or,
** reading, pio_read_bytes) per transaction.
**
** A master holds the bus for one tenure: up to dma_tenure_bytes (DMA, board) or
** pio_tenure_bytes (PIO) of one transfer, aligned in address space to that size,
** simulated as ONE kernel event whose length is the sum of its transactions. The
** arbiter runs at tenure boundaries; handing the bus to a master other than the
** last owner costs arb_cycles (the bus stays parked on its last owner).
*/
#ifndef BUS_GSC_H
#define BUS_GSC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/event.h"
#include "sim/model.h"
#include "sim/stats.h"

/* Bus masters. PIO: host CPU loads and stores; DMA: the host-side DMA engine
** moving host memory to the board; BOARD: transfers the board initiates (e.g.
** read-back), costed like DMA. */
typedef enum { GSC_PIO = 0, GSC_DMA = 1, GSC_BOARD = 2 } gsc_master;
#define GSC_NMASTERS 3

/* Direction, seen from the initiator. Only PIO cares: a PIO read is a CPU load,
** pio_read_bytes at a time, and the CPU waits read_latency_cycles for the data. */
typedef enum { GSC_WRITE = 0, GSC_READ = 1 } gsc_dir;

/* Arbitration among masters with requests waiting at a tenure boundary. */
typedef enum {
    GSC_ARB_PRIORITY = 0,       /* fixed order PIO > BOARD > DMA */
    GSC_ARB_ROUND_ROBIN = 1     /* cyclic PIO -> DMA -> BOARD, starting after the last owner */
} gsc_arb_policy;

/* The [bus] section. Field units are in the names; see gsc_section for sources. */
typedef struct gsc_params {
    uint64_t clock_hz;              /* bus clock */
    uint64_t width_bits;            /* data path width */
    uint64_t edges;                 /* data transfers per clock: 1 (GSC-1X) or 2 (GSC-2X) */
    uint64_t addr_cycles;           /* address phase per transaction */
    uint64_t ddr_preamble_edges;    /* strobe preamble per transaction, half clocks, edges == 2 only */
    uint64_t turnaround_cycles;     /* bus turnaround per transaction */
    uint64_t target_wait_cycles;    /* wait states the target inserts per transaction */
    uint64_t dma_burst_bytes;       /* DMA/board burst (multiple of the word) */
    uint64_t page_bytes;            /* host page (multiple of the burst) */
    uint64_t dma_page_cycles;       /* per page a DMA/board transfer enters */
    uint64_t dma_tenure_bytes;      /* DMA/board bus tenure (multiple of the burst) */
    uint64_t pio_write_bytes;       /* bytes per PIO write transaction (multiple of the word) */
    uint64_t pio_read_bytes;        /* bytes per PIO read transaction (multiple of the word) */
    uint64_t read_latency_cycles;   /* PIO read: cycles the target takes to return data */
    uint64_t pio_tenure_bytes;      /* PIO bus tenure (multiple of both PIO sizes) */
    int      arb_policy;            /* gsc_arb_policy */
    uint64_t arb_cycles;            /* cost of handing the bus to another master */
} gsc_params;

/* The parameter table (section "bus"), for the configuration registry. */
extern const cfg_section gsc_section;
/* The bus as a model (sim/model.h): its section, relations, window reset, report
** and utilization by cause. */
extern const sim_model gsc_model;

/* Fill p with the table's defaults (the GSC-2X of the VISUALIZE-48XP). */
void gsc_params_default(gsc_params *p);
/* Check ranges (the table's) and the relations between fields (sizes whole words
** and bursts); false with a message naming "bus.key" in err. */
bool gsc_params_check(const gsc_params *p, char *err, size_t errlen);

/* Largest transfer accepted (1 TiB): bounds every time computation. */
#define GSC_MAX_BYTES (1ull << 40)
/* Kernel priority of the bus's own events: after ordinary (priority 0) handlers at
** the same instant, so a request submitted by a completion handler is seen by the
** arbitration at that tenure boundary. */
#define GSC_EVENT_PRIORITY 1000

/* One transfer. addr is the host address of its first byte: only its position
** within bursts, words, tenures and pages matters. done(k, ctx, arg) (may be NULL)
** runs, at priority 0, at the time the last byte has crossed. */
typedef struct gsc_xfer {
    gsc_master  master;
    gsc_dir     dir;
    uint64_t    addr;
    uint64_t    bytes;              /* 1 .. GSC_MAX_BYTES */
    sim_handler done;
    void       *ctx;
    uint64_t    arg;
} gsc_xfer;

/* One tenure, as reported to an observer when it is granted. */
typedef struct gsc_tenure {
    gsc_master master;
    gsc_dir    dir;
    sim_time   start;               /* grant (arbitration cycles begin) */
    sim_time   data_start;          /* after arbitration */
    sim_time   end;                 /* bus free again */
    uint64_t   edges;               /* end - start in half clocks */
    uint64_t   arb_edges;           /* part of edges spent arbitrating */
    uint64_t   bytes, transactions, pages;
    bool       last;                /* this tenure completes its transfer */
} gsc_tenure;
typedef void (*gsc_observer)(void *ctx, const gsc_tenure *t);

typedef struct gsc_bus gsc_bus;

/* A bus on kernel k with parameters p (copied) named name ("bus" if NULL; also
** the prefix of its statistics). NULL with a message in err on bad input. */
gsc_bus *gsc_create(sim_kernel *k, const gsc_params *p, const char *name,
                    char *err, size_t errlen);
/* Cancels the bus's pending event; completion handlers already scheduled still run. */
void     gsc_destroy(gsc_bus *b);

/* Queue a transfer behind the same master's earlier ones. False (nothing queued,
** message in gsc_error) for an unknown master or direction, 0 bytes, more than
** GSC_MAX_BYTES, an address range that wraps, or out of memory. */
bool     gsc_submit(gsc_bus *b, const gsc_xfer *x);
/* Shorthand: a write of bytes from master m at address 0. */
bool     gsc_transfer(gsc_bus *b, gsc_master m, uint64_t bytes,
                      sim_handler done, void *ctx, uint64_t arg);
const char *gsc_error(const gsc_bus *b);

/* Unloaded cost, analytic: the bus idle and parked on the master, the transfer
** starting at an edge. 0 for invalid parameters or transfer; saturates at
** SIM_TIME_MAX. */
uint64_t gsc_xfer_edges(const gsc_params *p, const gsc_xfer *x);
sim_time gsc_xfer_ps(const gsc_params *p, const gsc_xfer *x);
sim_time gsc_transfer_ps(const gsc_params *p, gsc_master m, uint64_t bytes);
/* Raw rate of the data beats alone: width * edges * clock, in MB/s (1e6 B/s). */
double   gsc_raw_mb_per_s(const gsc_params *p);
const char *gsc_master_name(gsc_master m);

/* Observe every tenure as it is granted (NULL to stop). */
void     gsc_set_observer(gsc_bus *b, gsc_observer fn, void *ctx);
bool     gsc_busy(const gsc_bus *b);
size_t   gsc_queued(const gsc_bus *b, gsc_master m);   /* transfers not yet completed */
const sim_component *gsc_component(const gsc_bus *b);
const gsc_params *gsc_get_params(const gsc_bus *b);

/* Figures over [last reset, end] under "<name>.": bytes, bytes_pio/dma/board,
** transactions(_pio/_dma/_board), transfers_*, tenures, arb_changes, wait_mean_ns_*,
** wait_max_ns_* (queue wait from submit to first grant), utilization (fraction of
** time in a tenure), saturated_fraction (fraction of time the bus was busy while
** another master had a request waiting), mb_per_s, max_tenure_mb_per_s,
** burst_mb_per_s (one lone DMA burst, analytic), peak_mb_per_s (raw), and the
** component's busy/idle. A tenure counts once it has ended by `end`. Does not
** change the bus. end should be sim_now() or later; an end before the window
** reports zeros. */
void     gsc_report(const gsc_bus *b, stats *s, sim_time end);
/* Start a new measurement window at now (queues and bus state are kept). */
void     gsc_reset_stats(gsc_bus *b, sim_time now);

#endif
