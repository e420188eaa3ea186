/* sim/alloc.c -- allocation with fault injection (see alloc.h). */
#include "sim/alloc.h"

#include <stdatomic.h>
#include <stdlib.h>

static atomic_uint_fast64_t calls;      /* since the last fail_at */
static atomic_uint_fast64_t fail_at;    /* 0: never */
static atomic_int failed;

/* True when this call is the one to fail. Cheap when no failure is armed. */
static int inject(void)
{
    uint64_t n = atomic_fetch_add_explicit(&calls, 1, memory_order_relaxed) + 1;
    uint64_t f = atomic_load_explicit(&fail_at, memory_order_relaxed);
    if (f && n == f) {
        atomic_store_explicit(&failed, 1, memory_order_relaxed);
        return 1;
    }
    return 0;
}

void *sim_malloc(size_t n)
{
    return inject() ? NULL : malloc(n);
}

void *sim_calloc(size_t count, size_t size)
{
    return inject() ? NULL : calloc(count, size);
}

void *sim_realloc(void *p, size_t n)
{
    return inject() ? NULL : realloc(p, n);
}

void *sim_aligned_alloc(size_t align, size_t n)
{
    return inject() ? NULL : aligned_alloc(align, n);
}

void sim_alloc_fail_at(uint64_t n)
{
    atomic_store(&calls, 0);
    atomic_store(&failed, 0);
    atomic_store(&fail_at, n);
}

uint64_t sim_alloc_count(void)
{
    return atomic_load(&calls);
}

int sim_alloc_failed(void)
{
    return atomic_load(&failed);
}
