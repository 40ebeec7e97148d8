/* CLAE onboard core: neighbour table and selection (clae_sdk/sim/neighbors.py). */
#include "clae_neighbors.h"

#include <math.h>

#include "clae_math.h"

void clae_neighbors_init(clae_neighbor_table_t *t, uint32_t timeout_ms) {
  for (int i = 0; i < CLAE_MAX_PEERS; ++i) {
    t->peers[i].used = 0;
  }
  t->timeout_ms = timeout_ms ? timeout_ms : CLAE_DEFAULT_NEIGHBOR_TIMEOUT_MS;
}

static int pick_slot(const clae_neighbor_table_t *t, uint8_t id, uint32_t now_ms) {
  int free_slot = -1, oldest = 0;
  uint32_t oldest_age = 0;
  for (int i = 0; i < CLAE_MAX_PEERS; ++i) {
    const clae_peer_t *p = &t->peers[i];
    if (p->used && p->id == id) {
      return i;
    }
    if (!p->used) {
      if (free_slot < 0) {
        free_slot = i;
      }
      continue;
    }
    uint32_t age = now_ms - p->stamp_ms;
    if (age >= oldest_age) {
      oldest_age = age;
      oldest = i;
    }
  }
  return free_slot >= 0 ? free_slot : oldest;
}

int clae_neighbors_update(clae_neighbor_table_t *t, uint8_t id, uint8_t group,
                          const float pos[3], const float vel[3], uint32_t now_ms) {
  if (!clae_all_finite(pos, 3) || !clae_all_finite(vel, 3)) {
    return -1;
  }
  clae_peer_t *p = &t->peers[pick_slot(t, id, now_ms)];
  for (int i = 0; i < 3; ++i) {
    p->pos[i] = pos[i];
    p->vel[i] = vel[i];
  }
  p->stamp_ms = now_ms;
  p->id = id;
  p->group = group;
  p->used = 1;
  return 0;
}

int clae_neighbors_fresh(const clae_neighbor_table_t *t, const clae_peer_t *p, uint32_t now_ms) {
  return p->used && now_ms - p->stamp_ms <= t->timeout_ms;
}

static float rank_key(const float dp[3], const float dv[3]) {
  float dist = sqrtf(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]);
  float d = dist > CLAE_NEIGHBOR_MIN_DIST ? dist : CLAE_NEIGHBOR_MIN_DIST;
  return d + (dp[0] * dv[0] + dp[1] * dv[1] + dp[2] * dv[2]) / d;
}

int clae_neighbors_block(clae_neighbor_table_t *t, const float pos[3], const float vel[3],
                         uint32_t now_ms, float *block, uint32_t *flags) {
  int best[CLAE_NUM_NEIGHBORS];
  float best_key[CLAE_NUM_NEIGHBORS];
  int found = 0;
  for (int n = 0; n < CLAE_NUM_NEIGHBORS; ++n) {
    best[n] = -1;
    best_key[n] = INFINITY;
  }
  for (int i = 0; i < CLAE_MAX_PEERS; ++i) {
    clae_peer_t *p = &t->peers[i];
    if (!p->used) {
      continue;
    }
    if (!clae_neighbors_fresh(t, p, now_ms)) {
      p->used = 0; /* stale: dropped, never used */
      *flags |= CLAE_FLAG_NEIGHBOR_DROPPED;
      continue;
    }
    float dp[3], dv[3];
    for (int c = 0; c < 3; ++c) {
      dp[c] = p->pos[c] - pos[c];
      dv[c] = p->vel[c] - vel[c];
    }
    float key = rank_key(dp, dv);
    if (!(key < INFINITY)) {
      *flags |= CLAE_FLAG_NEIGHBOR_DROPPED;
      continue;
    }
    /* strict "<": among equal keys the earlier slot wins, as the simulator's argmin */
    for (int n = 0; n < CLAE_NUM_NEIGHBORS; ++n) {
      if (key < best_key[n]) {
        for (int m = CLAE_NUM_NEIGHBORS - 1; m > n; --m) {
          best[m] = best[m - 1];
          best_key[m] = best_key[m - 1];
        }
        best[n] = i;
        best_key[n] = key;
        break;
      }
    }
  }
  for (int n = 0; n < CLAE_NUM_NEIGHBORS; ++n) {
    float *row = block + n * CLAE_NEIGHBOR_FEATURES;
    if (best[n] < 0) {
      for (int c = 0; c < CLAE_NEIGHBOR_FEATURES; ++c) {
        row[c] = 0.0f;
      }
      continue;
    }
    const clae_peer_t *p = &t->peers[best[n]];
    for (int c = 0; c < 3; ++c) {
      row[c] = clae_clampf(p->pos[c] - pos[c], -CLAE_NEIGHBOR_POS_CLIP, CLAE_NEIGHBOR_POS_CLIP);
      row[3 + c] = clae_clampf(p->vel[c] - vel[c], -CLAE_NEIGHBOR_VEL_CLIP,
                               CLAE_NEIGHBOR_VEL_CLIP);
    }
    ++found;
  }
  if (found < CLAE_NUM_NEIGHBORS) {
    *flags |= CLAE_FLAG_FEW_NEIGHBORS;
  }
  return found;
}
