/* FNV-1a, 64 bit (Fowler, Noll, Vo): the hash of the cache keys and the
 * digests that check a saved result against its inputs. Not cryptographic. */
#ifndef DYNACC_FNV_H
#define DYNACC_FNV_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The 64-bit offset basis: the value to start *h with. */
#define DYN_FNV1A_OFFSET 14695981039346656037ULL

/* Folds the n bytes at data into *h. */
void dyn_fnv1a(unsigned long long *h, const void *data, size_t n);

#ifdef __cplusplus
}
#endif

#endif
