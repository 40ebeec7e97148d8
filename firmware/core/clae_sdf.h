/* CLAE onboard core: obstacle signed distance on the 3 x 3 grid around the robot. */
#ifndef CLAE_SDF_H
#define CLAE_SDF_H

#include <stdint.h>

#include "clae_config.h"

/* A-priori obstacles: full-height cylinders (axis xy, one radius). */
typedef struct {
  int32_t count; /* valid range 0..CLAE_MAX_OBSTACLES */
  float radius;
  float xy[CLAE_MAX_OBSTACLES][2];
} clae_obstacles_t;

/* Copy count obstacle axes (xy pairs) into o. A count below 0 stores none, one above
 * CLAE_MAX_OBSTACLES stores the first CLAE_MAX_OBSTACLES; both set CLAE_FLAG_OBSTACLE_COUNT
 * in the returned flags. */
uint32_t clae_obstacles_set(clae_obstacles_t *o, const float *xy, int32_t count, float radius);

/* 9 values min_c |p + off - c| - r at offsets {-0.1, 0, 0.1} m, x outer, y inner
 * (clae_sdk/sim/sdf.py); CLAE_SDF_EMPTY (10 m) with no usable obstacle. The count is
 * re-checked (out of range: clamped, CLAE_FLAG_OBSTACLE_COUNT); non-finite obstacles or
 * obstacles outside the room plus its margin (clae_in_room_xy), or all of them if the
 * radius is not finite, are skipped (CLAE_FLAG_OBSTACLE_INVALID); a finite radius outside
 * (0, CLAE_OBSTACLE_RADIUS_MAX] is replaced by CLAE_DEFAULT_OBSTACLE_RADIUS
 * (CLAE_FLAG_OBSTACLE_RADIUS). */
void clae_sdf_grid(const clae_obstacles_t *o, const float pos[3], float *sdf, uint32_t *flags);

#endif
