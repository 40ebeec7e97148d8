/* CLAE onboard core: single-precision kernels (layers, dot products, activations). */
#ifndef CLAE_MATH_H
#define CLAE_MATH_H

#include "clae_model.h"

/* sum_i a[i] b[i], summed in order. */
float clae_dot(const float *a, const float *b, int n);

/* `blocks` (>= 1) consecutive 4-row blocks of a layer (clae_model.h) over n inputs:
 * y[4 k + r] = sum_i w[4 n k + 4 i + r] x[i] (+ b[4 k + r] if b), for r = 0..3. Portable
 * C, or a Cortex-M4F loop (clae_kernel_m4.c) when built for one; both sum each row in
 * input order, a rounded product then a rounded sum per input, and add the bias last. */
void clae_blocks4(const float *w, const float *x, int n, int blocks, const float *b, float *y);

/* y = W x + b. */
void clae_linear(const clae_linear_t *layer, const float *x, float *y);

/* y[i] = clae_tanhf(y[i]) for 4 groups values, in place (the Cortex-M4F build runs 4 at
 * a time, clae_kernel_m4.c, bit for bit the same). */
void clae_tanh4(float *y, int groups);

/* y = tanh(W x + b). */
void clae_linear_tanh(const clae_linear_t *layer, const float *x, float *y);

/* exp(x) to about 2 ulp for |x| < 87 (0 below, +inf above); NaN passes through. */
float clae_expf(float x);

/* tanh(x) to about 1e-7 absolute; NaN passes through. */
float clae_tanhf(float x);

/* torch's softplus (beta 1, threshold 20): x above 20, else log(1 + exp(x)). */
float clae_softplusf(float x);

/* lo if x < lo, hi if x > hi, else x: a NaN stays NaN (unlike fminf / fmaxf). Inline:
 * the steering head and the edit clamp every parameter. */
static inline float clae_clampf(float x, float lo, float hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

/* 1 if every value is finite. */
int clae_all_finite(const float *x, int n);

/* 1 if |x|, |y| <= CLAE_ROOM_HALF_XY + CLAE_ROOM_MARGIN (0 for a non-finite value). */
int clae_in_room_xy(float x, float y);

/* 1 if p is in the room plus its margin (clae_in_room_xy, z in [CLAE_ROOM_Z_LOW - margin,
 * CLAE_ROOM_Z_HIGH + margin]); 0 for a non-finite value. */
int clae_in_room(const float p[3]);

#endif
