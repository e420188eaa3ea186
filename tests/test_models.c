/*
** test_models -- the model contract (sim/model.h) as the machine uses it: the
** section table is constant and safe to share between threads, every model of the
** machine's table is complete, every section has exactly one owner, and each
** relation between keys is refused with a message naming "section.key".
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <pthread.h>
#include <cmocka.h>
#include <cjson/cJSON.h>
#include "api/vx_backend.h"
#include "driver/vis48xp/driver.h"
#include "driver/vis48xp/machine.h"
#include "driver/vis48xp/report.h"

/* ------------------------------------------------------------ the tables */

static void test_section_table_is_constant(void **state)
{
    (void)state;
    size_t n1 = 0, n2 = 0;
    const cfg_section *const *a = drv_machine_sections(&n1);
    const cfg_section *const *b = drv_machine_sections(&n2);
    assert_ptr_equal(a, b);
    assert_int_equal(n1, n2);
    assert_int_equal(n1, 13);
    assert_ptr_equal(drv_machine_sections(NULL), a);
    assert_string_equal(a[0]->name, "bus");
    assert_string_equal(a[n1 - 1]->name, "run");
    for (size_t i = 0; i < n1; i++)
        assert_non_null(a[i]);
}

static size_t section_owners(const cfg_section *sec)
{
    size_t n, owners = 0;
    const drv_model_slot *slot = drv_machine_models(&n);
    for (size_t i = 0; i < n; i++)
        owners += slot[i].model->section == sec;
    return owners;
}

static void test_every_model_is_complete(void **state)
{
    (void)state;
    size_t n, ns, reporting = 0;
    const drv_model_slot *slot = drv_machine_models(&n);
    const cfg_section *const *secs = drv_machine_sections(&ns);
    int rank_seen[16] = { 0 };
    for (size_t i = 0; i < n; i++) {
        const sim_model *m = slot[i].model;
        assert_non_null(m);
        assert_non_null(m->name);
        assert_true(strlen(m->name) > 0);
        /* A model owns its section, named after it; only the geometry path has
        ** none, its stages own theirs. */
        if (m->section)
            assert_string_equal(m->section->name, m->name);
        else
            assert_string_equal(m->name, "geom");
        /* A part that exists at run time has the whole contract and a rank. */
        if (slot[i].instance != DRV_NO_INSTANCE) {
            assert_non_null(m->reset);
            assert_non_null(m->report);
            assert_non_null(m->utilization);
            assert_true(slot[i].rank >= 1 && slot[i].rank < 16);
            assert_int_equal(rank_seen[slot[i].rank]++, 0);
            reporting++;
        } else {
            assert_null(m->reset);
            assert_null(m->report);
            assert_null(m->utilization);
            assert_int_equal(slot[i].rank, 0);
        }
        /* Its section is the machine's, once. */
        if (m->section) {
            size_t found = 0;
            for (size_t j = 0; j < ns; j++)
                found += secs[j] == m->section;
            assert_int_equal(found, 1);
        }
        for (size_t j = 0; j < i; j++)
            assert_string_not_equal(slot[j].model->name, m->name);
    }
    for (size_t j = 0; j < ns; j++) {
        if (section_owners(secs[j]) != 1)
            fail_msg("section [%s] has %zu owners in the model table", secs[j]->name,
                     section_owners(secs[j]));
    }
    /* Ranks run 1..reporting without a gap. */
    for (size_t r = 1; r <= reporting; r++)
        assert_int_equal(rank_seen[r], 1);
    printf("  %zu models, %zu with an instance, %zu sections\n", n, reporting, ns);
}

/* The report and the bottleneck cope with a part not created yet: before the first
** volume draw there are no texture chips. */
static void test_models_report_before_the_first_draw(void **state)
{
    (void)state;
    char err[256];
    vx_backend *b = drv_backend_create(NULL, NULL, 16, 16, NULL, err, sizeof err);
    assert_non_null(b);
    drv_machine *m = drv_backend_machine(b);
    assert_null(m->tex);
    assert_non_null(m->stream);
    size_t n;
    const drv_model_slot *slot = drv_machine_models(&n);
    stats *s = stats_create();
    for (size_t i = 0; i < n; i++)
        if (slot[i].model->report)
            slot[i].model->report(drv_machine_instance(m, &slot[i]), s, 0, 0);
    double v = -1;
    assert_true(stats_get_f64(s, "texchip.busy_frac_max", &v));
    assert_true(v == 0);
    char buf[192];
    double busy = -1;
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, &busy), "none (idle)");
    assert_true(busy == 0);
    drv_machine_reset(m, 0);
    stats_destroy(s);
    b->ops->destroy(b);
}

/* ------------------------------------------------- contexts on two threads */

typedef struct made {
    char *json;                     /* the effective configuration of the machine made */
    char  err[256];
} made;

static void *make_backend(void *arg)
{
    made *out = arg;
    const char *set[] = { "volchip.chipsets=2", NULL };
    vx_backend *b = drv_backend_create(NULL, NULL, 32, 32, set, out->err, sizeof out->err);
    if (!b)
        return NULL;
    cJSON *j = cfg_to_json(drv_backend_machine(b)->cfg);
    out->json = cJSON_PrintUnformatted(j);
    cJSON_Delete(j);
    b->ops->destroy(b);
    return NULL;
}

static void test_two_threads_make_identical_machines(void **state)
{
    (void)state;
    for (int round = 0; round < 8; round++) {
        made a = { NULL, "" }, b = { NULL, "" };
        pthread_t ta, tb;
        assert_int_equal(pthread_create(&ta, NULL, make_backend, &a), 0);
        assert_int_equal(pthread_create(&tb, NULL, make_backend, &b), 0);
        pthread_join(ta, NULL);
        pthread_join(tb, NULL);
        if (!a.json || !b.json)
            fail_msg("a backend was not made: %s %s", a.err, b.err);
        assert_string_equal(a.json, b.json);
        assert_non_null(strstr(a.json, "\"chipsets\":2"));
        cJSON_free(a.json);
        cJSON_free(b.json);
    }
}

/* ------------------------------------------------- relations between keys */

/* Building the machine with `set` fails, naming name1 (and name2, if given). */
static void expect_refused(const char *set, const char *name1, const char *name2)
{
    char err[512] = "";
    const char *settings[] = { set, NULL };
    cfg *c = drv_machine_config(NULL, NULL, settings, err, sizeof err);
    if (!c)
        fail_msg("%s: refused by the loader already: %s", set, err);
    assert_null(drv_machine_create(c, err, sizeof err));
    printf("  %s: %s\n", set, err);
    if (!strstr(err, name1) || (name2 && !strstr(err, name2)))
        fail_msg("\"%s\" does not name %s %s", err, name1, name2 ? name2 : "");
}

static void test_relations_are_refused(void **state)
{
    (void)state;
    /* The bus: sizes are whole words, pages and tenures whole bursts. */
    expect_refused("bus.width=12", "bus.width", NULL);
    expect_refused("bus.dma_burst_bytes=66", "bus.dma_burst_bytes", NULL);
    expect_refused("bus.pio_write_bytes=6", "bus.pio_write_bytes", NULL);
    expect_refused("bus.pio_read_bytes=2", "bus.pio_read_bytes", NULL);
    expect_refused("bus.page_bytes=4000", "bus.page_bytes", "bus.dma_burst_bytes");
    expect_refused("bus.dma_tenure_bytes=100", "bus.dma_tenure_bytes", "bus.dma_burst_bytes");
    expect_refused("bus.pio_tenure_bytes=24", "bus.pio_tenure_bytes", "bus.pio_write_bytes");
    /* The texture chips: at most one copy per chip, whole-byte ports. */
    expect_refused("texchip.copies=3", "texchip.copies", "texchip.chips");
    expect_refused("texchip.width=12", "texchip.width", NULL);
    /* The LUT memory: a power of two of entries. */
    expect_refused("lutmem.entries=100000", "lutmem.entries", NULL);
    /* Each relation alone: a model without relations passes the shared check. */
    gsc_params gp;
    gsc_params_default(&gp);
    char err[256];
    assert_true(sim_model_check(&gsc_model, &gp, err, sizeof err));
    assert_true(sim_model_check(&geom_model, NULL, err, sizeof err));     /* no section */
    assert_false(sim_model_check(&volchip_model, NULL, err, sizeof err));
    assert_non_null(strstr(err, "volchip"));
}

/* A range the table declares is checked by the shared function, not by hand. */
static void test_ranges_come_from_the_tables(void **state)
{
    (void)state;
    char err[256];
    texchip_params tp;
    texchip_params_default(&tp);
    tp.ram_bytes = 1000;
    assert_false(texchip_params_check(&tp, err, sizeof err));
    assert_non_null(strstr(err, "texchip.ram"));
    volchip_params vp;
    volchip_params_default(&vp);
    vp.samples_per_clock = 0;
    assert_false(volchip_params_check(&vp, err, sizeof err));
    assert_non_null(strstr(err, "volchip.samples_per_clock"));
    lutmem_params lp;
    lutmem_params_default(&lp);
    lp.lookups_per_clock = 0;
    assert_false(lutmem_params_check(&lp, err, sizeof err));
    assert_non_null(strstr(err, "lutmem.lookups_per_clock"));
    assert_false(lutmem_params_check(NULL, err, sizeof err));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_section_table_is_constant),
        cmocka_unit_test(test_every_model_is_complete),
        cmocka_unit_test(test_models_report_before_the_first_draw),
        cmocka_unit_test(test_two_threads_make_identical_machines),
        cmocka_unit_test(test_relations_are_refused),
        cmocka_unit_test(test_ranges_come_from_the_tables),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
