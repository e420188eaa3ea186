/*
** sim/config_value.c -- one value of a machine description: choice names, units,
** the exact number parser and range check, and how a value is written back.
*/
#include "sim/alloc.h"
#include "sim/config_impl.h"

#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "sim/error.h"
#include "sim/convert.h"

/* ---------------------------------------------------------------- helpers */

char *cfg_dup_str(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = sim_malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

bool cfg_valid_name(const char *s)
{
    size_t n = 0;
    if (!s || !*s)
        return false;
    for (; s[n]; n++)
        if (!(islower((unsigned char)s[n]) || isdigit((unsigned char)s[n]) || s[n] == '_'))
            return false;
    return n <= CFG_NAME_MAX;
}

/* Index of choice `name` (length len) in "a|b|c", or -1. */
static int choice_index(const char *choices, const char *name, size_t len)
{
    int idx = 0;
    const char *p = choices;
    while (p && *p) {
        const char *bar = strchr(p, '|');
        size_t n = bar ? (size_t)(bar - p) : strlen(p);
        if (n == len && memcmp(p, name, len) == 0)
            return idx;
        idx++;
        p = bar ? bar + 1 : NULL;
    }
    return -1;
}

size_t cfg_choice_count(const char *choices)
{
    size_t n = 1;
    for (const char *p = choices; *p; p++)
        n += *p == '|';
    return n;
}

/* Copy choice idx into buf; "" if out of range. */
const char *cfg_choice_name(const char *choices, int idx, char *buf, size_t buflen)
{
    const char *p = choices;
    buf[0] = '\0';
    for (int i = 0; p && *p; i++) {
        const char *bar = strchr(p, '|');
        size_t n = bar ? (size_t)(bar - p) : strlen(p);
        if (i == idx) {
            if (n >= buflen)
                n = buflen - 1;
            memcpy(buf, p, n);
            buf[n] = '\0';
            break;
        }
        p = bar ? bar + 1 : NULL;
    }
    return buf;
}

/* "a|b|c" -> "a, b, c" for messages. */
static void choices_list(const char *choices, char *buf, size_t buflen)
{
    size_t o = 0;
    for (const char *p = choices; *p && o + 3 < buflen; p++) {
        if (*p == '|') {
            buf[o++] = ',';
            buf[o++] = ' ';
        } else {
            buf[o++] = *p;
        }
    }
    buf[o] = '\0';
}

/* ------------------------------------------------------------------ units */

typedef struct unit_suffix {
    const char *name;
    uint64_t    mul;    /* base units per one of this suffix (TIME: picoseconds) */
} unit_suffix;

static const unit_suffix units_none[] = { { NULL, 0 } };
static const unit_suffix units_hz[] = {
    { "Hz", 1 }, { "kHz", 1000 }, { "MHz", 1000000 }, { "GHz", 1000000000 }, { NULL, 0 } };
static const unit_suffix units_time[] = {
    { "ps", 1 }, { "ns", 1000 }, { "us", 1000000 }, { "ms", 1000000000 },
    { "s", 1000000000000ull }, { NULL, 0 } };
static const unit_suffix units_bytes[] = {
    { "B", 1 }, { "KB", 1000 }, { "MB", 1000000 }, { "GB", 1000000000 },
    { "KiB", 1024 }, { "MiB", 1048576 }, { "GiB", 1073741824 }, { NULL, 0 } };
static const unit_suffix units_rate[] = {
    { "B/s", 1 }, { "KB/s", 1000 }, { "MB/s", 1000000 }, { "GB/s", 1000000000 },
    { "KiB/s", 1024 }, { "MiB/s", 1048576 }, { "GiB/s", 1073741824 }, { NULL, 0 } };
static const unit_suffix units_cycles[] = { { "cycles", 1 }, { NULL, 0 } };
static const unit_suffix units_bits[] = { { "bits", 1 }, { NULL, 0 } };

static const unit_suffix *unit_table(cfg_unit u)
{
    switch (u) {
    case CFG_UNIT_HZ:     return units_hz;
    case CFG_UNIT_TIME:   return units_time;
    case CFG_UNIT_BYTES:  return units_bytes;
    case CFG_UNIT_RATE:   return units_rate;
    case CFG_UNIT_CYCLES: return units_cycles;
    case CFG_UNIT_BITS:   return units_bits;
    case CFG_UNIT_NONE:   break;
    }
    return units_none;
}

/* The unit a stored value is in: the base suffix, except F64 time, kept in seconds. */
static const char *storage_unit(cfg_type t, cfg_unit u)
{
    if (u == CFG_UNIT_NONE)
        return "";
    if (u == CFG_UNIT_TIME && t == CFG_F64)
        return "s";
    return unit_table(u)[0].name;
}

static void unit_list(cfg_unit u, char *buf, size_t buflen)
{
    size_t o = 0;
    buf[0] = '\0';
    for (const unit_suffix *s = unit_table(u); s->name; s++) {
        int n = snprintf(buf + o, buflen - o, "%s%s", o ? ", " : "", s->name);
        if (n < 0 || (size_t)n >= buflen - o)
            break;
        o += (size_t)n;
    }
}

/* ------------------------------------------------------------ value parse */

/* The lexical parts of "[+-]digits[.digits][e[+-]digits] [unit]". */
typedef struct num_lex {
    bool        neg;
    const char *num;                /* the number, sign included */
    const char *mant_end;           /* end of the digits, before any exponent */
    const char *int_d;  size_t n_int;
    const char *frac_d; size_t n_frac;
    long        exp;                /* clamped to +-100000 */
    const char *unit;   size_t n_unit;
} num_lex;

static bool ci_eq(const char *a, const char *b)
{
    for (; *a && *b; a++, b++)
        if (tolower((unsigned char)*a) != tolower((unsigned char)*b))
            return false;
    return *a == *b;
}

static bool lex_number(const char *text, num_lex *lx, char *why, size_t whylen)
{
    const char *p = text;
    memset(lx, 0, sizeof *lx);
    while (isspace((unsigned char)*p))
        p++;
    if (!*p) {
        sim_errf(why, whylen, "empty value");
        return false;
    }
    lx->num = p;
    if (*p == '+' || *p == '-')
        lx->neg = *p++ == '-';
    lx->int_d = p;
    while (isdigit((unsigned char)*p))
        p++;
    lx->n_int = (size_t)(p - lx->int_d);
    if (*p == '.') {
        lx->frac_d = ++p;
        while (isdigit((unsigned char)*p))
            p++;
        lx->n_frac = (size_t)(p - lx->frac_d);
    }
    if (lx->n_int + lx->n_frac == 0) {
        /* Give NaN and infinity their own message: strtod would accept them. */
        const char *w = lx->num + (*lx->num == '+' || *lx->num == '-');
        if (ci_eq(w, "nan") || ci_eq(w, "inf") || ci_eq(w, "infinity"))
            sim_errf(why, whylen, "NaN and infinity are not allowed");
        else
            sim_errf(why, whylen, "not a number");
        return false;
    }
    lx->mant_end = p;
    if ((*p == 'e' || *p == 'E') &&
        (isdigit((unsigned char)p[1]) ||
         ((p[1] == '+' || p[1] == '-') && isdigit((unsigned char)p[2])))) {
        bool eneg = false;
        p++;
        if (*p == '+' || *p == '-')
            eneg = *p++ == '-';
        long e = 0;
        while (isdigit((unsigned char)*p)) {
            if (e < 100000)
                e = e * 10 + (*p - '0');
            p++;
        }
        lx->exp = eneg ? -e : e;
    }
    while (*p == ' ' || *p == '\t')
        p++;
    lx->unit = p;
    while (*p && !isspace((unsigned char)*p))
        p++;
    lx->n_unit = (size_t)(p - lx->unit);
    const char *rest = p;
    while (isspace((unsigned char)*rest))
        rest++;
    if (*rest) {
        sim_errf(why, whylen, "unexpected text \"%s\" after the value", rest);
        return false;
    }
    return true;
}

static bool find_unit(const num_lex *lx, cfg_type t, cfg_unit u, uint64_t *mul,
                      char *why, size_t whylen)
{
    if (lx->n_unit == 0) {
        *mul = 1;
        return true;
    }
    for (const unit_suffix *s = unit_table(u); s->name; s++)
        if (strlen(s->name) == lx->n_unit && memcmp(s->name, lx->unit, lx->n_unit) == 0) {
            *mul = s->mul;
            return true;
        }
    if (u == CFG_UNIT_NONE) {
        sim_errf(why, whylen, "unexpected unit \"%.*s\" (this key takes a plain number)",
                 (int)lx->n_unit, lx->unit);
    } else {
        char list[128];
        unit_list(u, list, sizeof list);
        sim_errf(why, whylen, "unknown unit \"%.*s\" (expected %s)", (int)lx->n_unit, lx->unit, list);
    }
    (void)t;
    return false;
}

/* Exact decimal * mul for U64: 128-bit intermediates, so "1.5 GHz" is exactly
** 1500000000 and "0.5 ps" is rejected rather than rounded. */
__extension__ typedef unsigned __int128 cfg_u128;

static bool exact_u64(const num_lex *lx, uint64_t mul, const char *base, uint64_t *out,
                      char *why, size_t whylen)
{
    char digits[40];
    size_t nd = 0;
    long e10 = lx->exp - (long)lx->n_frac;
    bool started = false;
    for (size_t k = 0; k < lx->n_int + lx->n_frac; k++) {
        char ch = k < lx->n_int ? lx->int_d[k] : lx->frac_d[k - lx->n_int];
        if (ch == '0' && !started)
            continue;
        started = true;
        if (nd == sizeof digits) {
            /* Only trailing zeros may follow; they shift the exponent. */
            if (ch != '0') {
                sim_errf(why, whylen, "too many significant digits for an integer");
                return false;
            }
            e10++;
            continue;
        }
        digits[nd++] = ch;
    }
    while (nd > 0 && digits[nd - 1] == '0') {
        nd--;
        e10++;
    }
    if (nd == 0) {          /* zero, including "-0" */
        *out = 0;
        return true;
    }
    if (lx->neg) {
        sim_errf(why, whylen, "negative value not allowed");
        return false;
    }
    if (nd > 26) {          /* keeps D * mul (mul < 2^40) inside 128 bits */
        sim_errf(why, whylen, "too many significant digits for an integer");
        return false;
    }
    cfg_u128 d = 0;
    for (size_t k = 0; k < nd; k++)
        d = d * 10 + (cfg_u128)(digits[k] - '0');
    cfg_u128 n;
    if (e10 >= 0) {
        n = d;
        for (long k = 0; k < e10; k++) {
            n *= 10;
            if (n > UINT64_MAX)
                goto too_big;
        }
        if (n > UINT64_MAX)
            goto too_big;
        n *= mul;
    } else {
        n = d * mul;
        if (-e10 > 38)
            goto not_whole;
        cfg_u128 p10 = 1;
        for (long k = 0; k < -e10; k++)
            p10 *= 10;
        if (n % p10 != 0)
            goto not_whole;
        n /= p10;
    }
    if (n > UINT64_MAX)
        goto too_big;
    *out = (uint64_t)n;
    return true;
too_big:
    sim_errf(why, whylen, "too large (the maximum is %" PRIu64 "%s%s)", UINT64_MAX,
             *base ? " " : "", base);
    return false;
not_whole:
    sim_errf(why, whylen, "not a whole number%s%s", *base ? " of " : "", base);
    return false;
}

/* Decimal suffixes shift the exponent of the literal before strtod, so "0.3 ns"
** is exactly the double nearest 0.3e-9 s; binary ones (KiB...) multiply by a
** power of two, which is exact too. */
static bool parse_f64(const num_lex *lx, cfg_type t, cfg_unit u, uint64_t mul, double *out,
                      char *why, size_t whylen)
{
    char buf[160];
    long shift = 0;
    double bmul = 1;
    uint64_t m = mul;
    if (u == CFG_UNIT_TIME && t == CFG_F64) {
        shift = -12;                        /* mul is in ps; seconds are stored */
    }
    while (m >= 10 && m % 10 == 0) {
        m /= 10;
        shift++;
    }
    bmul = (double)m;
    size_t n = (size_t)(lx->mant_end - lx->num);
    if (n >= 120) {
        sim_errf(why, whylen, "number too long");
        return false;
    }
    snprintf(buf, sizeof buf, "%.*se%ld", (int)n, lx->num, lx->exp + shift);
    errno = 0;
    double v = strtod(buf, NULL);
    if (errno == ERANGE || !isfinite(v)) {
        sim_errf(why, whylen, "number out of the range of a double");
        return false;
    }
    v *= bmul;
    if (!isfinite(v)) {
        sim_errf(why, whylen, "number out of the range of a double");
        return false;
    }
    *out = v;
    return true;
}

bool cfg_parse_typed(const char *text, cfg_type t, cfg_unit u, const char *choices,
                        cfg_parsed *out, char *why, size_t whylen)
{
    memset(out, 0, sizeof *out);
    if (!text) {
        sim_errf(why, whylen, "empty value");
        return false;
    }
    if (t == CFG_BOOL || t == CFG_ENUM) {
        const char *s = text, *e;
        while (isspace((unsigned char)*s))
            s++;
        e = s + strlen(s);
        while (e > s && isspace((unsigned char)e[-1]))
            e--;
        size_t n = (size_t)(e - s);
        if (n == 0) {
            sim_errf(why, whylen, "empty value");
            return false;
        }
        if (t == CFG_BOOL) {
            static const char *const yes[] = { "true", "on", "yes", "1" };
            static const char *const no[] = { "false", "off", "no", "0" };
            for (size_t k = 0; k < 4; k++) {
                if (strlen(yes[k]) == n && strncasecmp(s, yes[k], n) == 0) {
                    out->i = 1;
                    return true;
                }
                if (strlen(no[k]) == n && strncasecmp(s, no[k], n) == 0) {
                    out->i = 0;
                    return true;
                }
            }
            sim_errf(why, whylen, "expected a boolean (true/false, on/off, yes/no, 1/0)");
            return false;
        }
        int idx = choices ? choice_index(choices, s, n) : -1;
        if (idx < 0) {
            char list[256];
            choices_list(choices ? choices : "", list, sizeof list);
            sim_errf(why, whylen, "unknown choice \"%.*s\" (expected one of %s)", (int)n, s, list);
            return false;
        }
        out->i = idx;
        return true;
    }
    num_lex lx;
    uint64_t mul;
    if (!lex_number(text, &lx, why, whylen) || !find_unit(&lx, t, u, &mul, why, whylen))
        return false;
    if (t == CFG_U64) {
        if (!exact_u64(&lx, mul, storage_unit(t, u), &out->u, why, whylen))
            return false;
        out->f = (double)out->u;
        return true;
    }
    if (!parse_f64(&lx, t, u, mul, &out->f, why, whylen))
        return false;
    return true;
}

bool cfg_parse_value(const char *text, cfg_type t, cfg_unit u, const char *choices,
                     double *out, char *why, size_t whylen)
{
    cfg_parsed v;
    if (!cfg_parse_typed(text, t, u, choices, &v, why, whylen))
        return false;
    if (out)
        *out = (t == CFG_U64 || t == CFG_F64) ? v.f : (double)v.i;
    return true;
}

/* ----------------------------------------------------------- formatting */

/* Shortest %g that reads back to the same double: keeps dumps readable and exact. */
static void fmt_double(double v, char *buf, size_t buflen)
{
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(buf, buflen, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            return;
    }
}

/* A range bound: an integer when it is one, else shortest %g. */
static void fmt_bound(double v, char *buf, size_t buflen)
{
    if (v == floor(v) && fabs(v) < 9.0e15)
        snprintf(buf, buflen, "%.0f", v);
    else
        fmt_double(v, buf, buflen);
}

void cfg_fmt_value(const cfg_param *p, const cfg_value *v, char *buf, size_t buflen)
{
    const char *unit = storage_unit(p->type, p->unit);
    char num[64];
    switch (p->type) {
    case CFG_U64:
        snprintf(buf, buflen, "%" PRIu64 "%s%s", v->u, *unit ? " " : "", unit);
        break;
    case CFG_F64:
        fmt_double(v->f, num, sizeof num);
        snprintf(buf, buflen, "%s%s%s", num, *unit ? " " : "", unit);
        break;
    case CFG_BOOL:
        snprintf(buf, buflen, "%s", v->i ? "true" : "false");
        break;
    case CFG_ENUM:
        cfg_choice_name(p->choices, v->i, buf, buflen);
        break;
    }
}

/* ----------------------------------------------------------------- ranges */

static bool u64_below(uint64_t v, double min)
{
    if (min <= 0)
        return false;
    if (min >= CFG_TWO64)
        return true;
    return v < sim_u64_from_double(ceil(min), NULL);
}

static bool u64_above(uint64_t v, double max)
{
    if (max >= CFG_TWO64)
        return false;
    if (max < 0)
        return true;
    return v > sim_u64_from_double(floor(max), NULL);
}

bool cfg_check_range(const cfg_param *p, const cfg_parsed *v, char *why, size_t whylen)
{
    bool bad;
    if (p->type == CFG_U64)
        bad = u64_below(v->u, p->min) || u64_above(v->u, p->max);
    else if (p->type == CFG_F64)
        bad = !(v->f >= p->min && v->f <= p->max);
    else
        return true;
    if (bad) {
        char val[64], lo[40], hi[40];
        const char *unit = storage_unit(p->type, p->unit);
        if (p->type == CFG_U64)
            snprintf(val, sizeof val, "%" PRIu64, v->u);
        else
            fmt_double(v->f, val, sizeof val);
        fmt_bound(p->min, lo, sizeof lo);
        fmt_bound(p->max, hi, sizeof hi);
        sim_errf(why, whylen, "%s%s%s is out of range [%s, %s]%s%s", val, *unit ? " " : "", unit,
                 lo, hi, *unit ? " " : "", unit);
        return false;
    }
    return true;
}
