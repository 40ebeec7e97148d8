/* CLAE onboard core: behavior heads, the first block of the steering observation.
 *
 * One head function per behavior id (clae_behavior.c), each computing what the SDK
 * behavior's `head` computes for one robot:
 *   CLAE_BEHAVIOR_VELOCITY  ("velocity",  9): [v - v*, p, g]
 *   CLAE_BEHAVIOR_FORMATION ("formation", 25): [v, g - p, p, phi_1, phi_2, phi_3, s*]
 *   CLAE_BEHAVIOR_CAMERA    ("stealth",  18): [p, v, g - p, d_cam (9)]
 * A model naming an id without a head is refused by clae_model_check (and the exporter).
 */
#ifndef CLAE_BEHAVIOR_H
#define CLAE_BEHAVIOR_H

#include <stdint.h>

#include "clae_cameras.h"
#include "clae_neighbors.h"
#include "clae_sdf.h"

/* Per-step behavior targets given to the core. */
typedef struct {
  float goal[3];  /* the base policy's goal g (world, m) */
  float v_ref[3]; /* velocity behavior: reference velocity v* (world, m/s), computed off
                     the core (a CBF-filtered min-snap reference on the host, or a param) */
  float side;     /* formation behavior: target square side s* (m) */
  uint8_t group;  /* formation behavior: the robot's own formation group; its teammates
                     are the fresh peers of the neighbour table with the same group */
} clae_targets_t;

/* What a head may read. */
typedef struct {
  const float *pos; /* 3, world */
  const float *vel; /* 3, world */
  const clae_targets_t *targets;
  const clae_neighbor_table_t *neighbors; /* formation head: teammates (fresh entries only) */
  const clae_obstacles_t *obstacles;
  const clae_cameras_t *cameras;          /* camera head; NULL: no cameras */
  uint32_t now_ms;                        /* for the neighbour timeout */
} clae_head_input_t;

/* Writes the head; raises CLAE_FLAG_* (few teammates, camera count / invalid) in *flags. */
typedef void (*clae_head_fn)(const clae_head_input_t *in, float *head, uint32_t *flags);

/* Head size of a behavior id; 0 if the core has no head for it. */
int clae_behavior_head_dim(int behavior);

/* Write the head of a behavior (clae_behavior_head_dim values), flags into *flags; returns
 * 0, or -1 if the core has no head for it. */
int clae_behavior_head(int behavior, const clae_head_input_t *in, float *head,
                       uint32_t *flags);

/* The formation head's teammate block phi_1..3 (CLAE_NUM_TEAMMATES x
 * CLAE_TEAMMATE_FEATURES values) of a robot at pos / vel in group `group`: the fresh peers
 * of that group, nearest first in xy distance (ties: the lower peer id first), each
 * (xy distance, x_j - x, y_j - y, vx_j - vx, vy_j - vy); rows of missing teammates are
 * zeros (CLAE_FLAG_FEW_TEAMMATES). Stale entries are skipped, never used (they stay in
 * the table: clae_neighbors_block frees them). Returns the teammates found (0..3). */
int clae_teammates_block(const clae_neighbor_table_t *t, uint8_t group, const float pos[3],
                         const float vel[3], uint32_t now_ms, float *block, uint32_t *flags);

#endif
