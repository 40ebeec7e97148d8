/* CLAE onboard core: the model description (weights live in flash as static const float).
 *
 * A generated header (`clae export firmware`) fills one clae_model_t; every matrix is
 * row-major [out][in], so each output is one contiguous dot product.
 */
#ifndef CLAE_MODEL_H
#define CLAE_MODEL_H

#include <stdint.h>

#include "clae_config.h"

/* y = W x + b with W in 4-row blocks (above); b (out values) may be NULL. */
typedef struct {
  uint16_t in;
  uint16_t out;
  const float *w;
  const float *b;
} clae_linear_t;

/* The attention navigation policy, split at the fused activation (3 H values). */
typedef struct {
  uint16_t hidden;       /* H */
  uint16_t feed_forward; /* width of the tanh layer after the fused activation */
  const float *obs_mean; /* CLAE_OBS_DIM: obs is standardised as (o - mean) * scale */
  const float *obs_scale;
  clae_linear_t self_enc[2], neighbor_enc[2], obstacle_enc[2]; /* Linear-tanh-Linear-tanh */
  clae_linear_t wq, wk, wv;                                     /* H -> H, no bias */
  const float *norm_w, *norm_b;                                 /* LayerNorm over H */
  float norm_eps;
  float att_scale; /* 1 / sqrt(H) */
  clae_linear_t feed_forward_layer; /* 3 H -> feed_forward, tanh */
  clae_linear_t head;               /* feed_forward -> 4, tanh */
} clae_base_model_t;

/* A standard (ReLU) SAE: l = relu(W_enc^T (x - b_dec) + b_enc), x_hat = W_dec^T l + b_dec.
 *
 * Dense (reconstruction splice, or no steering policy): enc is the layer d_in -> d_sae
 * (W_enc^T, b_enc) and dec the layer d_sae -> d_in (W_dec^T, b_dec).
 * Selected (error-preserving splice, selected_only = 1): only the steering policy's k
 * latents S are stored, in its order: enc is d_in -> k (W_enc[:, S]^T, b_enc[S]) and dec
 * is k -> d_in without bias (W_dec[S]^T), so x + D(l') - D(l) = x + dec(l'_S - l_S). */
typedef struct {
  uint16_t d_in;
  uint16_t d_sae;               /* latents of the trained SAE (all of them, even if selected) */
  uint8_t apply_b_dec_to_input;
  uint8_t selected_only;        /* 1: enc / dec hold only the k selected latents */
  const float *b_dec;           /* d_in */
  clae_linear_t enc;
  clae_linear_t dec;
} clae_sae_model_t;

/* The steering policy (actor) and the edit it drives. */
typedef struct {
  uint8_t behavior;  /* CLAE_BEHAVIOR_* */
  uint8_t edit_form; /* CLAE_EDIT_* */
  uint8_t splice;    /* CLAE_SPLICE_* */
  uint8_t head_type; /* CLAE_HEAD_* */
  uint16_t head_dim;
  uint16_t num_latents; /* k */
  uint16_t num_params;  /* P */
  uint16_t obs_dim;     /* head_dim + k + P */
  uint16_t action_repeat; /* K: the actor acts every K-th step, its params held in between */
  float fade_near;           /* the edit flown is identity + w (params - identity), w = */
  float fade_far;            /* clamp((sdf - near) / (far - near), 0, 1); both 0: no fade */
  const uint16_t *latents;   /* k selected latent indices */
  const float *edit_low;     /* P: the edit form's bounds (clamp, unit coordinates) */
  const float *edit_high;
  const float *identity;     /* P: parameters that change nothing */
  const float *action_low;   /* P: the actor's action box */
  const float *action_high;
  const float *norm_mean;    /* obs_dim, or NULL: the actor's running observation norm, */
  const float *norm_std;     /* obs' = clamp((obs - mean) / std, -clip, clip), std = */
  float norm_clip;           /* sqrt(var + eps) as the SDK computes it */
  clae_linear_t layer[2];    /* obs_dim -> hidden -> hidden, tanh */
  clae_linear_t out;         /* beta: hidden -> 2 P logits; gaussian: hidden -> P means */
} clae_steer_model_t;

typedef struct {
  const clae_base_model_t *base;
  const clae_sae_model_t *sae;     /* NULL: base policy only */
  const clae_steer_model_t *steer; /* NULL: base policy only */
  const char *source_sha256;
} clae_model_t;

/* 0 if every size fits the limits of clae_config.h and the parts agree, else a code < 0. */
int clae_model_check(const clae_model_t *model);

#endif
