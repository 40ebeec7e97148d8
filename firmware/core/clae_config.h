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
#define CLAE_FLAG_STATE_INVALID 0x0001u     /* non-finite self state or goal: no output */
#define CLAE_FLAG_FEW_NEIGHBORS 0x0002u     /* fewer than 2 fresh neighbours: zero rows */
#define CLAE_FLAG_NEIGHBOR_DROPPED 0x0004u  /* a neighbour was stale or not finite */
#define CLAE_FLAG_OBSTACLE_COUNT 0x0008u    /* obstacle count < 0 or > CLAE_MAX_OBSTACLES */
#define CLAE_FLAG_OBSTACLE_INVALID 0x0010u  /* a non-finite obstacle or radius was skipped */
#define CLAE_FLAG_STEER_FALLBACK 0x0020u    /* steering not finite: unedited base policy */
#define CLAE_FLAG_BASE_NONFINITE 0x0040u    /* base policy output not finite: motors off */
#define CLAE_FLAG_STEER_OFF 0x0080u         /* steering disabled or not in the model */
#define CLAE_FLAG_FEW_TEAMMATES 0x0100u     /* formation head: < 3 fresh teammates, zero rows */
#define CLAE_FLAG_CAMERA_COUNT 0x0200u      /* camera count < 0 or > CLAE_MAX_CAMERAS */
#define CLAE_FLAG_CAMERA_INVALID 0x0400u    /* a non-finite camera or radius was skipped */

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
