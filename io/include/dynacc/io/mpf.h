/* The test piece as a SINUMERIK 840D part program (.mpf), the way a
 * five-axis CAM post-processor writes a finishing cut: G1 blocks within a
 * chord tolerance (dynacc/sim/planning/blocks.h), continuous-path mode G642
 * with CTOL / OTOL, SOFT or BRISK, FFWON or FFWOF; machine axes X Y Z A B
 * with inverse-time feed G93, or tool-tip positions with orientation vectors
 * A3 B3 C3 under TRAORI at the tool-tip feed G94. The format, every word it
 * writes and what the program assumes of the machine: docs/part-program.md. */
#ifndef DYNACC_IO_MPF_H
#define DYNACC_IO_MPF_H

#include <stdio.h>

#include "dynacc/sim/geometry/piece.h"
#include "dynacc/sim/planning/blocks.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IO_MPF_CLEARANCE_DEFAULT 10e-3 /* m */

typedef struct io_mpf_opts {
  int brisk;        /* 1: BRISK (no axis jerk limit); 0: SOFT (default) */
  int ffw;          /* 1: FFWON; 0: FFWOF (default) */
  double clearance; /* m, approach and retract along the tool axis, above the piece's top (default 10 mm) */
} io_mpf_opts;

void io_mpf_opts_init(io_mpf_opts *o);

/* Writes the program of the npass passes (pass[k]: the blocks of pass k of
 * the tool path of piece pc, built for machine m, all with the same
 * options) to out. Their interpolation decides the program's form (machine
 * axes with G93, or TRAORI), their tolerances are written as CTOL / OTOL. The feed is m's programmed feed, the
 * spindle speed its process.spindle_rpm. Returns DYN_OK; DYN_EINVAL (no
 * blocks, passes built with different options, a block whose tool tip does
 * not move, bad options); the inverse-
 * kinematics errors of the approach and retract points; DYN_EIO when the
 * stream reports an error. */
int io_mpf_write(FILE *out, const sim_machine *m, const sim_piece *pc, int npass, const sim_blocks *pass,
                 const io_mpf_opts *o, dyn_err *err);

/* ---- reading a part program (io/mpf_read.c) -------------------------------
 * The documented subset (docs/part-program.md, "Reading a program"): N, G0,
 * G1, G90, G91, G93, G94, F, X Y Z A B, TRAORI / TRAFOOF with A3 B3 C3,
 * ORIWKS, ORIVECT, ORIAXES, G64, G642 with CTOL / OTOL, SOFT, BRISK, FFWON, FFWOF,
 * M30, `;` comments. Words that do not change the motion (S, M3, M5, T, D,
 * G17, G71, G40, G500, G54) are accepted with a notice; anything else is
 * refused with FILE:LINE and the word. */

enum { IO_MPF_RAPID = 0, IO_MPF_LINEAR = 1 };
enum { IO_MPF_G64 = 64, IO_MPF_G642 = 642 };

typedef struct io_mpf_block {
  int line;              /* line of the block in the file (1-based) */
  long n;                /* its N number, -1 without one */
  int motion;            /* IO_MPF_RAPID (G0) or IO_MPF_LINEAR (G1) */
  double q[SIM_NAXES];   /* end position of the machine axes, m and rad (under TRAORI from the inverse kinematics) */
  sim_cl cl;             /* end pose: tool tip (m) and unit tool axis in the workpiece frame */
  int traori;            /* 1: under TRAORI (tip and orientation interpolated in the workpiece frame) */
  int oriaxes;           /* under TRAORI: 1 ORIAXES (the rotary axes linear), 0 ORIVECT (great circle) */
  int inverse_time;      /* 1: G93, feed is 1 / block time in 1/s; 0: G94, feed in m/s */
  double feed;           /* 1/s or m/s; 0 for G0 */
  int soft, ffw;         /* SOFT (else BRISK), FFWON (else FFWOF) */
  int cont;              /* IO_MPF_G64 or IO_MPF_G642 */
  double ctol, otol;     /* m and rad (G642; 0 where not programmed) */
} io_mpf_block;

typedef struct io_mpf_program {
  int n;                 /* motion blocks */
  io_mpf_block *b;
  int nnotice;           /* notices: words accepted that do not change the motion */
  char (*notice)[160];   /* "FILE:LINE: S6000: spindle speed, not simulated" */
} io_mpf_program;

/* Reads the part program at path for machine m (its kinematics for TRAORI
 * and the forward kinematics of every end pose, its travel for every
 * block). out is filled (free with io_mpf_program_free, also after
 * failure). Returns DYN_OK; DYN_EIO (cannot read); DYN_EPARSE (a word
 * outside the subset, a malformed number, no M30, no F before the first G1:
 * "FILE:LINE: WORD: message"); DYN_ERANGE (a feed of zero or less, a block
 * beyond travel, an orientation the machine cannot reach: the allowed range
 * in the message); DYN_ENOMEM. */
int io_mpf_read(const char *path, const sim_machine *m, io_mpf_program *out, dyn_err *err);
/* The same from text in memory; name stands for the file in messages. */
int io_mpf_read_text(const char *text, size_t len, const char *name, const sim_machine *m, io_mpf_program *out,
                     dyn_err *err);
void io_mpf_program_free(io_mpf_program *p);

/* ---- simulating a program (io/mpf_passes.c) -------------------------------
 * The blocks of a program read by io_mpf_read, as the passes of a piece's
 * tool path that the simulation plans (sim_run_opts.program;
 * docs/part-program.md, "Simulating a program"). A pass of the program is a
 * run of consecutive G1 blocks (after a G0, or the program's start); its cut
 * is the blocks whose end lies within IO_MPF_ON_PATH x program.chord_tol_mm
 * of the tool tip of one pass of the tool path, from the first such end (the
 * start of the cut, at rest) to the last: the approach before and the
 * retract after are not simulated. */

#define IO_MPF_ON_PATH 10      /* a block end within 10 x program.chord_tol_mm of the path is on it */
#define IO_MPF_MAX_NOTICES 8

typedef struct io_mpf_passes {
  int npass;                      /* the tool path's passes, each cut by one pass of the program */
  sim_blocks pass[SIM_MAX_SURF];  /* pass[k].b[0]: the start of the cut; then one block per G1 block, with u
                                     located on the pass, q and cl as programmed, feed, ctol, otol */
  int line0[SIM_MAX_SURF];        /* line of the block that ends at the start of pass k's cut */
  int line1[SIM_MAX_SURF];        /* line of its last block */
  int nblocks;                    /* G1 blocks cut in all passes */
  int soft;                       /* 1: SOFT, 0: BRISK (one for the whole cut) */
  int ffw;                        /* 1: FFWON, 0: FFWOF (one for the whole cut) */
  int interp;                     /* SIM_BLOCKS_* of every pass, or -1 when the passes are interpolated differently */
  int mode_line;                  /* line of the first cutting block (the modes' notices name it) */
  double feed;                    /* m/s, mean tool-tip speed of the cut: its length / its programmed time */
  double feed_min, feed_max;      /* m/s, the blocks' programmed tool-tip speeds */
  double max_dist;                /* m, the largest distance of a cut block's end from its pass */
  double allowed;                 /* m, the distance allowed (IO_MPF_ON_PATH x program.chord_tol_mm) */
  char name[1024];                /* the file, for messages */
  int nnotice;
  char notice[IO_MPF_MAX_NOTICES][240]; /* "FILE:LINE: WORD: what the simulation does with it" */
} io_mpf_passes;

/* The passes of program prog (read from the file `name`, for messages) on
 * tool path tp of machine m's piece (sim_toolpath_build). Refused with
 * DYN_EINVAL and "FILE:LINE: N...: message": a block under TRAORI (the
 * simulation plans machine-axis programs only); a pass of the program none
 * of whose block ends lies on a pass of the piece, or a block end off the
 * pass between its first and last one on it ("the tool tip is X mm from the
 * piece's pass P (allowed 0.05 mm): this program does not cut this piece");
 * passes out of the piece's order, more or fewer passes than the piece's, a
 * cut that does not start at the start of its pass or end at its end; a
 * block whose tool tip does not move; SOFT and BRISK, or FFWON and FFWOF,
 * mixed within the cut; a pass that changes between TRAORI and machine axes. out is filled (free with io_mpf_passes_free, also
 * after failure). DYN_ENOMEM; the path's errors. */
struct sim_toolpath; /* dynacc/sim/geometry/toolpath.h */
int io_mpf_passes_build(const io_mpf_program *prog, const char *name, const sim_machine *m,
                        const struct sim_toolpath *tp, io_mpf_passes *out, dyn_err *err);

/* Makes m cut as the program says: program.smoothing from SOFT / BRISK,
 * program.interpolation from TRAORI (when every pass is cut one way), every
 * axis' ffw 0 under FFWOF, process.feed the program's mean feed; a
 * notice in p for each that differs from m (and for FFWON on a machine
 * whose ffw is 0 on every axis). */
void io_mpf_passes_apply(io_mpf_passes *p, sim_machine *m);
void io_mpf_passes_free(io_mpf_passes *p);

#ifdef __cplusplus
}
#endif

#endif
