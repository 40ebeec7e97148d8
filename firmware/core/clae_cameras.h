/* CLAE onboard core: a-priori surveillance cameras and the camera head's zone distances. */
#ifndef CLAE_CAMERAS_H
#define CLAE_CAMERAS_H

#include <stdint.h>

#include "clae_config.h"

/* A-priori cameras (clae_sdk/sim/cameras.py): a camera at (x, y) facing (fx, fy) (a unit
 * vector, as the simulator's; not normalised here) watches the disc of radius R about it
 * intersected with the half-plane in front of it. */
typedef struct {
  int32_t count; /* valid range 0..CLAE_MAX_CAMERAS */
  float radius;  /* surveillance radius R (m), one for every camera */
  float rows[CLAE_MAX_CAMERAS][4]; /* x, y, facing x, facing y (world) */
} clae_cameras_t;

/* Copy count camera rows (x, y, fx, fy) into c. A count below 0 stores none, one above
 * CLAE_MAX_CAMERAS stores the first CLAE_MAX_CAMERAS; both set CLAE_FLAG_CAMERA_COUNT in
 * the returned flags. */
uint32_t clae_cameras_set(clae_cameras_t *c, const float *rows, int32_t count, float radius);

/* 9 values: the signed distance to the nearest camera zone, min over cameras of
 * max(|q - c| - R, -(q - c) . f), at q = p_xy + (dx, dy) with dx, dy in {-0.1, 0, 0.1} m,
 * dx outer, dy inner (clae_stealth.cameras.zone_grid). CLAE_CAMERA_EMPTY (10 m) everywhere
 * with no usable camera (c NULL, count 0). The count is re-checked (out of range:
 * clamped, CLAE_FLAG_CAMERA_COUNT); non-finite camera rows and cameras outside the room
 * plus its margin (clae_in_room_xy), or all of them if the radius is not finite, are
 * skipped (CLAE_FLAG_CAMERA_INVALID); a finite radius outside (0, CLAE_CAMERA_RADIUS_MAX]
 * is replaced by CLAE_DEFAULT_CAMERA_RADIUS (CLAE_FLAG_CAMERA_RADIUS). */
void clae_camera_grid(const clae_cameras_t *c, const float pos[3], float *grid, uint32_t *flags);

#endif
