/*
** traces/trace_checksum.c -- the two checksums of the trace format
** (docs/trace-format.md): the CRC-32 every chunk carries and the 128-bit
** content hash that keys and verifies blobs.
*/
#include <pthread.h>
#include "traces/trace_private.h"

/* ---- CRC-32, slice-by-8 (tables built once) ---- */

static uint32_t crc_tab[8][256];
static pthread_once_t crc_once = PTHREAD_ONCE_INIT;

static void crc_init(void)
{
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++)
            c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_tab[0][n] = c;
    }
    for (uint32_t n = 0; n < 256; n++)
        for (int t = 1; t < 8; t++)
            crc_tab[t][n] = (crc_tab[t - 1][n] >> 8) ^ crc_tab[0][crc_tab[t - 1][n] & 0xff];
}

uint32_t trace_crc32(uint32_t crc, const void *data, size_t n)
{
    pthread_once(&crc_once, crc_init);
    const uint8_t *p = data;
    uint32_t c = ~crc;
    while (n >= 8) {
        uint32_t lo = c ^ get32(p), hi = get32(p + 4);
        c = crc_tab[7][lo & 0xff] ^ crc_tab[6][(lo >> 8) & 0xff] ^ crc_tab[5][(lo >> 16) & 0xff] ^
            crc_tab[4][lo >> 24] ^ crc_tab[3][hi & 0xff] ^ crc_tab[2][(hi >> 8) & 0xff] ^
            crc_tab[1][(hi >> 16) & 0xff] ^ crc_tab[0][hi >> 24];
        p += 8;
        n -= 8;
    }
    while (n--)
        c = crc_tab[0][(c ^ *p++) & 0xff] ^ (c >> 8);
    return ~c;
}

/* ---- the content hash: four xxhash-style lanes, two murmur finalisers ---- */

#define H_P1 0x9E3779B185EBCA87ull
#define H_P2 0xC2B2AE3D27D4EB4Full
#define H_P3 0x165667B19E3779F9ull
#define H_P4 0x85EBCA77C2B2AE63ull

static uint64_t rotl64(uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
static uint64_t h_round(uint64_t acc, uint64_t w) { return rotl64(acc + w * H_P2, 31) * H_P1; }

static uint64_t fmix64(uint64_t k)
{
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ull;
    k ^= k >> 33;
    return k;
}

void trace_hash128(const void *data, size_t n, uint64_t out[2])
{
    const uint8_t *p = data;
    uint64_t a = H_P1 + H_P2, b = H_P2, c = 0, d = (uint64_t)0 - H_P1;
    size_t i = 0;
    for (; i + 32 <= n; i += 32) {
        a = h_round(a, get64(p + i));
        b = h_round(b, get64(p + i + 8));
        c = h_round(c, get64(p + i + 16));
        d = h_round(d, get64(p + i + 24));
    }
    for (; i + 8 <= n; i += 8) {
        a = h_round(a, get64(p + i));
        uint64_t t = a; a = b; b = c; c = d; d = t;
    }
    uint64_t tail = 0;
    for (size_t k = 0; i + k < n; k++)
        tail |= (uint64_t)p[i + k] << (8 * k);
    b = h_round(b, tail ^ ((uint64_t)(n - i) << 56));
    uint64_t len = (uint64_t)n;
    uint64_t m = rotl64(a, 1) + rotl64(b, 7) + rotl64(c, 12) + rotl64(d, 18);
    out[0] = fmix64(m ^ (len * H_P3));
    out[1] = fmix64((a ^ rotl64(c, 29)) + (b ^ rotl64(d, 41)) * H_P4 + len + out[0]);
}
