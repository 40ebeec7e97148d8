/* CLAE onboard core: fixed dimensions, capacity limits and status flags.
 *
 * The limits size every buffer of the core (no heap); `clae export firmware` refuses a
 * bundle that does not fit them (clae_sdk/export/limits.py holds the same numbers and a
 * test checks that the two agree).
 */
#ifndef CLAE_CONFIG_H
#define CLAE_CONFIG_H

/* Observation of the base policy: self 19 | two neighbours 2 x 6 | obstacle SDF 3 x 3. */
#define CLAE_SELF_DIM 19
#define CLAE_NUM_NEIGHBORS 2
#define CLAE_NEIGHBOR_FEATURES 6
#define CLAE_NEIGHBOR_DIM (CLAE_NUM_NEIGHBORS * CLAE_NEIGHBOR_FEATURES)
#define CLAE_SDF_DIM 9
#define CLAE_OBS_DIM (CLAE_SELF_DIM + CLAE_NEIGHBOR_DIM + CLAE_SDF_DIM)
/* The SDF at the robot's own position (the 3 x 3 grid's centre). */
#define CLAE_SDF_CENTER (CLAE_SELF_DIM + CLAE_NEIGHBOR_DIM + 4)
#define CLAE_ACTION_DIM 4

/* Capacity limits. */
#define CLAE_MAX_HIDDEN 16        /* base policy encoder width H; fused activation is 3 H */
#define CLAE_MAX_FUSED (3 * CLAE_MAX_HIDDEN)
#define CLAE_MAX_FEED_FORWARD 256 /* base policy tanh layer after the fused activation */
#define CLAE_MAX_D_SAE 512        /* SAE latents */
#define CLAE_MAX_LATENTS 32       /* selected latents k */
#define CLAE_MAX_PARAMS 64        /* edit parameters P per robot */
#define CLAE_MAX_HEAD_DIM 32      /* behavior head of the steering observation (formation: 25) */
#define CLAE_MAX_STEER_OBS (CLAE_MAX_HEAD_DIM + CLAE_MAX_LATENTS + CLAE_MAX_PARAMS)
#define CLAE_MAX_STEER_HIDDEN 128 /* steering actor width */
#define CLAE_MAX_PEERS 10         /* neighbour table entries per robot */
#define CLAE_MAX_OBSTACLES 32     /* a-priori obstacle cylinders */
#define CLAE_MAX_CAMERAS 8        /* a-priori surveillance cameras (camera head) */

/* Observation constants of the simulator (clae_sdk/sim). */
#define CLAE_NEIGHBOR_POS_CLIP 10.0f
#define CLAE_NEIGHBOR_VEL_CLIP 6.0f
#define CLAE_NEIGHBOR_MIN_DIST 0.01f
#define CLAE_SDF_OFFSET 0.1f
#define CLAE_SDF_EMPTY 10.0f
#define CLAE_DEFAULT_NEIGHBOR_TIMEOUT_MS 500u

/* Behavior heads (plugins/clae-formation, plugins/clae-stealth). */
#define CLAE_NUM_TEAMMATES 3        /* formation: the other 3 robots of a 4-robot group */
#define CLAE_TEAMMATE_FEATURES 5    /* xy distance, relative xy position, relative xy velocity */
#define CLAE_CAMERA_GRID_STEP 0.1f  /* camera head: offsets {-0.1, 0, 0.1} m (GRID_STEP) */
#define CLAE_CAMERA_EMPTY 10.0f     /* camera head with no usable camera (nothing watches) */
#define CLAE_DEFAULT_CAMERA_RADIUS 2.5f

/* Range checks of what the ground and the sensors give (firmware/README.md, "Bad data").
 * The room is the simulator's (clae_sdk/sim/params.py, SimConfig.room_low / room_high:
 * x, y in [-5, 5] m, z in [0, 10] m) plus a margin; the app's own watchdog lands sooner,
 * beyond clae.maxXY / clae.maxZ (5 m, 4 m by default). */
#define CLAE_ROOM_HALF_XY 5.0f
#define CLAE_ROOM_Z_LOW 0.0f
#define CLAE_ROOM_Z_HIGH 10.0f
#define CLAE_ROOM_MARGIN 1.0f
#define CLAE_RATE_MAX 35.0f       /* rad/s per axis: the BMI088 gyro's full scale, +-2000
                                     deg/s (34.91 rad/s); a saturated reading passes */
#define CLAE_ROT_TOLERANCE 1e-2f  /* max |(R R^T - I)_ij|; and det R > 0 (no reflection) */
#define CLAE_V_REF_MAX 6.0f       /* m/s per axis of v*: the simulator's speed clip (the
                                     SDK's CBF keeps v* within 1 m/s xy, 0.6 m/s z) */
#define CLAE_OBSTACLE_RADIUS_MAX 5.0f     /* m: a usable obstacle radius is in (0, 5] */
#define CLAE_DEFAULT_OBSTACLE_RADIUS 0.3f /* m: the simulator's (layout.OBSTACLE_SIZE / 2)
                                             and the app's default clae.obsR */
#define CLAE_CAMERA_RADIUS_MAX 10.0f      /* m: a usable camera radius is in (0, 10] */

/* The Cortex-M4F block kernel (clae_kernel_m4.c): on for an ARMv7E-M hard-float build,
 * off elsewhere; -DCLAE_KERNEL_M4=0 forces the portable loop. */
#ifndef CLAE_KERNEL_M4
#if defined(__ARM_ARCH_7EM__) && defined(__ARM_FP) && defined(__ARM_PCS_VFP)
#define CLAE_KERNEL_M4 1
#else
#define CLAE_KERNEL_M4 0
#endif
#endif

/* Status flags returned by clae_step (a bit set; 0 is a clean step). */
#define CLAE_FLAG_STATE_INVALID 0x0001u     /* self state or goal not finite or out of
                                               range (the range flags below): no output */
#define CLAE_FLAG_FEW_NEIGHBORS 0x0002u     /* fewer than 2 fresh neighbours: zero rows */
#define CLAE_FLAG_NEIGHBOR_DROPPED 0x0004u  /* a neighbour was stale or not finite */
#define CLAE_FLAG_OBSTACLE_COUNT 0x0008u    /* obstacle count < 0 or > CLAE_MAX_OBSTACLES */
#define CLAE_FLAG_OBSTACLE_INVALID 0x0010u  /* a non-finite or out-of-room obstacle, or a
                                               non-finite radius, was skipped */
#define CLAE_FLAG_STEER_FALLBACK 0x0020u    /* steering not finite: unedited base policy */
#define CLAE_FLAG_BASE_NONFINITE 0x0040u    /* base policy output not finite: motors off */
#define CLAE_FLAG_STEER_OFF 0x0080u         /* steering disabled or not in the model */
#define CLAE_FLAG_FEW_TEAMMATES 0x0100u     /* formation head: < 3 fresh teammates, zero rows */
#define CLAE_FLAG_CAMERA_COUNT 0x0200u      /* camera count < 0 or > CLAE_MAX_CAMERAS */
#define CLAE_FLAG_CAMERA_INVALID 0x0400u    /* a non-finite or out-of-room camera, or a
                                               non-finite radius, was skipped */
/* Range checks (finite values out of range). The four state checks are refused like a
 * non-finite state: CLAE_FLAG_STATE_INVALID is set with them (no output, motors off, the
 * app lands). */
#define CLAE_FLAG_POS_RANGE 0x0800u         /* own position outside the room + margin */
#define CLAE_FLAG_GOAL_RANGE 0x1000u        /* goal outside the room + margin */
#define CLAE_FLAG_RATE_RANGE 0x2000u        /* a body rate beyond CLAE_RATE_MAX */
#define CLAE_FLAG_ROT_INVALID 0x4000u       /* R not a rotation within CLAE_ROT_TOLERANCE */
#define CLAE_FLAG_V_REF_RANGE 0x8000u       /* velocity head: v* not finite or beyond
                                               CLAE_V_REF_MAX: the decision is refused */
#define CLAE_FLAG_OBSTACLE_RADIUS 0x10000u  /* obstacle radius outside (0, 5] m: 0.3 m used */
#define CLAE_FLAG_CAMERA_RADIUS 0x20000u    /* camera radius outside (0, 10] m: 2.5 m used */

/* Model kinds (written by the exporter). */
#define CLAE_EDIT_AFFINE 1
#define CLAE_EDIT_MULTIPLICATIVE 2
#define CLAE_SPLICE_RECONSTRUCTION 1
#define CLAE_SPLICE_ERROR_PRESERVING 2
#define CLAE_HEAD_BETA 1
#define CLAE_HEAD_GAUSSIAN 2
#define CLAE_HEAD_GAUSSIAN_TANH 3
#define CLAE_BEHAVIOR_VELOCITY 1
#define CLAE_BEHAVIOR_FORMATION 2 /* the SDK's behavior "formation" */
#define CLAE_BEHAVIOR_CAMERA 3    /* the SDK's behavior "stealth" (camera zones) */

/* Steering-policy constants of the SDK (clae_sdk/steering/heads.py). */
#define CLAE_BETA_EPS 1e-6f
#define CLAE_BETA_LOGIT_LIMIT 200.0f
#define CLAE_SOFTPLUS_THRESHOLD 20.0f

#endif
