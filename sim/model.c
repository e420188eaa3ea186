/*
** sim/model.c -- the shared parts of the model contract (see model.h).
*/
#include "sim/model.h"

bool sim_model_check(const sim_model *m, const void *params, char *err, size_t errlen)
{
    if (!m->section)
        return true;
    if (!cfg_section_check(m->section, params, err, errlen))
        return false;
    return !m->relations || m->relations(params, err, errlen);
}

double sim_model_stat(const stats *s, const char *name)
{
    double v = 0;
    return stats_get_f64(s, name, &v) ? v : 0;
}
