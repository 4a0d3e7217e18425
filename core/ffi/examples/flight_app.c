/* A flight application of the causal-probe C API (include/causal_probe.h only), written as
   docs/integration.md says a host works.

   The application owns every loop, all memory (static storage sized by the header's
   compile-time constants, no heap) and the "hardware": here a kinematic arm (it is where it
   was commanded) and a toy object that the end effector pushes along the ground, a light
   object (class 0) twice as far as a heavy one (class 1). It reads the object only when the
   API asks for it, retries a trial that a fault ended, checkpoints the learner after every
   request, once "reboots" halfway (zeroes the learner's memory and restores it), then
   classifies new objects with the learned action. Exit 0 only if the rebooted run ends with
   the same learned action, bit for bit, as the uninterrupted one, and classification works.

   flight_app --save FILE    also writes the halfway checkpoint, the host state kept beside it
                             and the final result to FILE, in a byte order of its own (little
                             endian), so that another CPU can resume it;
   flight_app --resume FILE  restores FILE's checkpoint, learns to the end and exits 0 only if
                             it ends with FILE's result, bit for bit (.ci/run runs this across
                             x86-64 and big-endian 32-bit PowerPC, both ways).

   Builds warning-free as C11 and as C++17 with -Wall -Wextra -Werror (.ci/run). */
#define _POSIX_C_SOURCE 200809L
#include "causal_probe.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#ifdef __cplusplus
#define ALIGNED(n) alignas(n)
#define STATIC_ASSERT(c, m) static_assert(c, m)
#else
#define ALIGNED(n) _Alignas(n)
#define STATIC_ASSERT(c, m) _Static_assert(c, m)
#endif

/* Static storage of exactly the sizes the header gives, checked against the library once. */
ALIGNED(CP_LEARNER_ALIGN) static unsigned char learner_mem[CP_LEARNER_SIZE];
ALIGNED(CP_TRIAL_ALIGN) static unsigned char trial_mem[CP_TRIAL_SIZE];
static uint8_t checkpoint[CP_CHECKPOINT_SIZE];
STATIC_ASSERT(CP_VERSION_MAJOR == 4, "written against version 4 of the C API");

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

/* The reference scenario's cube (docs/integration.md, "The reference arm and plan"). */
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

/* One attempt, tick by tick, from the start pose: the status that ended it. */
static CpStatus attempt(CpTrial *t, World *w, const float start[3]) {
  float angles[3], cmd[3];
  memcpy(angles, start, sizeof angles); /* the arm at rest at the start angles */
  CpStatus s = cp_trial_begin(t, w->object, CP_OK, cmd);
  CpTickOutput out = {false, {0.0f, 0.0f, 0.0f}};
  while (s == CP_OK && !out.done) {
    memcpy(angles, cmd, sizeof angles); /* command, then wait one control period */
    step_world(w, angles);
    bool wants = false;
    s = cp_trial_wants_object(t, &wants);
    if (s != CP_OK) break;
    CpTickInput in;
    memset(&in, 0, sizeof in);
    in.period = 1.0f / 240.0f;
    in.period_measured = 1;
    memcpy(in.angles, angles, sizeof in.angles);
    if (wants) { /* read the sensor only on a sample tick */
      memcpy(in.object, w->object, sizeof in.object);
      in.object_status = CP_OK;
    }
    s = cp_trial_tick(t, &in, &out);
    memcpy(cmd, out.command, sizeof cmd);
  }
  return s;
}

/* One monitored trial of `action` on an object of class `cls`, retried after a fault as the
   API allows; its series, outcome and fault counts are what cp_learner_submit_trial takes. */
static CpStatus run_trial(const float action[9], float lead, int cls, uint64_t noise, float series[CP_SAMPLES][3], uint32_t *samples,
                          uint32_t *outcome, CpFaultCounts *faults) {
  float start[3];
  CpStatus s = cp_trial_start(trial_mem, sizeof trial_mem, action, lead, noise, start);
  if (s != CP_OK) return s;
  CpTrial *t = (CpTrial *)(void *)trial_mem;
  for (;;) {
    World w;
    present(&w, cls);
    s = attempt(t, &w, start);
    if (s == CP_OK) break;
    float hold[3];
    cp_trial_hold(t, hold);                          /* command the safe hold */
    if (cp_trial_retry(t, start) != CP_OK) break;    /* CP_FINISHED: retries spent */
  }
  return cp_trial_series(t, &series[0][0], CP_SAMPLES, samples, outcome, faults);
}

/* The learned result, field by field (a struct's padding bytes are not part of its value). */
static int same_learned(const CpLearned *x, const CpLearned *y) {
  return memcmp(x->action, y->action, sizeof x->action) == 0 && memcmp(&x->lead, &y->lead, sizeof x->lead) == 0 &&
         memcmp(x->centroids, y->centroids, sizeof x->centroids) == 0 &&
         memcmp(&x->reward, &y->reward, sizeof x->reward) == 0 && memcmp(&x->f1, &y->f1, sizeof x->f1) == 0 &&
         memcmp(&x->silhouette, &y->silhouette, sizeof x->silhouette) == 0 && x->swapped == y->swapped &&
         x->iteration == y->iteration && x->samples == y->samples;
}

/* What a host keeps in non-volatile storage beside the checkpoint for a bit-exact resume:
   here only the request counter (it seeds each trial's sensor noise); classes follow from
   the environment index. Written little endian, whatever the CPU. */
typedef struct {
  uint32_t requests;
  size_t written;
} HostState;

static CpLearnerOptions options(void) {
  CpLearnerOptions o;
  cp_learner_options_default(&o);
  o.iterations = 6;
  o.actions = 10;
  o.first_actions = 20;
  o.environments = ENVIRONMENTS;
  o.keep_best = 1;
  o.hold_when_uninformative = 1;
  o.search_lead = 1; /* compliant actions: each trial holds its commands near the object */
  return o;
}

/* Non-volatile storage: the last checkpoint and the host state taken with it. */
static HostState nvm;

/* Answers requests until learning stops; with `reboot_at` > 0 the learner's memory and the
   host's RAM are lost after that many requests and both come back from storage, and `saved`
   (if not null) gets a copy of what storage held then. */
static CpStatus learn(CpLearner *l, HostState *h, uint32_t reboot_at, HostState *saved, uint8_t *saved_ck) {
  float series[CP_SAMPLES][3];
  CpStatus s = CP_OK;
  for (;;) {
    CpRequest q;
    s = cp_learner_next_request(l, &q);
    if (s != CP_OK) break;
    if (q.kind == CP_REQUEST_DRAW) {
      s = cp_learner_submit_draw(l, CP_OK); /* the host picks q.count objects: class = index % 2 */
    } else if (q.kind == CP_REQUEST_TRIAL) {
      uint32_t n = 0, outcome = CP_OK;
      CpFaultCounts f;
      int cls = (int)(q.environment % 2);
      s = run_trial(q.action, q.lead, cls, 1000u + h->requests, series, &n, &outcome, &f);
      if (s == CP_OK) s = cp_learner_submit_trial(l, q.environment, &series[0][0], n, cls, outcome, &f);
    } else {
      bool done = false;
      s = cp_learner_work(l, 1, &done); /* one bounded slice of the action's scoring */
    }
    if (s != CP_OK) break;
    h->requests++;
    /* A checkpoint after every request, except while an action awaits scoring (the next
       request is work); the host state goes to storage with it. */
    CpRequest next;
    CpStatus ns = cp_learner_next_request(l, &next);
    if (ns == CP_FINISHED || (ns == CP_OK && next.kind != CP_REQUEST_WORK)) {
      s = cp_learner_checkpoint(l, checkpoint, sizeof checkpoint, &h->written);
      if (s != CP_OK) break;
      nvm = *h;
    }
    if (h->requests == reboot_at) {
      if (saved) {
        *saved = nvm;
        memcpy(saved_ck, checkpoint, sizeof checkpoint);
      }
      memset(learner_mem, 0, sizeof learner_mem); /* power cycle: RAM lost, storage kept */
      *h = nvm;
      CpLearnerOptions o = options();
      s = cp_learner_restore(learner_mem, sizeof learner_mem, checkpoint, nvm.written, &o);
      if (s != CP_OK) break;
    }
  }
  return s == CP_FINISHED ? CP_OK : s;
}

/* Whether the first iteration is proposed face pushes (--face). */
static int face_pushes_on;

static CpStatus learn_from_start(uint32_t reboot_at, CpLearned *best, HostState *h, HostState *saved, uint8_t *saved_ck) {
  CpLearnerOptions o = options();
  CpStatus s = cp_learner_init(learner_mem, sizeof learner_mem, &o, 7);
  CpLearner *l = (CpLearner *)(void *)learner_mem;
  /* With --face the first iteration starts with pushes at the face of the cube where the camera
     sees it. This toy world moves a touched cube by its overlap, whatever the force, so pushes
     that stop at the face reveal little here; in the simulated world they do (docs/results.md). */
  const float effector_start[3] = {1.0f, 0.0f, 0.3f}, cube[3] = {1.4f, 0.0f, CUBE_HALF};
  uint32_t proposed = 0;
  if (s == CP_OK && face_pushes_on) s = cp_learner_propose_face(l, effector_start, cube, CUBE_HALF, &proposed);
  memset(h, 0, sizeof *h);
  if (s == CP_OK) s = learn(l, h, reboot_at, saved, saved_ck);
  return s == CP_OK ? cp_learner_best(l, best) : s;
}

/* Both learning runs: straight through (saving the halfway state), then with a reboot halfway. */
typedef struct {
  CpLearned plain, rebooted;
  HostState h, again, half;
  uint8_t half_ck[CP_CHECKPOINT_SIZE];
  CpStatus a, b;
} Runs;

static Runs runs;

static void *learn_both(void *arg) {
  Runs *r = (Runs *)arg;
  HostState first;
  r->a = learn_from_start(0, &r->plain, &r->h, NULL, NULL);
  first = r->h;
  r->b = learn_from_start(first.requests / 2, &r->rebooted, &r->again, &r->half, r->half_ck);
  return NULL;
}

/* ---- the byte-order-independent file of --save and --resume ---- */

static void put32(FILE *f, uint32_t v) {
  for (int i = 0; i < 4; i++) fputc((int)((v >> (8 * i)) & 0xFF), f);
}

static int get32(FILE *f, uint32_t *v) {
  *v = 0;
  for (int i = 0; i < 4; i++) {
    int c = fgetc(f);
    if (c == EOF) return 0;
    *v |= (uint32_t)c << (8 * i);
  }
  return 1;
}

static uint32_t bits(float x) {
  uint32_t u;
  memcpy(&u, &x, sizeof u);
  return u;
}

static float unbits(uint32_t u) {
  float x;
  memcpy(&x, &u, sizeof x);
  return x;
}

/* Every float of a learned result as its bits, then its integers. */
#define LEARNED_FLOATS (9 + 4 + 2 * CP_SAMPLES * 3)
static void learned_floats(CpLearned *x, float **out) {
  int k = 0;
  for (int i = 0; i < 9; i++) out[k++] = &x->action[i];
  out[k++] = &x->lead;
  out[k++] = &x->reward;
  out[k++] = &x->f1;
  out[k++] = &x->silhouette;
  for (int c = 0; c < 2; c++)
    for (int i = 0; i < CP_SAMPLES; i++)
      for (int j = 0; j < 3; j++) out[k++] = &x->centroids[c][i][j];
}

static int save(const char *path, const HostState *h, const uint8_t *ck, CpLearned *best) {
  FILE *f = fopen(path, "wb");
  if (!f) return 0;
  fwrite("CPAPP001", 1, 8, f);
  put32(f, h->requests);
  put32(f, (uint32_t)h->written);
  fwrite(ck, 1, h->written, f);
  float *p[LEARNED_FLOATS];
  learned_floats(best, p);
  for (int i = 0; i < LEARNED_FLOATS; i++) put32(f, bits(*p[i]));
  put32(f, best->swapped);
  put32(f, best->iteration);
  put32(f, best->samples);
  return fclose(f) == 0;
}

static int load(const char *path, HostState *h, uint8_t *ck, CpLearned *best) {
  FILE *f = fopen(path, "rb");
  char magic[8];
  uint32_t req = 0, written = 0, v = 0;
  int ok = f && fread(magic, 1, 8, f) == 8 && memcmp(magic, "CPAPP001", 8) == 0 && get32(f, &req) && get32(f, &written) &&
           written <= CP_CHECKPOINT_SIZE && fread(ck, 1, written, f) == written;
  memset(best, 0, sizeof *best);
  float *p[LEARNED_FLOATS];
  learned_floats(best, p);
  for (int i = 0; ok && i < LEARNED_FLOATS; i++) {
    ok = get32(f, &v);
    *p[i] = unbits(v);
  }
  if (ok) {
    ok = get32(f, &v) && get32(f, &best->iteration) && get32(f, &best->samples);
    best->swapped = (uint8_t)v;
  }
  if (f) fclose(f);
  h->requests = req;
  h->written = written;
  return ok;
}

/* Restores FILE's halfway checkpoint, learns to the end, compares with FILE's result. */
static int resume(const char *path) {
  static uint8_t ck[CP_CHECKPOINT_SIZE];
  HostState h;
  CpLearned expected, got;
  if (!load(path, &h, ck, &expected)) {
    printf("%s: not a flight_app state file\n", path);
    return 1;
  }
  CpLearnerOptions o = options();
  CpStatus s = cp_learner_restore(learner_mem, sizeof learner_mem, ck, h.written, &o);
  CpLearner *l = (CpLearner *)(void *)learner_mem;
  uint32_t at = h.requests;
  if (s == CP_OK) s = learn(l, &h, 0, NULL, NULL);
  if (s == CP_OK) s = cp_learner_best(l, &got);
  int same = s == CP_OK && same_learned(&expected, &got);
  printf("C flight app: resumed %s after %u requests, %u requests in all: %s (%s)\n", path, at, h.requests,
         same ? "identical result" : "DIFFERENT", cp_status_str(s));
  return same ? 0 : 1;
}

int main(int argc, char **argv) {
  if (cp_version() >> 16 != CP_VERSION_MAJOR || cp_learner_size() > CP_LEARNER_SIZE || cp_learner_align() > CP_LEARNER_ALIGN ||
      cp_trial_size() > CP_TRIAL_SIZE || cp_trial_align() > CP_TRIAL_ALIGN || cp_checkpoint_size() != CP_CHECKPOINT_SIZE) {
    printf("this library does not match the header\n");
    return 1;
  }
  if (argc == 3 && strcmp(argv[1], "--resume") == 0) return resume(argv[2]);
  const char *save_to = argc == 3 && strcmp(argv[1], "--save") == 0 ? argv[2] : NULL;
  face_pushes_on = argc == 2 && strcmp(argv[1], "--face") == 0;
  if (argc != 1 && !save_to && !face_pushes_on) {
    printf("usage: flight_app [--save FILE | --resume FILE | --face]\n");
    return 2;
  }
  memset(thread_stack, COLOUR, sizeof thread_stack);
  pthread_attr_t attr;
  pthread_t thread;
  if (pthread_attr_init(&attr) != 0 || pthread_attr_setstack(&attr, thread_stack, sizeof thread_stack) != 0 ||
      pthread_create(&thread, &attr, learn_both, &runs) != 0 || pthread_join(thread, NULL) != 0) {
    printf("cannot run the learning thread\n");
    return 1;
  }
  size_t stack = stack_used();
  CpLearned plain = runs.plain;
  uint32_t requests = runs.h.requests;
  int same = runs.a == CP_OK && runs.b == CP_OK && same_learned(&runs.plain, &runs.rebooted);
  if (save_to && !save(save_to, &runs.half, runs.half_ck, &plain)) {
    printf("cannot write %s\n", save_to);
    return 1;
  }
  /* Classify new objects with the learned action. */
  int correct = 0, objects = 20;
  double confidence = 0.0;
  for (int k = 0; k < objects; k++) {
    float series[CP_SAMPLES][3];
    uint32_t n = 0, outcome = CP_OK;
    CpFaultCounts f;
    int cls = k % 2;
    CpClassification got;
    if (run_trial(plain.action, plain.lead, cls, 5000u + (uint64_t)k, series, &n, &outcome, &f) == CP_OK && outcome == CP_OK &&
        cp_classify_detail(&plain, &series[0][0], n, &got) == CP_OK) {
      confidence += (double)got.confidence;
      correct += got.class_id == cls;
    }
  }
  printf("C flight app: %u requests, learner %zu bytes, checkpoint %zu bytes, trial %zu bytes; best reward %.3f "
         "(F1 %.3f); restored after %u requests: %s (%s, %s); %d of %d new objects classified right (mean confidence %.2f)\n",
         requests, cp_learner_size(), cp_checkpoint_size(), cp_trial_size(), (double)plain.reward, (double)plain.f1,
         requests / 2, same ? "identical result" : "DIFFERENT", cp_status_str(runs.a), cp_status_str(runs.b), correct, objects,
         confidence / objects);
  printf("stack high-water of learning (both runs, the restore included, on a thread): %zu bytes\n", stack);
  return same && correct >= objects * 3 / 4 ? 0 : 1;
}
