/* Part-program blocks: a tool path cut into straight G1 blocks within a
 * chord tolerance, the way a CAM post-processor writes a five-axis finishing
 * pass (docs/part-program.md). Two interpolations, as the control does them:
 *   SIM_BLOCKS_AXES    machine axes X Y Z A B move linearly between block
 *                      ends (G1 without a transformation): the tool tip runs
 *                      on the forward kinematics of the interpolated axes,
 *                      a curve in the workpiece frame;
 *   SIM_BLOCKS_TRAORI  the tool tip moves on the straight line between block
 *                      ends in the workpiece frame and the tool axis turns
 *                      on the great circle between the two orientations
 *                      (TRAORI with ORIVECT);
 *   SIM_BLOCKS_TRAORI_AXES  the tool tip on that line, the rotary axes A, B
 *                      linear between the block ends' and the tool axis
 *                      theirs (TRAORI with ORIAXES).
 * A block is accepted when every interpolated point of it is within `tol` of
 * the path's tool-tip curve and its tool axis within `otol` of the path's at
 * the nearest point; blocks are as long as that allows (and max_len). */
#ifndef DYNACC_SIM_PLANNING_BLOCKS_H
#define DYNACC_SIM_PLANNING_BLOCKS_H

#include "dynacc/sim/geometry/path.h"
#include "dynacc/sim/machine.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { SIM_BLOCKS_AXES = 0, SIM_BLOCKS_TRAORI = 1, SIM_BLOCKS_TRAORI_AXES = 2 };

#define SIM_BLOCKS_TOL_DEFAULT 5e-6      /* m: 0.005 mm, a typical finishing chord tolerance */
#define SIM_BLOCKS_OTOL_DEFAULT 8.7266e-4 /* rad: 0.05 deg */
#define SIM_BLOCKS_MAX_LEN_DEFAULT 10e-3 /* m */

typedef struct sim_blocks_opts {
  int interp;     /* SIM_BLOCKS_AXES (default), SIM_BLOCKS_TRAORI or SIM_BLOCKS_TRAORI_AXES */
  double tol;     /* m, tool-tip chord tolerance, > 0 */
  double otol;    /* rad, tool-axis tolerance, > 0 */
  double max_len; /* m, longest tool-tip chord of a block, > 0 */
} sim_blocks_opts;

void sim_blocks_opts_init(sim_blocks_opts *o);

typedef struct sim_block {
  double u;              /* path parameter of the block's end point */
  sim_cl cl;             /* cutter location there (workpiece frame, m; unit axis) */
  double q[SIM_NAXES];   /* machine axes there (m, rad), continuous along the pass */
  double dev;            /* m, largest tool-tip deviation found inside the block that ends here */
  double odev;           /* rad, largest tool-axis deviation found inside it */
  double feed;           /* m/s, programmed tool-tip speed along the chord of the block that ends
                            here; 0: the machine's programmed feed (the builder's blocks) */
  double ctol, otol;     /* m, rad: G642 at the transition after this block, rounding within the
                            contour and orientation tolerances (CTOL, OTOL); 0, 0: G64, none */
} sim_block;

/* b[0] is the start of the pass (dev 0); block k runs from b[k-1] to b[k]. */
typedef struct sim_blocks {
  int n;
  sim_block *b;
  sim_blocks_opts opts;  /* the interpolation and tolerances the blocks were built with */
} sim_blocks;

/* Cuts path p into blocks for machine m (its inverse kinematics, with
 * continuity, and its travel). o NULL: defaults. out is filled (free with
 * sim_blocks_free, also after failure). Returns DYN_OK; DYN_EINVAL (bad
 * options, empty path); the inverse-kinematics errors (DYN_ETRAVEL,
 * DYN_ESINGULAR) with the tool-tip position; DYN_ESOLVER when a block
 * shorter than 1e-9 of the path cannot meet the tolerances; DYN_ENOMEM. */
int sim_blocks_build(const sim_machine *m, const sim_path *p, const sim_blocks_opts *o, sim_blocks *out,
                     dyn_err *err);
void sim_blocks_free(sim_blocks *b);

/* The pose at fraction s of the block from a to b as the control
 * interpolates it (interp: SIM_BLOCKS_AXES, SIM_BLOCKS_TRAORI or
 * SIM_BLOCKS_TRAORI_AXES): *tip (m) and the unit *axis. s outside 0 .. 1
 * extends the block: its line, under TRAORI the great circle of its
 * orientations, under ORIAXES the rotary axes' lines. */
void sim_blocks_pose(const sim_machine *m, int interp, const sim_block *a, const sim_block *b, double s,
                     sim_vec3 *tip, sim_vec3 *axis);

/* The deviation of one block from a to b of path p, checked on `nchk`
 * interpolated points against the path sampled at `nref` + 1 points (the
 * builder uses 16 and 24; nref at most 1024): *dev (m) and *odev (rad). For tests and for the
 * check of a written program. */
void sim_blocks_deviation(const sim_machine *m, const sim_path *p, int interp, const sim_block *a,
                          const sim_block *b, int nchk, int nref, double *dev, double *odev);

/* Locates the blocks of a part program on pass p (docs/part-program.md,
 * "Simulating a program"): sets each block's u to the path parameter of the
 * point of p's tool-tip curve nearest to the block's tool tip (cl.tip),
 * searching forward from the u of the last block located within max_dist
 * (b[0] from p->u0), so that u never decreases over those blocks. A block
 * farther than max_dist gets the nearest point after that u but does not
 * move the search. The search: p's tool tip sampled at 4096 intervals of u;
 * the first stretch of that polyline after the search start within
 * max_dist (plus the polyline's own chord error) of the tip, else the whole
 * rest; its nearest segment; then golden-section search of |tip(u) - x|^2
 * on the segment and its two neighbours, to the resolution of u.
 * *bad (may be NULL): the first block farther than max_dist, -1 for none.
 * *dist (may be NULL): that block's distance (m), or with *bad -1 the
 * largest distance of all blocks. Returns DYN_OK (also with a block off the
 * curve: see *bad); DYN_EINVAL (empty path or blocks, max_dist not
 * positive); the path's status when it cannot be evaluated; DYN_ENOMEM. */
int sim_blocks_locate(const sim_path *p, sim_blocks *b, double max_dist, int *bad, double *dist, dyn_err *err);

#ifdef __cplusplus
}
#endif

#endif
