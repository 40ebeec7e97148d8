/* CLAE steering app: a-priori obstacle cylinders and surveillance cameras uploaded over the
 * CRTP app channel.
 *
 * Obstacles (<= 30 bytes): command u8 (1: obstacles, 2: clear), first index u8, total
 * count u8, n u8 (0..3), then n (x, y) float32 pairs (world, m). The list is used once its
 * last packet (first + n == total) has arrived; a total above CLAE_MAX_OBSTACLES keeps the
 * first CLAE_MAX_OBSTACLES. The radius is the param clae.obsR.
 * Cameras, the same way: command u8 (3: cameras, 4: clear), first u8, total u8, n u8 (0..1),
 * then n (x, y, facing x, facing y) float32 rows (world; a unit facing vector); a total
 * above CLAE_MAX_CAMERAS keeps the first CLAE_MAX_CAMERAS. The radius is the param
 * clae.camR. A packet [5] is the ground station's heartbeat (clae_app_link.c). */
#include <string.h>

#include "app_channel.h"
#include "clae_app.h"

#define CLAE_OBSTACLES_SET 1
#define CLAE_OBSTACLES_CLEAR 2
#define CLAE_CAMERAS_SET 3
#define CLAE_CAMERAS_CLEAR 4
#define CLAE_OBSTACLES_PER_PACKET 3
#define CLAE_CAMERAS_PER_PACKET 1

static clae_obstacles_t active;
static float staged[CLAE_MAX_OBSTACLES][2];
static float radius = 0.3f;
static clae_cameras_t cameras;
static float staged_cameras[CLAE_MAX_CAMERAS][4];
static float camera_radius = CLAE_DEFAULT_CAMERA_RADIUS;

static void handle_cameras(const uint8_t *p, size_t size) {
  const int first = p[1], total = p[2], n = p[3];
  if (n > CLAE_CAMERAS_PER_PACKET || size != (size_t)(4 + 16 * n)) {
    return;
  }
  for (int i = 0; i < n; ++i) {
    if (first + i < CLAE_MAX_CAMERAS) {
      memcpy(staged_cameras[first + i], p + 4 + 16 * i, 16);
    }
  }
  if (first + n == total) {
    clae_cameras_set(&cameras, &staged_cameras[0][0], total, camera_radius);
  }
}

static void handle(const uint8_t *p, size_t size, uint32_t now_ms) {
  if (size >= 1 && p[0] == CLAE_APP_HEARTBEAT) {
    clae_app_link_heard(now_ms);
    return;
  }
  if (size >= 1 && p[0] == CLAE_OBSTACLES_CLEAR) {
    clae_obstacles_set(&active, NULL, 0, radius);
    return;
  }
  if (size >= 1 && p[0] == CLAE_CAMERAS_CLEAR) {
    clae_cameras_set(&cameras, NULL, 0, camera_radius);
    return;
  }
  if (size >= 4 && p[0] == CLAE_CAMERAS_SET) {
    handle_cameras(p, size);
    return;
  }
  if (size < 4 || p[0] != CLAE_OBSTACLES_SET) {
    return;
  }
  const int first = p[1], total = p[2], n = p[3];
  if (n > CLAE_OBSTACLES_PER_PACKET || size != (size_t)(4 + 8 * n)) {
    return;
  }
  for (int i = 0; i < n; ++i) {
    if (first + i < CLAE_MAX_OBSTACLES) {
      memcpy(staged[first + i], p + 4 + 8 * i, 8);
    }
  }
  if (first + n == total) {
    clae_obstacles_set(&active, &staged[0][0], total, radius);
  }
}

void clae_app_obstacles_poll(uint32_t now_ms) {
  uint8_t packet[APPCHANNEL_MTU];
  size_t size;
  while ((size = appchannelReceiveDataPacket(packet, sizeof packet, 0)) > 0) {
    handle(packet, size, now_ms);
  }
  clae_app_telemetry.obstacles = (uint8_t)active.count;
  clae_app_telemetry.cameras = (uint8_t)cameras.count;
}

const clae_obstacles_t *clae_app_obstacles(void) { return &active; }

void clae_app_obstacles_set_radius(float r) {
  radius = r;
  active.radius = r;
}

const clae_cameras_t *clae_app_cameras(void) { return &cameras; }

void clae_app_cameras_set_radius(float r) {
  camera_radius = r;
  cameras.radius = r;
}
