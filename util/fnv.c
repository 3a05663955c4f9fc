/* FNV-1a, 64 bit (dynacc/util/fnv.h). */
#include "dynacc/util/fnv.h"

void dyn_fnv1a(unsigned long long *h, const void *data, size_t n) {
  const unsigned char *p = data;
  for (size_t i = 0; i < n; i++) *h = (*h ^ p[i]) * 1099511628211ULL;
}
