/* Host-only entry points of the core for the Python tests (ctypes): batched calls over
 * arrays, and a swarm of robots stepped together. Not part of the firmware build. */
#include <stdint.h>
#include <string.h>

#include "clae.h"

#define CLAE_HOST_MAX_ROBOTS 64

static clae_scratch_t scratch;
static clae_robot_t swarm[CLAE_HOST_MAX_ROBOTS];
static clae_obstacles_t obstacles;
static clae_cameras_t cameras;
static uint8_t swarm_group[CLAE_HOST_MAX_ROBOTS]; /* formation group of each robot */
static float swarm_side[CLAE_HOST_MAX_ROBOTS];    /* s* of each robot */

#define CLAE_HOST_DIMS 18

/* Sizes and kinds of the compiled-in model, in this order (0 when a part is absent):
 * hidden, feed_forward, fused, d_sae, k, P, head_dim, steer_obs_dim, steer_hidden,
 * behavior, edit_form, splice, head_type, check result, max robots, encoded latents
 * (d_sae dense, k selected), selected_only, action_repeat. */
int clae_host_dims(int32_t *out) {
  const clae_model_t *m = clae_model();
  memset(out, 0, sizeof(int32_t) * CLAE_HOST_DIMS);
  out[0] = m->base->hidden;
  out[1] = m->base->feed_forward;
  out[2] = 3 * m->base->hidden;
  if (m->sae) {
    out[3] = m->sae->d_sae;
    out[15] = clae_sae_num_encoded(m->sae);
    out[16] = m->sae->selected_only;
  }
  if (m->steer) {
    const clae_steer_model_t *s = m->steer;
    out[4] = s->num_latents;
    out[5] = s->num_params;
    out[6] = s->head_dim;
    out[7] = s->obs_dim;
    out[8] = s->layer[0].out;
    out[9] = s->behavior;
    out[10] = s->edit_form;
    out[11] = s->splice;
    out[12] = s->head_type;
    out[17] = s->action_repeat;
  }
  out[13] = clae_model_check(m);
  out[14] = CLAE_HOST_MAX_ROBOTS;
  return CLAE_HOST_DIMS;
}

const char *clae_host_source_sha256(void) { return clae_model()->source_sha256; }

/* x = F(o) and u = G(x) (unedited) for n observations [n][40]. */
void clae_host_base(const float *obs, int n, float *fused, float *actions) {
  const clae_base_model_t *b = clae_model()->base;
  const int d = 3 * b->hidden;
  for (int i = 0; i < n; ++i) {
    clae_base_features(b, obs + i * CLAE_OBS_DIM, fused + i * d, &scratch.base);
    clae_base_actions(b, fused + i * d, actions + i * CLAE_ACTION_DIM, &scratch.base);
  }
}

/* u = G(x) for n activations [n][3H]. */
void clae_host_actions(const float *x, int n, float *actions) {
  const clae_base_model_t *b = clae_model()->base;
  for (int i = 0; i < n; ++i) {
    clae_base_actions(b, x + i * 3 * b->hidden, actions + i * CLAE_ACTION_DIM, &scratch.base);
  }
}

/* l = E(x) for n activations [n][d_in] -> [n][encoded]: every latent (dense) or the k
 * selected ones. */
void clae_host_sae_encode(const float *x, int n, float *latents) {
  const clae_sae_model_t *s = clae_model()->sae;
  const int encoded = clae_sae_num_encoded(s);
  for (int i = 0; i < n; ++i) {
    clae_sae_encode(s, x + i * s->d_in, latents + i * encoded);
  }
}

/* x' for n activations and params [n][P]; applied[i] = 1 if edited. */
void clae_host_edit(const float *x, const float *params, int n, float *edited,
                    int32_t *applied) {
  const clae_model_t *m = clae_model();
  const int d = m->sae->d_in, p = m->steer->num_params;
  for (int i = 0; i < n; ++i) {
    clae_sae_encode(m->sae, x + i * d, scratch.latents);
    applied[i] = clae_edit_apply(m->steer, m->sae, x + i * d, scratch.latents, params + i * p,
                                 edited + i * d, &scratch.edit);
  }
}

/* Steering actions for n steering observations [n][obs_dim] -> [n][P]. */
void clae_host_steer(const float *obs, int n, float *params) {
  const clae_steer_model_t *s = clae_model()->steer;
  for (int i = 0; i < n; ++i) {
    clae_steer_act(s, obs + i * s->obs_dim, params + i * s->num_params, &scratch.steer);
  }
}

/* Obstacles shared by every robot (count is checked as documented); returns the flags. */
uint32_t clae_host_set_obstacles(const float *xy, int32_t count, float radius) {
  return clae_obstacles_set(&obstacles, xy, count, radius);
}

/* Obstacles stored as given, without the range check of clae_obstacles_set (for tests of
 * the step's own check). */
void clae_host_set_obstacles_raw(const float *xy, int32_t count, float radius) {
  memset(&obstacles, 0, sizeof obstacles);
  for (int32_t i = 0; i < count && i < CLAE_MAX_OBSTACLES; ++i) {
    obstacles.xy[i][0] = xy[2 * i];
    obstacles.xy[i][1] = xy[2 * i + 1];
  }
  obstacles.count = count;
  obstacles.radius = radius;
}

/* Cameras shared by every robot, rows [count][4] (x, y, fx, fy); count is checked as
 * documented; returns the flags. */
uint32_t clae_host_set_cameras(const float *rows, int32_t count, float radius) {
  return clae_cameras_set(&cameras, rows, count, radius);
}

/* Cameras stored as given, without the range check of clae_cameras_set. */
void clae_host_set_cameras_raw(const float *rows, int32_t count, float radius) {
  memset(&cameras, 0, sizeof cameras);
  for (int32_t i = 0; i < count && i < CLAE_MAX_CAMERAS; ++i) {
    memcpy(cameras.rows[i], rows + 4 * i, sizeof cameras.rows[i]);
  }
  cameras.count = count;
  cameras.radius = radius;
}

/* n robots with empty neighbour tables and identity params, all in formation group 0 with
 * s* = 0.5 m until clae_host_swarm_set_formation. */
int clae_host_swarm_reset(int n, uint32_t timeout_ms) {
  if (n < 1 || n > CLAE_HOST_MAX_ROBOTS) {
    return -1;
  }
  for (int i = 0; i < n; ++i) {
    clae_robot_init(&swarm[i], clae_model(), timeout_ms);
    swarm_group[i] = 0;
    swarm_side[i] = 0.5f;
  }
  return 0;
}

/* Robot i's own formation group and s* (its targets; what it broadcasts in swarm_step). */
void clae_host_swarm_set_formation(int i, int32_t group, float side) {
  swarm_group[i] = (uint8_t)group;
  swarm_side[i] = side;
}

/* Robot i starts a new episode: identity params, steering tick 0 (what the app does when
 * clae.enable goes to 1). */
void clae_host_swarm_reset_robot(int i) { clae_robot_reset_params(&swarm[i], clae_model()); }

/* Every robot i hears every other robot j (its position, velocity and formation group, as
 * the P2P broadcast carries them) at now_ms; pos / vel [n][3]. */
void clae_host_swarm_hear_all(int n, const float *pos, const float *vel, uint32_t now_ms) {
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (j != i) {
        clae_neighbors_update(&swarm[i].neighbors, (uint8_t)j, swarm_group[j], pos + 3 * j,
                              vel + 3 * j, now_ms);
      }
    }
  }
}

/* Robot i's step counter of the steering policy (its action_repeat phase). */
void clae_host_swarm_set_tick(int i, uint32_t tick) { swarm[i].tick = tick; }

/* Robot i's steering memory: its tick, the params its next observation shows and the
 * params it holds ([P] each; for tests that resume a robot after a refused step). */
void clae_host_swarm_set_memory(int i, uint32_t tick, const float *params, const float *held) {
  const clae_steer_model_t *s = clae_model()->steer;
  swarm[i].tick = tick;
  if (s) {
    memcpy(swarm[i].params, params, sizeof(float) * s->num_params);
    memcpy(swarm[i].held, held, sizeof(float) * s->num_params);
  }
}

/* Robot i hears from robot j of formation group `group` (its P2P broadcast) at now_ms. */
int clae_host_swarm_hear(int i, int j, int32_t group, const float *pos, const float *vel,
                         uint32_t now_ms) {
  return clae_neighbors_update(&swarm[i].neighbors, (uint8_t)j, (uint8_t)group, pos, vel,
                               now_ms);
}

static void targets_of(int i, const float *goal, const float *v_ref, clae_targets_t *t) {
  memcpy(t->goal, goal, sizeof t->goal);
  memcpy(t->v_ref, v_ref, sizeof t->v_ref);
  t->side = swarm_side[i];
  t->group = swarm_group[i];
}

/* The head of `behavior` (any id, not only the compiled model's) for robot i at pos / vel
 * with goal / v_ref, its neighbour table as it is (nothing freed) and the shared cameras
 * and obstacles: head [clae_behavior_head_dim], flags in *flags; returns the head size,
 * or -1 if the core has no head for the id. */
int clae_host_head(int behavior, int i, const float *pos, const float *vel, const float *goal,
                   const float *v_ref, uint32_t now_ms, float *head, uint32_t *flags) {
  clae_targets_t t;
  targets_of(i, goal, v_ref, &t);
  const clae_head_input_t in = {pos, vel, &t, &swarm[i].neighbors, &obstacles, &cameras,
                                now_ms};
  *flags = 0;
  if (clae_behavior_head(behavior, &in, head, flags) != 0) {
    return -1;
  }
  return clae_behavior_head_dim(behavior);
}

/* One step of robot i: state pos/vel [3], rot [9], omega [3], goal/v_ref [3] (group and s*
 * from clae_host_swarm_set_formation; the shared obstacles and cameras). Outputs:
 * obs [40], fused / edited [3H], selected [k], params [P], actions [4], neighbours used,
 * steered (1 if the actor ran); returns flags. */
uint32_t clae_host_robot_step(int i, const float *pos, const float *vel, const float *rot,
                              const float *omega, const float *goal, const float *v_ref,
                              uint32_t now_ms, int steer, float *obs, float *fused,
                              float *edited, float *selected, float *params, float *actions,
                              int32_t *neighbors, int32_t *steered) {
  const clae_model_t *m = clae_model();
  clae_self_state_t s;
  clae_targets_t t;
  clae_output_t out;
  memcpy(s.pos, pos, sizeof s.pos);
  memcpy(s.vel, vel, sizeof s.vel);
  memcpy(s.rot, rot, sizeof s.rot);
  memcpy(s.omega, omega, sizeof s.omega);
  targets_of(i, goal, v_ref, &t);
  clae_step(m, &swarm[i], &s, &t, &obstacles, &cameras, now_ms, steer, &scratch, &out);
  const int d = 3 * m->base->hidden;
  memcpy(obs, out.obs, sizeof out.obs);
  memcpy(fused, out.fused, sizeof(float) * (size_t)d);
  memcpy(edited, out.edited, sizeof(float) * (size_t)d);
  if (m->steer) {
    memcpy(selected, out.selected, sizeof(float) * m->steer->num_latents);
    memcpy(params, out.params, sizeof(float) * m->steer->num_params);
  }
  memcpy(actions, out.actions, sizeof out.actions);
  *neighbors = out.neighbors;
  *steered = out.steered;
  return out.flags;
}

/* One step of the robots with active[i] != 0 among n (steering on where steer[i] != 0),
 * without hearing (clae_host_swarm_hear_all first): pos / vel / omega / goal / v_ref
 * [n][3], rot [n][9]; outputs per robot as in clae_host_robot_step, stacked over all n
 * (rows of inactive robots untouched); steered [n], flags [n]. */
void clae_host_swarm_step_active(int n, const int32_t *active, const int32_t *steer,
                                 const float *pos, const float *vel, const float *rot,
                                 const float *omega, const float *goal, const float *v_ref,
                                 uint32_t now_ms, float *obs, float *fused, float *edited,
                                 float *selected, float *params, float *actions,
                                 int32_t *neighbors, int32_t *steered, uint32_t *flags) {
  const clae_model_t *m = clae_model();
  const int d = 3 * m->base->hidden;
  const int k = m->steer ? m->steer->num_latents : 0, p = m->steer ? m->steer->num_params : 0;
  for (int i = 0; i < n; ++i) {
    if (!active[i]) {
      continue;
    }
    flags[i] = clae_host_robot_step(i, pos + 3 * i, vel + 3 * i, rot + 9 * i, omega + 3 * i,
                                    goal + 3 * i, v_ref + 3 * i, now_ms, steer[i],
                                    obs + i * CLAE_OBS_DIM, fused + i * d, edited + i * d,
                                    selected + i * k, params + i * p,
                                    actions + i * CLAE_ACTION_DIM, neighbors + i,
                                    steered + i);
  }
}

/* One step of the whole swarm (n robots, every robot hears every other, with its group, at
 * now_ms first, then every robot steps with the same steer):
 * pos / vel / omega / goal / v_ref [n][3], rot [n][9]; outputs per robot as in
 * clae_host_robot_step, stacked; steered [n], flags [n]. */
void clae_host_swarm_step(int n, const float *pos, const float *vel, const float *rot,
                          const float *omega, const float *goal, const float *v_ref,
                          uint32_t now_ms, int steer, float *obs, float *fused, float *edited,
                          float *selected, float *params, float *actions, int32_t *neighbors,
                          int32_t *steered, uint32_t *flags) {
  static int32_t all[CLAE_HOST_MAX_ROBOTS], steers[CLAE_HOST_MAX_ROBOTS];
  for (int i = 0; i < n && i < CLAE_HOST_MAX_ROBOTS; ++i) {
    all[i] = 1;
    steers[i] = steer;
  }
  clae_host_swarm_hear_all(n, pos, vel, now_ms);
  clae_host_swarm_step_active(n, all, steers, pos, vel, rot, omega, goal, v_ref, now_ms, obs,
                              fused, edited, selected, params, actions, neighbors, steered,
                              flags);
}

/* Scalar kernels, for accuracy tests. */
void clae_host_tanh(const float *x, int n, float *y) {
  for (int i = 0; i < n; ++i) {
    y[i] = clae_tanhf(x[i]);
  }
}

void clae_host_exp(const float *x, int n, float *y) {
  for (int i = 0; i < n; ++i) {
    y[i] = clae_expf(x[i]);
  }
}

/* Rotation matrices [n][9] of quaternions [n][4] (x, y, z, w), as the app builds them. */
void clae_host_rot_from_quat(const float *q, int n, float *rot) {
  for (int i = 0; i < n; ++i) {
    clae_rot_from_quat(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3], rot + 9 * i);
  }
}

/* Normalized motor forces of actions. */
void clae_host_forces(const float *actions, int n, float *forces) {
  for (int i = 0; i < n; ++i) {
    forces[i] = clae_action_to_force(actions[i]);
  }
}
