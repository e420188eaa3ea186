/*
** sim/alloc.h -- the allocator of the datapath, the trace reader and writer and the
** configuration loader, with fault injection for tests: sim_malloc, sim_calloc and
** sim_realloc are malloc, calloc and realloc, except that after sim_alloc_fail_at(n)
** the n-th call from then on (counted over all threads) fails, returning NULL as an
** exhausted heap would. Tests walk n over every allocation of a run to prove that
** each failure gives a clear error, leaks nothing, and leaves things usable.
** Release with free().
*/
#ifndef SIM_ALLOC_H
#define SIM_ALLOC_H

#include <stddef.h>
#include <stdint.h>

void *sim_malloc(size_t n);
void *sim_calloc(size_t count, size_t size);
void *sim_realloc(void *p, size_t n);
void *sim_aligned_alloc(size_t align, size_t n);   /* n a multiple of align */

/* Test hooks. fail_at(0): never fail. count: calls made since the last fail_at. */
void     sim_alloc_fail_at(uint64_t n);
uint64_t sim_alloc_count(void);
/* Whether the injected failure has happened since the last fail_at. */
int      sim_alloc_failed(void);

#endif
