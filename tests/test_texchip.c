/*
** tests/test_texchip.c -- chips/texchip.c: capacity from the RAM, reservations
** (hits, misses, all or nothing, pinning), the three replacement policies, tags
** across draws, the RAM's read and load-port bandwidth, reporting and the
** parameter errors.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "chips/texchip.h"
#include "sim/config.h"
#include "sim/event.h"
#include "sim/stats.h"

#define NB 64
static char data[NB][8];            /* stand-ins for block pointers */

/* Block b of the test volume. */
static texchip_tag tg(int b)
{
    texchip_tag t = { data[b], b };
    return t;
}

static void tags(texchip_tag *out, const int *blocks, int n)
{
    for (int i = 0; i < n; i++)
        out[i] = tg(blocks[i]);
}

/* 32 slots of 2 KiB: 64 KiB of RAM, one copy. */
static texchip *small_cache(sim_kernel *k, int policy, uint64_t seed)
{
    texchip_params p;
    texchip_params_default(&p);
    p.ram_bytes = 64 * 1024;
    p.copies = 1;
    p.policy = policy;
    p.seed = seed;
    char err[256];
    texchip *t = texchip_create(k, &p, 2048, err, sizeof err);
    if (!t)
        printf("texchip_create: %s\n", err);
    assert_non_null(t);
    assert_int_equal(texchip_capacity(t), 32);
    return t;
}

/* Load block b alone: reserve, arrive, release. */
static void touch(texchip *t, int b)
{
    int miss[1], n = 0;
    texchip_tag g = tg(b);
    assert_true(texchip_reserve(t, &g, 1, miss, &n));
    if (n)
        texchip_loaded(t, g, 2048);
    assert_int_equal(texchip_block_state(t, g), TEX_RESIDENT);
    texchip_release(t, &g, 1);
}

static void test_capacity_default(void **st)
{
    (void)st;
    texchip_params p;
    texchip_params_default(&p);
    uint64_t slots = texchip_slots(&p, 32 * 32 * 32);
    printf("  32 MiB / 2 copies / 32 KiB blocks = %llu slots (design: 512)\n",
           (unsigned long long)slots);
    assert_int_equal(slots, 512);
    assert_int_equal(texchip_slots(&p, 2 * 32 * 32 * 32), 256);     /* 16-bit voxels */
    assert_int_equal(texchip_slots(&p, 0), 0);
    sim_kernel *k = sim_create();
    char err[256];
    texchip *t = texchip_create(k, &p, 32768, err, sizeof err);
    assert_non_null(t);
    assert_int_equal(texchip_capacity(t), 512);
    texchip_destroy(t);
    sim_destroy(k);
}

static void test_reserve_hits_misses(void **st)
{
    (void)st;
    sim_kernel *k = sim_create();
    texchip *t = small_cache(k, TEX_LRU, 1);
    int blocks[3] = { 5, 6, 7 }, miss[3], n = -1;
    texchip_tag g[3];
    tags(g, blocks, 3);
    assert_true(texchip_reserve(t, g, 3, miss, &n));
    assert_int_equal(n, 3);
    assert_int_equal(miss[0], 0);       /* positions in the tag list */
    assert_int_equal(miss[2], 2);
    assert_int_equal(texchip_block_state(t, tg(5)), TEX_LOADING);
    assert_false(texchip_all_resident(t, g, 3));
    assert_int_equal(texchip_pinned(t), 3);
    /* A second command sharing block 7: 7 is already loading, a hit. */
    int b2[2] = { 7, 8 }, m2[2], n2 = -1;
    texchip_tag g2[2];
    tags(g2, b2, 2);
    assert_true(texchip_reserve(t, g2, 2, m2, &n2));
    assert_int_equal(n2, 1);
    assert_int_equal(m2[0], 1);
    for (int i = 0; i < 3; i++)
        texchip_loaded(t, g[miss[i]], 2048);
    assert_true(texchip_all_resident(t, g, 3));
    texchip_loaded(t, tg(8), 1000);
    texchip_loaded(t, tg(8), 1000);     /* a second arrival changes nothing */
    texchip_loaded(t, tg(40), 1000);    /* nor does one never asked for */
    texchip_counts c = texchip_get_counts(t);
    assert_int_equal(c.hits, 1);
    assert_int_equal(c.misses, 4);
    assert_int_equal(c.loads, 4);
    assert_int_equal(c.bytes_loaded, 3 * 2048 + 1000);
    texchip_release(t, g, 3);
    texchip_release(t, g2, 2);
    assert_int_equal(texchip_pinned(t), 0);
    texchip_release(t, g2, 2);          /* over-release is harmless */
    assert_int_equal(texchip_pinned(t), 0);
    texchip_destroy(t);
    sim_destroy(k);
}

static void test_pinning_all_or_nothing(void **st)
{
    (void)st;
    sim_kernel *k = sim_create();
    texchip *t = small_cache(k, TEX_LRU, 1);
    int all[32], miss[32], n;
    texchip_tag ga[32];
    for (int i = 0; i < 32; i++)
        all[i] = i;
    tags(ga, all, 32);
    assert_true(texchip_reserve(t, ga, 30, miss, &n));    /* 30 of 32 pinned */
    assert_int_equal(n, 30);
    int three[3] = { 40, 41, 42 };
    texchip_tag g3[3];
    tags(g3, three, 3);
    assert_false(texchip_reserve(t, g3, 3, miss, &n));    /* 2 free slots only */
    assert_int_equal(n, 0);
    assert_int_equal(texchip_block_state(t, tg(40)), TEX_ABSENT);
    assert_int_equal(texchip_block_state(t, tg(41)), TEX_ABSENT);
    assert_int_equal(texchip_get_counts(t).refused, 1);
    assert_int_equal(texchip_pinned(t), 30);
    for (int i = 0; i < 30; i++)
        texchip_loaded(t, ga[i], 2048);
    texchip_release(t, ga, 1);                            /* unpin block 0 */
    assert_true(texchip_reserve(t, g3, 3, miss, &n));
    assert_int_equal(n, 3);
    assert_int_equal(texchip_block_state(t, tg(0)), TEX_ABSENT);  /* the only victim */
    assert_int_equal(texchip_get_counts(t).evictions, 1);
    /* Loading blocks are pinned: with 29 + 3 pinned, nothing more fits. */
    texchip_tag g50 = tg(50);
    assert_false(texchip_reserve(t, &g50, 1, miss, &n));
    texchip_destroy(t);
    sim_destroy(k);
}

/* Fill 32 slots with blocks 0..31, touch block 0 again, then load block 40. */
static int victim_after_fill(int policy, uint64_t seed)
{
    sim_kernel *k = sim_create();
    texchip *t = small_cache(k, policy, seed);
    for (int b = 0; b < 32; b++)
        touch(t, b);
    touch(t, 0);
    touch(t, 40);
    int victim = -1;
    for (int b = 0; b < 32; b++)
        if (texchip_block_state(t, tg(b)) == TEX_ABSENT) {
            assert_int_equal(victim, -1);
            victim = b;
        }
    assert_true(victim >= 0);
    texchip_destroy(t);
    sim_destroy(k);
    return victim;
}

static void test_policies(void **st)
{
    (void)st;
    int lru = victim_after_fill(TEX_LRU, 1);
    int fifo = victim_after_fill(TEX_FIFO, 1);
    int r1 = victim_after_fill(TEX_RANDOM, 7), r1b = victim_after_fill(TEX_RANDOM, 7);
    int differ = 0;
    for (uint64_t s = 1; s < 20; s++)
        differ += victim_after_fill(TEX_RANDOM, s) != r1;
    printf("  victims: lru %d (want 1), fifo %d (want 0), random(7) %d twice %d, other seeds differ %d/19\n",
           lru, fifo, r1, r1b, differ);
    assert_int_equal(lru, 1);       /* 0 was used again, 1 is the least recent */
    assert_int_equal(fifo, 0);      /* 0 was loaded first */
    assert_int_equal(r1, r1b);      /* seeded: deterministic */
    assert_true(differ > 0);
}

static void test_tags(void **st)
{
    (void)st;
    sim_kernel *k = sim_create();
    texchip *t = small_cache(k, TEX_LRU, 1);
    for (int b = 0; b < 10; b++)
        touch(t, b);
    /* The same block index at another address is another block. */
    static char other[8];
    texchip_tag moved = { other, 3 };
    assert_int_equal(texchip_block_state(t, moved), TEX_ABSENT);
    assert_int_equal(texchip_block_state(t, tg(3)), TEX_RESIDENT);
    /* Two volumes share the cache: both tags live side by side. */
    touch(t, 3);
    int miss[1], n;
    assert_true(texchip_reserve(t, &moved, 1, miss, &n));
    assert_int_equal(n, 1);
    texchip_loaded(t, moved, 2048);
    assert_int_equal(texchip_block_state(t, moved), TEX_RESIDENT);
    assert_int_equal(texchip_block_state(t, tg(3)), TEX_RESIDENT);
    texchip_release(t, &moved, 1);
    texchip_tag bad = { data[0], -1 };
    assert_int_equal(texchip_block_state(t, bad), TEX_ABSENT);
    /* Churn: many evictions keep the tag table consistent (backward-shift deletes). */
    for (int round = 0; round < 20; round++)
        for (int b = 0; b < NB; b++)
            touch(t, (b * 7 + round) % NB);
    int resident = 0;
    for (int b = 0; b < NB; b++)
        resident += texchip_block_state(t, tg(b)) == TEX_RESIDENT;
    printf("  after churn: %d blocks resident of 32 slots, %llu evictions\n", resident,
           (unsigned long long)texchip_get_counts(t).evictions);
    assert_true(resident <= 32 && resident >= 31);
    texchip_destroy(t);
    sim_destroy(k);
}

static void test_ram_bandwidth(void **st)
{
    (void)st;
    sim_kernel *k = sim_create();
    texchip_params p;
    texchip_params_default(&p);         /* 2 chips x 64 bits x 100 MHz = 1.6 GB/s */
    char err[128];
    texchip *t = texchip_create(k, &p, 32768, err, sizeof err);
    assert_non_null(t);
    sim_time done = texchip_read(t, 16000);
    printf("  16000 B read: %.3f us (want 10.000 at 1.6 GB/s)\n", (double)done / 1e6);
    assert_int_equal(done, 10000000);
    /* A second read queues behind the first. */
    assert_int_equal(texchip_read(t, 16000), 20000000);
    /* A load writes both copies: 32 KiB per chip at 800 MB/s = 40.96 us. */
    texchip_tag b = tg(0);
    int miss[1], n;
    assert_true(texchip_reserve(t, &b, 1, miss, &n));
    texchip_loaded(t, b, 32768);
    sim_time after = texchip_read(t, 16);
    printf("  read after a 32 KiB load: done at %.3f us (want 60.970)\n", (double)after / 1e6);
    assert_int_equal(after, 20000000 + 40960000 + 10000);
    stats *s = stats_create();
    texchip_report(t, s, 100000000);
    double v;
    assert_true(stats_get_f64(s, "chips.texchip0.busy_frac", &v));
    printf("  texchip0 busy over 100 us: %.4f\n", v);
    assert_true(v > 0.60 && v < 0.62);
    assert_true(stats_get_f64(s, "chips.texchip1.busy_frac", &v));
    assert_true(stats_get_f64(s, "texchip.miss_rate", &v));
    assert_true(v == 1.0);
    assert_true(stats_get_f64(s, "texchip.capacity_blocks", &v) && v == 512);
    double bf = texchip_busy_frac(t, 100000000);
    assert_true(bf > 0.60 && bf < 0.62);
    /* A reset starts an empty window. */
    texchip_reset(t, 100000000);
    assert_int_equal(texchip_get_counts(t).misses, 0);
    assert_true(texchip_busy_frac(t, 100000000) == 0);
    stats_destroy(s);
    texchip_release(t, &b, 1);
    texchip_destroy(t);
    sim_destroy(k);
}

static void test_param_errors(void **st)
{
    (void)st;
    texchip_params p;
    char err[256];
    texchip_params_default(&p);
    assert_true(texchip_params_check(&p, err, sizeof err));
    assert_false(texchip_params_check(NULL, err, sizeof err));
    p.copies = 3;
    assert_false(texchip_params_check(&p, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "copies"));
    texchip_params_default(&p);
    p.chips = 0;
    assert_false(texchip_params_check(&p, err, sizeof err));
    assert_non_null(strstr(err, "chips"));
    texchip_params_default(&p);
    p.width_bits = 12;
    assert_false(texchip_params_check(&p, err, sizeof err));
    assert_non_null(strstr(err, "width"));
    texchip_params_default(&p);
    p.policy = 5;
    assert_false(texchip_params_check(&p, err, sizeof err));
    assert_non_null(strstr(err, "policy"));
    texchip_params_default(&p);
    p.ram_bytes = 1000;
    assert_false(texchip_params_check(&p, err, sizeof err));
    assert_non_null(strstr(err, "ram"));
    /* Too small a cache for one neighbourhood. */
    texchip_params_default(&p);
    p.ram_bytes = 1024 * 1024;
    sim_kernel *k = sim_create();
    assert_null(texchip_create(k, &p, 32768, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "26 neighbours"));
    assert_non_null(strstr(err, "texchip.ram >= 1769472 B"));   /* 27 x 32 KiB x 2 copies */
    p.ram_bytes = 0;
    assert_null(texchip_create(k, &p, 32768, err, sizeof err));
    sim_destroy(k);
    /* The section table loads through the registry. */
    const cfg_section *secs[1] = { &texchip_section };
    cfg *c = cfg_create(secs, 1);
    assert_non_null(c);
    assert_true(cfg_set(c, "texchip.policy=fifo", "test", err, sizeof err));
    assert_false(cfg_set(c, "texchip.policy=mru", "test", err, sizeof err));
    printf("  %s\n", err);
    texchip_params q;
    assert_true(cfg_fill(c, "texchip", &q));
    assert_int_equal(q.policy, TEX_FIFO);
    assert_int_equal(q.ram_bytes, 32 * 1024 * 1024);
    cfg_destroy(c);
}

static uint64_t rnd(uint64_t *x)
{
    *x ^= *x << 13;
    *x ^= *x >> 7;
    *x ^= *x << 17;
    return *x;
}

/* Slot handles against tags: two identical caches driven by the same random
** commands (overlapping neighbourhoods, duplicates, negative blocks, releases
** out of order), one by tag and one by texchip_reserve_slots with guesses that
** are right, stale, out of range or garbage. Every answer and state must agree. */
static void test_slot_handles(void **st)
{
    (void)st;
    for (int policy = TEX_LRU; policy <= TEX_RANDOM; policy++) {
        sim_kernel *k = sim_create();
        texchip *a = small_cache(k, policy, 7), *b = small_cache(k, policy, 7);
        enum { CMDS = 8, N = 9 };
        texchip_tag tg_cmd[CMDS][N];
        int32_t slot[CMDS][N], last[NB];
        int ntag[CMDS], late[CMDS][N], nlate[CMDS];
        bool held[CMDS] = { false };
        uint64_t x = 0x1234567ull + (uint64_t)policy, ops = 0, guessed = 0;
        for (int i = 0; i < NB; i++)
            last[i] = -1;
        for (int step = 0; step < 4000; step++, ops++) {
            int c = (int)(rnd(&x) % CMDS);
            if (held[c]) {
                /* finish: all resident agrees (before and after the late loads), then release */
                assert_int_equal(texchip_all_resident(a, tg_cmd[c], ntag[c]),
                                 texchip_slots_resident(b, slot[c], ntag[c]));
                for (int i = 0; i < nlate[c]; i++) {
                    texchip_loaded(a, tg_cmd[c][late[c][i]], 2048);
                    texchip_loaded(b, tg_cmd[c][late[c][i]], 2048);
                }
                assert_int_equal(texchip_all_resident(a, tg_cmd[c], ntag[c]),
                                 texchip_slots_resident(b, slot[c], ntag[c]));
                texchip_release(a, tg_cmd[c], ntag[c]);
                texchip_release_slots(b, slot[c], ntag[c]);
                held[c] = false;
                continue;
            }
            int n = 1 + (int)(rnd(&x) % N), base = (int)(rnd(&x) % NB);
            for (int i = 0; i < n; i++) {
                int blk = (base + (int)(rnd(&x) % 12)) % NB;
                tg_cmd[c][i] = rnd(&x) % 50 == 0 ? (texchip_tag){ NULL, -1 } : tg(blk);
                uint64_t r = rnd(&x) % 8;
                slot[c][i] = r < 5 && tg_cmd[c][i].block >= 0 ? last[tg_cmd[c][i].block]
                           : r == 5 ? (int32_t)(rnd(&x) % 40) : r == 6 ? -7 : 1 << 30;
                guessed += r < 5;
            }
            ntag[c] = n;
            int ma[N], mb[N], na = -1, nb = -1;
            bool oka = texchip_reserve(a, tg_cmd[c], n, ma, &na);
            bool okb = texchip_reserve_slots(b, tg_cmd[c], n, slot[c], mb, &nb);
            assert_int_equal(oka, okb);
            assert_int_equal(na, nb);
            for (int i = 0; i < na; i++)
                assert_int_equal(ma[i], mb[i]);
            if (!oka)
                continue;
            held[c] = true;
            for (int i = 0; i < n; i++) {
                if (tg_cmd[c][i].block < 0) {
                    assert_int_equal(slot[c][i], -1);
                    continue;
                }
                /* -1: no victim was left (a miss evicted a block this command had
                ** found but not yet pinned); the by-tag cache then agrees above. */
                assert_true(slot[c][i] >= -1 && slot[c][i] < 32);
                if (slot[c][i] >= 0)
                    last[tg_cmd[c][i].block] = slot[c][i];
            }
            nlate[c] = 0;
            for (int i = 0; i < na; i++)
                if (rnd(&x) % 2) {
                    texchip_loaded(a, tg_cmd[c][ma[i]], 2048);
                    texchip_loaded(b, tg_cmd[c][mb[i]], 2048);
                } else {
                    late[c][nlate[c]++] = ma[i];
                }
            for (int blk = 0; blk < NB; blk++)
                assert_int_equal(texchip_block_state(a, tg(blk)), texchip_block_state(b, tg(blk)));
            assert_int_equal(texchip_pinned(a), texchip_pinned(b));
        }
        texchip_counts ca = texchip_get_counts(a), cb = texchip_get_counts(b);
        assert_memory_equal(&ca, &cb, sizeof ca);
        printf("    policy %d: %llu operations, %llu right or stale guesses: both caches agree"
               " (hits %llu, misses %llu, refused %llu)\n", policy, (unsigned long long)ops,
               (unsigned long long)guessed, (unsigned long long)ca.hits, (unsigned long long)ca.misses,
               (unsigned long long)ca.refused);
        texchip_destroy(a);
        texchip_destroy(b);
        sim_destroy(k);
    }
}

/* Regression: a miss must never evict a block the same reservation found (it was
** evictable, not yet pinned). Old code evicted it, missed on it again and, with
** too few other slots, ran out and left a block neither pinned nor loading
** (the driver then waited for it forever). */
static void test_own_blocks_not_evicted(void **st)
{
    (void)st;
    for (int policy = TEX_LRU; policy <= TEX_RANDOM; policy++) {
        for (int with_slots = 0; with_slots < 2; with_slots++) {
            sim_kernel *k = sim_create();
            texchip *t = small_cache(k, policy, 7);
            for (int b = 0; b < 32; b++)
                touch(t, b);        /* full; block 0 least recently used */
            /* One absent block ahead of 26 found ones: only one slot may change. */
            texchip_tag g[27];
            int32_t sl[27];
            int miss[27], nm = -1;
            g[0] = tg(40);
            for (int i = 1; i < 27; i++)
                g[i] = tg(i - 1);
            for (int i = 0; i < 27; i++)
                sl[i] = -1;
            texchip_counts c0 = texchip_get_counts(t);
            assert_true(with_slots ? texchip_reserve_slots(t, g, 27, sl, miss, &nm)
                                   : texchip_reserve(t, g, 27, miss, &nm));
            texchip_counts c1 = texchip_get_counts(t);
            printf("    policy %d%s: 1 absent of 27: %d missing, %llu evicted (expected 1, 1)\n",
                   policy, with_slots ? " (slots)" : "", nm,
                   (unsigned long long)(c1.evictions - c0.evictions));
            assert_int_equal(nm, 1);
            assert_int_equal(miss[0], 0);
            assert_int_equal(c1.evictions - c0.evictions, 1);
            assert_int_equal(c1.hits - c0.hits, 26);
            assert_int_equal(texchip_pinned(t), 27);
            for (int i = 1; i < 27; i++)
                assert_int_equal(texchip_block_state(t, g[i]), TEX_RESIDENT);
            assert_int_equal(texchip_block_state(t, g[0]), TEX_LOADING);
            if (with_slots)
                for (int i = 0; i < 27; i++)
                    assert_true(sl[i] >= 0);
            texchip_loaded(t, g[0], 2048);
            assert_true(texchip_all_resident(t, g, 27));
            texchip_release(t, g, 27);
            assert_int_equal(texchip_pinned(t), 0);

            /* 10 slots pinned by another command, 22 evictable, all of them found by
            ** this one with 2 more absent: 24 blocks do not fit in 22, so refuse. */
            texchip_tag o[10], h[24];
            int om[10], on = -1;
            for (int i = 0; i < 10; i++)
                o[i] = tg(i + 10);
            assert_true(texchip_reserve(t, o, 10, om, &on));
            int others[22], nothers = 0;
            for (int b = 0; b < 41 && nothers < 22; b++)
                if ((b < 10 || b >= 20) && texchip_block_state(t, tg(b)) == TEX_RESIDENT)
                    others[nothers++] = b;
            assert_int_equal(nothers, 22);
            h[0] = tg(41);
            h[1] = tg(42);
            for (int i = 0; i < 22; i++)
                h[i + 2] = tg(others[i]);
            for (int i = 0; i < 24; i++)
                sl[i] = -1;
            c0 = texchip_get_counts(t);
            assert_false(with_slots ? texchip_reserve_slots(t, h, 24, sl, miss, &nm)
                                    : texchip_reserve(t, h, 24, miss, &nm));
            c1 = texchip_get_counts(t);
            assert_int_equal(nm, 0);
            assert_int_equal(c1.refused - c0.refused, 1);
            assert_int_equal(c1.evictions, c0.evictions);
            assert_int_equal(texchip_pinned(t), 10);
            assert_int_equal(texchip_block_state(t, h[0]), TEX_ABSENT);
            /* The other command finishes: now it fits, and loads in full. */
            texchip_release(t, o, 10);
            assert_true(with_slots ? texchip_reserve_slots(t, h, 24, sl, miss, &nm)
                                   : texchip_reserve(t, h, 24, miss, &nm));
            assert_int_equal(nm, 2);
            assert_int_equal(texchip_pinned(t), 24);
            for (int i = 0; i < nm; i++)
                texchip_loaded(t, h[miss[i]], 2048);
            assert_true(texchip_all_resident(t, h, 24));
            if (with_slots)
                assert_true(texchip_slots_resident(t, sl, 24));
            texchip_release(t, h, 24);
            assert_int_equal(texchip_pinned(t), 0);
            texchip_destroy(t);
            sim_destroy(k);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_capacity_default),
        cmocka_unit_test(test_reserve_hits_misses),
        cmocka_unit_test(test_pinning_all_or_nothing),
        cmocka_unit_test(test_policies),
        cmocka_unit_test(test_tags),
        cmocka_unit_test(test_ram_bandwidth),
        cmocka_unit_test(test_param_errors),
        cmocka_unit_test(test_slot_handles),
        cmocka_unit_test(test_own_blocks_not_evicted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
