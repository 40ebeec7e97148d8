/* CLAE steering app: the out-of-tree controller (1 kHz) and its watchdog.
 *
 * clae.enable = 0: the firmware's PID controller flies the commander's setpoints (take-off,
 * hover, manual flight) and nothing of CLAE acts.
 * clae.enable = 1: the motors get the core's forces in force mode (controlModeForce).
 * The watchdog lands instead, and stays landed until clae.enable is set to 0, when:
 *   - the state estimate is lost (not finite, outside clae.maxXY / clae.maxZ, or tumbled);
 *   - the core reports a non-finite state or base-policy output (the core itself already
 *     falls back to the unedited base policy when only the steering output is not finite);
 *   - no fresh command arrived for CLAE_APP_COMMAND_TIMEOUT ms;
 *   - the ground link is lost (no heartbeat for clae.linkTmo ms, clae_app_link.c).
 * The ground-link watchdog also lands an airborne drone with clae.enable = 0 (the
 * commander's setpoints stop counting while the ground station is gone); that landing
 * ends, and the commander flies again, when heartbeats come back.
 * Landing is the PID controller: with a good estimate a level descent at clae.landVz until
 * below 5 cm; with a lost estimate a level attitude hold while the thrust ramps from
 * clae.landThr to 0 in clae.landSec. Then the motors are off. */
#include <math.h>

#include "clae_app.h"
#include "controller.h"
#include "controller_pid.h"
#include "supervisor.h"

#define LANDED_HEIGHT 0.05f
#define STARTUP_GRACE_TICKS 50 /* after enable, the first command may take this long */

static uint8_t mode = CLAE_MODE_OFF;
static uint32_t mode_since;
static bool blind;

void controllerOutOfTreeInit(void) { controllerPidInit(); }

bool controllerOutOfTreeTest(void) { return controllerPidTest(); }

static bool estimate_lost(const state_t *s) {
  const float v[6] = {s->position.x, s->position.y, s->position.z,
                      s->velocity.x, s->velocity.y, s->velocity.z};
  for (int i = 0; i < 6; ++i) {
    if (!isfinite(v[i])) {
      return true;
    }
  }
  const clae_app_settings_t *cfg = &clae_app_settings;
  return fabsf(s->position.x) > cfg->max_xy || fabsf(s->position.y) > cfg->max_xy ||
         s->position.z > cfg->max_z || supervisorIsTumbled();
}

static void motors_off(control_t *control) {
  control->controlMode = controlModeForce;
  for (int i = 0; i < STABILIZER_NR_OF_MOTORS; ++i) {
    control->normalizedForces[i] = 0.0f;
  }
}

static void start_landing(uint32_t tick, bool lost) {
  mode = CLAE_MODE_LANDING;
  mode_since = tick;
  blind = lost;
  controllerPidInit(); /* fresh integrators for the landing */
}

static void land(control_t *control, const sensorData_t *sensors, const state_t *state,
                 uint32_t tick) {
  setpoint_t sp = {0};
  sp.mode.roll = modeAbs;
  sp.mode.pitch = modeAbs;
  sp.mode.yaw = modeVelocity;
  const clae_app_settings_t *cfg = &clae_app_settings;
  const float elapsed = (float)(tick - mode_since) / (float)RATE_MAIN_LOOP;
  if (blind) {
    const float left = cfg->land_seconds > 0.0f ? 1.0f - elapsed / cfg->land_seconds : 0.0f;
    if (left <= 0.0f) {
      mode = CLAE_MODE_LANDED;
      motors_off(control);
      return;
    }
    sp.thrust = (float)cfg->land_thrust * left;
  } else {
    if (state->position.z < LANDED_HEIGHT) {
      mode = CLAE_MODE_LANDED;
      motors_off(control);
      return;
    }
    sp.mode.x = modeVelocity;
    sp.mode.y = modeVelocity;
    sp.mode.z = modeVelocity;
    sp.mode.roll = modeDisable;
    sp.mode.pitch = modeDisable;
    sp.velocity.z = -cfg->land_speed;
  }
  control->controlMode = controlModeLegacy;
  controllerPid(control, &sp, sensors, state, tick);
}

static bool command_usable(const clae_app_command_t *c, uint32_t tick) {
  if (!c->valid || tick - c->tick > CLAE_APP_COMMAND_TIMEOUT) {
    return false;
  }
  return !(c->flags & (CLAE_FLAG_STATE_INVALID | CLAE_FLAG_BASE_NONFINITE));
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t tick) {
  const bool lost = estimate_lost(state);
  const bool link_lost = clae_app_link_lost();
  clae_app_put_snapshot(state, sensors, setpoint, tick, lost);
  if (!clae_app_settings.enable) {
    if (link_lost && mode == CLAE_MODE_OFF && state->position.z > LANDED_HEIGHT) {
      start_landing(tick, lost); /* the ground station is gone: land on our own */
    } else if (!link_lost || mode == CLAE_MODE_OFF) {
      mode = CLAE_MODE_OFF;
      control->controlMode = controlModeLegacy;
      controllerPid(control, setpoint, sensors, state, tick);
      clae_app_telemetry.mode = mode;
      return;
    }
  } else if (mode == CLAE_MODE_OFF) {
    mode = CLAE_MODE_FLYING;
    mode_since = tick;
  }
  if (mode == CLAE_MODE_FLYING) {
    clae_app_command_t command;
    clae_app_get_command(&command);
    const bool starting = tick - mode_since < STARTUP_GRACE_TICKS &&
                          (!command.valid || command.tick < mode_since);
    if (lost) {
      start_landing(tick, true);
    } else if (link_lost) {
      start_landing(tick, false);
    } else if (starting) {
      controllerPid(control, setpoint, sensors, state, tick); /* until the first command */
    } else if (!command_usable(&command, tick)) {
      start_landing(tick, false);
    } else {
      control->controlMode = controlModeForce;
      for (int i = 0; i < STABILIZER_NR_OF_MOTORS; ++i) {
        control->normalizedForces[i] = command.forces[i];
        clae_app_telemetry.forces[i] = command.forces[i];
      }
    }
  }
  if (mode == CLAE_MODE_LANDING) {
    land(control, sensors, state, tick);
  } else if (mode == CLAE_MODE_LANDED) {
    motors_off(control);
  }
  clae_app_telemetry.mode = mode;
}
