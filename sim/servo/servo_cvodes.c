/* CVODES reference integrator of the servo plant: BDF with the exact dense
 * Jacobian of the current mode, root functions on every mode boundary,
 * re-initialised at each controller sample (the held torque command and the
 * held load disturbance change there) and at each mode switch (the
 * right-hand side changes there). The right-hand side is the mode's affine
 * system A x + B u + c (+ E d) from the same augmented matrix as the fast
 * path's. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "servo_impl.h"


struct srv_cv {
  SUNContext ctx;
  void *mem;
  N_Vector y, atol;
  SUNMatrix J;
  SUNLinearSolver LS;
  srv_plant *p;
  int region[SRV_NELEM];
  double M[SRV_ZMAX * SRV_ZMAX];
  double u, d, t;  /* held torque command, held load disturbance (plant with nd = 1), time */
  int nroot;
  int root_elem[2 * SRV_NELEM];
  int root_hi[2 * SRV_NELEM];
  char msg[256];
};

static int rhs(sunrealtype t, N_Vector y, N_Vector yd, void *ud) {
  (void)t;
  srv_cv *cv = ud;
  int n = cv->p->n, w = cv->p->w, nd = cv->p->nd;
  const double *x = N_VGetArrayPointer(y);
  double *dx = N_VGetArrayPointer(yd);
  for (int i = 0; i < n; i++) {
    const double *row = cv->M + i * w;
    double s = row[n] * cv->u + row[n + 1];
    if (nd) s += row[n + 2] * cv->d;
    for (int j = 0; j < n; j++) s += row[j] * x[j];
    dx[i] = s;
  }
  return 0;
}

static int jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void *ud, N_Vector t1, N_Vector t2,
               N_Vector t3) {
  (void)t, (void)y, (void)fy, (void)t1, (void)t2, (void)t3;
  srv_cv *cv = ud;
  int n = cv->p->n, w = cv->p->w;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) SM_ELEMENT_D(J, i, j) = cv->M[i * w + j];
  return 0;
}

static int roots(sunrealtype t, N_Vector y, sunrealtype *g, void *ud) {
  (void)t;
  srv_cv *cv = ud;
  const double *x = N_VGetArrayPointer(y);
  for (int r = 0; r < cv->nroot; r++) {
    double lo, hi;
    int e = cv->root_elem[r];
    srv_elem_bounds(cv->p, e, &lo, &hi);
    g[r] = srv_elem_value(cv->p, e, x) - (cv->root_hi[r] ? hi : lo);
  }
  return 0;
}

/* CVODES would print its messages; the library never prints, so keep it. */
static void on_error(int code, const char *module, const char *function, char *msg, void *ud) {
  srv_cv *cv = ud;
  snprintf(cv->msg, sizeof cv->msg, "%s %s (%d): %s", module, function, code, msg);
}

/* Absolute tolerances per state: a position tolerance in load units, scaled
 * to each body by its ratio; speeds per millisecond; torque in N m. */
static void set_atol(srv_cv *cv, double atol) {
  const srv_plant *p = cv->p;
  double *a = N_VGetArrayPointer(cv->atol), scale[3];
  scale[p->nbody - 1] = 1.0;
  for (int i = p->ntrans - 1; i >= 0; i--) scale[p->trans[i].b1] = scale[p->trans[i].b2] / p->trans[i].a1;
  for (int b = 0; b < p->nbody; b++) {
    a[2 * b] = atol * scale[b];
    a[2 * b + 1] = atol * scale[b] * 1e3;
  }
  a[p->n - 1] = atol * 1e3;
}

static int setup(srv_cv *cv, const double *x0, double t0, double rtol, double atol, long max_steps) {
  int n = cv->p->n;
  if (SUNContext_Create(NULL, &cv->ctx)) return -1;
  cv->y = N_VNew_Serial(n, cv->ctx);
  cv->atol = N_VNew_Serial(n, cv->ctx);
  cv->J = SUNDenseMatrix(n, n, cv->ctx);
  if (!cv->y || !cv->atol || !cv->J) return -1;
  cv->LS = SUNLinSol_Dense(cv->y, cv->J, cv->ctx);
  cv->mem = CVodeCreate(CV_BDF, cv->ctx);
  if (!cv->LS || !cv->mem) return -1;
  memcpy(N_VGetArrayPointer(cv->y), x0, sizeof(double) * n);
  set_atol(cv, atol);
  if (CVodeInit(cv->mem, rhs, t0, cv->y) || CVodeSVtolerances(cv->mem, rtol, cv->atol) ||
      CVodeSetUserData(cv->mem, cv) || CVodeSetErrHandlerFn(cv->mem, on_error, cv) ||
      CVodeSetLinearSolver(cv->mem, cv->LS, cv->J) || CVodeSetJacFn(cv->mem, jac) ||
      CVodeSetMaxNumSteps(cv->mem, max_steps))
    return -1;
  if (cv->nroot > 0 && (CVodeRootInit(cv->mem, cv->nroot, roots) || CVodeSetNoInactiveRootWarn(cv->mem)))
    return -1;
  return 0;
}

int srv_cv_create(srv_cv **out, srv_plant *p, const double *x0, double t0, double rtol, double atol, long max_steps,
                  dyn_err *err) {
  srv_cv *cv = calloc(1, sizeof *cv);
  *out = NULL;
  if (!cv) return dyn_err_set(err, DYN_ENOMEM, "servo: out of memory for CVODES");
  cv->p = p;
  cv->t = t0;
  for (int e = 0; e < p->nelem; e++)
    if (p->can_switch[e])
      for (int hi = 0; hi < 2; hi++) {
        cv->root_elem[cv->nroot] = e;
        cv->root_hi[cv->nroot++] = hi;
      }
  if (setup(cv, x0, t0, rtol, atol, max_steps)) {
    int rc = dyn_err_set(err, DYN_ESOLVER, "servo: CVODES set-up failed%s%s", cv->msg[0] ? ": " : "", cv->msg);
    srv_cv_free(&cv);
    return rc;
  }
  *out = cv;
  return DYN_OK;
}

/* Applies the root crossings just returned: +1 up, -1 down, one region. */
static void switch_modes(srv_cv *cv, long *nswitch) {
  int info[2 * SRV_NELEM];
  CVodeGetRootInfo(cv->mem, info);
  for (int r = 0; r < cv->nroot; r++) {
    if (!info[r]) continue;
    int e = cv->root_elem[r], to = cv->region[e] + (info[r] > 0 ? 1 : -1);
    if (to < 0 || to > 2) continue;
    /* only the boundary of the current region counts */
    if ((cv->root_hi[r] && cv->region[e] + (info[r] > 0 ? 0 : -1) != 1) ||
        (!cv->root_hi[r] && cv->region[e] + (info[r] > 0 ? 1 : 0) != 1))
      continue;
    cv->region[e] = to;
    (*nswitch)++;
  }
}

/* What to try for a failed CVode call, by its return flag. */
static const char *cv_hint(int flag) {
  switch (flag) {
  case CV_TOO_MUCH_WORK:
    return "more internal steps than allowed in one speed-control step: raise cv_max_steps (sim_servo_opts) or "
           "loosen cv_rtol / cv_atol; check the axis for a very stiff or undamped mode (stiffness vs damping)";
  case CV_TOO_MUCH_ACC:
    return "the tolerances are tighter than double precision allows: raise cv_rtol / cv_atol";
  case CV_ERR_FAILURE:
  case CV_CONV_FAILURE:
    return "repeated error-test or Newton convergence failures: check the axis' stiffness and damping (stiffness "
           "far above what the step can resolve), or loosen cv_rtol";
  default:
    return "see the CVODES message";
  }
}

/* A failed CVode call as a dyn_err: the flag's name, the axis, the time,
 * CVODES' own message and a hint; DYN_ENOCONV when the integration did not
 * converge (too much work, accuracy, error or convergence failures), else
 * DYN_ESOLVER. */
static int cv_failure(const srv_cv *cv, int flag, double t, dyn_err *err) {
  int noconv = flag == CV_TOO_MUCH_WORK || flag == CV_TOO_MUCH_ACC || flag == CV_ERR_FAILURE ||
               flag == CV_CONV_FAILURE;
  char *name = CVodeGetReturnFlagName(flag); /* allocated by SUNDIALS */
  int rc = dyn_err_set(err, noconv ? DYN_ENOCONV : DYN_ESOLVER,
                       "servo: axis %s: CVODES %s (flag %d) at t=%.9g s%s%s; %s", sim_axis_names[cv->p->axis],
                       name ? name : "failure", flag, t, cv->msg[0] ? ": " : "", cv->msg, cv_hint(flag));
  free(name);
  return rc;
}

int srv_cv_step(srv_cv *cv, double *x, int *region, double u, double d, double h, long *nswitch, dyn_err *err) {
  int n = cv->p->n;
  double target = cv->t + h, tret = cv->t;
  memcpy(cv->region, region, sizeof cv->region);
  memcpy(N_VGetArrayPointer(cv->y), x, sizeof(double) * n);
  cv->u = u;
  cv->d = d;
  srv_system(cv->p, cv->region, cv->M);
  while (tret < target) {
    if (CVodeReInit(cv->mem, tret, cv->y) || CVodeSetStopTime(cv->mem, target))
      return dyn_err_set(err, DYN_ESOLVER, "servo: CVODES re-initialisation failed: %s", cv->msg);
    int flag = CVode(cv->mem, target, cv->y, &tret, CV_NORMAL);
    if (flag < 0) return cv_failure(cv, flag, tret, err);
    if (flag == CV_ROOT_RETURN) {
      switch_modes(cv, nswitch);
      srv_system(cv->p, cv->region, cv->M);
    } else {
      tret = target;
    }
  }
  cv->t = target;
  memcpy(x, N_VGetArrayPointer(cv->y), sizeof(double) * n);
  memcpy(region, cv->region, sizeof cv->region);
  return DYN_OK;
}

void srv_cv_free(srv_cv **cvp) {
  if (!cvp || !*cvp) return;
  srv_cv *cv = *cvp;
  if (cv->mem) CVodeFree(&cv->mem);
  if (cv->LS) SUNLinSolFree(cv->LS);
  if (cv->J) SUNMatDestroy(cv->J);
  if (cv->y) N_VDestroy(cv->y);
  if (cv->atol) N_VDestroy(cv->atol);
  if (cv->ctx) SUNContext_Free(&cv->ctx);
  free(cv);
  *cvp = NULL;
}
