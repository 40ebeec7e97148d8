/* CLAE onboard core: the neighbour table of one robot and the 2-nearest selection (the
 * formation head reads its teammates from the same table, clae_behavior.c). */
#ifndef CLAE_NEIGHBORS_H
#define CLAE_NEIGHBORS_H

#include <stdint.h>

#include "clae_config.h"

typedef struct {
  float pos[3];
  float vel[3];
  uint32_t stamp_ms; /* local receive time */
  uint8_t id;
  uint8_t group;     /* formation group the peer broadcast (P2P group byte) */
  uint8_t used;      /* 0: free slot */
} clae_peer_t;

typedef struct {
  clae_peer_t peers[CLAE_MAX_PEERS];
  uint32_t timeout_ms; /* entries older than this are dropped */
} clae_neighbor_table_t;

/* Empty table with the given timeout (0: CLAE_DEFAULT_NEIGHBOR_TIMEOUT_MS). */
void clae_neighbors_init(clae_neighbor_table_t *t, uint32_t timeout_ms);

/* Store a neighbour's state (and formation group) received at now_ms: its own slot, else a
 * free slot, else the oldest. Returns 0, or -1 (table unchanged) if a value is not finite. */
int clae_neighbors_update(clae_neighbor_table_t *t, uint8_t id, uint8_t group,
                          const float pos[3], const float vel[3], uint32_t now_ms);

/* 1 if an entry is in use and not older than the table's timeout at now_ms (the one rule
 * for stale entries: the 2-nearest block frees them, the formation head skips them). */
int clae_neighbors_fresh(const clae_neighbor_table_t *t, const clae_peer_t *p, uint32_t now_ms);

/* The 12-value block [dp, dv] of the best 2 neighbours of a robot at pos / vel, ranked as
 * the simulator does: |dp| + (dp / |dp|) . dv with |dp| floored at 0.01, dp = p_j - p_i,
 * dv = v_j - v_i, clipped to +-10 m and +-6 m/s; missing neighbours are zero rows.
 * Stale entries (older than the timeout) are freed first and never used. Sets
 * CLAE_FLAG_FEW_NEIGHBORS / CLAE_FLAG_NEIGHBOR_DROPPED in *flags; returns how many were
 * found (0..2). */
int clae_neighbors_block(clae_neighbor_table_t *t, const float pos[3], const float vel[3],
                         uint32_t now_ms, float *block, uint32_t *flags);

#endif
