/*
** tests/test_stats.c -- the statistics registry: names and the leaf/group rule,
** component fractions, histogram bucket edges, and the three outputs (table,
** JSON, CSV) checked by parsing them back.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sim/component.h"
#include "sim/stats.h"

/* ---- helpers ------------------------------------------------------------ */

typedef struct capture {
    FILE *tmp;
    int   saved;
} capture;

/* Redirect stderr to a temporary file, to check the registry's messages. */
static void capture_begin(capture *c)
{
    fflush(stderr);
    c->tmp = tmpfile();
    assert_non_null(c->tmp);
    c->saved = dup(2);
    assert_true(c->saved >= 0);
    assert_true(dup2(fileno(c->tmp), 2) >= 0);
}

static char *capture_end(capture *c)
{
    fflush(stderr);
    assert_true(dup2(c->saved, 2) >= 0);
    close(c->saved);
    long n = ftell(c->tmp);
    assert_true(n >= 0);
    char *buf = calloc(1, (size_t)n + 1);
    assert_non_null(buf);
    rewind(c->tmp);
    assert_int_equal(fread(buf, 1, (size_t)n, c->tmp), (size_t)n);
    fclose(c->tmp);
    return buf;
}

static size_t count_of(const char *hay, const char *needle)
{
    size_t n = 0;
    for (const char *p = hay; (p = strstr(p, needle)) != NULL; p += strlen(needle))
        n++;
    return n;
}

typedef void (*writer)(const stats *, FILE *);

/* Output through a real FILE (tmpfile), read back as one string. */
static char *render(const stats *s, writer w)
{
    FILE *f = tmpfile();
    assert_non_null(f);
    w(s, f);
    long n = ftell(f);
    assert_true(n >= 0);
    char *buf = calloc(1, (size_t)n + 1);
    assert_non_null(buf);
    rewind(f);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    return buf;
}

static cJSON *json_round_trip(const stats *s)
{
    cJSON *j = stats_to_json(s);
    assert_non_null(j);
    char *text = cJSON_PrintUnformatted(j);
    cJSON_Delete(j);
    assert_non_null(text);
    cJSON *p = cJSON_Parse(text);
    free(text);
    assert_non_null(p);
    return p;
}

static cJSON *at(cJSON *o, const char *path)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *seg = strtok(buf, "."); seg && o; seg = strtok(NULL, "."))
        o = cJSON_GetObjectItemCaseSensitive(o, seg);
    return o;
}

/* A strict RFC 4180 reader: rows of exactly 3 fields. */
typedef struct csv_row {
    char *f[3];
} csv_row;

static size_t parse_csv(const char *text, csv_row *rows, size_t max)
{
    size_t nrows = 0;
    const char *p = text;
    while (*p) {
        assert_true(nrows < max);
        csv_row *r = &rows[nrows++];
        for (int k = 0; k < 3; k++) {
            size_t cap = strlen(p) + 1, o = 0;
            char *v = calloc(1, cap);
            assert_non_null(v);
            if (*p == '"') {
                p++;
                for (;;) {
                    assert_true(*p != '\0');        /* unterminated quote */
                    if (*p == '"' && p[1] == '"') {
                        v[o++] = '"';
                        p += 2;
                    } else if (*p == '"') {
                        p++;
                        break;
                    } else {
                        v[o++] = *p++;
                    }
                }
            } else {
                while (*p && *p != ',' && *p != '\n') {
                    assert_true(*p != '"');         /* a bare quote must have been quoted */
                    v[o++] = *p++;
                }
            }
            r->f[k] = v;
            if (k < 2) {
                assert_int_equal(*p, ',');
                p++;
            }
        }
        assert_int_equal(*p, '\n');
        p++;
    }
    return nrows;
}

static void free_rows(csv_row *rows, size_t n)
{
    for (size_t k = 0; k < n; k++)
        for (int j = 0; j < 3; j++)
            free(rows[k].f[j]);
}

/* ---- scalars -------------------------------------------------------------- */

static void test_set_get(void **state)
{
    (void)state;
    stats *s = stats_create();
    assert_non_null(s);
    double d;
    uint64_t u;
    stats_set_u64(s, "bus.bytes", 1234, "B", "bytes moved");
    stats_set_f64(s, "bus.utilization", 0.75, "fraction", "busy fraction");
    stats_set_str(s, "run.config", "vis48xp.ini", "machine description");
    assert_true(stats_get_f64(s, "bus.bytes", &d) && d == 1234);
    assert_true(stats_get_u64(s, "bus.bytes", &u) && u == 1234);
    assert_true(stats_get_f64(s, "bus.utilization", &d) && d == 0.75);
    assert_false(stats_get_u64(s, "bus.utilization", &u));
    assert_string_equal(stats_get_str(s, "run.config"), "vis48xp.ini");
    assert_null(stats_get_str(s, "bus.bytes"));
    assert_false(stats_get_f64(s, "run.config", &d));
    assert_false(stats_get_f64(s, "nope", &d));
    assert_null(stats_get_str(s, "nope"));
    assert_int_equal(stats_count(s), 3);

    /* Overwrite: same entry, new value (and type), order kept. */
    stats_set_u64(s, "bus.bytes", 99, NULL, NULL);
    assert_true(stats_get_u64(s, "bus.bytes", &u) && u == 99);
    stats_set_f64(s, "bus.bytes", 1.5, NULL, NULL);
    assert_true(stats_get_f64(s, "bus.bytes", &d) && d == 1.5);
    assert_false(stats_get_u64(s, "bus.bytes", &u));
    stats_set_str(s, "run.config", NULL, NULL);
    assert_string_equal(stats_get_str(s, "run.config"), "");
    assert_int_equal(stats_count(s), 3);

    /* Counters start at 0 and saturate rather than wrap. */
    stats_add_u64(s, "bus.events", 5, "count", "events");
    stats_add_u64(s, "bus.events", 7, NULL, NULL);
    assert_true(stats_get_u64(s, "bus.events", &u) && u == 12);
    stats_add_u64(s, "bus.events", UINT64_MAX, NULL, NULL);
    assert_true(stats_get_u64(s, "bus.events", &u) && u == UINT64_MAX);

    capture c;
    capture_begin(&c);
    stats_add_u64(s, "bus.utilization", 1, NULL, NULL);   /* an f64 is not a counter */
    stats_add_u64(s, "bus.utilization", 1, NULL, NULL);
    char *msg = capture_end(&c);
    assert_int_equal(count_of(msg, "\"bus.utilization\" refused"), 1);
    free(msg);
    assert_true(stats_get_f64(s, "bus.utilization", &d) && d == 0.75);
    stats_destroy(s);
    stats_destroy(NULL);
}

static void test_names(void **state)
{
    (void)state;
    stats *s = stats_create();
    static const char *const bad[] = {
        "", "Bus.bytes", "bus..bytes", ".bus", "bus.", "bus bytes", "bus-bytes", "bus.bytes!", "é",
    };
    capture c;
    capture_begin(&c);
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        stats_set_u64(s, bad[k], 1, NULL, NULL);
        stats_set_u64(s, bad[k], 2, NULL, NULL);        /* said once per name */
    }
    char longname[300];
    memset(longname, 'a', sizeof longname);
    longname[sizeof longname - 1] = '\0';
    stats_set_f64(s, longname, 1, NULL, NULL);
    stats_set_u64(s, NULL, 1, NULL, NULL);
    char *msg = capture_end(&c);
    assert_int_equal(stats_count(s), 0);
    assert_int_equal(count_of(msg, "refused"), sizeof bad / sizeof bad[0] + 2);
    assert_non_null(strstr(msg, "stats: \"Bus.bytes\" refused: names are segments of [a-z0-9_] joined by '.'"));
    free(msg);
    /* Good ones: digits and underscores anywhere, any depth. */
    stats_set_u64(s, "volchip0.busy_ps", 1, NULL, NULL);
    stats_set_u64(s, "a.b.c.d_2.e9", 1, NULL, NULL);
    stats_set_u64(s, "_x", 1, NULL, NULL);
    longname[255] = '\0';
    stats_set_u64(s, longname, 1, NULL, NULL);
    assert_int_equal(stats_count(s), 4);
    stats_destroy(s);
}

static void test_leaf_and_group(void **state)
{
    (void)state;
    stats *s = stats_create();
    double d;
    stats_set_u64(s, "bus.bytes", 10, "B", NULL);
    stats_set_u64(s, "frames", 3, NULL, NULL);
    capture c;
    capture_begin(&c);
    stats_set_u64(s, "bus", 1, NULL, NULL);             /* a group already */
    stats_set_u64(s, "frames.late", 1, NULL, NULL);     /* a value already */
    stats_set_u64(s, "bus.bytes.pio", 1, NULL, NULL);   /* a value already, deeper */
    stats_hist_create(s, "bus", 0, 1, 4, NULL, NULL);
    char *msg = capture_end(&c);
    printf("%s", msg);
    assert_non_null(strstr(msg, "\"bus\" refused: already a group of other entries (\"bus.*\"); the first kept"));
    assert_non_null(strstr(msg, "\"frames.late\" refused: \"frames\" is already a value, so it cannot be a group"));
    assert_non_null(strstr(msg, "\"bus.bytes.pio\" refused: \"bus.bytes\" is already a value"));
    free(msg);
    assert_int_equal(stats_count(s), 2);
    assert_false(stats_get_f64(s, "bus", &d));
    assert_false(stats_get_f64(s, "frames.late", &d));
    assert_true(stats_get_f64(s, "frames", &d) && d == 3);
    /* Siblings of a group are fine. */
    stats_set_u64(s, "bus.bytes_pio", 4, "B", NULL);
    assert_int_equal(stats_count(s), 3);
    cJSON *j = json_round_trip(s);
    assert_true(cJSON_IsObject(at(j, "bus")));
    assert_true(at(j, "bus.bytes")->valuedouble == 10);
    assert_true(at(j, "bus.bytes_pio")->valuedouble == 4);
    assert_true(at(j, "frames")->valuedouble == 3);
    cJSON_Delete(j);
    stats_destroy(s);
}

/* ---- components ----------------------------------------------------------- */

static void test_component(void **state)
{
    (void)state;
    stats *s = stats_create();
    sim_component c;
    memset(&c, 0, sizeof c);
    snprintf(c.name, sizeof c.name, "volchip0");
    c.kind = "volume_chip";
    c.busy_ps = 600;
    c.stalled_ps = 150;
    c.work_items = 42;
    stats_component(s, "chips.", &c, 1000);
    double b, st, id;
    uint64_t w;
    assert_true(stats_get_f64(s, "chips.volchip0.busy_frac", &b));
    assert_true(stats_get_f64(s, "chips.volchip0.stalled_frac", &st));
    assert_true(stats_get_f64(s, "chips.volchip0.idle_frac", &id));
    assert_true(stats_get_u64(s, "chips.volchip0.work_items", &w));
    printf("busy %.3f (expected 0.600), stalled %.3f (0.150), idle %.3f (0.250), items %llu (42)\n",
           b, st, id, (unsigned long long)w);
    assert_true(b == 0.6 && st == 0.15 && fabs(id - 0.25) < 1e-15 && w == 42);
    /* Empty prefix; a zero-length run reports idle, not NaN. */
    snprintf(c.name, sizeof c.name, "bus");
    stats_component(s, "", &c, 0);
    assert_true(stats_get_f64(s, "bus.busy_frac", &b) && b == 0);
    assert_true(stats_get_f64(s, "bus.idle_frac", &id) && id == 1);
    assert_true(stats_get_f64(s, "bus.stalled_frac", &st) && st == 0);
    /* NULL prefix is "", NULL component ignored. */
    snprintf(c.name, sizeof c.name, "dma");
    stats_component(s, NULL, &c, 2000);
    assert_true(stats_get_f64(s, "dma.busy_frac", &b) && b == 0.3);
    size_t n = stats_count(s);
    stats_component(s, "x.", NULL, 10);
    assert_int_equal(stats_count(s), n);
    /* A name that is not a valid path segment is refused with a message. */
    snprintf(c.name, sizeof c.name, "Vol Chip");
    capture cap;
    capture_begin(&cap);
    stats_component(s, "", &c, 10);
    char *msg = capture_end(&cap);
    assert_non_null(strstr(msg, "\"Vol Chip.busy_frac\" refused"));
    free(msg);
    assert_int_equal(stats_count(s), n);
    stats_destroy(s);
}

/* ---- histograms ----------------------------------------------------------- */

static void test_hist_edges(void **state)
{
    (void)state;
    stats *s = stats_create();
    stats_hist *h = stats_hist_create(s, "lat.hist", 0, 10, 10, "ns", "latency");
    assert_non_null(h);
    stats_hist_add(h, 0);               /* lo: first bucket */
    stats_hist_add(h, 1);               /* an inner edge: the upper bucket */
    stats_hist_add(h, nextafter(1, 0)); /* just below it: the lower one */
    stats_hist_add(h, 9.999);
    stats_hist_add(h, nextafter(10, 0));/* last bucket */
    stats_hist_add(h, 10);              /* hi: overflow */
    stats_hist_add(h, 1e300);
    stats_hist_add(h, INFINITY);
    stats_hist_add(h, -1e-300);         /* below lo: underflow */
    stats_hist_add(h, -INFINITY);
    stats_hist_add(h, NAN);             /* not a sample */
    cJSON *j = json_round_trip(s);
    cJSON *o = at(j, "lat.hist");
    assert_true(cJSON_IsObject(o));
    assert_true(at(o, "lo")->valuedouble == 0);
    assert_true(at(o, "hi")->valuedouble == 10);
    cJSON *b = at(o, "buckets");
    assert_int_equal(cJSON_GetArraySize(b), 10);
    static const double want[10] = { 2, 1, 0, 0, 0, 0, 0, 0, 0, 2 };
    for (int k = 0; k < 10; k++) {
        if (cJSON_GetArrayItem(b, k)->valuedouble != want[k])
            printf("bucket %d: %g, expected %g\n", k, cJSON_GetArrayItem(b, k)->valuedouble, want[k]);
        assert_true(cJSON_GetArrayItem(b, k)->valuedouble == want[k]);
    }
    assert_true(at(o, "underflow")->valuedouble == 2);
    assert_true(at(o, "overflow")->valuedouble == 3);
    assert_true(at(o, "count")->valuedouble == 10);
    assert_true(cJSON_IsNull(at(o, "mean")));      /* inf - inf */
    cJSON_Delete(j);

    /* Every computed edge lands in the bucket it opens, for awkward ranges. */
    const double ranges[][2] = { { 0.1, 0.7 }, { -3, 7 }, { 1e-9, 3e-9 }, { 100, 1e6 } };
    const size_t nb[] = { 6, 7, 3, 13 };
    for (size_t r = 0; r < 4; r++) {
        char name[32];
        snprintf(name, sizeof name, "edge.h%zu", r);
        double lo = ranges[r][0], hi = ranges[r][1];
        stats_hist *e = stats_hist_create(s, name, lo, hi, nb[r], NULL, NULL);
        assert_non_null(e);
        for (size_t k = 0; k < nb[r]; k++) {
            double edge = lo + (hi - lo) * (double)k / (double)nb[r];
            stats_hist_add(e, edge);
        }
        cJSON *jj = json_round_trip(s);
        cJSON *bb = at(at(jj, "edge"), name + 5);
        for (size_t k = 0; k < nb[r]; k++)
            assert_true(cJSON_GetArrayItem(at(bb, "buckets"), (int)k)->valuedouble == 1);
        assert_true(at(bb, "underflow")->valuedouble == 0 && at(bb, "overflow")->valuedouble == 0);
        cJSON_Delete(jj);
    }

    /* The mean covers every sample. */
    stats_hist *m = stats_hist_create(s, "m", 0, 4, 2, NULL, NULL);
    stats_hist_add(m, 1);
    stats_hist_add(m, 2);
    stats_hist_add(m, 6);
    j = json_round_trip(s);
    assert_true(at(j, "m.mean")->valuedouble == 3);
    assert_true(at(j, "m.count")->valuedouble == 3);
    cJSON_Delete(j);
    stats_destroy(s);
}

static void test_hist_errors(void **state)
{
    (void)state;
    stats *s = stats_create();
    capture c;
    capture_begin(&c);
    assert_null(stats_hist_create(s, "h", 1, 1, 4, NULL, NULL));         /* lo == hi */
    assert_null(stats_hist_create(s, "h", 2, 1, 4, NULL, NULL));         /* lo > hi */
    assert_null(stats_hist_create(s, "h", 0, 1, 0, NULL, NULL));         /* no buckets */
    assert_null(stats_hist_create(s, "h", 0, INFINITY, 4, NULL, NULL));
    assert_null(stats_hist_create(s, "h", NAN, 1, 4, NULL, NULL));
    assert_null(stats_hist_create(s, "h", 0, 1, (size_t)1 << 40, NULL, NULL));   /* absurd size */
    assert_null(stats_hist_create(s, "Bad", 0, 1, 4, NULL, NULL));
    assert_null(stats_hist_create(NULL, "h", 0, 1, 4, NULL, NULL));
    char *msg = capture_end(&c);
    assert_int_equal(count_of(msg, "refused"), 7);
    free(msg);
    assert_int_equal(stats_count(s), 0);

    stats_hist *h = stats_hist_create(s, "h", 0, 1, 4, NULL, NULL);
    assert_non_null(h);
    assert_ptr_equal(stats_hist_create(s, "h", 0, 1, 4, NULL, NULL), h);   /* same shape: same */
    stats_set_u64(s, "x", 1, NULL, NULL);
    capture_begin(&c);
    assert_null(stats_hist_create(s, "h", 0, 2, 4, NULL, NULL));         /* another shape */
    assert_null(stats_hist_create(s, "x", 0, 1, 4, NULL, NULL));         /* a scalar */
    stats_set_u64(s, "h", 5, NULL, NULL);                                /* a histogram */
    msg = capture_end(&c);
    assert_int_equal(count_of(msg, "refused"), 3);
    free(msg);
    stats_hist_add(NULL, 1);            /* tolerated */
    assert_int_equal(stats_count(s), 2);
    stats_destroy(s);
}

/* ---- outputs -------------------------------------------------------------- */

static stats *sample(void)
{
    stats *s = stats_create();
    stats_set_str(s, "run.config", "vis48xp.ini", "machine description");
    stats_set_u64(s, "bus.bytes", 16777216, "B", "bytes that crossed the bus");
    stats_set_f64(s, "bus.utilization", 0.7346, "fraction", "busy fraction");
    stats_set_f64(s, "bus.rate", 2.4e8, "B/s", "sustained rate");
    stats_set_u64(s, "frames", 12, "count", "frames rendered");
    stats_set_f64(s, "run.wall_s", 1234.5678, "s", "wall time");
    stats_set_f64(s, "run.tiny", 2.5e-7, "s", "a small value");
    stats_set_str(s, "run.note", "a \"quoted\", comma\nand newline", "awkward text");
    stats_set_f64(s, "bus.third", 1.0 / 3.0, "", "a third");
    stats_hist *h = stats_hist_create(s, "bus.lat", 0, 100, 4, "ns", "latency");
    stats_hist_add(h, 10);
    stats_hist_add(h, 60);
    stats_hist_add(h, 120);
    return s;
}

static void test_json_shape(void **state)
{
    (void)state;
    stats *s = sample();
    capture c;
    capture_begin(&c);
    stats_set_f64(s, "bus.broken", NAN, "", "not finite");
    stats_set_f64(s, "bus.broken", INFINITY, "", "not finite");     /* noted once */
    char *msg = capture_end(&c);
    assert_int_equal(count_of(msg, "bus.broken"), 1);
    assert_non_null(strstr(msg, "not finite (JSON: null)"));
    free(msg);
    cJSON *j = json_round_trip(s);
    /* Top level in order of first creation: run, bus, frames. */
    assert_string_equal(cJSON_GetArrayItem(j, 0)->string, "run");
    assert_string_equal(cJSON_GetArrayItem(j, 1)->string, "bus");
    assert_string_equal(cJSON_GetArrayItem(j, 2)->string, "frames");
    assert_int_equal(cJSON_GetArraySize(j), 3);
    assert_true(cJSON_IsString(at(j, "run.config")));
    assert_string_equal(at(j, "run.config")->valuestring, "vis48xp.ini");
    assert_string_equal(at(j, "run.note")->valuestring, "a \"quoted\", comma\nand newline");
    assert_true(at(j, "bus.bytes")->valuedouble == 16777216);
    assert_true(at(j, "bus.utilization")->valuedouble == 0.7346);
    assert_true(at(j, "bus.third")->valuedouble == 1.0 / 3.0);
    assert_true(cJSON_IsNull(at(j, "bus.broken")));
    cJSON *h = at(j, "bus.lat");
    static const char *const keys[] = { "lo", "hi", "buckets", "underflow", "overflow", "count", "mean" };
    assert_int_equal(cJSON_GetArraySize(h), 7);
    for (int k = 0; k < 7; k++)
        assert_string_equal(cJSON_GetArrayItem(h, k)->string, keys[k]);
    assert_true(cJSON_IsArray(at(h, "buckets")));
    assert_true(cJSON_GetArrayItem(at(h, "buckets"), 0)->valuedouble == 1);
    assert_true(cJSON_GetArrayItem(at(h, "buckets"), 2)->valuedouble == 1);
    assert_true(at(h, "overflow")->valuedouble == 1);
    assert_true(at(h, "mean")->valuedouble == 190.0 / 3.0);
    cJSON_Delete(j);
    assert_null(stats_to_json(NULL));
    /* An empty registry is an empty object. */
    stats *e = stats_create();
    j = json_round_trip(e);
    assert_int_equal(cJSON_GetArraySize(j), 0);
    cJSON_Delete(j);
    stats_destroy(e);
    stats_destroy(s);
}

static void test_csv_round_trip(void **state)
{
    (void)state;
    stats *s = sample();
    capture c;
    capture_begin(&c);
    stats_set_f64(s, "bus.broken", -INFINITY, "", "not finite");
    free(capture_end(&c));
    stats_set_str(s, "run.unit_test", "", NULL);
    char *text = render(s, stats_write_csv);
    csv_row rows[64];
    size_t n = parse_csv(text, rows, 64);
    printf("%s", text);
    /* header + 11 scalars + 4 histogram summaries + 4 buckets */
    assert_int_equal(n, 1 + 11 + 4 + 4);
    assert_string_equal(rows[0].f[0], "name");
    assert_string_equal(rows[0].f[1], "value");
    assert_string_equal(rows[0].f[2], "unit");
    assert_string_equal(rows[1].f[0], "run.config");
    assert_string_equal(rows[1].f[1], "vis48xp.ini");
    assert_string_equal(rows[2].f[0], "bus.bytes");
    assert_string_equal(rows[2].f[1], "16777216");
    assert_string_equal(rows[2].f[2], "B");
    for (size_t k = 1; k < n; k++) {
        const char *name = rows[k].f[0];
        double d;
        const char *str = stats_get_str(s, name);
        if (str) {
            assert_string_equal(rows[k].f[1], str);
        } else if (stats_get_f64(s, name, &d)) {
            /* Numbers read back to the identical double. */
            double back = strtod(rows[k].f[1], NULL);
            assert_true(back == d || (isnan(back) && isnan(d)));
        } else {
            assert_non_null(strstr(name, "bus.lat."));
        }
    }
    assert_non_null(strstr(text, "\nrun.note,\"a \"\"quoted\"\", comma\nand newline\",\n"));
    assert_non_null(strstr(text, "\nbus.broken,-inf,\n"));
    assert_non_null(strstr(text, "\nbus.third,0.3333333333333333,\n"));
    assert_non_null(strstr(text, "\nbus.lat.count,3,\n"));
    assert_non_null(strstr(text, "\nbus.lat.overflow,1,\n"));
    assert_non_null(strstr(text, "\nbus.lat.bucket2,1,\n"));
    assert_non_null(strstr(text, "\nrun.unit_test,\"\",\n"));
    free_rows(rows, n);
    free(text);
    /* A unit with a comma is quoted too. */
    stats *u = stats_create();
    stats_set_u64(u, "odd", 1, "a,b", NULL);
    text = render(u, stats_write_csv);
    assert_string_equal(text, "name,value,unit\nodd,1,\"a,b\"\n");
    free(text);
    stats_destroy(u);
    stats_destroy(s);
}

static void test_table(void **state)
{
    (void)state;
    stats *s = sample();
    char *t = render(s, stats_print_table);
    printf("%s", t);
    /* Groups by first segment, in order of first appearance, each once. */
    const char *run = strstr(t, "\nrun\n"), *bus = strstr(t, "\nbus\n");
    assert_non_null(run);
    assert_non_null(bus);
    assert_true(run < bus);
    assert_int_equal(count_of(t, "\nbus\n"), 1);
    /* run.wall_s is listed under run although created after bus entries. */
    const char *wall = strstr(t, "  wall_s ");
    assert_non_null(wall);
    assert_true(wall > run && wall < bus);
    assert_non_null(strstr(t, " 16777216  B "));        /* integers exact */
    assert_non_null(strstr(t, " 0.735  fraction"));     /* fractions to 3 decimals */
    assert_non_null(strstr(t, " 240.0 M  B/s"));        /* large values with SI prefix */
    assert_non_null(strstr(t, " 1234.6  s"));
    assert_non_null(strstr(t, " 2.500e-07  s"));
    assert_non_null(strstr(t, "n=3"));
    assert_non_null(strstr(t, "[0, 100) in 4: under 0 | 1 0 1 0 | over 1, mean 63.333"));
    assert_non_null(strstr(t, "frames "));
    /* Value columns line up: the unit column starts at the same offset in every row. */
    const char *l1 = strstr(t, "  bytes "), *l2 = strstr(t, "  utilization ");
    const char *u1 = strstr(l1, " B "), *u2 = strstr(l2, " fraction ");
    assert_int_equal(u1 - l1, u2 - l2);
    free(t);
    stats_destroy(s);
}

static void test_null_and_determinism(void **state)
{
    (void)state;
    /* NULL registries are ignored, not dereferenced. */
    stats_set_u64(NULL, "a", 1, NULL, NULL);
    stats_set_f64(NULL, "a", 1, NULL, NULL);
    stats_set_str(NULL, "a", "x", NULL);
    stats_add_u64(NULL, "a", 1, NULL, NULL);
    stats_component(NULL, "", NULL, 1);
    stats_print_table(NULL, stdout);
    stats_write_csv(NULL, stdout);
    assert_int_equal(stats_count(NULL), 0);
    assert_false(stats_get_f64(NULL, "a", NULL));

    /* Many entries (the hash table grows) keep creation order; same input, same bytes. */
    char *out[4];
    for (int r = 0; r < 4; r++) {
        /* unsized twice, then sized below and above the count: the same bytes */
        stats *s = r < 2 ? stats_create() : stats_create_sized(r == 2 ? 100 : 20000);
        char name[64];
        for (int k = 0; k < 5000; k++) {
            snprintf(name, sizeof name, "g%d.e%d", k % 7, k);
            stats_add_u64(s, name, (uint64_t)k, "count", "x");
        }
        assert_int_equal(stats_count(s), 5000);
        uint64_t v;
        assert_true(stats_get_u64(s, "g1.e4999", &v) && v == 4999);
        out[r] = render(s, stats_write_csv);
        assert_non_null(strstr(out[r], "name,value,unit\ng0.e0,0,count\ng1.e1,1,count\n"));
        cJSON *j = stats_to_json(s);
        char *js = cJSON_PrintUnformatted(j);
        size_t len = strlen(out[r]);
        out[r] = realloc(out[r], len + strlen(js) + 1);
        strcpy(out[r] + len, js);
        free(js);
        cJSON_Delete(j);
        stats_destroy(s);
    }
    for (int r = 1; r < 4; r++)
        assert_string_equal(out[0], out[r]);
    for (int r = 0; r < 4; r++)
        free(out[r]);
}

/* Names at the limits: 127 dots in 255 characters (every prefix a group, the
** prefix hashes of one pass all used), one character more refused, a thousand
** dots refused without overrunning anything; units and docs replaced and kept. */
static void test_long_names_and_meta(void **state)
{
    (void)state;
    stats *s = stats_create_sized(4);
    char name[1100];
    for (int k = 0; k < 255; k++)
        name[k] = k % 2 ? '.' : 'a';
    name[255] = '\0';
    assert_int_equal(strlen(name), 255);
    stats_set_u64(s, name, 7, "u", "d");
    uint64_t v = 0;
    assert_true(stats_get_u64(s, name, &v) && v == 7);
    /* every prefix is now a group, so as a value it is refused; longer names are invalid */
    name[253] = '\0';
    stats_set_u64(s, name, 1, NULL, NULL);
    assert_false(stats_get_u64(s, name, &v));
    name[253] = '.';
    char longer[1200];
    snprintf(longer, sizeof longer, "%s.b", name);
    stats_set_u64(s, longer, 1, NULL, NULL);
    assert_false(stats_get_u64(s, longer, &v));
    snprintf(longer, sizeof longer, "%sa", name);          /* 256 characters */
    stats_set_u64(s, longer, 1, NULL, NULL);
    assert_false(stats_get_u64(s, longer, &v));
    for (int k = 0; k < 1099; k++)
        name[k] = k % 2 ? '.' : 'b';
    name[1099] = '\0';
    stats_set_f64(s, name, 1, NULL, NULL);
    assert_int_equal(stats_count(s), 1);
    /* meta: a later set replaces unit and doc, an empty one keeps them */
    stats_set_f64(s, "m.x", 1.5, "s", "first doc");
    stats_set_f64(s, "m.x", 2.5, "ms", "second doc");
    stats_set_f64(s, "m.x", 3.5, "", "");
    stats_set_f64(s, "m.x", 4.5, "ms", "second doc");
    stats_set_str(s, "m.y", "text", "a string");
    stats_set_u64(s, "m.y", 3, "count", "now a number");
    char *csv = render(s, stats_write_csv);
    printf("  %s", strstr(csv, "m.x"));
    assert_non_null(strstr(csv, "m.x,4.5,ms\nm.y,3,count\n"));
    free(csv);
    stats_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_set_get),
        cmocka_unit_test(test_names),
        cmocka_unit_test(test_leaf_and_group),
        cmocka_unit_test(test_component),
        cmocka_unit_test(test_hist_edges),
        cmocka_unit_test(test_hist_errors),
        cmocka_unit_test(test_json_shape),
        cmocka_unit_test(test_csv_round_trip),
        cmocka_unit_test(test_table),
        cmocka_unit_test(test_long_names_and_meta),
        cmocka_unit_test(test_null_and_determinism),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
