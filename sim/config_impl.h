/*
** sim/config_impl.h -- private to the configuration registry (sim/config*.c): the
** registry's layout and the helpers its files share. Nothing outside sim/ includes it.
*/
#ifndef SIM_CONFIG_IMPL_H
#define SIM_CONFIG_IMPL_H

#include "sim/config.h"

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

/* One parsed value, before it is stored: the fields of cfg_value without origin. */
typedef struct cfg_parsed {
    uint64_t u;
    double   f;
    int      i;
} cfg_parsed;

/* config_value.c: names, choices, values. */
bool  cfg_valid_name(const char *s);                 /* [a-z0-9_]+, at most CFG_NAME_MAX */
char *cfg_dup_str(const char *s);                    /* malloc'd copy; NULL when out of memory */
size_t cfg_choice_count(const char *choices);        /* choices in "a|b|c" */
const char *cfg_choice_name(const char *choices, int idx, char *buf, size_t buflen);
/* Parse text as a value of (t, u, choices); no range check. why gets the reason. */
bool  cfg_parse_typed(const char *text, cfg_type t, cfg_unit u, const char *choices,
                      cfg_parsed *out, char *why, size_t whylen);
/* Is v inside p's [min, max]? why gets "V unit is out of range [lo, hi] unit". */
bool  cfg_check_range(const cfg_param *p, const cfg_parsed *v, char *why, size_t whylen);
/* A stored value as the dumps write it: base unit, shortest exact form. */
void  cfg_fmt_value(const cfg_param *p, const cfg_value *v, char *buf, size_t buflen);

/* config.c: the registry's own lookups. */
long  cfg_find_section(const cfg *c, const char *name, size_t len);   /* index or -1 */
long  cfg_find_key(const cfg_section *s, const char *key);           /* index or -1 */
/* Make c hold n's values (n is then destroyed): the commit step of a load. */
void  cfg_commit(cfg *c, cfg *n);

#endif
