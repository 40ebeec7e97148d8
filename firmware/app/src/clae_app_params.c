/* CLAE steering app: params (group "clae") and log groups ("claeEdit", "claeLat",
 * "claeTime", "claeCtl"); firmware/README.md lists them. */
#include "clae_app.h"
#include "log.h"
#include "param.h"

clae_app_settings_t clae_app_settings = {
    .enable = 0,
    .steer = 1,
    .behavior = CLAE_BEHAVIOR_VELOCITY,
    .target_src = 0,
    .goal = {0.0f, 0.0f, 1.0f},
    .v_ref = {0.0f, 0.0f, 0.0f},
    .group = 0,
    .side = 0.5f,
    .neighbor_timeout_ms = CLAE_DEFAULT_NEIGHBOR_TIMEOUT_MS,
    .p2p_divider = 2,
    .land_speed = 0.3f,
    .land_thrust = 36000,
    .land_seconds = 3.0f,
    .max_xy = 5.0f,
    .max_z = 4.0f,
    .obstacle_radius = 0.3f,
    .camera_radius = CLAE_DEFAULT_CAMERA_RADIUS,
    .link_timeout_ms = 1000,
};

clae_app_telemetry_t clae_app_telemetry;

/* The first 4 bytes of the compiled weights header's source sha256, big-endian (read-only
 * param clae.wHash): `clae hw deploy` compares it with the bundle it deploys. */
static uint32_t weights_hash;

void clae_app_set_weights_hash(const char *source_sha256) {
  uint32_t value = 0;
  for (int i = 0; i < 8 && source_sha256[i] != '\0'; ++i) {
    const char c = source_sha256[i];
    const uint32_t digit = (c >= '0' && c <= '9')   ? (uint32_t)(c - '0')
                           : (c >= 'a' && c <= 'f') ? (uint32_t)(c - 'a' + 10)
                           : (c >= 'A' && c <= 'F') ? (uint32_t)(c - 'A' + 10)
                                                    : 0u;
    value = (value << 4) | digit;
  }
  weights_hash = value;
}

static void radius_changed(void) {
  clae_app_obstacles_set_radius(clae_app_settings.obstacle_radius);
}

static void camera_radius_changed(void) {
  clae_app_cameras_set_radius(clae_app_settings.camera_radius);
}

PARAM_GROUP_START(clae)
PARAM_ADD(PARAM_UINT32 | PARAM_RONLY, wHash, &weights_hash)
PARAM_ADD(PARAM_UINT8, enable, &clae_app_settings.enable)
PARAM_ADD(PARAM_UINT8, steer, &clae_app_settings.steer)
PARAM_ADD(PARAM_UINT8, behavior, &clae_app_settings.behavior)
PARAM_ADD(PARAM_UINT8, tgtSrc, &clae_app_settings.target_src)
PARAM_ADD(PARAM_FLOAT, goalX, &clae_app_settings.goal[0])
PARAM_ADD(PARAM_FLOAT, goalY, &clae_app_settings.goal[1])
PARAM_ADD(PARAM_FLOAT, goalZ, &clae_app_settings.goal[2])
PARAM_ADD(PARAM_FLOAT, vrefX, &clae_app_settings.v_ref[0])
PARAM_ADD(PARAM_FLOAT, vrefY, &clae_app_settings.v_ref[1])
PARAM_ADD(PARAM_FLOAT, vrefZ, &clae_app_settings.v_ref[2])
PARAM_ADD(PARAM_UINT8, group, &clae_app_settings.group)
PARAM_ADD(PARAM_FLOAT, side, &clae_app_settings.side)
PARAM_ADD(PARAM_UINT16, nbrTmo, &clae_app_settings.neighbor_timeout_ms)
PARAM_ADD(PARAM_UINT8, p2pDiv, &clae_app_settings.p2p_divider)
PARAM_ADD(PARAM_FLOAT, landVz, &clae_app_settings.land_speed)
PARAM_ADD(PARAM_UINT16, landThr, &clae_app_settings.land_thrust)
PARAM_ADD(PARAM_FLOAT, landSec, &clae_app_settings.land_seconds)
PARAM_ADD(PARAM_FLOAT, maxXY, &clae_app_settings.max_xy)
PARAM_ADD(PARAM_FLOAT, maxZ, &clae_app_settings.max_z)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, obsR, &clae_app_settings.obstacle_radius, radius_changed)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, camR, &clae_app_settings.camera_radius, camera_radius_changed)
PARAM_ADD(PARAM_UINT16, linkTmo, &clae_app_settings.link_timeout_ms)
PARAM_GROUP_STOP(clae)

LOG_GROUP_START(claeEdit)
LOG_ADD(LOG_FLOAT, p0, &clae_app_telemetry.params[0])
LOG_ADD(LOG_FLOAT, p1, &clae_app_telemetry.params[1])
LOG_ADD(LOG_FLOAT, p2, &clae_app_telemetry.params[2])
LOG_ADD(LOG_FLOAT, p3, &clae_app_telemetry.params[3])
LOG_ADD(LOG_FLOAT, p4, &clae_app_telemetry.params[4])
LOG_ADD(LOG_FLOAT, p5, &clae_app_telemetry.params[5])
LOG_ADD(LOG_FLOAT, p6, &clae_app_telemetry.params[6])
LOG_ADD(LOG_FLOAT, p7, &clae_app_telemetry.params[7])
LOG_ADD(LOG_FLOAT, p8, &clae_app_telemetry.params[8])
LOG_ADD(LOG_FLOAT, p9, &clae_app_telemetry.params[9])
LOG_ADD(LOG_FLOAT, p10, &clae_app_telemetry.params[10])
LOG_ADD(LOG_FLOAT, p11, &clae_app_telemetry.params[11])
LOG_ADD(LOG_FLOAT, p12, &clae_app_telemetry.params[12])
LOG_ADD(LOG_FLOAT, p13, &clae_app_telemetry.params[13])
LOG_ADD(LOG_FLOAT, p14, &clae_app_telemetry.params[14])
LOG_ADD(LOG_FLOAT, p15, &clae_app_telemetry.params[15])
LOG_ADD(LOG_FLOAT, p16, &clae_app_telemetry.params[16])
LOG_ADD(LOG_FLOAT, p17, &clae_app_telemetry.params[17])
LOG_ADD(LOG_FLOAT, p18, &clae_app_telemetry.params[18])
LOG_ADD(LOG_FLOAT, p19, &clae_app_telemetry.params[19])
LOG_ADD(LOG_FLOAT, p20, &clae_app_telemetry.params[20])
LOG_ADD(LOG_FLOAT, p21, &clae_app_telemetry.params[21])
LOG_ADD(LOG_FLOAT, p22, &clae_app_telemetry.params[22])
LOG_ADD(LOG_FLOAT, p23, &clae_app_telemetry.params[23])
LOG_ADD(LOG_FLOAT, p24, &clae_app_telemetry.params[24])
LOG_ADD(LOG_FLOAT, p25, &clae_app_telemetry.params[25])
LOG_ADD(LOG_FLOAT, p26, &clae_app_telemetry.params[26])
LOG_ADD(LOG_FLOAT, p27, &clae_app_telemetry.params[27])
LOG_ADD(LOG_FLOAT, p28, &clae_app_telemetry.params[28])
LOG_ADD(LOG_FLOAT, p29, &clae_app_telemetry.params[29])
LOG_ADD(LOG_FLOAT, p30, &clae_app_telemetry.params[30])
LOG_ADD(LOG_FLOAT, p31, &clae_app_telemetry.params[31])
LOG_GROUP_STOP(claeEdit)

LOG_GROUP_START(claeLat)
LOG_ADD(LOG_FLOAT, l0, &clae_app_telemetry.latents[0])
LOG_ADD(LOG_FLOAT, l1, &clae_app_telemetry.latents[1])
LOG_ADD(LOG_FLOAT, l2, &clae_app_telemetry.latents[2])
LOG_ADD(LOG_FLOAT, l3, &clae_app_telemetry.latents[3])
LOG_ADD(LOG_FLOAT, l4, &clae_app_telemetry.latents[4])
LOG_ADD(LOG_FLOAT, l5, &clae_app_telemetry.latents[5])
LOG_ADD(LOG_FLOAT, l6, &clae_app_telemetry.latents[6])
LOG_ADD(LOG_FLOAT, l7, &clae_app_telemetry.latents[7])
LOG_ADD(LOG_FLOAT, l8, &clae_app_telemetry.latents[8])
LOG_ADD(LOG_FLOAT, l9, &clae_app_telemetry.latents[9])
LOG_ADD(LOG_FLOAT, l10, &clae_app_telemetry.latents[10])
LOG_ADD(LOG_FLOAT, l11, &clae_app_telemetry.latents[11])
LOG_ADD(LOG_FLOAT, l12, &clae_app_telemetry.latents[12])
LOG_ADD(LOG_FLOAT, l13, &clae_app_telemetry.latents[13])
LOG_ADD(LOG_FLOAT, l14, &clae_app_telemetry.latents[14])
LOG_ADD(LOG_FLOAT, l15, &clae_app_telemetry.latents[15])
LOG_GROUP_STOP(claeLat)

LOG_GROUP_START(claeTime)
LOG_ADD(LOG_UINT32, stepUs, &clae_app_telemetry.step_us)
LOG_ADD(LOG_UINT32, maxUs, &clae_app_telemetry.max_step_us)
LOG_ADD(LOG_UINT32, steerUs, &clae_app_telemetry.steer_step_us)
LOG_ADD(LOG_UINT32, overruns, &clae_app_telemetry.overruns)
LOG_GROUP_STOP(claeTime)

LOG_GROUP_START(claeCtl)
LOG_ADD(LOG_FLOAT, f0, &clae_app_telemetry.forces[0])
LOG_ADD(LOG_FLOAT, f1, &clae_app_telemetry.forces[1])
LOG_ADD(LOG_FLOAT, f2, &clae_app_telemetry.forces[2])
LOG_ADD(LOG_FLOAT, f3, &clae_app_telemetry.forces[3])
LOG_ADD(LOG_UINT32, flags, &clae_app_telemetry.flags)
LOG_ADD(LOG_UINT8, mode, &clae_app_telemetry.mode)
LOG_ADD(LOG_UINT8, nbrs, &clae_app_telemetry.neighbors)
LOG_ADD(LOG_UINT8, obstacles, &clae_app_telemetry.obstacles)
LOG_ADD(LOG_UINT8, cameras, &clae_app_telemetry.cameras)
LOG_ADD(LOG_UINT8, linkLost, &clae_app_telemetry.link_lost)
LOG_GROUP_STOP(claeCtl)
