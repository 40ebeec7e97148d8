/* CLAE onboard core: the behavior head table.
 *
 * Each head computes, for one robot, what the SDK behavior's `head` computes (float32, in
 * the same order of operations where that is cheap):
 *   velocity (plugins/clae-velocity): [v - v*, p, g], 9 values;
 *   formation (plugins/clae-formation, FormationBehavior.head): [v, g - p, p, phi_1,
 *     phi_2, phi_3, s*], 25 values; phi_k is the k-th nearest teammate in xy distance
 *     (clae_teammates_block: the neighbour table's fresh peers of the robot's group, which
 *     the P2P packet carries);
 *   camera (plugins/clae-stealth, StealthBehavior.head): [p, v, g - p, d_cam], 18 values;
 *     d_cam the zone distances of the a-priori camera list on the 3 x 3 grid
 *     (clae_camera_grid).
 * A behavior is added by writing its head function and a row here, plus its name and head
 * size in clae_sdk/export/limits.py (BEHAVIORS).
 */
#include "clae_behavior.h"

#include <math.h>
#include <stddef.h>

#include "clae_config.h"

static void velocity_head(const clae_head_input_t *in, float *head, uint32_t *flags) {
  (void)flags;
  for (int c = 0; c < 3; ++c) {
    head[c] = in->vel[c] - in->targets->v_ref[c];
    head[3 + c] = in->pos[c];
    head[6 + c] = in->targets->goal[c];
  }
}

int clae_teammates_block(const clae_neighbor_table_t *t, uint8_t group, const float pos[3],
                         const float vel[3], uint32_t now_ms, float *block, uint32_t *flags) {
  const clae_peer_t *best[CLAE_NUM_TEAMMATES];
  float best_dist[CLAE_NUM_TEAMMATES];
  int found = 0;
  for (int n = 0; n < CLAE_NUM_TEAMMATES; ++n) {
    best[n] = NULL;
    best_dist[n] = INFINITY;
  }
  for (int i = 0; i < CLAE_MAX_PEERS; ++i) {
    const clae_peer_t *p = &t->peers[i];
    if (!p->used || p->group != group) {
      continue;
    }
    if (!clae_neighbors_fresh(t, p, now_ms)) {
      *flags |= CLAE_FLAG_NEIGHBOR_DROPPED; /* stale: never used */
      continue;
    }
    /* |xy_i - xy_j| as geometry.teammates computes it (the squares do not see the sign) */
    const float dx = pos[0] - p->pos[0], dy = pos[1] - p->pos[1];
    const float dist = sqrtf(dx * dx + dy * dy);
    if (!(dist < INFINITY)) {
      continue;
    }
    /* ascending distance; equal distances: the lower peer id first (torch.topk orders
     * exact ties by its selection algorithm, which no fixed rule reproduces) */
    for (int n = 0; n < CLAE_NUM_TEAMMATES; ++n) {
      if (dist < best_dist[n] || (dist == best_dist[n] && best[n] && p->id < best[n]->id)) {
        for (int m = CLAE_NUM_TEAMMATES - 1; m > n; --m) {
          best[m] = best[m - 1];
          best_dist[m] = best_dist[m - 1];
        }
        best[n] = p;
        best_dist[n] = dist;
        break;
      }
    }
  }
  for (int n = 0; n < CLAE_NUM_TEAMMATES; ++n) {
    float *row = block + n * CLAE_TEAMMATE_FEATURES;
    const clae_peer_t *p = best[n];
    if (!p) {
      for (int c = 0; c < CLAE_TEAMMATE_FEATURES; ++c) {
        row[c] = 0.0f;
      }
      continue;
    }
    row[0] = best_dist[n];
    row[1] = p->pos[0] - pos[0];
    row[2] = p->pos[1] - pos[1];
    row[3] = p->vel[0] - vel[0];
    row[4] = p->vel[1] - vel[1];
    ++found;
  }
  if (found < CLAE_NUM_TEAMMATES) {
    *flags |= CLAE_FLAG_FEW_TEAMMATES;
  }
  return found;
}

static void formation_head(const clae_head_input_t *in, float *head, uint32_t *flags) {
  for (int c = 0; c < 3; ++c) {
    head[c] = in->vel[c];
    head[3 + c] = in->targets->goal[c] - in->pos[c];
    head[6 + c] = in->pos[c];
  }
  clae_teammates_block(in->neighbors, in->targets->group, in->pos, in->vel, in->now_ms,
                       head + 9, flags);
  head[9 + CLAE_NUM_TEAMMATES * CLAE_TEAMMATE_FEATURES] = in->targets->side;
}

static void camera_head(const clae_head_input_t *in, float *head, uint32_t *flags) {
  for (int c = 0; c < 3; ++c) {
    head[c] = in->pos[c];
    head[3 + c] = in->vel[c];
    head[6 + c] = in->targets->goal[c] - in->pos[c];
  }
  clae_camera_grid(in->cameras, in->pos, head + 9, flags);
}

typedef struct {
  int id;
  int head_dim;
  clae_head_fn head;
} clae_behavior_row_t;

static const clae_behavior_row_t behaviors[] = {
    {CLAE_BEHAVIOR_VELOCITY, 9, velocity_head},
    {CLAE_BEHAVIOR_FORMATION, 9 + CLAE_NUM_TEAMMATES * CLAE_TEAMMATE_FEATURES + 1,
     formation_head},
    {CLAE_BEHAVIOR_CAMERA, 9 + 9, camera_head},
};

static const clae_behavior_row_t *find(int behavior) {
  for (size_t i = 0; i < sizeof behaviors / sizeof behaviors[0]; ++i) {
    if (behaviors[i].id == behavior && behaviors[i].head != NULL) {
      return &behaviors[i];
    }
  }
  return NULL;
}

int clae_behavior_head_dim(int behavior) {
  const clae_behavior_row_t *row = find(behavior);
  return row ? row->head_dim : 0;
}

int clae_behavior_head(int behavior, const clae_head_input_t *in, float *head,
                       uint32_t *flags) {
  const clae_behavior_row_t *row = find(behavior);
  if (!row) {
    return -1;
  }
  row->head(in, head, flags);
  return 0;
}
