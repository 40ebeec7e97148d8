/* CLAE steering app: what its parts share (settings, telemetry, the exchange between the
 * 1 kHz out-of-tree controller and the 100 Hz app task). */
#ifndef CLAE_APP_H
#define CLAE_APP_H

#include <stdbool.h>
#include <stdint.h>

#include "clae.h"
#include "stabilizer_types.h"

#define CLAE_APP_PERIOD_MS 10          /* the core runs at 100 Hz */
#define CLAE_APP_COMMAND_TIMEOUT 30    /* ticks (ms) a command stays valid */
#define CLAE_APP_LOG_PARAMS 32         /* edit params logged (affine: gains, then offsets, of the first 16 latents) */
#define CLAE_APP_LOG_LATENTS 16        /* selected latents logged */

/* Params (group "clae"), see clae_app_params.c. */
typedef struct {
  uint8_t enable;      /* 1: the CLAE core flies the robot (force mode) */
  uint8_t steer;       /* 1: steering edits on; 0: the unedited base policy */
  uint8_t behavior;    /* behavior id to steer (must be the compiled model's): CLAE_BEHAVIOR_* */
  uint8_t target_src;  /* 0: goal / v* from params; 1: from the commander setpoint */
  float goal[3];
  float v_ref[3];
  uint8_t group;       /* own formation group (formation head; broadcast by P2P) */
  float side;          /* formation head: target square side s* (m) */
  uint16_t neighbor_timeout_ms;
  uint8_t p2p_divider; /* broadcast own state every N-th step */
  float land_speed;    /* m/s, descent with a good estimate */
  uint16_t land_thrust; /* legacy thrust at the start of a blind descent */
  float land_seconds;  /* blind descent ramp to zero thrust */
  float max_xy;        /* |x|, |y| beyond this: estimate lost */
  float max_z;
  float obstacle_radius;
  float camera_radius; /* camera head: surveillance radius R (m) */
  uint16_t link_timeout_ms; /* ground-link watchdog: land after this long without a
                               heartbeat (0: off) */
} clae_app_settings_t;

extern clae_app_settings_t clae_app_settings;

/* Set the read-only param clae.wHash from the model's source sha256 (hex). */
void clae_app_set_weights_hash(const char *source_sha256);

/* Log variables (groups "claeEdit", "claeLat", "claeTime", "claeCtl"). */
typedef struct {
  float params[CLAE_APP_LOG_PARAMS];
  float latents[CLAE_APP_LOG_LATENTS];
  float forces[4];
  uint32_t step_us;
  uint32_t max_step_us;
  uint32_t steer_step_us; /* the last step that ran the steering policy (every K-th) */
  uint32_t overruns;
  uint32_t flags;
  uint8_t neighbors;
  uint8_t mode;
  uint8_t obstacles;
  uint8_t cameras;
  uint8_t link_lost;  /* 1: the ground-link watchdog fired */
} clae_app_telemetry_t;

extern clae_app_telemetry_t clae_app_telemetry;

/* Controller modes (log claeCtl.mode). */
enum { CLAE_MODE_OFF = 0, CLAE_MODE_FLYING = 1, CLAE_MODE_LANDING = 2, CLAE_MODE_LANDED = 3 };

/* State estimate snapshot written by the controller every tick. */
typedef struct {
  state_t state;
  Axis3f gyro;        /* deg/s, body */
  setpoint_t setpoint; /* the commander's, for target_src = 1 */
  uint32_t tick;
  bool lost;
  bool valid;
} clae_app_snapshot_t;

/* Motor command written by the app task every step. */
typedef struct {
  float forces[4];    /* normalized 0..1, motors M1..M4 */
  uint32_t flags;     /* CLAE_FLAG_* of the step */
  uint32_t tick;      /* controller tick of the state it was computed from */
  bool valid;
} clae_app_command_t;

void clae_app_put_snapshot(const state_t *state, const sensorData_t *sensors,
                           const setpoint_t *setpoint, uint32_t tick, bool lost);
bool clae_app_get_snapshot(clae_app_snapshot_t *out);
void clae_app_put_command(const clae_app_command_t *command);
void clae_app_get_command(clae_app_command_t *out);

/* P2P: broadcast own state, queue received ones, move them into a neighbour table. */
void clae_app_p2p_init(uint8_t own_id);
void clae_app_p2p_broadcast(uint8_t group, const float pos[3], const float vel[3]);
void clae_app_p2p_drain(clae_neighbor_table_t *table);

/* Ground-link watchdog (clae_app_link.c): heartbeats from the app channel, checked by the
 * app task every step, read by the controller. */
#define CLAE_APP_HEARTBEAT 5 /* app-channel packet [5]: the ground station is there */
void clae_app_link_heard(uint32_t now_ms);
void clae_app_link_update(uint32_t now_ms);
bool clae_app_link_lost(void);

/* A-priori obstacles and cameras uploaded over the app channel (see firmware/README.md). */
void clae_app_obstacles_poll(uint32_t now_ms);
const clae_obstacles_t *clae_app_obstacles(void);
void clae_app_obstacles_set_radius(float radius);
const clae_cameras_t *clae_app_cameras(void);
void clae_app_cameras_set_radius(float radius);

#endif
