/* The cache key of a sensitivity table: a hash of everything the table
 * depends on (the machine's simulation parameters by their stage tags, the
 * measuring plan, the options, the model). */
#include <stdio.h>
#include <string.h>

#include "dynacc/sim/simulate.h"
#include "dynacc/sim/studies/sensitivity.h"
#include "dynacc/util/fnv.h"
#include "dynacc/version.h"

static void hash_double(unsigned long long *h, double v) { dyn_fnv1a(h, &v, sizeof v); }

/* Every parameter a simulation's result depends on (a stage tag of
 * SIM_STAGES_SIMULATION): not the recorded-only or evaluation-only ones. */
static void hash_machine(unsigned long long *h, const sim_machine *m) {
  for (const sim_param_desc *p = sim_param_table; p->name; p++) {
    if (!(p->stages & SIM_STAGES_SIMULATION)) continue;
    dyn_fnv1a(h, p->name, strlen(p->name));
    if (p->type == SIM_PT_STRING) {
      const char *s = (const char *)m + p->offset;
      dyn_fnv1a(h, s, strlen(s));
      continue;
    }
    int per_axis = sim_param_is_axis(p);
    for (int a = 0; a < (per_axis ? SIM_NAXES : 1); a++)
      if (sim_param_applies(p, a)) hash_double(h, sim_param_get(m, p, a));
  }
}

/* The measuring plan stands for the curve data (a changed curve file with
 * the same name changes the key). */
static void hash_plan(unsigned long long *h, const sim_machine *m, int piece) {
  sim_piece pc;
  dyn_err err;
  if (sim_piece_build(m, piece, &pc, &err) == DYN_OK)
    for (int i = 0; i < pc.npts; i++) {
      hash_double(h, pc.pts[i].p.x), hash_double(h, pc.pts[i].p.y), hash_double(h, pc.pts[i].p.z);
      hash_double(h, pc.pts[i].n.x), hash_double(h, pc.pts[i].n.y), hash_double(h, pc.pts[i].n.z);
    }
  sim_piece_free(&pc);
}

void sim_sens_key(const sim_machine *m, const sim_sens_opts *o, char key[17]) {
  unsigned long long h = DYN_FNV1A_OFFSET;
  dyn_fnv1a(&h, SIM_MODEL_VERSION, strlen(SIM_MODEL_VERSION));
  dyn_fnv1a(&h, DYNACC_VERSION, strlen(DYNACC_VERSION));
  hash_machine(&h, m);
  hash_plan(&h, m, o->piece);
  double opts[] = {o->piece, o->kv_change, o->vel_loop, o->accel_change, o->jerk_change, o->backlash,
                   o->affected_rel, o->affected_floor};
  for (size_t i = 0; i < sizeof opts / sizeof opts[0]; i++) hash_double(&h, opts[i]);
  snprintf(key, 17, "%016llx", h);
}
