/* Model-version guard: every shipped case is simulated (S piece; the
 * default also as cone and circle) and a digest of its results is compared
 * with tests/data/model-digest.txt (format at the top of that file), which
 * holds the SIM_MODEL_VERSION it was made with. Results that change while
 * SIM_MODEL_VERSION stays the same fail here: the caches keyed by the model
 * version (sensitivity tables) would serve stale results, and the shipped
 * data sets and figures would no longer be what the model computes.
 *
 *   DYNACC_WRITE_DIGEST=1 build/tests/test_model_digest
 *
 * rewrites the file with the current results and model version (docs/model.md,
 * "Model digest"). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "testutil.h"

#include "dynacc/io/case.h"
#include "dynacc/sim/simulate.h"

#define DIGEST_FILE "tests/data/model-digest.txt"
#define REGEN "DYNACC_WRITE_DIGEST=1 build/tests/test_model_digest"

typedef struct digest_case {
  const char *file;  /* under cases/ */
  const char *piece; /* s, cone, circle */
  int kind;
} digest_case;

static const digest_case cases[] = {
    {"default.yaml", "s", SIM_PIECE_S},         {"default.yaml", "cone", SIM_PIECE_CONE},
    {"default.yaml", "circle", SIM_PIECE_CIRCLE}, {"default-ffw.yaml", "s", SIM_PIECE_S},
    {"machine-b.yaml", "s", SIM_PIECE_S},       {"machine-b-fast.yaml", "s", SIM_PIECE_S},
    {"machine-b-soft-a.yaml", "s", SIM_PIECE_S},
};
#define NCASES (int)(sizeof cases / sizeof cases[0])

static const char header[] =
    "# Model digest: tests/test_model_digest.c compares it with the results of the\n"
    "# shipped cases. Written by: DYNACC_WRITE_DIGEST=1 build/tests/test_model_digest\n"
    "# (docs/model.md, \"Model digest\"); do not edit by hand.\n"
    "#\n"
    "# Format: lines starting with '#' and empty lines are ignored; one line\n"
    "#   model_version VERSION\n"
    "# (the SIM_MODEL_VERSION of sim/include/dynacc/sim/simulate.h the digests were\n"
    "# made with), then one line per simulation\n"
    "#   CASE PIECE DIGEST\n"
    "# CASE a file under cases/, PIECE s, cone or circle (the case's own settings,\n"
    "# default run options: servo model, no noise), DIGEST 16 hex digits: FNV-1a\n"
    "# 64 over the bytes of the deviations (dev, every measuring point in order),\n"
    "# then the ideal-axes deviations (geom), then the cut time, each an IEEE\n"
    "# double in the machine's byte order (little endian on x86-64 and arm64).\n"
    "#\n"
    "# A digest of floating-point results is meaningful for one compiler and\n"
    "# floating-point setting: the build compiles with -ffp-contract=off (no fused\n"
    "# multiply-adds); another compiler, libm, -march with FMA or -ffast-math may\n"
    "# change the last bits without any change of the model.\n";

/* FNV-1a, 64 bit */
static void fnv(unsigned long long *h, const void *data, size_t n) {
  const unsigned char *p = data;
  for (size_t i = 0; i < n; i++) *h = (*h ^ p[i]) * 1099511628211ULL;
}

static void digest_of(const digest_case *c, char out[17]) {
  char rel[128];
  snprintf(rel, sizeof rel, "cases/%s", c->file);
  sim_machine m;
  dyn_err err;
  if (io_case_load_file(tu_src(rel), &m, &err)) fail_msg("%s: %s", rel, err.msg);
  sim_run_opts o;
  sim_run_opts_init(&o);
  o.piece = c->kind;
  sim_result r;
  if (sim_run(&m, &o, &r, &err)) fail_msg("%s, %s: %s", rel, c->piece, err.msg);
  unsigned long long h = 14695981039346656037ULL;
  fnv(&h, r.dev, (size_t)r.piece.npts * sizeof *r.dev);
  fnv(&h, r.geom, (size_t)r.piece.npts * sizeof *r.geom);
  fnv(&h, &r.cut_time, sizeof r.cut_time);
  snprintf(out, 17, "%016llx", h);
  sim_result_free(&r);
}

static void write_file(const char *path, char digest[][17]) {
  char tmp[4200];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  FILE *f = fopen(tmp, "w");
  if (!f) fail_msg("%s: cannot write", tmp);
  fputs(header, f);
  fprintf(f, "\nmodel_version %s\n\n", SIM_MODEL_VERSION);
  for (int i = 0; i < NCASES; i++) fprintf(f, "%s %s %s\n", cases[i].file, cases[i].piece, digest[i]);
  if (fclose(f) || rename(tmp, path)) fail_msg("%s: cannot write", path);
  printf("wrote %s (model version %s)\n", path, SIM_MODEL_VERSION);
}

static void test_model_digest(void **state) {
  (void)state;
  char digest[NCASES][17];
  for (int i = 0; i < NCASES; i++) digest_of(&cases[i], digest[i]);
  const char *path = tu_src(DIGEST_FILE);
  char path_copy[4096];
  snprintf(path_copy, sizeof path_copy, "%s", path);
  const char *w = getenv("DYNACC_WRITE_DIGEST");
  if (w && strcmp(w, "1") == 0) {
    write_file(path_copy, digest);
    return;
  }

  FILE *f = fopen(path_copy, "r");
  if (!f) fail_msg("%s: cannot read; write it with %s", DIGEST_FILE, REGEN);
  char line[512], version[128] = "";
  char stored[NCASES][17];
  int have[NCASES] = {0}, lineno = 0;
  while (fgets(line, sizeof line, f)) {
    lineno++;
    char a[128], b[128], c[128];
    if (line[0] == '#' || strspn(line, " \t\r\n") == strlen(line)) continue;
    int n = sscanf(line, "%127s %127s %127s", a, b, c);
    if (n == 2 && strcmp(a, "model_version") == 0) {
      snprintf(version, sizeof version, "%s", b);
      continue;
    }
    int k = -1;
    for (int i = 0; n == 3 && i < NCASES; i++)
      if (strcmp(cases[i].file, a) == 0 && strcmp(cases[i].piece, b) == 0) k = i;
    if (k < 0 || strlen(c) != 16) {
      fclose(f);
      fail_msg("%s:%d: not a digest line of this test (%s); regenerate the file: %s", DIGEST_FILE, lineno, a, REGEN);
    }
    snprintf(stored[k], 17, "%s", c);
    have[k] = 1;
  }
  fclose(f);

  if (strcmp(version, SIM_MODEL_VERSION) != 0)
    fail_msg("%s was made with model version \"%s\", the model is version \"%s\" (SIM_MODEL_VERSION): "
             "regenerate the digest file: %s",
             DIGEST_FILE, version, SIM_MODEL_VERSION, REGEN);
  char first[1024] = "";
  for (int i = 0; i < NCASES; i++) {
    char msg[1024] = "";
    if (!have[i])
      snprintf(msg, sizeof msg, "%s: no digest for %s, piece %s: regenerate the digest file: %s", DIGEST_FILE,
               cases[i].file, cases[i].piece, REGEN);
    else if (strcmp(stored[i], digest[i]) != 0)
      snprintf(msg, sizeof msg,
               "results of %s (piece %s) changed without a model version change: bump SIM_MODEL_VERSION "
               "(sim/include/dynacc/sim/simulate.h), regenerate every shipped data set and figure "
               "(cases/measured/machine-b-piece1.csv, docs/img/sensitivity-s.png and sensitivity-cone.png, the "
               "numbers quoted in the docs: docs/model.md \"Model digest\" says how), and regenerate the digest: %s",
               cases[i].file, cases[i].piece, REGEN);
    printf("%-18s %-6s %s%s\n", cases[i].file, cases[i].piece, digest[i],
           !have[i] ? " (not in the file)" : *msg ? " (differs from the stored digest)" : "");
    if (*msg && !*first) snprintf(first, sizeof first, "%s", msg);
  }
  if (*first) fail_msg("%s", first);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_model_digest),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
