/*
** tests/test_opcodes.c -- the tables generated from the one opcode list
** (api/vx_opcodes.h, TRACE_REC_LIST): every opcode has an entry at its own
** number, with a name and the replay's slot kinds, and the letters the tables
** use are ones their readers know. Adding an opcode without what it needs
** fails here, not in a replay.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <string.h>
#include "traces/trace_format.h"

/* Numbers are stored in traces: a few fixed points catch a renumbering. */
static void test_numbering_is_stable(void **state)
{
    (void)state;
    assert_int_equal(VX_OP_NONE, 0);
    assert_int_equal(VX_OP_CREATE_CONTEXT, 1);
    assert_int_equal(VX_OP_SWAP_BUFFERS, 8);
    assert_int_equal(VX_OP_DRAW_VOLUME, 17);
    assert_int_equal(VX_OP_GET_LOOKUP_TABLE, 63);
    assert_int_equal(VX_OP_END_CAPTURE, 65);
    assert_true(VX_OP_COUNT >= 66);
    assert_int_equal(TRACE_REC_CONTEXT, 0x8000);
    assert_int_equal(TRACE_REC_SNAPSHOT, 0x8001);
    assert_int_equal(TRACE_REC_CARRY, 0x8002);
}

static void check_entry(uint32_t op, const trace_opinfo *e)
{
    assert_non_null(e);
    assert_int_equal(e->op, op);                /* at its own number: no hole, no duplicate */
    assert_non_null(e->name);
    assert_non_null(e->kinds);
    assert_true(strlen(e->kinds) <= 8);         /* vx_capture_args has eight integer slots */
    assert_int_equal(strspn(e->kinds, "eibfcgu-"), strlen(e->kinds));
    assert_string_equal(trace_op_name(op), e->name);
    assert_int_equal(trace_op_known(op), e->recorded);
    assert_int_equal(trace_op_draws(op), e->draws);
}

static void test_every_opcode_has_an_entry(void **state)
{
    (void)state;
    for (uint32_t op = 1; op < VX_OP_COUNT; op++) {
        const trace_opinfo *e = trace_op_info(op);
        check_entry(op, e);
        assert_memory_equal(e->name, "vx", 2);  /* the API function it records */
        if (e->dump) {
            /* Each letter takes the next integer or double slot. */
            int ni = 0, nd = 0;
            for (const char *p = e->dump; *p; p++) {
                assert_non_null(strchr("ieFd=", *p));
                if (*p == 'd')
                    nd++;
                else if (*p != '=')
                    ni++;
            }
            assert_true(ni <= 8 && nd <= 16);
            assert_true(e->recorded);
        }
    }
    for (uint32_t op = TRACE_REC_FIRST; op < TRACE_REC_END; op++) {
        const trace_opinfo *e = trace_op_info(op);
        check_entry(op, e);
        assert_memory_equal(e->name, "trace.", 6);
        assert_true(e->recorded);
        assert_false(e->draws);
    }
}

static void test_not_opcodes(void **state)
{
    (void)state;
    const uint32_t none[] = { VX_OP_NONE, VX_OP_COUNT, TRACE_REC_FIRST - 1, TRACE_REC_END, 999,
                              UINT32_MAX };
    for (size_t k = 0; k < sizeof none / sizeof none[0]; k++) {
        assert_null(trace_op_info(none[k]));
        assert_string_equal(trace_op_name(none[k]), "?");
        assert_false(trace_op_known(none[k]));
        assert_false(trace_op_draws(none[k]));
    }
    /* Calls the API does not report have an entry but no place in a trace. */
    assert_false(trace_op_known(VX_OP_CREATE_ERROR));
    assert_false(trace_op_known(VX_OP_BEGIN_CAPTURE));
    assert_string_equal(trace_op_name(VX_OP_CREATE_ERROR), "vxCreateError");
    assert_true(trace_op_draws(VX_OP_SWAP_BUFFERS));
    assert_true(trace_op_draws(VX_OP_DRAW_VOLUME));
    assert_false(trace_op_draws(VX_OP_ENABLE));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_numbering_is_stable),
        cmocka_unit_test(test_every_opcode_has_an_entry),
        cmocka_unit_test(test_not_opcodes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
