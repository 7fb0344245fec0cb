/* cosim_direct.h - the direct path between cosim's compiled loop (src/cosim/run/_fastloop.c) and cosim's own
 * native FMI 2.0 units (template.c), defined once: codegen.py writes this file into every generated model.c,
 * and _fastloop.c includes it. Python never mirrors it (it passes the filled struct on as an opaque buffer of
 * cosim_direct_size() bytes).
 *
 * A generated unit exports COSIM_DIRECT_SYMBOL (cosim_direct_fn). The compiled loop calls it once per block of
 * Reals it moves (a get or a set of n value references): the unit checks, as fmi2GetReal / fmi2SetReal would on
 * every call, that each value reference is one of its Reals and, for a set, an input or tunable parameter
 * (settable in every phase); it fills the struct and the block's Real indices and output groups. From then on
 * the loop moves the block's values itself, with fmi2GetReal's and fmi2SetReal's operations (cs_get_reals,
 * cs_set_reals): a get computes the output groups it reads that are not valid (update: any phase; in
 * initialization every group, as the FMI call does) and copies the Reals; a set in stepping compares each value's
 * bits with the Real's, writes it and invalidates the groups reading a changed one. A set outside stepping (its
 * effect depends on the phase) and every block the unit refused take the FMI call. Everything that can fail while
 * stepping still fails the same way: update returns the FMI status that fmi2GetReal would return.
 */
#ifndef COSIM_DIRECT_H
#define COSIM_DIRECT_H

#include <stddef.h>
#include <stdint.h>

#define COSIM_DIRECT_SYMBOL "cosim_direct_v1"
#define COSIM_DIRECT_VERSION 1

typedef struct {
    int64_t version;              /* COSIM_DIRECT_VERSION */
    double *r;                    /* the instance's Reals, Real k at r[k] (value reference k + 1) */
    int *valid;                   /* the instance's bit mask of valid output groups */
    const int *phase;             /* the instance's phase; a set goes direct only while *phase == stepping */
    int64_t stepping;
    const signed char *reads;     /* per Real: the output groups that read it (a change invalidates them) */
    int (*update)(void *model, int need);   /* compute the groups need where not valid; an fmi2Status */
    void *model;
} cosim_direct;

/* fill *out (size bytes: sizeof(cosim_direct)) for the block vr[0..n-1] of instance c, a set if for_set, with
   index[i] the Real of vr[i] and *need the output groups a get reads; 0 done, else the block takes the FMI call */
typedef int (*cosim_direct_fn)(void *c, cosim_direct *out, size_t size, int for_set, const unsigned int *vr,
                               size_t n, int64_t *index, int64_t *need);

#endif
