/* CLAE steering app: the ground-link watchdog.
 *
 * The ground station sends a heartbeat over the app channel ([5], clae_app_obstacles.c
 * reads the channel) at least every 100 ms while it flies the swarm. Once one has arrived,
 * no heartbeat for clae.linkTmo ms (0: never) marks the link lost, and the controller lands
 * on its own (clae_app_controller.c) until heartbeats come back. */
#include "clae_app.h"

static uint32_t last_ms;
static bool heard;
static volatile bool lost;

void clae_app_link_heard(uint32_t now_ms) {
  last_ms = now_ms;
  heard = true;
}

void clae_app_link_update(uint32_t now_ms) {
  const uint16_t timeout = clae_app_settings.link_timeout_ms;
  lost = heard && timeout != 0 && now_ms - last_ms > timeout;
  clae_app_telemetry.link_lost = lost ? 1 : 0;
}

bool clae_app_link_lost(void) { return lost; }
