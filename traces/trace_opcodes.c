/*
** traces/trace_opcodes.c -- the opcode tables, generated from the one list of
** API opcodes (api/vx_opcodes.h) and the recorder's records (TRACE_REC_LIST):
** names, whether a trace may hold an op, the replay's slot kinds, whether it
** draws, and the dump's layout. Nothing else in traces/ lists opcodes.
*/
#include <stddef.h>
#include "traces/trace_format.h"

#define TRACE_API_ENTRY(op, number, function, recorded, kinds, draws, dump) \
    [number] = { number, function, recorded, kinds, draws, dump },
static const trace_opinfo api_ops[VX_OP_COUNT] = {
    VX_OPCODE_LIST(TRACE_API_ENTRY)
};
#undef TRACE_API_ENTRY

/* A trace may hold every recorder record; none draws; each has its own printer. */
#define TRACE_REC_ENTRY(rec, number, name, kinds) \
    [number - TRACE_REC_FIRST] = { number, name, true, kinds, false, NULL },
static const trace_opinfo rec_ops[TRACE_REC_END - TRACE_REC_FIRST] = {
    TRACE_REC_LIST(TRACE_REC_ENTRY)
};
#undef TRACE_REC_ENTRY

const trace_opinfo *trace_op_info(uint32_t op)
{
    /* VX_OP_NONE and any hole in a list have no name: not an opcode. */
    const trace_opinfo *e = op < VX_OP_COUNT ? &api_ops[op]
                          : op >= TRACE_REC_FIRST && op < TRACE_REC_END ? &rec_ops[op - TRACE_REC_FIRST]
                          : NULL;
    return e && e->name ? e : NULL;
}

const char *trace_op_name(uint32_t op)
{
    const trace_opinfo *e = trace_op_info(op);
    return e ? e->name : "?";
}

bool trace_op_known(uint32_t op)
{
    const trace_opinfo *e = trace_op_info(op);
    return e && e->recorded;
}

bool trace_op_draws(uint32_t op)
{
    const trace_opinfo *e = trace_op_info(op);
    return e && e->draws;
}
