/* CLAE core benchmark: full steps of recorded robots on the Cortex-M4.
 *
 * For every input of bench_inputs.h (one robot, its neighbours and their groups, the
 * obstacles and cameras, its targets: goal, v*, s*, group): a fresh robot hears its
 * neighbours and steps once (the actor runs, so the steering memory is not the identity);
 * its tick then jumps to action_repeat, which is what the action_repeat - 1 held steps in
 * between would leave (they change nothing else with the same inputs). Then two measured
 * steps, each between the markers clae_bench_mark(0) / (1) whose executed instructions
 * the benchmark script counts in the emulator's trace: a step that runs the actor, then
 * one that holds its params (one that runs it again when action_repeat is 1). The outputs
 * of each measured step go out over semihosting as hex words: "out <2 i + measured step>
 * <flags> <actions x4> <params x P> <fused x 3H> <steered>". Then a check of the block
 * tanh (clae_tanh4) against the scalar one (clae_tanhf) on TANH_CHECK values: "tanh
 * <values> <mismatches>" (bit patterns). */
#include <string.h>

#include "bench_inputs.h"
#include "clae.h"
#include "semihost.h"

static clae_robot_t robot;
static clae_scratch_t scratch;
static clae_output_t output;
static clae_obstacles_t obstacles;
static clae_cameras_t cameras;

#define TANH_CHECK 1024

static float tanh_values[TANH_CHECK];

__attribute__((noinline)) void clae_bench_mark(int which) { __asm__ volatile("" ::"r"(which)); }

static uint32_t bits(float v) {
  uint32_t u;
  memcpy(&u, &v, sizeof u);
  return u;
}

static void report(int i, const clae_model_t *m) {
  clae_semihost_write("out ");
  clae_semihost_write_hex((uint32_t)i);
  clae_semihost_write_hex(output.flags);
  for (int a = 0; a < CLAE_ACTION_DIM; ++a) {
    clae_semihost_write_hex(bits(output.actions[a]));
  }
  for (int p = 0; p < (m->steer ? m->steer->num_params : 0); ++p) {
    clae_semihost_write_hex(bits(output.params[p]));
  }
  for (int d = 0; d < 3 * m->base->hidden; ++d) {
    clae_semihost_write_hex(bits(output.fused[d]));
  }
  clae_semihost_write_hex((uint32_t)output.steered);
  clae_semihost_write("\n");
}

/* clae_tanh4 against clae_tanhf on [-12, 12] (an LCG's draws), zeros, the saturation
 * edge, infinities and a NaN; returns the number of results whose bits differ. */
static uint32_t tanh_check(void) {
  static const float special[8] = {0.0f, -0.0f, 9.0f, -9.0f, 8.999999f, 1e30f, -1e30f, 0.0f};
  uint32_t state = 12345u, mismatches = 0u;
  for (int i = 0; i < TANH_CHECK; ++i) {
    state = state * 1664525u + 1013904223u;
    tanh_values[i] = -12.0f + 24.0f * (float)(state >> 8) * (1.0f / 16777216.0f);
  }
  for (int i = 0; i < 8; ++i) {
    tanh_values[i] = special[i];
  }
  const uint32_t inf = 0x7f800000u, neg_inf = 0xff800000u, nan = 0x7fc00000u;
  memcpy(&tanh_values[8], &inf, sizeof inf);
  memcpy(&tanh_values[9], &neg_inf, sizeof neg_inf);
  memcpy(&tanh_values[10], &nan, sizeof nan);
  float expected[4];
  for (int g = 0; g < TANH_CHECK; g += 4) {
    for (int r = 0; r < 4; ++r) {
      expected[r] = clae_tanhf(tanh_values[g + r]);
    }
    clae_tanh4(&tanh_values[g], 1);
    for (int r = 0; r < 4; ++r) {
      mismatches += bits(tanh_values[g + r]) != bits(expected[r]);
    }
  }
  return mismatches;
}

int main(void) {
  const clae_model_t *m = clae_model();
  if (clae_model_check(m) != 0) {
    clae_semihost_write("model check failed\n");
    return 1;
  }
  clae_obstacles_set(&obstacles, &bench_obstacles[0][0], BENCH_NUM_OBSTACLES, BENCH_RADIUS);
  clae_cameras_set(&cameras, &bench_cameras[0][0], BENCH_NUM_CAMERAS, BENCH_CAMERA_RADIUS);
  for (int i = 0; i < BENCH_NUM_INPUTS; ++i) {
    const bench_input_t *in = &bench_inputs[i];
    clae_robot_init(&robot, m, 0);
    for (int j = 0; j < BENCH_NUM_PEERS; ++j) {
      clae_neighbors_update(&robot.neighbors, (uint8_t)j, in->peer_group[j], in->peer_pos[j],
                            in->peer_vel[j], 0);
    }
    clae_step(m, &robot, &in->self, &in->targets, &obstacles, &cameras, 0, 1, &scratch, &output);
    robot.tick = m->steer ? m->steer->action_repeat : robot.tick;
    for (int measured = 0; measured < 2; ++measured) {
      clae_bench_mark(0);
      clae_step(m, &robot, &in->self, &in->targets, &obstacles, &cameras, 0, 1, &scratch,
                &output);
      clae_bench_mark(1);
      report(2 * i + measured, m);
    }
  }
  const uint32_t mismatches = tanh_check();
  clae_semihost_write("tanh ");
  clae_semihost_write_hex(TANH_CHECK);
  clae_semihost_write_hex(mismatches);
  clae_semihost_write("\n");
  clae_semihost_write("done\n");
  return 0;
}
