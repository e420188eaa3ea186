/*
** sim/config.c -- the machine-description registry (see config.h).
** Values are kept in their exact type (uint64_t for U64, so integers above 2^53
** survive a dump and reload). INI text is parsed by libinih, fed one cleaned line
** at a time by our own reader so that we know the line number of every key and
** so that inih's continuation-line and line-length quirks cannot bite.
*/
#include "sim/config.h"
#include "sim/error.h"

#include <cjson/cJSON.h>
#include <ctype.h>
#include <errno.h>
#include <ini.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* inih truncates section and key names at 50 bytes; we refuse longer ones. */
#define CFG_NAME_MAX    49
#define CFG_CHOICE_MAX  63
#define CFG_FILE_MAX    (1u << 20)      /* machine descriptions are small */
#define CFG_TWO64       18446744073709551616.0

typedef struct cfg_value {
    uint64_t u;         /* CFG_U64 */
    double   f;         /* CFG_F64 */
    int      i;         /* CFG_BOOL (0/1) and CFG_ENUM (choice index) */
    char    *origin;    /* NULL means "default" */
} cfg_value;

struct cfg {
    const cfg_section **sections;   /* our copy of the pointer array; tables borrowed */
    size_t             nsections;
    size_t            *first;       /* index in vals of each section's first param */
    cfg_value         *vals;
    size_t             nvals;
};

/* ---------------------------------------------------------------- helpers */

static char *dup_str(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

static bool valid_name(const char *s)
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

static size_t choice_count(const char *choices)
{
    size_t n = 1;
    for (const char *p = choices; *p; p++)
        n += *p == '|';
    return n;
}

/* Copy choice idx into buf; "" if out of range. */
static const char *choice_name(const char *choices, int idx, char *buf, size_t buflen)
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

typedef struct cfg_parsed {
    uint64_t u;
    double   f;
    int      i;
} cfg_parsed;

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

static bool parse_typed(const char *text, cfg_type t, cfg_unit u, const char *choices,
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
    if (!parse_typed(text, t, u, choices, &v, why, whylen))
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

static void fmt_value(const cfg_param *p, const cfg_value *v, char *buf, size_t buflen)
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
        choice_name(p->choices, v->i, buf, buflen);
        break;
    }
}

/* -------------------------------------------------------------- registry */

static bool u64_below(uint64_t v, double min)
{
    if (min <= 0)
        return false;
    if (min >= CFG_TWO64)
        return true;
    return v < (uint64_t)ceil(min);
}

static bool u64_above(uint64_t v, double max)
{
    if (max >= CFG_TWO64)
        return false;
    if (max < 0)
        return true;
    return v > (uint64_t)floor(max);
}

static bool check_range(const cfg_param *p, const cfg_parsed *v, char *why, size_t whylen)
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

static size_t field_size(cfg_type t)
{
    switch (t) {
    case CFG_U64:  return sizeof(uint64_t);
    case CFG_F64:  return sizeof(double);
    case CFG_BOOL: return sizeof(bool);
    case CFG_ENUM: return sizeof(int);
    }
    return 0;
}

/* A table is code, so a bad one is a programming error: say exactly what. */
static bool check_table(const cfg_section *s, const cfg_section *const *all, size_t idx)
{
    if (!s || !valid_name(s->name)) {
        fprintf(stderr, "cfg_create: section %zu: missing or invalid name \"%s\" ([a-z0-9_], at most %d chars)\n",
                idx, s && s->name ? s->name : "(null)", CFG_NAME_MAX);
        return false;
    }
    for (size_t j = 0; j < idx; j++)
        if (strcmp(all[j]->name, s->name) == 0) {
            fprintf(stderr, "cfg_create: section [%s] declared twice\n", s->name);
            return false;
        }
    if (s->nparams > 0 && !s->params) {
        fprintf(stderr, "cfg_create: section [%s]: params is NULL\n", s->name);
        return false;
    }
    for (size_t k = 0; k < s->nparams; k++) {
        const cfg_param *p = &s->params[k];
        const char *why = NULL;
        char whybuf[256];
        if (!valid_name(p->key))
            why = "missing or invalid key ([a-z0-9_], at most 49 chars)";
        else if (field_size(p->type) == 0)
            why = "unknown type";
        else if (p->offset > s->struct_size || field_size(p->type) > s->struct_size - p->offset)
            why = "offset outside struct_size";
        for (size_t j = 0; !why && j < k; j++)
            if (strcmp(s->params[j].key, p->key) == 0)
                why = "key declared twice";
        if (!why && (p->type == CFG_U64 || p->type == CFG_F64) && !(p->min <= p->max))
            why = "min > max";
        if (!why && p->type == CFG_U64 &&
            !(p->def >= 0 && p->def < CFG_TWO64 && p->def == floor(p->def)))
            why = "default is not a non-negative integer";
        if (!why && (p->type == CFG_U64 || p->type == CFG_F64)) {
            cfg_parsed v = { (uint64_t)(p->type == CFG_U64 ? p->def : 0), p->def, 0 };
            if (!isfinite(p->def))
                why = "default is not finite";
            else if (!check_range(p, &v, whybuf, sizeof whybuf))
                why = "default out of range";
        }
        if (!why && p->type == CFG_BOOL && p->def != 0 && p->def != 1)
            why = "boolean default must be 0 or 1";
        if (!why && p->type == CFG_ENUM) {
            if (!p->choices || !*p->choices)
                why = "enum without choices";
            else if (!(p->def >= 0 && p->def < (double)choice_count(p->choices) && p->def == floor(p->def)))
                why = "enum default is not a choice index";
            else {
                const char *c = p->choices;
                while (!why) {
                    const char *bar = strchr(c, '|');
                    size_t n = bar ? (size_t)(bar - c) : strlen(c);
                    if (n == 0 || n > CFG_CHOICE_MAX || memchr(c, ' ', n))
                        why = "empty, overlong or spaced choice name";
                    if (!bar)
                        break;
                    c = bar + 1;
                }
            }
        }
        if (why) {
            fprintf(stderr, "cfg_create: [%s] %s: %s\n", s->name, p->key ? p->key : "(null)", why);
            return false;
        }
    }
    return true;
}

static void set_default(const cfg_param *p, cfg_value *v)
{
    v->u = p->type == CFG_U64 ? (uint64_t)p->def : 0;
    v->f = p->type == CFG_F64 ? p->def : 0;
    v->i = (p->type == CFG_BOOL || p->type == CFG_ENUM) ? (int)p->def : 0;
    v->origin = NULL;
}

cfg *cfg_create(const cfg_section *const *sections, size_t nsections)
{
    if (nsections > 0 && !sections) {
        fprintf(stderr, "cfg_create: sections is NULL\n");
        return NULL;
    }
    size_t nvals = 0;
    for (size_t k = 0; k < nsections; k++) {
        if (!check_table(sections[k], sections, k))
            return NULL;
        nvals += sections[k]->nparams;
    }
    cfg *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->sections = calloc(nsections ? nsections : 1, sizeof *c->sections);
    c->first = calloc(nsections ? nsections : 1, sizeof *c->first);
    c->vals = calloc(nvals ? nvals : 1, sizeof *c->vals);
    if (!c->sections || !c->first || !c->vals) {
        cfg_destroy(c);
        return NULL;
    }
    c->nsections = nsections;
    c->nvals = nvals;
    size_t at = 0;
    for (size_t k = 0; k < nsections; k++) {
        c->sections[k] = sections[k];
        c->first[k] = at;
        for (size_t j = 0; j < sections[k]->nparams; j++)
            set_default(&sections[k]->params[j], &c->vals[at++]);
    }
    return c;
}

void cfg_destroy(cfg *c)
{
    if (!c)
        return;
    if (c->vals)
        for (size_t k = 0; k < c->nvals; k++)
            free(c->vals[k].origin);
    free(c->vals);
    free(c->first);
    free(c->sections);
    free(c);
}

cfg *cfg_clone(const cfg *c)
{
    if (!c)
        return NULL;
    cfg *d = cfg_create((const cfg_section *const *)c->sections, c->nsections);
    if (!d)
        return NULL;
    for (size_t k = 0; k < c->nvals; k++) {
        d->vals[k] = c->vals[k];
        d->vals[k].origin = NULL;
        if (c->vals[k].origin && !(d->vals[k].origin = dup_str(c->vals[k].origin))) {
            cfg_destroy(d);
            return NULL;
        }
    }
    return d;
}

/* Make c hold n's values (n is then destroyed): the commit step of a load. */
static void commit(cfg *c, cfg *n)
{
    cfg_value *t = c->vals;
    c->vals = n->vals;
    n->vals = t;
    cfg_destroy(n);
}

static long find_section(const cfg *c, const char *name, size_t len)
{
    for (size_t k = 0; k < c->nsections; k++)
        if (strlen(c->sections[k]->name) == len && memcmp(c->sections[k]->name, name, len) == 0)
            return (long)k;
    return -1;
}

static long find_key(const cfg_section *s, const char *key)
{
    for (size_t k = 0; k < s->nparams; k++)
        if (strcmp(s->params[k].key, key) == 0)
            return (long)k;
    return -1;
}

/* Edit distance for "did you mean"; names are short (<= 49 chars). */
static size_t edit_distance(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    size_t row[64];
    if (la > 63 || lb > 63)
        return SIZE_MAX;
    for (size_t j = 0; j <= lb; j++)
        row[j] = j;
    for (size_t i = 1; i <= la; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            size_t up = row[j];
            size_t best = diag + (a[i - 1] != b[j - 1]);
            if (up + 1 < best)
                best = up + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[lb];
}

/* Close: a typo or two, or one name a prefix of the other ("clock" for "clock_hz"). */
static bool close_enough(const char *want, const char *have, size_t d)
{
    size_t lw = strlen(want), lh = strlen(have);
    size_t l = lw > lh ? lw : lh, m = lw < lh ? lw : lh;
    return d <= 2 || d * 3 <= l || (m >= 3 && strncmp(want, have, m) == 0);
}

static const char *suggest_key(const cfg_section *s, const char *key)
{
    const char *best = NULL;
    size_t bd = SIZE_MAX;
    for (size_t k = 0; k < s->nparams; k++) {
        size_t d = edit_distance(key, s->params[k].key);
        if (d < bd) {
            bd = d;
            best = s->params[k].key;
        }
    }
    return best && close_enough(key, best, bd) ? best : NULL;
}

static const char *suggest_section(const cfg *c, const char *name)
{
    const char *best = NULL;
    size_t bd = SIZE_MAX;
    for (size_t k = 0; k < c->nsections; k++) {
        size_t d = edit_distance(name, c->sections[k]->name);
        if (d < bd) {
            bd = d;
            best = c->sections[k]->name;
        }
    }
    return best && close_enough(name, best, bd) ? best : NULL;
}

/* "ORIGIN:LINE" or just "ORIGIN" when line is 0. */
static void where_str(const char *origin, int line, char *buf, size_t buflen)
{
    if (line > 0)
        snprintf(buf, buflen, "%s:%d", origin, line);
    else
        snprintf(buf, buflen, "%s", origin);
}

static void unknown_key_err(const cfg_section *s, const char *where, const char *key,
                            char *err, size_t errlen)
{
    const char *sug = suggest_key(s, key);
    if (sug) {
        sim_errf(err, errlen, "%s: [%s] %s: unknown key (did you mean \"%s\"?)", where, s->name, key, sug);
    } else {
        char keys[512];
        size_t o = 0;
        keys[0] = '\0';
        for (size_t k = 0; k < s->nparams; k++) {
            int n = snprintf(keys + o, sizeof keys - o, "%s%s", k ? ", " : "", s->params[k].key);
            if (n < 0 || (size_t)n >= sizeof keys - o)
                break;
            o += (size_t)n;
        }
        sim_errf(err, errlen, "%s: [%s] %s: unknown key (known keys: %s)", where, s->name, key,
                s->nparams ? keys : "none");
    }
}

static void unknown_section_err(const cfg *c, const char *where, const char *name,
                                char *err, size_t errlen)
{
    const char *sug = suggest_section(c, name);
    if (sug)
        sim_errf(err, errlen, "%s: unknown section [%s] (did you mean [%s]?)", where, name, sug);
    else
        sim_errf(err, errlen, "%s: unknown section [%s]", where, name);
}

/* Parse, range-check and store one value; origin_line 0 for --set. */
static bool assign(cfg *c, size_t sec, size_t key, const char *value, const char *origin,
                   int line, char *err, size_t errlen)
{
    const cfg_section *s = c->sections[sec];
    const cfg_param *p = &s->params[key];
    char where[300], why[300];
    cfg_parsed v;
    where_str(origin, line, where, sizeof where);
    if (!parse_typed(value, p->type, p->unit, p->choices, &v, why, sizeof why) ||
        !check_range(p, &v, why, sizeof why)) {
        sim_errf(err, errlen, "%s: [%s] %s = \"%s\": %s", where, s->name, p->key, value, why);
        return false;
    }
    cfg_value *dst = &c->vals[c->first[sec] + key];
    char *o = dup_str(where);
    if (!o) {
        sim_errf(err, errlen, "%s: out of memory", where);
        return false;
    }
    free(dst->origin);
    dst->u = v.u;
    dst->f = v.f;
    dst->i = v.i;
    dst->origin = o;
    return true;
}

/* ------------------------------------------------------------- INI loads */

typedef struct load_state {
    cfg        *c;          /* the clone being filled */
    const char *origin;
    const char *text, *pos; /* whole input, next unread byte */
    int         line;       /* number of the line last handed to inih */
    int        *seen;       /* per value: line it was set on in this load, 0 if not */
    bool        failed;
    char       *err;
    size_t      errlen;
} load_state;

/* [machine] belongs to the machine registry, which reads its `kind` to choose the
** machine before this configuration exists; here it is only checked: one key,
** kind, naming a machine ([a-z0-9_]+). */
static bool is_machine_section(const char *name, size_t n)
{
    return n == 7 && memcmp(name, "machine", 7) == 0;
}

static int machine_key(load_state *st, const char *where, const char *name, const char *value)
{
    if (strcmp(name, "kind") != 0) {
        sim_errf(st->err, st->errlen, "%s: [machine] %s: unknown key (the only key is kind)", where, name);
        st->failed = true;
        return 0;
    }
    size_t n = strlen(value);
    bool ok = n > 0 && n < 64;
    for (size_t i = 0; ok && i < n; i++)
        ok = (value[i] >= 'a' && value[i] <= 'z') || (value[i] >= '0' && value[i] <= '9') || value[i] == '_';
    if (!ok) {
        sim_errf(st->err, st->errlen, "%s: [machine] kind = \"%s\": not a machine name (see `vxsim machines`)",
                where, value);
        st->failed = true;
        return 0;
    }
    return 1;
}

/* inih's reader: hands over one line at a time with leading blanks and comments
** removed, so inih never sees continuation lines, and checks section headers
** itself (inih does not report empty or unknown sections). */
static char *load_reader(char *buf, int num, void *user)
{
    load_state *st = user;
    if (st->failed || !*st->pos)
        return NULL;
    const char *b = st->pos, *e = strchr(b, '\n');
    if (!e)
        e = b + strlen(b);
    st->pos = *e ? e + 1 : e;
    st->line++;
    while (b < e && (*b == ' ' || *b == '\t'))
        b++;
    if (b < e && (*b == ';' || *b == '#'))
        e = b;
    for (const char *q = b; q < e; q++)
        if (*q == ';' && q > b && (q[-1] == ' ' || q[-1] == '\t')) {
            e = q;
            break;
        }
    while (e > b && isspace((unsigned char)e[-1]))
        e--;
    size_t n = (size_t)(e - b);
    char where[300];
    where_str(st->origin, st->line, where, sizeof where);
    if (num < 3 || n > (size_t)num - 2) {
        sim_errf(st->err, st->errlen, "%s: line too long (at most %d characters, comments excluded)",
                where, num - 2);
        st->failed = true;
        return NULL;
    }
    if (n > 0 && *b == '[') {
        const char *close = memchr(b, ']', n);
        if (!close) {
            sim_errf(st->err, st->errlen, "%s: section header \"%.*s\" has no closing ']'", where, (int)n, b);
            st->failed = true;
            return NULL;
        }
        if (close + 1 != e) {
            sim_errf(st->err, st->errlen, "%s: unexpected text \"%.*s\" after section header",
                    where, (int)(e - close - 1), close + 1);
            st->failed = true;
            return NULL;
        }
        const char *nb = b + 1, *ne = close;
        while (nb < ne && isspace((unsigned char)*nb))
            nb++;
        while (ne > nb && isspace((unsigned char)ne[-1]))
            ne--;
        if (find_section(st->c, nb, (size_t)(ne - nb)) < 0 && !is_machine_section(nb, (size_t)(ne - nb))) {
            char name[128];
            snprintf(name, sizeof name, "%.*s", (int)(ne - nb), nb);
            unknown_section_err(st->c, where, name, st->err, st->errlen);
            st->failed = true;
            return NULL;
        }
        /* Hand inih the trimmed name: it would keep "[ bus ]"'s blanks. */
        snprintf(buf, (size_t)num, "[%.*s]\n", (int)(ne - nb), nb);
        return buf;
    }
    memcpy(buf, b, n);
    buf[n] = '\n';
    buf[n + 1] = '\0';
    return buf;
}

static int load_handler(void *user, const char *section, const char *name, const char *value)
{
    load_state *st = user;
    char where[300];
    if (st->failed)
        return 1;
    where_str(st->origin, st->line, where, sizeof where);
    if (!section || !*section) {
        sim_errf(st->err, st->errlen, "%s: key \"%s\" before any [section]", where, name);
        st->failed = true;
        return 0;
    }
    long sec = find_section(st->c, section, strlen(section));
    if (sec < 0 && is_machine_section(section, strlen(section)))
        return machine_key(st, where, name, value);
    if (sec < 0) {      /* the reader already checked; kept for safety */
        unknown_section_err(st->c, where, section, st->err, st->errlen);
        st->failed = true;
        return 0;
    }
    const cfg_section *s = st->c->sections[sec];
    long key = find_key(s, name);
    if (key < 0) {
        unknown_key_err(s, where, name, st->err, st->errlen);
        st->failed = true;
        return 0;
    }
    int *seen = &st->seen[st->c->first[sec] + (size_t)key];
    if (*seen) {
        sim_errf(st->err, st->errlen, "%s: [%s] %s: duplicate key (first set on line %d)",
                where, s->name, name, *seen);
        st->failed = true;
        return 0;
    }
    *seen = st->line;
    if (!assign(st->c, (size_t)sec, (size_t)key, value, st->origin, st->line, st->err, st->errlen)) {
        st->failed = true;
        return 0;
    }
    return 1;
}

/* Line `line` (1-based) of text, for quoting syntax errors. */
static void quote_line(const char *text, int line, char *buf, size_t buflen)
{
    const char *p = text;
    for (int k = 1; k < line && p; k++) {
        p = strchr(p, '\n');
        if (p)
            p++;
    }
    if (!p) {
        buf[0] = '\0';
        return;
    }
    while (*p == ' ' || *p == '\t')
        p++;
    size_t n = strcspn(p, "\r\n");
    if (n > 60)
        n = 60;
    snprintf(buf, buflen, "%.*s", (int)n, p);
}

static bool load_text(cfg *c, const char *text, const char *origin, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!origin)
        origin = "<string>";
    if (!c || !text) {
        sim_errf(err, errlen, "%s: no configuration or no text", origin);
        return false;
    }
    if ((unsigned char)text[0] == 0xEF && (unsigned char)text[1] == 0xBB &&
        (unsigned char)text[2] == 0xBF)
        text += 3;
    cfg *n = cfg_clone(c);
    int *seen = calloc(c->nvals ? c->nvals : 1, sizeof *seen);
    if (!n || !seen) {
        cfg_destroy(n);
        free(seen);
        sim_errf(err, errlen, "%s: out of memory", origin);
        return false;
    }
    load_state st = { n, origin, text, text, 0, seen, false, err, errlen };
    int rc = ini_parse_stream(load_reader, &st, load_handler, &st);
    free(seen);
    /* inih's own errors are lines that are neither [section] nor key = value;
    ** ours stop the parse at their line, so an earlier inih error came first. */
    if (rc > 0 && (!st.failed || rc < st.line)) {
        char q[80];
        quote_line(text, rc, q, sizeof q);
        sim_errf(err, errlen, "%s:%d: expected \"key = value\" or \"[section]\", got \"%s\"", origin, rc, q);
        st.failed = true;
    } else if (rc < 0 && !st.failed) {
        sim_errf(err, errlen, "%s: parser error %d (out of memory?)", origin, rc);
        st.failed = true;
    }
    if (st.failed) {
        cfg_destroy(n);
        return false;
    }
    commit(c, n);
    return true;
}

bool cfg_load_string(cfg *c, const char *text, const char *origin, char *err, size_t errlen)
{
    return load_text(c, text, origin, err, errlen);
}

bool cfg_load_file(cfg *c, const char *path, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!path) {
        sim_errf(err, errlen, "cfg_load_file: no path");
        return false;
    }
    FILE *f = fopen(path, "rb");
    if (!f) {
        sim_errf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return false;
    }
    /* Read at most CFG_FILE_MAX bytes plus one, to tell "too large" apart. */
    char *buf = malloc(CFG_FILE_MAX + 2);
    if (!buf) {
        fclose(f);
        sim_errf(err, errlen, "%s: out of memory", path);
        return false;
    }
    size_t n = fread(buf, 1, CFG_FILE_MAX + 1, f);
    int rerr = ferror(f) ? errno : 0;
    fclose(f);
    bool ok = false;
    if (rerr)
        sim_errf(err, errlen, "%s: cannot read: %s", path, strerror(rerr));
    else if (n > CFG_FILE_MAX)
        sim_errf(err, errlen, "%s: file too large (more than %u bytes)", path, CFG_FILE_MAX);
    else if (memchr(buf, '\0', n))
        sim_errf(err, errlen, "%s: contains a NUL byte (not a text file?)", path);
    else {
        buf[n] = '\0';
        ok = load_text(c, buf, path, err, errlen);
    }
    free(buf);
    return ok;
}

bool cfg_set(cfg *c, const char *assignment, const char *origin, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!origin)
        origin = "--set";
    if (!c || !assignment) {
        sim_errf(err, errlen, "%s: nothing to set", origin);
        return false;
    }
    const char *eq = strchr(assignment, '=');
    if (!eq) {
        sim_errf(err, errlen, "%s: \"%s\": expected section.key=value (no '=')", origin, assignment);
        return false;
    }
    const char *lb = assignment, *le = eq;
    while (lb < le && isspace((unsigned char)*lb))
        lb++;
    while (le > lb && isspace((unsigned char)le[-1]))
        le--;
    const char *dot = memchr(lb, '.', (size_t)(le - lb));
    if (!dot || dot == lb || dot + 1 == le) {
        sim_errf(err, errlen, "%s: \"%s\": expected section.key=value (no '.' between section and key)",
                origin, assignment);
        return false;
    }
    char key[128], value[512];
    if ((size_t)(le - dot - 1) >= sizeof key || strlen(eq + 1) >= sizeof value) {
        sim_errf(err, errlen, "%s: \"%.60s...\": too long", origin, assignment);
        return false;
    }
    snprintf(key, sizeof key, "%.*s", (int)(le - dot - 1), dot + 1);
    snprintf(value, sizeof value, "%s", eq + 1);
    long sec = find_section(c, lb, (size_t)(dot - lb));
    if (sec < 0) {
        char name[128];
        snprintf(name, sizeof name, "%.*s", (int)(dot - lb) > 100 ? 100 : (int)(dot - lb), lb);
        unknown_section_err(c, origin, name, err, errlen);
        return false;
    }
    long k = find_key(c->sections[sec], key);
    if (k < 0) {
        unknown_key_err(c->sections[sec], origin, key, err, errlen);
        return false;
    }
    /* Trim the value as inih would, so "--set a.b = 5" and the INI agree. */
    char *vb = value, *ve = value + strlen(value);
    while (*vb && isspace((unsigned char)*vb))
        vb++;
    while (ve > vb && isspace((unsigned char)ve[-1]))
        *--ve = '\0';
    /* One value: assign() only writes after every check passed, which is all-or-nothing. */
    return assign(c, (size_t)sec, (size_t)k, vb, origin, 0, err, errlen);
}

/* -------------------------------------------------------------- reading */

static const cfg_value *lookup(const cfg *c, const char *section, const char *key,
                               const cfg_param **pp)
{
    if (!c || !section || !key)
        return NULL;
    long s = find_section(c, section, strlen(section));
    if (s < 0)
        return NULL;
    long k = find_key(c->sections[s], key);
    if (k < 0)
        return NULL;
    *pp = &c->sections[s]->params[k];
    return &c->vals[c->first[s] + (size_t)k];
}

bool cfg_fill(const cfg *c, const char *section, void *out)
{
    if (!c || !section || !out)
        return false;
    long s = find_section(c, section, strlen(section));
    if (s < 0)
        return false;
    const cfg_section *sec = c->sections[s];
    for (size_t k = 0; k < sec->nparams; k++) {
        const cfg_param *p = &sec->params[k];
        const cfg_value *v = &c->vals[c->first[s] + k];
        char *dst = (char *)out + p->offset;
        bool b = v->i != 0;
        switch (p->type) {
        case CFG_U64:  memcpy(dst, &v->u, sizeof v->u); break;
        case CFG_F64:  memcpy(dst, &v->f, sizeof v->f); break;
        case CFG_BOOL: memcpy(dst, &b, sizeof b); break;
        case CFG_ENUM: memcpy(dst, &v->i, sizeof v->i); break;
        }
    }
    return true;
}

/* A typed read of a key that does not exist, or of the wrong type, is a bug in
** the caller: stop at once rather than simulate with a made-up value. */
static const cfg_value *must(const cfg *c, const char *section, const char *key, cfg_type want,
                             const char *fn, const cfg_param **pp)
{
    const cfg_value *v = lookup(c, section, key, pp);
    if (!v) {
        fprintf(stderr, "%s: no parameter [%s] %s\n", fn, section ? section : "(null)", key ? key : "(null)");
        abort();
    }
    if ((*pp)->type != want && !(want == CFG_F64 && (*pp)->type == CFG_U64)) {
        fprintf(stderr, "%s: parameter [%s] %s has another type\n", fn, section, key);
        abort();
    }
    return v;
}

uint64_t cfg_u64(const cfg *c, const char *section, const char *key)
{
    const cfg_param *p;
    return must(c, section, key, CFG_U64, "cfg_u64", &p)->u;
}

double cfg_f64(const cfg *c, const char *section, const char *key)
{
    const cfg_param *p;
    const cfg_value *v = must(c, section, key, CFG_F64, "cfg_f64", &p);
    return p->type == CFG_U64 ? (double)v->u : v->f;
}

bool cfg_bool(const cfg *c, const char *section, const char *key)
{
    const cfg_param *p;
    return must(c, section, key, CFG_BOOL, "cfg_bool", &p)->i != 0;
}

int cfg_enum(const cfg *c, const char *section, const char *key)
{
    const cfg_param *p;
    return must(c, section, key, CFG_ENUM, "cfg_enum", &p)->i;
}

const char *cfg_origin(const cfg *c, const char *section, const char *key)
{
    const cfg_param *p;
    const cfg_value *v = lookup(c, section, key, &p);
    if (!v)
        return NULL;
    return v->origin ? v->origin : "default";
}

/* ---------------------------------------------------------------- output */

/* Docs and origins go into ';' comments: keep them on one line. */
static void put_comment_text(const char *s, FILE *out)
{
    for (; s && *s; s++)
        fputc((unsigned char)*s < 0x20 ? ' ' : *s, out);
}

void cfg_dump_ini(const cfg *c, FILE *out)
{
    if (!c || !out)
        return;
    fputs("; vxsim effective configuration, itself a machine description that loads back.\n"
          "; key = value unit  ; meaning [where the value came from]\n", out);
    for (size_t s = 0; s < c->nsections; s++) {
        const cfg_section *sec = c->sections[s];
        char line[256];
        int width = 0;
        for (size_t k = 0; k < sec->nparams; k++) {
            char val[128];
            fmt_value(&sec->params[k], &c->vals[c->first[s] + k], val, sizeof val);
            int n = snprintf(line, sizeof line, "%s = %s", sec->params[k].key, val);
            if (n > width)
                width = n;
        }
        fprintf(out, "\n[%s]\n", sec->name);
        if (sec->doc) {
            fputs("; ", out);
            put_comment_text(sec->doc, out);
            fputc('\n', out);
        }
        for (size_t k = 0; k < sec->nparams; k++) {
            const cfg_param *p = &sec->params[k];
            const cfg_value *v = &c->vals[c->first[s] + k];
            char val[128];
            fmt_value(p, v, val, sizeof val);
            snprintf(line, sizeof line, "%s = %s", p->key, val);
            fprintf(out, "%-*s  ; ", width, line);
            put_comment_text(p->doc ? p->doc : "", out);
            if (p->type == CFG_ENUM) {
                fputs(" (", out);
                put_comment_text(p->choices, out);
                fputc(')', out);
            }
            fputs(" [", out);
            put_comment_text(v->origin ? v->origin : "default", out);
            fputs("]\n", out);
        }
    }
}

struct cJSON *cfg_to_json(const cfg *c)
{
    if (!c)
        return NULL;
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return NULL;
    for (size_t s = 0; s < c->nsections; s++) {
        const cfg_section *sec = c->sections[s];
        cJSON *o = cJSON_CreateObject();
        if (!o || !cJSON_AddItemToObject(root, sec->name, o)) {
            cJSON_Delete(o);
            cJSON_Delete(root);
            return NULL;
        }
        for (size_t k = 0; k < sec->nparams; k++) {
            const cfg_param *p = &sec->params[k];
            const cfg_value *v = &c->vals[c->first[s] + k];
            cJSON *item = NULL;
            char name[CFG_CHOICE_MAX + 1];
            switch (p->type) {
            case CFG_U64:  item = cJSON_CreateNumber((double)v->u); break;
            case CFG_F64:  item = cJSON_CreateNumber(v->f); break;
            case CFG_BOOL: item = cJSON_CreateBool(v->i != 0); break;
            case CFG_ENUM: item = cJSON_CreateString(choice_name(p->choices, v->i, name, sizeof name)); break;
            }
            if (!item || !cJSON_AddItemToObject(o, p->key, item)) {
                cJSON_Delete(item);
                cJSON_Delete(root);
                return NULL;
            }
        }
    }
    return root;
}

void cfg_section_defaults(const cfg_section *sec, void *out)
{
    memset(out, 0, sec->struct_size);
    for (size_t i = 0; i < sec->nparams; i++) {
        const cfg_param *q = &sec->params[i];
        char *f = (char *)out + q->offset;
        if (q->type == CFG_U64) { uint64_t v = (uint64_t)q->def; memcpy(f, &v, sizeof v); }
        else if (q->type == CFG_F64) { double v = q->def; memcpy(f, &v, sizeof v); }
        else if (q->type == CFG_BOOL) { bool v = q->def != 0; memcpy(f, &v, sizeof v); }
        else { int v = (int)q->def; memcpy(f, &v, sizeof v); }
    }
}

static size_t count_choices(const char *choices)
{
    size_t n = choices && *choices ? 1 : 0;
    for (const char *p = choices; p && *p; p++)
        n += *p == '|';
    return n;
}

bool cfg_section_check(const cfg_section *sec, const void *in, char *err, size_t errlen)
{
    if (!in)
        return sim_errf(err, errlen, "%s: no parameters", sec->name);
    for (size_t i = 0; i < sec->nparams; i++) {
        const cfg_param *q = &sec->params[i];
        const char *f = (const char *)in + q->offset;
        double v;
        if (q->type == CFG_U64) { uint64_t u; memcpy(&u, f, sizeof u); v = (double)u; }
        else if (q->type == CFG_F64) {
            memcpy(&v, f, sizeof v);
            if (!isfinite(v))
                return sim_errf(err, errlen, "%s.%s is not finite", sec->name, q->key);
        } else if (q->type == CFG_BOOL) continue;
        else {
            int e;
            memcpy(&e, f, sizeof e);
            if (e < 0 || (size_t)e >= count_choices(q->choices))
                return sim_errf(err, errlen, "%s.%s = %d is not one of %s", sec->name, q->key, e,
                                q->choices);
            continue;
        }
        if (v < q->min || v > q->max)
            return sim_errf(err, errlen, "%s.%s = %.17g is out of range [%.17g, %.17g]", sec->name,
                            q->key, v, q->min, q->max);
    }
    return true;
}
