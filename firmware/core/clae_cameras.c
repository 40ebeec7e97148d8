/* CLAE onboard core: zone distances of the a-priori cameras (the camera head). */
#include "clae_cameras.h"

#include <math.h>

#include "clae_math.h"

static int32_t camera_count(int32_t count, uint32_t *flags) {
  if (count < 0) {
    *flags |= CLAE_FLAG_CAMERA_COUNT;
    return 0;
  }
  if (count > CLAE_MAX_CAMERAS) {
    *flags |= CLAE_FLAG_CAMERA_COUNT;
    return CLAE_MAX_CAMERAS;
  }
  return count;
}

uint32_t clae_cameras_set(clae_cameras_t *c, const float *rows, int32_t count, float radius) {
  uint32_t flags = 0;
  int32_t n = camera_count(count, &flags);
  for (int32_t i = 0; i < n; ++i) {
    for (int k = 0; k < 4; ++k) {
      c->rows[i][k] = rows[4 * i + k];
    }
  }
  c->count = n;
  c->radius = radius;
  return flags;
}

void clae_camera_grid(const clae_cameras_t *c, const float pos[3], float *grid, uint32_t *flags) {
  const float off[3] = {-CLAE_CAMERA_GRID_STEP, 0.0f, CLAE_CAMERA_GRID_STEP};
  float best[9];
  int any = 0;
  int32_t n = c ? camera_count(c->count, flags) : 0;
  float radius = n > 0 ? c->radius : CLAE_DEFAULT_CAMERA_RADIUS;
  if (n > 0 && !isfinite(radius)) {
    *flags |= CLAE_FLAG_CAMERA_INVALID;
    n = 0;
  } else if (n > 0 && !(radius > 0.0f && radius <= CLAE_CAMERA_RADIUS_MAX)) {
    *flags |= CLAE_FLAG_CAMERA_RADIUS; /* the cameras stay, at the simulator's radius */
    radius = CLAE_DEFAULT_CAMERA_RADIUS;
  }
  for (int g = 0; g < 9; ++g) {
    best[g] = INFINITY;
  }
  for (int32_t k = 0; k < n; ++k) {
    const float *cam = c->rows[k];
    if (!clae_all_finite(cam, 4) || !clae_in_room_xy(cam[0], cam[1])) {
      *flags |= CLAE_FLAG_CAMERA_INVALID;
      continue;
    }
    any = 1;
    /* the simulator's order: q = p + offset, rel = q - c, |rel| and rel . f per point */
    for (int ix = 0; ix < 3; ++ix) {
      const float rx = (pos[0] + off[ix]) - cam[0];
      for (int iy = 0; iy < 3; ++iy) {
        const float ry = (pos[1] + off[iy]) - cam[1];
        const float outside = sqrtf(rx * rx + ry * ry) - radius;
        const float behind = -(rx * cam[2] + ry * cam[3]);
        const float d = outside > behind ? outside : behind;
        if (d < best[3 * ix + iy]) {
          best[3 * ix + iy] = d;
        }
      }
    }
  }
  for (int g = 0; g < 9; ++g) {
    grid[g] = any ? best[g] : CLAE_CAMERA_EMPTY;
  }
}
