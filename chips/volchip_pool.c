/*
** chips/volchip_pool.c -- the host threads of a draw beyond the caller's: a phase
** (a function every thread runs on shared work counters) is published by bumping
** a generation number; the workers spin briefly and then sleep, and the caller
** runs the phase as thread 0 and waits until every worker has finished it.
** Results never depend on the thread count (run.threads): phases split work into
** disjoint pixels or blocks, and what threads add up are integer counts.
*/
#include <pthread.h>
#include <stdatomic.h>
#include "chips/volchip_ctx.h"

/* Spins before sleeping: the serial work between two phases (decode, queueing) outlasts
** a few thousand, and a futex wake-up costs far more than spinning through it. */
#define DP_SPINS 200000

/* Wait until *v != old; false if told to quit. */
static bool pool_wait_change(dp_pool *p, atomic_uint *v, unsigned old)
{
    for (int i = 0; i < DP_SPINS; i++) {
        if (atomic_load_explicit(&p->quit, memory_order_acquire))
            return false;
        if (atomic_load_explicit(v, memory_order_acquire) != old)
            return true;
    }
    pthread_mutex_lock(&p->mu);
    while (atomic_load_explicit(v, memory_order_acquire) == old &&
           !atomic_load_explicit(&p->quit, memory_order_acquire))
        pthread_cond_wait(&p->go, &p->mu);
    pthread_mutex_unlock(&p->mu);
    return !atomic_load_explicit(&p->quit, memory_order_acquire);
}

/* Wait until every worker has finished the current phase. */
static void pool_wait_done(dp_pool *p)
{
    unsigned want = (unsigned)p->nworkers;
    for (int i = 0; i < DP_SPINS; i++)
        if (atomic_load_explicit(&p->done, memory_order_acquire) == want)
            return;
    pthread_mutex_lock(&p->mu);
    while (atomic_load_explicit(&p->done, memory_order_acquire) != want)
        pthread_cond_wait(&p->fin, &p->mu);
    pthread_mutex_unlock(&p->mu);
}

static void *pool_main(void *arg)
{
    dp_worker *w = arg;
    dp_pool *p = w->p;
    unsigned seen = 0;
    while (pool_wait_change(p, &p->gen, seen)) {
        seen = atomic_load_explicit(&p->gen, memory_order_acquire);
        p->fn(p->x, w->tid);
        pthread_mutex_lock(&p->mu);
        if (atomic_fetch_add_explicit(&p->done, 1, memory_order_acq_rel) + 1 == (unsigned)p->nworkers)
            pthread_cond_signal(&p->fin);
        pthread_mutex_unlock(&p->mu);
    }
    return NULL;
}

/* Hand fn to the workers and return at once; 0 when there are none. The previous
** phase has been joined, so no worker still counts into done. */
unsigned dp_phase_begin(dp_ctx *x, void (*fn)(dp_ctx *x, int tid))
{
    if (x->nt < 2 || !x->pool.started)
        return 0;
    dp_pool *p = &x->pool;
    p->fn = fn;
    p->x = x;
    atomic_store_explicit(&p->done, 0, memory_order_relaxed);
    unsigned g = atomic_load_explicit(&p->gen, memory_order_relaxed) + 1;
    pthread_mutex_lock(&p->mu);
    atomic_store_explicit(&p->gen, g, memory_order_release);
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    return g;
}

/* Run fn as thread 0, then wait for the workers' run g (dp_phase_begin's). */
void dp_phase_join(dp_ctx *x, void (*fn)(dp_ctx *x, int tid), unsigned g)
{
    fn(x, 0);
    if (g)
        pool_wait_done(&x->pool);
}

/* Run fn on every thread (tid 0 here) and wait for all. */
void dp_run_phase(dp_ctx *x, void (*fn)(dp_ctx *x, int tid))
{
    dp_phase_join(x, fn, dp_phase_begin(x, fn));
}

static void pool_quit(dp_pool *p)
{
    pthread_mutex_lock(&p->mu);
    atomic_store_explicit(&p->quit, true, memory_order_release);
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nworkers; i++)
        pthread_join(p->th[i], NULL);
    p->nworkers = 0;
}

void dp_pool_start(dp_ctx *x)
{
    dp_pool *p = &x->pool;
    atomic_init(&p->gen, 0);
    atomic_init(&p->done, 0);
    atomic_init(&p->quit, false);
    p->started = false;
    p->nworkers = 0;
    if (x->nt < 2)
        return;
    if (pthread_mutex_init(&p->mu, NULL) != 0) {
        x->nt = 1;
        return;
    }
    if (pthread_cond_init(&p->go, NULL) != 0) {
        pthread_mutex_destroy(&p->mu);
        x->nt = 1;
        return;
    }
    if (pthread_cond_init(&p->fin, NULL) != 0) {
        pthread_cond_destroy(&p->go);
        pthread_mutex_destroy(&p->mu);
        x->nt = 1;
        return;
    }
    for (int i = 0; i < x->nt - 1; i++) {
        p->wk[i].p = p;
        p->wk[i].tid = i + 1;
        if (pthread_create(&p->th[i], NULL, pool_main, &p->wk[i]) != 0)
            break;
        p->nworkers++;
    }
    if (p->nworkers == x->nt - 1) {
        p->started = true;
        return;
    }
    /* Fewer threads than asked: run on this one alone (the same image, slower). */
    pool_quit(p);
    pthread_cond_destroy(&p->fin);
    pthread_cond_destroy(&p->go);
    pthread_mutex_destroy(&p->mu);
    x->nt = 1;
}

void dp_pool_stop(dp_ctx *x)
{
    dp_pool *p = &x->pool;
    if (!p->started)
        return;
    pool_quit(p);
    pthread_cond_destroy(&p->fin);
    pthread_cond_destroy(&p->go);
    pthread_mutex_destroy(&p->mu);
    p->started = false;
}
