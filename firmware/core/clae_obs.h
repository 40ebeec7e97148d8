/* CLAE onboard core: the 40-value base-policy observation of one robot
 * (clae_sdk/sim/observations.py): p - g, v, R row-major, omega, z | 2 neighbours | SDF. */
#ifndef CLAE_OBS_H
#define CLAE_OBS_H

#include <stdint.h>

#include "clae_neighbors.h"
#include "clae_sdf.h"

/* The robot's own state estimate (world frame, z up). */
typedef struct {
  float pos[3];   /* m */
  float vel[3];   /* m/s */
  float rot[9];   /* body-to-world rotation, row-major */
  float omega[3]; /* body angular rate, rad/s */
} clae_self_state_t;

/* 1 if every value of the state and the goal is finite. */
int clae_self_valid(const clae_self_state_t *s, const float goal[3]);

/* The range checks of a finite state and goal: CLAE_FLAG_POS_RANGE (position outside the
 * room plus its margin), CLAE_FLAG_GOAL_RANGE (the goal, likewise), CLAE_FLAG_RATE_RANGE
 * (|omega_i| > CLAE_RATE_MAX), CLAE_FLAG_ROT_INVALID (|(R R^T - I)_ij| >=
 * CLAE_ROT_TOLERANCE for some i, j, or det R <= 0); 0 when all hold. */
uint32_t clae_self_range(const clae_self_state_t *s, const float goal[3]);

/* Fill obs (CLAE_OBS_DIM values); returns the neighbours found (0..2), flags in *flags. */
int clae_observe(const clae_self_state_t *s, const float goal[3], clae_neighbor_table_t *nb,
                 const clae_obstacles_t *obstacles, uint32_t now_ms, float *obs,
                 uint32_t *flags);

/* Row-major body-to-world rotation of a unit quaternion (x, y, z, w). */
void clae_rot_from_quat(float qx, float qy, float qz, float qw, float rot[9]);

#endif
