/*
** tests/fuzz/fuzz_config.c -- libFuzzer harness for the INI machine parser
** (sim/config.h) over the VISUALIZE-48XP's sections (drv_machine_sections).
**
**   make fuzz && build-fuzz/fuzz_config tests/fuzz/config
**
** The input is loaded as a machine description with cfg_load_string. The
** promises checked, each an abort when broken:
** - a load that fails leaves the configuration exactly as it was (its JSON
**   before and after are equal) and says why, naming the origin;
** - a load that succeeds dumps (cfg_dump_ini, as `vxsim config --dump`) to a
**   text that loads into a fresh configuration with identical values.
** The input is loaded over a configuration that already holds one setting, so
** "unchanged" is not merely "still the defaults".
*/
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cjson/cJSON.h>
#include "driver/vis48xp/machine.h"
#include "sim/config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void fz_die(const char *what, const char *detail)
{
    fprintf(stderr, "fuzz_config: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    abort();
}

static cfg *fz_fresh(void)
{
    size_t n = 0;
    const cfg_section *const *secs = drv_machine_sections(&n);
    cfg *c = cfg_create(secs, n);
    if (!c)
        fz_die("cfg_create refused the machine's own sections", NULL);
    return c;
}

static char *fz_json(const cfg *c)
{
    cJSON *j = cfg_to_json(c);
    char *s = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
    if (!s)
        fz_die("cfg_to_json gave nothing", NULL);
    return s;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > (1u << 16))
        return 0;                   /* the parser's own 1 MiB cap is tested elsewhere */
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';              /* an embedded NUL simply ends the text early */

    char err[512];
    cfg *c = fz_fresh();
    if (!cfg_set(c, "bus.clock=33MHz", "--set", err, sizeof err))
        fz_die("the harness's own --set failed", err);
    char *before = fz_json(c);
    err[0] = '\0';
    if (!cfg_load_string(c, text, "fuzz.ini", err, sizeof err)) {
        char *after = fz_json(c);
        if (strcmp(before, after) != 0)
            fz_die("a failed load changed the configuration", err);
        if (!err[0] || !strstr(err, "fuzz.ini"))
            fz_die("a failed load did not name its origin", err);
        free(after);
    } else {
        /* Dump, reload into a fresh configuration: the values must be identical. */
        char *dump = NULL;
        size_t dlen = 0;
        FILE *f = open_memstream(&dump, &dlen);
        if (!f)
            fz_die("open_memstream failed", NULL);
        cfg_dump_ini(c, f);
        fclose(f);
        cfg *back = fz_fresh();
        char err2[512];
        if (!cfg_load_string(back, dump, "dump.ini", err2, sizeof err2)) {
            fprintf(stderr, "%s\n", dump);
            fz_die("the dump of a loaded configuration does not load back", err2);
        }
        char *a = fz_json(c), *b = fz_json(back);
        if (strcmp(a, b) != 0) {
            fprintf(stderr, "loaded: %s\nreloaded: %s\n", a, b);
            fz_die("the dump loads back to different values", NULL);
        }
        free(a);
        free(b);
        free(dump);
        cfg_destroy(back);
    }
    free(before);
    cfg_destroy(c);
    free(text);
    return 0;
}
