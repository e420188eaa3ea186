/*
** sim/stats.h -- the statistics registry. Every figure a run reports is a named
** entry ("bus.bytes", "volchip0.busy_frac") with a unit and a one-line meaning,
** so the human table, JSON (--stats) and CSV (--csv) always agree.
*/
#ifndef SIM_STATS_H
#define SIM_STATS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef struct stats stats;
typedef struct stats_hist stats_hist;
struct sim_component;

/* Rules (docs/config.md, "Statistics output", has the user's view):
** - Names are segments of [a-z0-9_] joined by '.', at most 255 chars.
** - A name cannot be both a value and a group: once "bus.bytes" exists, "bus" and
**   "bus.bytes.x" are refused (and vice versa); the first one stays.
** - A refused call does nothing and says why on stderr, once per name and reason.
** - Non-finite f64 values are noted on stderr (once per entry), written as null in
**   JSON and as nan/inf/-inf in the table and CSV.
** - JSON numbers are doubles: u64 values above 2^53 lose their low bits there (the
**   table and CSV print them exactly). */
stats *stats_create(void);
/* The same, with room for `entries` entries made at once (a hint: more still fit). */
stats *stats_create_sized(size_t entries);
void   stats_destroy(stats *s);

/* Set (create or overwrite) a scalar. Names are dotted paths; the JSON nests them
** ("bus.utilization" -> {"bus": {"utilization": ...}}). Order of first creation is
** the order of output. */
void   stats_set_u64(stats *s, const char *name, uint64_t v, const char *unit, const char *doc);
void   stats_set_f64(stats *s, const char *name, double v, const char *unit, const char *doc);
void   stats_set_str(stats *s, const char *name, const char *v, const char *doc);
/* Add to a u64 counter (created at 0; saturates at UINT64_MAX; refused on a non-u64). */
void   stats_add_u64(stats *s, const char *name, uint64_t delta, const char *unit, const char *doc);
bool   stats_get_f64(const stats *s, const char *name, double *out);   /* u64 read as double */
const char *stats_get_str(const stats *s, const char *name);
/* Exact read of a u64 entry (false if missing or of another type). */
bool   stats_get_u64(const stats *s, const char *name, uint64_t *out);
/* Number of entries (scalars and histograms) created so far. */
size_t stats_count(const stats *s);

/* Entries by position, in creation order (the order of every output), for code
** that lists or copies a registry (the API's performance counters). unit and doc
** may be NULL; str is set for STATS_STR; a histogram reports only its kind.
** False when i >= stats_count(s). stats_index_of: the position of name, or -1. */
typedef enum { STATS_U64, STATS_F64, STATS_STR, STATS_HIST } stats_kind;
typedef struct stats_entry_view {
    const char *name, *unit, *doc;
    stats_kind  kind;
    uint64_t    u;
    double      f;              /* the value as a double, for U64 too */
    const char *str;
} stats_entry_view;
bool   stats_entry_at(const stats *s, size_t i, stats_entry_view *out);
long   stats_index_of(const stats *s, const char *name);

/* Busy/stalled/idle fractions and work items of a component over a window of
** span_ps picoseconds (normally end - c->start, after sim_comp_finish(c, end)),
** under "<prefix><name>." (prefix may be "" or e.g. "chips."). Read straight from
** busy_ps, stalled_ps and work_items, so call sim_comp_finish(c, end) first;
** idle_frac = 1 - busy - stalled, and end_ps == 0 reports 0, 0, 1. */
void   stats_component(stats *s, const char *prefix, const struct sim_component *c, uint64_t span_ps);

/* Fixed-bucket histograms: nbuckets between lo and hi, plus under/overflow. Bucket i
** holds [lo + (hi-lo)*i/n, lo + (hi-lo)*(i+1)/n); v < lo is underflow, v >= hi overflow;
** NaN samples are ignored. count and mean cover all other samples. NULL (message on
** stderr) for lo >= hi, non-finite bounds, 0 or more than 2^20 buckets, or a name
** taken by something else; asking again with the same shape returns the same one.
** stats_hist_add(NULL, v) does nothing. */
stats_hist *stats_hist_create(stats *s, const char *name, double lo, double hi,
                              size_t nbuckets, const char *unit, const char *doc);
void   stats_hist_add(stats_hist *h, double v);

/* Output. The JSON object is a cJSON tree the caller may extend and must free. */
void   stats_print_table(const stats *s, FILE *out);
struct cJSON *stats_to_json(const stats *s);
/* CSV: header "name,value,unit", then one row per scalar (RFC 4180 quoting; string
** values always quoted; doubles in shortest round-trip form); a histogram h gives rows
** h.count, h.mean, h.underflow, h.overflow, h.bucket0 ... Lines end in "\n". */
void   stats_write_csv(const stats *s, FILE *out);    /* header "name,value,unit" then one row each */

#endif
