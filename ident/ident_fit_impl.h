/* The fit of an identification (internal, ident/ident_fit.c): the unknowns
 * the data fit, and the lack-of-fit test with its consequences
 * (docs/identify.md sec. 3 and 8a). */
#ifndef IDENT_FIT_IMPL_H
#define IDENT_FIT_IMPL_H

#include "dynacc/ident/identify.h"

/* The identifiable flag of estimate e of u from its std and undetermined
 * flag (docs/identify.md sec. 8; prior_dominated is judged later), set
 * again wherever the std changes. */
int ident_std_identifiable(const ident_estimate *e, const ident_unknown *u, const ident_opts *o);

/* tr((J'J + P)^-1 J'J) at x: J the whitened data Jacobian at the model's
 * sigma, P the prior rows; from the cached Jacobian at x. Returns DYN_OK,
 * DYN_ENOMEM, DYN_EINTERNAL (not positive definite) or a simulation's status. */
int ident_effective_unknowns(ident_model *mod, const double *x, double *peff);

/* After the solve of the model's (kept) unknowns at x with the estimates in
 * r: r->effective_unknowns, the lack-of-fit test r->fit; when flagged the
 * stds inflated (r->std_inflation) and, unless o->no_suspects, the unknowns
 * of the machine outside full (the set before screening) whose columns best
 * explain the residual (r->suspect). Returns DYN_OK or an error. */
int ident_fit_check(ident_model *mod, const ident_opts *o, const ident_set *full, const double *x, ident_result *r,
                    dyn_err *err);

#endif
