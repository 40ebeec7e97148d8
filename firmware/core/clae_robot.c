/* CLAE onboard core: the per-robot step (the closed loop of clae_sdk/steering/methods.py,
 * ClosedLoopMethod, for one robot). */
#include "clae_robot.h"

#include <math.h>
#include <string.h>

#include "clae_math.h"
#include "clae_sae.h"

void clae_robot_reset_params(clae_robot_t *r, const clae_model_t *m) {
  memset(r->params, 0, sizeof r->params);
  if (m->steer) {
    memcpy(r->params, m->steer->identity, sizeof(float) * m->steer->num_params);
  }
  memcpy(r->held, r->params, sizeof r->held);
  r->tick = 0;
}

void clae_robot_init(clae_robot_t *r, const clae_model_t *m, uint32_t neighbor_timeout_ms) {
  clae_neighbors_init(&r->neighbors, neighbor_timeout_ms);
  clae_robot_reset_params(r, m);
}

static void motors_off(float *actions) {
  for (int i = 0; i < CLAE_ACTION_DIM; ++i) {
    actions[i] = -1.0f;
  }
}

/* The actor's params from the steering observation [head, l_S, unit(last params)]: into
 * r->held, and r->params as the next observation shows them (clamped, or the identity
 * when not finite: SteeringObservation.next_params). */
static void run_actor(const clae_model_t *m, clae_robot_t *r, const clae_head_input_t *in,
                      clae_scratch_t *w, clae_output_t *out) {
  const clae_steer_model_t *s = m->steer;
  float *obs = w->steer_obs;
  clae_behavior_head(s->behavior, in, obs, &out->flags);
  for (int i = 0; i < s->num_latents; ++i) {
    obs[s->head_dim + i] = out->selected[i];
  }
  clae_steer_unit(s, r->params, obs + s->head_dim + s->num_latents);
  clae_steer_act(s, obs, r->held, &w->steer);
  if (clae_all_finite(r->held, s->num_params)) {
    clae_edit_clamp(s, r->held, r->params);
  } else {
    memcpy(r->params, s->identity, sizeof(float) * s->num_params);
  }
  out->steered = 1;
}

/* The edit flown: the held params faded toward the identity near a cylinder
 * (clae_sdk/steering/fade.py), or the held params themselves without a fade. */
static const float *faded_params(const clae_steer_model_t *s, const clae_robot_t *r,
                                 const float *obs, float *faded) {
  if (s->fade_near == 0.0f && s->fade_far == 0.0f) {
    return r->held;
  }
  const float ramp = (obs[CLAE_SDF_CENTER] - s->fade_near) / (s->fade_far - s->fade_near);
  const float weight = clae_clampf(ramp, 0.0f, 1.0f);
  for (int i = 0; i < s->num_params; ++i) {
    faded[i] = s->identity[i] + weight * (r->held[i] - s->identity[i]);
  }
  return faded;
}

/* A decision refused (v* out of range, CLAE_FLAG_V_REF_RANGE): the actor does not run; its
 * held params are not finite, which flies the unedited base policy until its next decision
 * (CLAE_FLAG_STEER_FALLBACK), and the memory its next observation shows is the identity:
 * what a non-finite actor output does (run_actor). */
static void refuse_decision(const clae_steer_model_t *s, clae_robot_t *r, clae_output_t *out) {
  for (int i = 0; i < s->num_params; ++i) {
    r->held[i] = NAN;
  }
  memcpy(r->params, s->identity, sizeof(float) * s->num_params);
  out->steered = 1;
}

/* 1 if v* is finite and within CLAE_V_REF_MAX on every axis. */
static int v_ref_valid(const float v_ref[3]) {
  for (int c = 0; c < 3; ++c) {
    if (!(fabsf(v_ref[c]) <= CLAE_V_REF_MAX)) {
      return 0;
    }
  }
  return 1;
}

static void steer_edit(const clae_model_t *m, clae_robot_t *r, const clae_head_input_t *in,
                       clae_scratch_t *w, clae_output_t *out) {
  const clae_steer_model_t *s = m->steer;
  const int d = m->sae->d_in, k = s->num_latents;
  float faded[CLAE_MAX_PARAMS];
  clae_sae_encode(m->sae, out->fused, w->latents);
  for (int i = 0; i < k; ++i) {
    out->selected[i] = w->latents[m->sae->selected_only ? i : s->latents[i]];
  }
  /* v* is read by the velocity head only (the other heads do not see it) */
  const int refused = s->behavior == CLAE_BEHAVIOR_VELOCITY && !v_ref_valid(in->targets->v_ref);
  if (refused) {
    out->flags |= CLAE_FLAG_V_REF_RANGE;
  }
  if (r->tick % s->action_repeat == 0) {
    if (refused) {
      refuse_decision(s, r, out);
    } else {
      run_actor(m, r, in, w, out);
    }
  }
  r->tick++;
  memcpy(out->params, r->held, sizeof(float) * s->num_params);
  const float *flown = faded_params(s, r, out->obs, faded);
  if (!clae_edit_apply(s, m->sae, out->fused, w->latents, flown, out->edited, &w->edit)) {
    out->flags |= CLAE_FLAG_STEER_FALLBACK; /* non-finite params: unedited, as EditForm.apply */
    return;
  }
  if (!clae_all_finite(out->edited, d)) {
    out->flags |= CLAE_FLAG_STEER_FALLBACK;
    memcpy(out->edited, out->fused, sizeof(float) * (size_t)d);
    return;
  }
  out->edit_applied = 1;
}

uint32_t clae_step(const clae_model_t *m, clae_robot_t *r, const clae_self_state_t *self,
                   const clae_targets_t *targets, const clae_obstacles_t *obstacles,
                   const clae_cameras_t *cameras, uint32_t now_ms, int steer,
                   clae_scratch_t *w, clae_output_t *out) {
  const int d = 3 * m->base->hidden;
  out->flags = 0;
  out->neighbors = 0;
  out->edit_applied = 0;
  out->steered = 0;
  for (int i = 0; i < CLAE_MAX_LATENTS; ++i) {
    out->selected[i] = 0.0f;
  }
  for (int i = 0; i < CLAE_MAX_PARAMS; ++i) {
    out->params[i] = 0.0f;
  }
  /* a non-finite state, or a finite one out of range (its own flags with STATE_INVALID):
   * nothing is evaluated, motors off, the caller's watchdog lands */
  const uint32_t refused = clae_self_valid(self, targets->goal)
                               ? clae_self_range(self, targets->goal)
                               : CLAE_FLAG_STATE_INVALID;
  if (refused) {
    memset(out, 0, sizeof *out); /* rare: no stale values left behind */
    out->flags = CLAE_FLAG_STATE_INVALID | refused;
    motors_off(out->actions);
    return out->flags;
  }
  out->neighbors = clae_observe(self, targets->goal, &r->neighbors, obstacles, now_ms, out->obs,
                                &out->flags);
  clae_base_features(m->base, out->obs, out->fused, &w->base);
  if (steer && m->steer && m->sae) {
    const clae_head_input_t in = {self->pos, self->vel, targets, &r->neighbors,
                                  obstacles, cameras, now_ms};
    steer_edit(m, r, &in, w, out); /* writes every value of x' */
  } else {
    memcpy(out->edited, out->fused, sizeof(float) * (size_t)d);
    out->flags |= CLAE_FLAG_STEER_OFF;
    clae_robot_reset_params(r, m); /* steering that resumes starts at the identity edit */
  }
  clae_base_actions(m->base, out->edited, out->actions, &w->base);
  if (!clae_all_finite(out->actions, CLAE_ACTION_DIM) && out->edit_applied) {
    out->flags |= CLAE_FLAG_STEER_FALLBACK; /* watchdog: retry unedited */
    out->edit_applied = 0;
    memcpy(out->edited, out->fused, sizeof(float) * (size_t)d);
    clae_base_actions(m->base, out->edited, out->actions, &w->base);
  }
  if (!clae_all_finite(out->actions, CLAE_ACTION_DIM)) {
    out->flags |= CLAE_FLAG_BASE_NONFINITE;
    motors_off(out->actions);
  }
  return out->flags;
}

float clae_action_to_force(float action) {
  if (!isfinite(action)) {
    return 0.0f;
  }
  return 0.5f * (clae_clampf(action, -1.0f, 1.0f) + 1.0f);
}
