/* CLAE steering app: the 100 Hz task running the core from the state estimate.
 *
 * Each step: read the app channel (obstacle / camera uploads, the ground station's
 * heartbeat) and check the ground link; take the controller's latest state snapshot and
 * queued neighbour states; run clae_step; hand the motor forces to the controller; broadcast
 * the own state; update the logs. The controller (clae_app_controller.c) applies the
 * forces at 1 kHz and owns every fallback. */
#include <math.h>
#include <string.h>

#include "FreeRTOS.h"
#include "app.h"
#include "clae_app.h"
#include "configblock.h"
#include "task.h"
#include "usec_time.h"

#define DEBUG_MODULE "CLAE"
#include "debug.h"

#define DEG_TO_RAD 0.017453292f
#define CLAE_APP_HASH_SHOWN 16 /* characters of the weights hash printed at start-up */

static clae_robot_t robot;
static clae_scratch_t scratch;
static clae_output_t output;

static void self_from_snapshot(const clae_app_snapshot_t *s, clae_self_state_t *self) {
  const state_t *st = &s->state;
  self->pos[0] = st->position.x;
  self->pos[1] = st->position.y;
  self->pos[2] = st->position.z;
  self->vel[0] = st->velocity.x;
  self->vel[1] = st->velocity.y;
  self->vel[2] = st->velocity.z;
  clae_rot_from_quat(st->attitudeQuaternion.x, st->attitudeQuaternion.y,
                     st->attitudeQuaternion.z, st->attitudeQuaternion.w, self->rot);
  self->omega[0] = s->gyro.x * DEG_TO_RAD;
  self->omega[1] = s->gyro.y * DEG_TO_RAD;
  self->omega[2] = s->gyro.z * DEG_TO_RAD;
}

/* Goal and v*: from the params, or from the commander's setpoint (position when absolute,
 * velocity when given) with target_src = 1. The formation group and s*: from the params. */
static void targets_from(const clae_app_snapshot_t *s, clae_targets_t *t) {
  const clae_app_settings_t *cfg = &clae_app_settings;
  memcpy(t->goal, cfg->goal, sizeof t->goal);
  memcpy(t->v_ref, cfg->v_ref, sizeof t->v_ref);
  t->side = cfg->side;
  t->group = cfg->group;
  if (cfg->target_src != 1) {
    return;
  }
  const setpoint_t *sp = &s->setpoint;
  if (sp->mode.x == modeAbs && sp->mode.y == modeAbs && sp->mode.z == modeAbs) {
    t->goal[0] = sp->position.x;
    t->goal[1] = sp->position.y;
    t->goal[2] = sp->position.z;
  }
  t->v_ref[0] = sp->velocity.x;
  t->v_ref[1] = sp->velocity.y;
  t->v_ref[2] = sp->velocity.z;
}

static void publish(const clae_model_t *m, uint32_t tick) {
  clae_app_command_t command = {{0.0f}, output.flags, tick, true};
  for (int i = 0; i < CLAE_ACTION_DIM; ++i) {
    command.forces[i] = clae_action_to_force(output.actions[i]);
  }
  clae_app_put_command(&command);
  const int p = m->steer ? m->steer->num_params : 0, k = m->steer ? m->steer->num_latents : 0;
  /* affine ([m_1..m_k, c_1..c_k]): the gains, then the offsets, of the first latents whose
   * pair fits the log; otherwise the first params */
  const bool affine = m->steer && m->steer->edit_form == CLAE_EDIT_AFFINE;
  const int shown = affine ? (k < CLAE_APP_LOG_PARAMS / 2 ? k : CLAE_APP_LOG_PARAMS / 2) : p;
  for (int i = 0; i < CLAE_APP_LOG_PARAMS; ++i) {
    const int from = affine && i >= shown ? k + i - shown : i;
    clae_app_telemetry.params[i] = i < (affine ? 2 * shown : p) ? output.params[from] : 0.0f;
  }
  for (int i = 0; i < CLAE_APP_LOG_LATENTS; ++i) {
    clae_app_telemetry.latents[i] = i < k ? output.selected[i] : 0.0f;
  }
  clae_app_telemetry.flags = output.flags;
  clae_app_telemetry.neighbors = (uint8_t)output.neighbors;
}

static void run_step(const clae_model_t *m, const clae_app_snapshot_t *snap, uint32_t now_ms) {
  clae_self_state_t self;
  clae_targets_t targets;
  self_from_snapshot(snap, &self);
  targets_from(snap, &targets);
  const int steer = clae_app_settings.steer && m->steer &&
                    clae_app_settings.behavior == m->steer->behavior;
  robot.neighbors.timeout_ms = clae_app_settings.neighbor_timeout_ms
                                   ? clae_app_settings.neighbor_timeout_ms
                                   : CLAE_DEFAULT_NEIGHBOR_TIMEOUT_MS;
  const uint64_t start = usecTimestamp();
  clae_step(m, &robot, &self, &targets, clae_app_obstacles(), clae_app_cameras(), now_ms, steer,
            &scratch, &output);
  const uint32_t spent = (uint32_t)(usecTimestamp() - start);
  clae_app_telemetry.step_us = spent;
  if (output.steered) {
    clae_app_telemetry.steer_step_us = spent;
  }
  if (spent > clae_app_telemetry.max_step_us) {
    clae_app_telemetry.max_step_us = spent;
  }
  if (spent > 1000u * CLAE_APP_PERIOD_MS) {
    clae_app_telemetry.overruns++;
  }
  publish(m, snap->tick);
}

void appMain(void) {
  const clae_model_t *m = clae_model();
  if (clae_model_check(m) != 0) {
    DEBUG_PRINT("the compiled model does not fit the core (%d); CLAE stays off\n",
                clae_model_check(m));
    while (1) {
      vTaskDelay(M2T(1000));
    }
  }
  clae_app_set_weights_hash(m->source_sha256);
  clae_robot_init(&robot, m, clae_app_settings.neighbor_timeout_ms);
  clae_app_p2p_init((uint8_t)(configblockGetRadioAddress() & 0xFF));
  /* the firmware's printf (eprintf) has no precision field: "%.16s" would loop forever, so
   * the hash prefix is cut here and printed with a plain %s (firmware/tools/eprintf_check.py
   * checks every format string the app prints against eprintf's rules) */
  char hash[CLAE_APP_HASH_SHOWN + 1];
  size_t shown = 0;
  while (shown < CLAE_APP_HASH_SHOWN && m->source_sha256[shown] != '\0') {
    hash[shown] = m->source_sha256[shown];
    ++shown;
  }
  hash[shown] = '\0';
  DEBUG_PRINT("model %s..., steering %s\n", hash, m->steer ? "on" : "absent");
  uint8_t was_enabled = 0;
  uint32_t step = 0;
  TickType_t wake = xTaskGetTickCount();
  while (1) {
    vTaskDelayUntil(&wake, M2T(CLAE_APP_PERIOD_MS));
    const uint32_t now_ms = T2M(xTaskGetTickCount());
    clae_app_obstacles_poll(now_ms);
    clae_app_link_update(now_ms);
    clae_app_p2p_drain(&robot.neighbors);
    clae_app_snapshot_t snap;
    if (!clae_app_get_snapshot(&snap)) {
      continue;
    }
    if (clae_app_settings.enable && !was_enabled) {
      clae_robot_reset_params(&robot, m); /* a new episode starts at the identity edit */
    }
    was_enabled = clae_app_settings.enable;
    run_step(m, &snap, now_ms);
    const uint8_t divider = clae_app_settings.p2p_divider ? clae_app_settings.p2p_divider : 1;
    if (++step % divider == 0) {
      const float pos[3] = {snap.state.position.x, snap.state.position.y,
                            snap.state.position.z};
      const float vel[3] = {snap.state.velocity.x, snap.state.velocity.y,
                            snap.state.velocity.z};
      if (isfinite(pos[0]) && isfinite(pos[1]) && isfinite(pos[2])) {
        clae_app_p2p_broadcast(clae_app_settings.group, pos, vel);
      }
    }
  }
}
