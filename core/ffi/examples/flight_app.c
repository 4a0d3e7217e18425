/* A flight application of the causal-probe C API (include/causal_probe.h only).

   The application owns every loop, all memory (static storage, no heap) and the "hardware":
   here a kinematic arm (it is where it was commanded) and a toy object that the end effector
   pushes along the ground, a light object (class 0) twice as far as a heavy one (class 1).
   It runs a whole learning loop trial by trial, each trial tick by tick through the
   host-driven trial; checkpoints the learner after every request; once, halfway, "reboots"
   (zeroes the learner's memory and restores it from the checkpoint); then classifies new
   objects with the learned action. It runs the same learning without the reboot and exits 0
   only if both end with the same learned action, bit for bit, and classification works.

   Builds warning-free as C11 and as C++17 with -Wall -Wextra -Werror (.ci/run). */
#define _POSIX_C_SOURCE 200809L
#include "causal_probe.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#ifdef __cplusplus
#define ALIGNED(n) alignas(n)
#else
#define ALIGNED(n) _Alignas(n)
#endif

/* Static storage, sized generously at compile time and checked against the library at start. */
ALIGNED(16) static unsigned char learner_mem[32768];
ALIGNED(16) static unsigned char trial_mem[4096];
static unsigned char checkpoint[32768];

#define ENVIRONMENTS 8
#define STACK (512 * 1024)
#define COLOUR 0xA5

/* Stack high-water: learning runs on a thread whose stack is this painted buffer; afterwards
   the bytes no longer painted are the stack it used (the technique of `causal-probe budget`). */
ALIGNED(64) static unsigned char thread_stack[STACK];

static size_t stack_used(void) {
  size_t untouched = 0;
  while (untouched < STACK && thread_stack[untouched] == COLOUR) untouched++;
  return STACK - untouched;
}
#define CUBE_HALF 0.125f
#define EFFECTOR_RADIUS 0.05f

/* The toy world: one object at a time, presented at the start of each trial. */
typedef struct {
  float object[3];
  int cls;
} World;

static void present(World *w, int cls) {
  w->object[0] = 1.4f;
  w->object[1] = 0.0f;
  w->object[2] = CUBE_HALF;
  w->cls = cls;
}

/* After the arm moved to `angles`: a touching effector pushes the object away in the ground
   plane, by its overlap (light object) or half of it (heavy object). */
static void step_world(World *w, const float angles[3]) {
  float e[3];
  if (cp_forward_kinematics(angles, e) != CP_OK || e[2] > 2.0f * CUBE_HALF + EFFECTOR_RADIUS) {
    return;
  }
  float dx = w->object[0] - e[0], dy = w->object[1] - e[1];
  float d = sqrtf(dx * dx + dy * dy), reach = CUBE_HALF + EFFECTOR_RADIUS;
  if (d < reach && d > 1e-6f) {
    float push = (reach - d) * (w->cls == 0 ? 1.0f : 0.5f);
    w->object[0] += push * dx / d;
    w->object[1] += push * dy / d;
  }
}

/* One monitored trial of `action` on an object of class `cls`, tick by tick; the series goes
   to `series` (samples into *samples), the outcome code and fault counts beside it. */
static CpStatus run_trial(const float action[9], int cls, uint64_t noise, float series[CP_SAMPLES][3], uint32_t *samples,
                          uint32_t *outcome, CpFaultCounts *faults) {
  World w;
  present(&w, cls);
  float angles[3], cmd[3];
  CpStatus s = cp_trial_start(trial_mem, sizeof trial_mem, action, noise, angles);
  if (s != CP_OK) return s;
  CpTrial *t = (CpTrial *)(void *)trial_mem;
  s = cp_trial_begin(t, w.object, CP_OK, cmd);
  CpTickOutput out = {false, {0.0f, 0.0f, 0.0f}};
  for (int tick = 0; s == CP_OK && !out.done && tick < 100000; tick++) {
    memcpy(angles, cmd, sizeof angles); /* command, then wait one control period */
    step_world(&w, angles);
    CpTickInput in;
    in.period = 1.0f / 240.0f;
    memcpy(in.angles, angles, sizeof in.angles);
    memset(in.rates, 0, sizeof in.rates);
    memcpy(in.object, w.object, sizeof in.object);
    in.object_status = CP_OK;
    s = cp_trial_tick(t, &in, &out);
    memcpy(cmd, out.command, sizeof cmd);
  }
  CpStatus ended = CP_OK;
  CpStatus r = cp_trial_series(t, &series[0][0], CP_SAMPLES, samples, &ended, faults);
  *outcome = (uint32_t)(s == CP_OK ? ended : s);
  return r;
}

/* Learns to the end; with `reboot_at` > 0 the learner is zeroed and restored from its
   checkpoint after that many requests. Returns CP_OK and the best action in *best. */
static CpStatus learn(uint32_t reboot_at, CpLearned *best, uint32_t *requests) {
  CpLearnerOptions o;
  cp_learner_options_default(&o);
  o.iterations = 6;
  o.actions = 10;
  o.first_actions = 20;
  o.environments = ENVIRONMENTS;
  o.keep_best = true;
  o.hold_when_uninformative = true;
  CpStatus s = cp_learner_init(learner_mem, sizeof learner_mem, &o, 7);
  CpLearner *l = (CpLearner *)(void *)learner_mem;
  float series[CP_SAMPLES][3];
  *requests = 0;
  while (s == CP_OK && !cp_learner_stopped(l)) {
    CpRequest q;
    s = cp_learner_next_request(l, &q);
    if (s != CP_OK) break;
    if (q.draw) {
      s = cp_learner_submit_draw(l, CP_OK); /* the host picks q.count objects: class = index % 2 */
    } else {
      uint32_t n = 0, outcome = CP_OK;
      CpFaultCounts f;
      s = run_trial(q.action, (int)(q.environment % 2), 1000u + *requests, series, &n, &outcome, &f);
      if (s == CP_OK) s = cp_learner_submit_trial(l, q.environment, &series[0][0], n, (int)(q.environment % 2), outcome, &f);
    }
    size_t written = 0;
    if (s == CP_OK) s = cp_learner_checkpoint(l, checkpoint, sizeof checkpoint, &written);
    if (++*requests == reboot_at && s == CP_OK) {
      memset(learner_mem, 0, sizeof learner_mem); /* power cycle: RAM lost, storage kept */
      s = cp_learner_restore(learner_mem, sizeof learner_mem, checkpoint, written);
    }
  }
  return s == CP_OK ? cp_learner_best(l, best) : s;
}

/* Both learning runs: straight through, then with a reboot halfway. */
typedef struct {
  CpLearned plain, rebooted;
  uint32_t requests, again;
  CpStatus a, b;
} Runs;

static void *learn_both(void *arg) {
  Runs *r = (Runs *)arg;
  r->a = learn(0, &r->plain, &r->requests);
  r->b = learn(r->requests / 2, &r->rebooted, &r->again);
  return NULL;
}

/* Field by field (a struct's padding bytes are not part of its value). */
static int same_learned(const CpLearned *x, const CpLearned *y) {
  return memcmp(x->action, y->action, sizeof x->action) == 0 && memcmp(x->centroids, y->centroids, sizeof x->centroids) == 0 &&
         memcmp(&x->reward, &y->reward, sizeof x->reward) == 0 && memcmp(&x->f1, &y->f1, sizeof x->f1) == 0 &&
         memcmp(&x->silhouette, &y->silhouette, sizeof x->silhouette) == 0 && x->swapped == y->swapped &&
         x->iteration == y->iteration && x->samples == y->samples;
}

int main(void) {
  if (cp_learner_size() > sizeof learner_mem || cp_learner_align() > 16 || cp_trial_size() > sizeof trial_mem ||
      cp_trial_align() > 16 || cp_checkpoint_size() > sizeof checkpoint) {
    printf("static storage too small for this library\n");
    return 1;
  }
  Runs r;
  memset(thread_stack, COLOUR, sizeof thread_stack);
  pthread_attr_t attr;
  pthread_t thread;
  if (pthread_attr_init(&attr) != 0 || pthread_attr_setstack(&attr, thread_stack, sizeof thread_stack) != 0 ||
      pthread_create(&thread, &attr, learn_both, &r) != 0 || pthread_join(thread, NULL) != 0) {
    printf("cannot run the learning thread\n");
    return 1;
  }
  size_t stack = stack_used();
  CpLearned plain = r.plain;
  uint32_t requests = r.requests;
  int same = r.a == CP_OK && r.b == CP_OK && same_learned(&r.plain, &r.rebooted);
  /* Classify new objects with the learned action. */
  int correct = 0, objects = 20;
  for (int k = 0; k < objects; k++) {
    float series[CP_SAMPLES][3];
    uint32_t n = 0, outcome = CP_OK;
    CpFaultCounts f;
    int cls = k % 2, got = -1;
    if (run_trial(plain.action, cls, 5000u + (uint64_t)k, series, &n, &outcome, &f) == CP_OK && outcome == CP_OK &&
        cp_classify(&plain, &series[0][0], n, &got) == CP_OK && got == cls) {
      correct++;
    }
  }
  printf("C flight app: %u requests, learner %zu bytes, checkpoint %zu bytes, trial %zu bytes; best reward %.3f "
         "(F1 %.3f); restored after %u requests: %s; %d of %d new objects classified right\n",
         requests, cp_learner_size(), cp_checkpoint_size(), cp_trial_size(), (double)plain.reward, (double)plain.f1,
         requests / 2, same ? "identical result" : "DIFFERENT", correct, objects);
  printf("stack high-water of learning (both runs, the restore included, on a thread): %zu bytes\n", stack);
  return same && correct >= objects * 3 / 4 ? 0 : 1;
}
