/* CLAE onboard core: single-precision kernels. Float literals only: no double math. */
#include "clae_math.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#if defined(__GNUC__)
#define CLAE_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define CLAE_ALWAYS_INLINE inline
#endif

float clae_dot(const float *a, const float *b, int n) {
  float s = 0.0f;
  for (int i = 0; i < n; ++i) {
    s += a[i] * b[i];
  }
  return s;
}

#if !CLAE_KERNEL_M4
void clae_blocks4(const float *w, const float *x, int n, int blocks, const float *b, float *y) {
  for (int k = 0; k < blocks; ++k, y += 4) {
    float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f, a3 = 0.0f;
    for (int i = 0; i < n; ++i, w += 4) {
      const float xi = x[i];
      a0 += w[0] * xi;
      a1 += w[1] * xi;
      a2 += w[2] * xi;
      a3 += w[3] * xi;
    }
    if (b) {
      a0 += b[0];
      a1 += b[1];
      a2 += b[2];
      a3 += b[3];
      b += 4;
    }
    y[0] = a0;
    y[1] = a1;
    y[2] = a2;
    y[3] = a3;
  }
}
#endif

void clae_linear(const clae_linear_t *layer, const float *x, float *y) {
  const int in = layer->in, out = layer->out, full = out / 4;
  if (full > 0) {
    clae_blocks4(layer->w, x, in, full, layer->b, y);
  }
  if (4 * full < out) { /* last block: rows past `out` are zero padding */
    const int o = 4 * full;
    float tail[4];
    clae_blocks4(layer->w + o * in, x, in, 1, NULL, tail);
    for (int r = 0; o + r < out; ++r) {
      y[o + r] = layer->b ? tail[r] + layer->b[o + r] : tail[r];
    }
  }
}

/* exp(x) for -87 <= x <= 88: x = n ln2 + r with |r| <= ln2 / 2, exp(r) by a degree-7
 * Taylor polynomial (truncation below 6e-9), times 2^n through the exponent bits. */
static CLAE_ALWAYS_INLINE float exp_in_range(float x) {
  const float log2e = 1.44269504f;
  const float ln2_hi = 0.693145751953125f; /* ln 2 split so n * ln2_hi is exact */
  const float ln2_lo = 1.42860677e-6f;
  const float t = x * log2e;
  const int n = (int)(t + (t >= 0.0f ? 0.5f : -0.5f));
  const float fn = (float)n;
  const float r = (x - fn * ln2_hi) - fn * ln2_lo;
  float p = 1.0f / 5040.0f;
  p = p * r + 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const uint32_t bits = (uint32_t)(n + 127) << 23;
  float scale;
  memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

float clae_expf(float x) {
  if (x != x) {
    return x;
  }
  if (x > 88.0f) {
    return INFINITY;
  }
  if (x < -87.0f) {
    return 0.0f;
  }
  return exp_in_range(x);
}

/* tanh(a) = a P(s) / Q(s), s = a^2 / 81, on 0 <= a < 9: a (5, 4) rational fitted to tanh
 * for this core (maximum error 1e-9 in exact arithmetic, 3.6e-7 evaluated in float). */
static CLAE_ALWAYS_INLINE float tanh_inline(float x) {
  const float a = fabsf(x);
  if (!(a < 9.0f)) { /* |tanh| rounds to 1 beyond 9; NaN falls through unchanged */
    return a == a ? copysignf(1.0f, x) : x;
  }
  const float s = a * a * (1.0f / 81.0f);
  float p = -0.04213159158825874f;
  p = p * s + 1.308671236038208f;
  p = p * s + 14.839688301086426f;
  p = p * s + 25.351306915283203f;
  p = p * s + 11.077844619750977f;
  p = p * s + 1.0f;
  float q = 55.17478942871094f;
  q = q * s + 208.9125213623047f;
  q = q * s + 178.6532745361328f;
  q = q * s + 38.077842712402344f;
  q = q * s + 1.0f;
  const float t = a * (p / q);
  return copysignf(t < 1.0f ? t : 1.0f, x);
}

float clae_tanhf(float x) { return tanh_inline(x); }

#if !CLAE_KERNEL_M4
void clae_tanh4(float *y, int groups) {
  for (int i = 0; i < 4 * groups; ++i) {
    y[i] = tanh_inline(y[i]);
  }
}
#endif

void clae_linear_tanh(const clae_linear_t *layer, const float *x, float *y) {
  const int groups = layer->out / 4;
  clae_linear(layer, x, y);
  if (groups > 0) {
    clae_tanh4(y, groups);
  }
  for (int o = 4 * groups; o < layer->out; ++o) {
    y[o] = tanh_inline(y[o]);
  }
}

float clae_softplusf(float x) {
  return x > CLAE_SOFTPLUS_THRESHOLD ? x : log1pf(clae_expf(x));
}

int clae_all_finite(const float *x, int n) {
  uint32_t all = 0u; /* the exponent bits are all ones for an infinity or a NaN only */
  for (int i = 0; i < n; ++i) {
    uint32_t bits;
    memcpy(&bits, &x[i], sizeof bits);
    all |= (uint32_t)((bits & 0x7f800000u) == 0x7f800000u);
  }
  return all == 0u;
}

int clae_in_room_xy(float x, float y) {
  const float half = CLAE_ROOM_HALF_XY + CLAE_ROOM_MARGIN;
  return fabsf(x) <= half && fabsf(y) <= half; /* a NaN compares false */
}

int clae_in_room(const float p[3]) {
  return clae_in_room_xy(p[0], p[1]) && p[2] >= CLAE_ROOM_Z_LOW - CLAE_ROOM_MARGIN &&
         p[2] <= CLAE_ROOM_Z_HIGH + CLAE_ROOM_MARGIN;
}
