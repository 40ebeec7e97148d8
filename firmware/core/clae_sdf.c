/* CLAE onboard core: the obstacle SDF observation from a-priori cylinder positions. */
#include "clae_sdf.h"

#include <math.h>

#include "clae_math.h"

static int32_t checked_count(int32_t count, uint32_t *flags) {
  if (count < 0) {
    *flags |= CLAE_FLAG_OBSTACLE_COUNT;
    return 0;
  }
  if (count > CLAE_MAX_OBSTACLES) {
    *flags |= CLAE_FLAG_OBSTACLE_COUNT;
    return CLAE_MAX_OBSTACLES;
  }
  return count;
}

uint32_t clae_obstacles_set(clae_obstacles_t *o, const float *xy, int32_t count, float radius) {
  uint32_t flags = 0;
  int32_t n = checked_count(count, &flags);
  for (int32_t i = 0; i < n; ++i) {
    o->xy[i][0] = xy[2 * i];
    o->xy[i][1] = xy[2 * i + 1];
  }
  o->count = n;
  o->radius = radius;
  return flags;
}

void clae_sdf_grid(const clae_obstacles_t *o, const float pos[3], float *sdf, uint32_t *flags) {
  const float off[3] = {-CLAE_SDF_OFFSET, 0.0f, CLAE_SDF_OFFSET};
  float best[9];
  int any = 0;
  int32_t n = checked_count(o->count, flags);
  float radius = o->radius;
  if (n > 0 && !isfinite(radius)) {
    *flags |= CLAE_FLAG_OBSTACLE_INVALID;
    n = 0;
  } else if (n > 0 && !(radius > 0.0f && radius <= CLAE_OBSTACLE_RADIUS_MAX)) {
    *flags |= CLAE_FLAG_OBSTACLE_RADIUS; /* the obstacles stay, at the trained radius */
    radius = CLAE_DEFAULT_OBSTACLE_RADIUS;
  }
  for (int g = 0; g < 9; ++g) {
    best[g] = INFINITY;
  }
  for (int32_t c = 0; c < n; ++c) {
    const float dx = pos[0] - o->xy[c][0], dy = pos[1] - o->xy[c][1];
    if (!clae_in_room_xy(o->xy[c][0], o->xy[c][1]) || !isfinite(dx) || !isfinite(dy)) {
      *flags |= CLAE_FLAG_OBSTACLE_INVALID;
      continue;
    }
    any = 1;
    for (int ix = 0; ix < 3; ++ix) {
      const float gx = dx + off[ix], gx2 = gx * gx;
      for (int iy = 0; iy < 3; ++iy) {
        const float gy = dy + off[iy], d2 = gx2 + gy * gy;
        if (d2 < best[3 * ix + iy]) {
          best[3 * ix + iy] = d2;
        }
      }
    }
  }
  for (int g = 0; g < 9; ++g) {
    sdf[g] = any ? sqrtf(best[g]) - radius : CLAE_SDF_EMPTY;
  }
}
