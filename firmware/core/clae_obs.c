/* CLAE onboard core: observation assembly. */
#include "clae_obs.h"

#include <math.h>

#include "clae_math.h"

int clae_self_valid(const clae_self_state_t *s, const float goal[3]) {
  return clae_all_finite(s->pos, 3) && clae_all_finite(s->vel, 3) &&
         clae_all_finite(s->rot, 9) && clae_all_finite(s->omega, 3) &&
         clae_all_finite(goal, 3);
}

/* R R^T = I within the tolerance (rows of unit length, pairwise orthogonal) and det R > 0
 * (a rotation, not a reflection). */
static int is_rotation(const float *r) {
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      const float dot = r[3 * i] * r[3 * j] + r[3 * i + 1] * r[3 * j + 1] +
                        r[3 * i + 2] * r[3 * j + 2];
      if (!(fabsf(dot - (i == j ? 1.0f : 0.0f)) < CLAE_ROT_TOLERANCE)) {
        return 0;
      }
    }
  }
  const float det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                    r[2] * (r[3] * r[7] - r[4] * r[6]);
  return det > 0.0f;
}

uint32_t clae_self_range(const clae_self_state_t *s, const float goal[3]) {
  uint32_t flags = 0u;
  if (!clae_in_room(s->pos)) {
    flags |= CLAE_FLAG_POS_RANGE;
  }
  if (!clae_in_room(goal)) {
    flags |= CLAE_FLAG_GOAL_RANGE;
  }
  for (int c = 0; c < 3; ++c) {
    if (!(fabsf(s->omega[c]) <= CLAE_RATE_MAX)) {
      flags |= CLAE_FLAG_RATE_RANGE;
    }
  }
  if (!is_rotation(s->rot)) {
    flags |= CLAE_FLAG_ROT_INVALID;
  }
  return flags;
}

int clae_observe(const clae_self_state_t *s, const float goal[3], clae_neighbor_table_t *nb,
                 const clae_obstacles_t *obstacles, uint32_t now_ms, float *obs,
                 uint32_t *flags) {
  for (int c = 0; c < 3; ++c) {
    obs[c] = s->pos[c] - goal[c];
    obs[3 + c] = s->vel[c];
    obs[15 + c] = s->omega[c];
  }
  for (int i = 0; i < 9; ++i) {
    obs[6 + i] = s->rot[i];
  }
  obs[18] = s->pos[2];
  int found = clae_neighbors_block(nb, s->pos, s->vel, now_ms, obs + CLAE_SELF_DIM, flags);
  clae_sdf_grid(obstacles, s->pos, obs + CLAE_SELF_DIM + CLAE_NEIGHBOR_DIM, flags);
  return found;
}

void clae_rot_from_quat(float qx, float qy, float qz, float qw, float rot[9]) {
  const float xx = qx * qx, yy = qy * qy, zz = qz * qz;
  const float xy = qx * qy, xz = qx * qz, yz = qy * qz;
  const float wx = qw * qx, wy = qw * qy, wz = qw * qz;
  rot[0] = 1.0f - 2.0f * (yy + zz);
  rot[1] = 2.0f * (xy - wz);
  rot[2] = 2.0f * (xz + wy);
  rot[3] = 2.0f * (xy + wz);
  rot[4] = 1.0f - 2.0f * (xx + zz);
  rot[5] = 2.0f * (yz - wx);
  rot[6] = 2.0f * (xz - wy);
  rot[7] = 2.0f * (yz + wx);
  rot[8] = 1.0f - 2.0f * (xx + yy);
}
