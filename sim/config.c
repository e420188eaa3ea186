/*
** sim/config.c -- the machine-description registry (see config.h): its tables
** checked, values created at their defaults, cloned, read and copied into params
** structs. Values are kept in their exact type (uint64_t for U64, so integers
** above 2^53 survive a dump and reload). Values are parsed in config_value.c,
** loaded in config_load.c, written out in config_dump.c.
*/
#include "sim/alloc.h"
#include "sim/config_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/error.h"
#include "sim/convert.h"

/* -------------------------------------------------------------- registry */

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
    if (!s || !cfg_valid_name(s->name)) {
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
        if (!cfg_valid_name(p->key))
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
            cfg_parsed v = { sim_u64_from_double(p->type == CFG_U64 ? p->def : 0, NULL), p->def, 0 };
            if (!isfinite(p->def))
                why = "default is not finite";
            else if (!cfg_check_range(p, &v, whybuf, sizeof whybuf))
                why = "default out of range";
        }
        if (!why && p->type == CFG_BOOL && p->def != 0 && p->def != 1)
            why = "boolean default must be 0 or 1";
        if (!why && p->type == CFG_ENUM) {
            if (!p->choices || !*p->choices)
                why = "enum without choices";
            else if (!(p->def >= 0 && p->def < (double)cfg_choice_count(p->choices) && p->def == floor(p->def)))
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
    v->u = p->type == CFG_U64 ? sim_u64_from_double(p->def, NULL) : 0;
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
    cfg *c = sim_calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->sections = sim_calloc(nsections ? nsections : 1, sizeof *c->sections);
    c->first = sim_calloc(nsections ? nsections : 1, sizeof *c->first);
    c->vals = sim_calloc(nvals ? nvals : 1, sizeof *c->vals);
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
        if (c->vals[k].origin && !(d->vals[k].origin = cfg_dup_str(c->vals[k].origin))) {
            cfg_destroy(d);
            return NULL;
        }
    }
    return d;
}

void cfg_commit(cfg *c, cfg *n)
{
    cfg_value *t = c->vals;
    c->vals = n->vals;
    n->vals = t;
    cfg_destroy(n);
}

long cfg_find_section(const cfg *c, const char *name, size_t len)
{
    for (size_t k = 0; k < c->nsections; k++)
        if (strlen(c->sections[k]->name) == len && memcmp(c->sections[k]->name, name, len) == 0)
            return (long)k;
    return -1;
}

long cfg_find_key(const cfg_section *s, const char *key)
{
    for (size_t k = 0; k < s->nparams; k++)
        if (strcmp(s->params[k].key, key) == 0)
            return (long)k;
    return -1;
}

/* -------------------------------------------------------------- reading */

static const cfg_value *lookup(const cfg *c, const char *section, const char *key,
                               const cfg_param **pp)
{
    if (!c || !section || !key)
        return NULL;
    long s = cfg_find_section(c, section, strlen(section));
    if (s < 0)
        return NULL;
    long k = cfg_find_key(c->sections[s], key);
    if (k < 0)
        return NULL;
    *pp = &c->sections[s]->params[k];
    return &c->vals[c->first[s] + (size_t)k];
}

bool cfg_fill(const cfg *c, const char *section, void *out)
{
    if (!c || !section || !out)
        return false;
    long s = cfg_find_section(c, section, strlen(section));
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

/* ------------------------------------------------------- params structs */

void cfg_section_defaults(const cfg_section *sec, void *out)
{
    memset(out, 0, sec->struct_size);
    for (size_t i = 0; i < sec->nparams; i++) {
        const cfg_param *q = &sec->params[i];
        char *f = (char *)out + q->offset;
        if (q->type == CFG_U64) { uint64_t v = sim_u64_from_double(q->def, NULL); memcpy(f, &v, sizeof v); }
        else if (q->type == CFG_F64) { double v = q->def; memcpy(f, &v, sizeof v); }
        else if (q->type == CFG_BOOL) { bool v = q->def != 0; memcpy(f, &v, sizeof v); }
        else { int v = (int)q->def; memcpy(f, &v, sizeof v); }
    }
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
            if (e < 0 || !q->choices || !*q->choices || (size_t)e >= cfg_choice_count(q->choices))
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
