/* CLAE onboard core: one robot's fixed-size state and the full 100 Hz step.
 *
 * clae_step: observation assembly -> x = F(o) -> l = E(x) -> every action_repeat-th step
 * the steering observation [behavior head, l_S, last params in unit coordinates] and the
 * actor's edit params (held for the steps in between) -> x' (edit, splice) -> u = G(x').
 * A non-finite steering output (or edited activation) falls back to the unedited x; a
 * non-finite or out-of-range self state or goal (clae_self_range) or a non-finite action
 * turns the motors off (actions -1) and raises a flag for the caller's watchdog; an
 * out-of-range v* refuses the velocity actor's decision (CLAE_FLAG_V_REF_RANGE).
 */
#ifndef CLAE_ROBOT_H
#define CLAE_ROBOT_H

#include <stdint.h>

#include "clae_base.h"
#include "clae_behavior.h"
#include "clae_edit.h"
#include "clae_model.h"
#include "clae_obs.h"
#include "clae_steer.h"

typedef struct {
  clae_neighbor_table_t neighbors;
  float params[CLAE_MAX_PARAMS]; /* the actor's last params, clamped (non-finite: identity);
                                    what its next observation shows (identity after a reset) */
  float held[CLAE_MAX_PARAMS];   /* the actor's last params as it gave them, edited with
                                    until it acts again (identity after a reset) */
  uint32_t tick;                 /* steered steps since the reset: the actor acts when
                                    tick % action_repeat == 0 */
} clae_robot_t;

/* Working memory of one step; one instance serves any number of robots in turn. */
typedef struct {
  clae_base_scratch_t base;
  clae_edit_scratch_t edit;
  clae_steer_scratch_t steer;
  float latents[CLAE_MAX_D_SAE];
  float steer_obs[CLAE_MAX_STEER_OBS];
} clae_scratch_t;

typedef struct {
  float obs[CLAE_OBS_DIM];
  float fused[CLAE_MAX_FUSED];         /* x = F(o) */
  float edited[CLAE_MAX_FUSED];        /* x' (= x when not edited) */
  float selected[CLAE_MAX_LATENTS];    /* E(x)[S] of the unedited x */
  float params[CLAE_MAX_PARAMS];       /* the edit params of this step: the actor's output,
                                          this step's or held from its last one */
  float actions[CLAE_ACTION_DIM];      /* thrust actions in [-1, 1] */
  uint32_t flags;                      /* CLAE_FLAG_* */
  int32_t neighbors;                   /* fresh neighbours used (0..2) */
  int32_t edit_applied;                /* 1 if x' came from an edit */
  int32_t steered;                     /* 1 if the steering policy (actor) ran this step */
} clae_output_t;

/* Empty neighbour table (timeout 0: default), identity params. */
void clae_robot_init(clae_robot_t *r, const clae_model_t *m, uint32_t neighbor_timeout_ms);

/* A new episode: identity params, the actor acts at the next steered step (the neighbour
 * table is kept). */
void clae_robot_reset_params(clae_robot_t *r, const clae_model_t *m);

/* One step; returns out->flags. With steer, the actor runs at the first steered step after
 * a reset and then every action_repeat-th step (ClosedLoopMethod's tick), its params held
 * in between; the behavior head (and its flags: few teammates, camera count / invalid) is
 * evaluated on those steps only. cameras may be NULL (no cameras: the camera head reads
 * CLAE_CAMERA_EMPTY). steer = 0 runs the unedited base policy (and resets the params memory
 * and the tick). Call clae_model_check once before the first step. */
uint32_t clae_step(const clae_model_t *m, clae_robot_t *r, const clae_self_state_t *self,
                   const clae_targets_t *targets, const clae_obstacles_t *obstacles,
                   const clae_cameras_t *cameras, uint32_t now_ms, int steer,
                   clae_scratch_t *w, clae_output_t *out);

/* Normalized motor force of an action: (clip(a, -1, 1) + 1) / 2; 0 if not finite. */
float clae_action_to_force(float action);

#endif
