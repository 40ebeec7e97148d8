/* CLAE onboard core: checking a model against the core's limits. */
#include "clae_model.h"

#include <math.h>
#include <stddef.h>

#include "clae_behavior.h"

static int linear_ok(const clae_linear_t *l, int in, int out) {
  return l->w != NULL && l->in == in && l->out == out;
}

static int base_ok(const clae_base_model_t *b) {
  const int h = b->hidden, ff = b->feed_forward;
  if (h < 1 || h > CLAE_MAX_HIDDEN || ff < 1 || ff > CLAE_MAX_FEED_FORWARD) {
    return 0;
  }
  return linear_ok(&b->wq, h, h) && linear_ok(&b->wk, h, h) && linear_ok(&b->wv, h, h) &&
         linear_ok(&b->self_enc[0], CLAE_SELF_DIM, h) && linear_ok(&b->self_enc[1], h, h) &&
         linear_ok(&b->neighbor_enc[0], CLAE_NEIGHBOR_DIM, h) &&
         linear_ok(&b->neighbor_enc[1], h, h) &&
         linear_ok(&b->obstacle_enc[0], CLAE_SDF_DIM, h) &&
         linear_ok(&b->obstacle_enc[1], h, h) &&
         linear_ok(&b->feed_forward_layer, 3 * h, ff) &&
         linear_ok(&b->head, ff, CLAE_ACTION_DIM);
}

static int steer_ok(const clae_steer_model_t *s, const clae_sae_model_t *sae) {
  const int k = s->num_latents, p = s->num_params;
  const int hidden = s->layer[0].out;
  const int outputs = s->head_type == CLAE_HEAD_BETA ? 2 * p : p;
  if (k < 1 || k > CLAE_MAX_LATENTS || p < 1 || p > CLAE_MAX_PARAMS || s->action_repeat < 1) {
    return 0;
  }
  if (!(s->fade_near == 0.0f && s->fade_far == 0.0f) &&
      !(s->fade_near >= 0.0f && s->fade_near < s->fade_far && isfinite(s->fade_far))) {
    return 0;
  }
  if (p != (s->edit_form == CLAE_EDIT_AFFINE ? 2 * k : k)) {
    return 0;
  }
  if (clae_behavior_head_dim(s->behavior) != s->head_dim || s->head_dim < 1 ||
      s->head_dim > CLAE_MAX_HEAD_DIM || s->obs_dim != s->head_dim + k + p) {
    return 0;
  }
  if (hidden < 1 || hidden > CLAE_MAX_STEER_HIDDEN) {
    return 0;
  }
  /* the error-preserving splice runs on the selected latents only, reconstruction on all */
  if ((s->splice == CLAE_SPLICE_ERROR_PRESERVING) != (sae->selected_only == 1) ||
      (s->splice != CLAE_SPLICE_ERROR_PRESERVING && s->splice != CLAE_SPLICE_RECONSTRUCTION)) {
    return 0;
  }
  if (sae->selected_only && (sae->enc.out != k || sae->dec.in != k)) {
    return 0;
  }
  for (int i = 0; i < k; ++i) {
    if (s->latents[i] >= sae->d_sae) {
      return 0;
    }
  }
  return linear_ok(&s->layer[0], s->obs_dim, hidden) && linear_ok(&s->layer[1], hidden, hidden) &&
         linear_ok(&s->out, hidden, outputs);
}

/* Dense: every latent, at most CLAE_MAX_D_SAE; selected: the k of the steering policy
 * (checked against it in steer_ok), any d_sae. */
static int sae_ok(const clae_sae_model_t *sae, int fused) {
  if (sae->d_in != fused || sae->d_sae < 1 || !sae->b_dec ||
      (!sae->selected_only && sae->d_sae > CLAE_MAX_D_SAE)) {
    return 0;
  }
  if (sae->selected_only) {
    const int k = sae->enc.out;
    return k >= 1 && k <= CLAE_MAX_LATENTS && k <= sae->d_sae && sae->enc.b != NULL &&
           linear_ok(&sae->enc, sae->d_in, k) && linear_ok(&sae->dec, k, sae->d_in) &&
           sae->dec.b == NULL;
  }
  return linear_ok(&sae->enc, sae->d_in, sae->d_sae) && sae->enc.b != NULL &&
         linear_ok(&sae->dec, sae->d_sae, sae->d_in) && sae->dec.b == sae->b_dec;
}

int clae_model_check(const clae_model_t *model) {
  if (!model || !model->base || !base_ok(model->base)) {
    return -1;
  }
  const clae_sae_model_t *sae = model->sae;
  if (sae && !sae_ok(sae, 3 * model->base->hidden)) {
    return -2;
  }
  if (sae && sae->selected_only && !model->steer) {
    return -3; /* selected latents without the steering policy that selected them */
  }
  if (model->steer && (!sae || !steer_ok(model->steer, sae))) {
    return -3;
  }
  return 0;
}
