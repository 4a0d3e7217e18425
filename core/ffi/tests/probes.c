/* Misuse probes of the C API, in C, as an integrator's review ran them: each regression test
   is named after the defect it pins down. The one argument is a stored calibration
   (core/ffi/tests/data/calibration.bin) for the calibrated checkpoint's test. .ci/run builds this with AddressSanitizer and
   UBSan (-fsanitize=address,undefined -fno-sanitize-recover=all) and runs it; it prints one
   line per test and "N passed, M failed", and exits non-zero on any failure. */
#include "causal_probe.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifdef __cplusplus
#define ALIGNED(n) alignas(n)
#else
#define ALIGNED(n) _Alignas(n)
#endif

ALIGNED(16) static unsigned char learner_mem[CP_LEARNER_SIZE + 16];
ALIGNED(16) static unsigned char trial_mem[CP_TRIAL_SIZE + 16];
ALIGNED(16) static unsigned char other_mem[CP_LEARNER_SIZE + 16];
ALIGNED(16) static unsigned char other_trial[CP_TRIAL_SIZE];
static uint8_t ck[CP_CHECKPOINT_SIZE], ck2[CP_CHECKPOINT_SIZE];
ALIGNED(16) static unsigned char cal_mem[CP_CALIBRATION_SIZE], cal_mem2[CP_CALIBRATION_SIZE];
static uint8_t stored[CP_CALIBRATION_STORED_SIZE], calibrated[CP_CALIBRATED_CHECKPOINT_SIZE];
static const char *calibration_path;

static int passed, failed, test_ok;

#define CHECK(c)                                                    \
  do {                                                              \
    if (!(c)) {                                                     \
      printf("    %s:%d: check failed: %s\n", __FILE__, __LINE__, #c); \
      test_ok = 0;                                                  \
    }                                                               \
  } while (0)

static void run(const char *name, void (*f)(void)) {
  test_ok = 1;
  f();
  printf("test %s ... %s\n", name, test_ok ? "ok" : "FAILED");
  if (test_ok) passed++; else failed++;
}

static const float ACTION[9] = {0.1f, 0.0f, -0.1f, 0.2f, 0.0f, 0.0f, 0.0f, 0.0f, 0.1f};
static const float OBJECT[3] = {1.4f, 0.0f, 0.125f};

static CpLearnerOptions small_options(void) {
  CpLearnerOptions o;
  cp_learner_options_default(&o);
  o.iterations = 2;
  o.actions = 3;
  o.environments = 4;
  return o;
}

static CpLearner *init_learner(void) {
  CpLearnerOptions o = small_options();
  CHECK(cp_learner_init(learner_mem, CP_LEARNER_SIZE, &o, 7) == CP_OK);
  return (CpLearner *)(void *)learner_mem;
}

static CpTrial *start_trial(void) {
  float start[3];
  CHECK(cp_trial_start(trial_mem, CP_TRIAL_SIZE, ACTION, INFINITY, 1, start) == CP_OK);
  return (CpTrial *)(void *)trial_mem;
}

static CpTickInput tick_input(const float angles[3], int wants, float x) {
  CpTickInput in;
  memset(&in, 0, sizeof in);
  in.period = 1.0f / 240.0f;
  in.period_measured = 1;
  memcpy(in.angles, angles, sizeof in.angles);
  if (wants) {
    in.object[0] = x;
    in.object[1] = OBJECT[1];
    in.object[2] = OBJECT[2];
    in.object_status = CP_OK;
  } else {
    in.object_status = 0xDEAD; /* ignored off a sample tick */
  }
  return in;
}

/* A kinematic host that reads the object only when the API asks: the tick status that ended it. */
static CpStatus drive(CpTrial *t, float x) {
  float cmd[3], object[3] = {x, OBJECT[1], OBJECT[2]};
  CpStatus s = cp_trial_begin(t, object, CP_OK, cmd);
  CpTickOutput out = {false, {0, 0, 0}};
  while (s == CP_OK && !out.done) {
    bool wants = false;
    if (cp_trial_wants_object(t, &wants) != CP_OK) return CP_OTHER;
    CpTickInput in = tick_input(cmd, wants, x);
    s = cp_trial_tick(t, &in, &out);
    memcpy(cmd, out.command, sizeof cmd);
  }
  return s;
}

static void regression_wants_object_is_answered_before_the_tick(void) {
  CpTrial *t = start_trial();
  CHECK(drive(t, OBJECT[0]) == CP_OK);
  float series[CP_SAMPLES][3];
  uint32_t n = 0, outcome = 99;
  CpFaultCounts f;
  CHECK(cp_trial_series(t, &series[0][0], CP_SAMPLES, &n, &outcome, &f) == CP_OK);
  CHECK(n == CP_SAMPLES && outcome == CP_OK && f.sensor_lost == 0 && f.bridged == 0 && f.failed_trials == 0);
}

/* The documented host loop, literally: learns to the end. */
static CpStatus learn(CpLearner *l, int max_requests) {
  float series[CP_SAMPLES][3];
  for (int i = 0; i < max_requests; i++) {
    CpRequest q;
    CpStatus s = cp_learner_next_request(l, &q);
    if (s != CP_OK) return s;
    if (q.kind == CP_REQUEST_DRAW) {
      s = cp_learner_submit_draw(l, CP_OK);
    } else if (q.kind == CP_REQUEST_WORK) {
      bool done = false;
      s = cp_learner_work(l, 1, &done);
    } else {
      float start[3];
      s = cp_trial_start(trial_mem, CP_TRIAL_SIZE, q.action, q.lead, q.environment, start);
      CpTrial *t = (CpTrial *)(void *)trial_mem;
      if (s == CP_OK) s = drive(t, 1.4f + 0.01f * (float)(q.environment % 2));
      uint32_t n = 0, outcome = 0;
      CpFaultCounts f;
      if (s == CP_OK) s = cp_trial_series(t, &series[0][0], CP_SAMPLES, &n, &outcome, &f);
      if (s == CP_OK) s = cp_learner_submit_trial(l, q.environment, &series[0][0], n, (int)(q.environment % 2), outcome, &f);
    }
    if (s != CP_OK) return s;
  }
  return CP_OK;
}

static void regression_the_documented_host_loop_learns(void) {
  CpLearner *l = init_learner();
  CHECK(learn(l, 100000) == CP_FINISHED);
  CpProgress p;
  CHECK(cp_learner_progress(l, &p) == CP_OK && p.stopped && p.iterations == 2 && p.faults.failed_trials == 0);
  CpLearned best;
  CHECK(cp_learner_best(l, &best) == CP_OK && best.samples == CP_SAMPLES);
}

/* A learner and the calibration of its action in one checkpoint: refused before learning
   ends, restored together, and a damaged record leaves the live handles as they were. */
static void a_learner_and_its_calibration_restore_together(void) {
  FILE *f = fopen(calibration_path, "rb");
  CHECK(f != NULL);
  if (f == NULL) return;
  size_t len = fread(stored, 1, sizeof stored, f);
  fclose(f);
  CHECK(cp_calibration_load(cal_mem, sizeof cal_mem, stored, len) == CP_OK);
  const CpCalibration *c = (const CpCalibration *)(const void *)cal_mem;
  CpLearner *l = init_learner();
  size_t w = 0;
  CHECK(cp_learner_checkpoint_calibrated(l, c, calibrated, sizeof calibrated, &w) == CP_OUT_OF_ORDER);
  CHECK(learn(l, 100000) == CP_FINISHED);
  CHECK(cp_learner_checkpoint_calibrated(l, c, calibrated, sizeof calibrated - 1, &w) == CP_BUFFER_TOO_SMALL);
  CHECK(cp_learner_checkpoint_calibrated(l, c, calibrated, sizeof calibrated, &w) == CP_OK && w == CP_CALIBRATED_CHECKPOINT_SIZE);
  CHECK(cp_learner_restore_calibrated(other_mem, CP_LEARNER_SIZE, cal_mem2, sizeof cal_mem2, calibrated, w, NULL) == CP_OK);
  const CpLearner *l2 = (const CpLearner *)(const void *)other_mem;
  const CpCalibration *c2 = (const CpCalibration *)(const void *)cal_mem2;
  float series[CP_SAMPLES][3];
  for (int i = 0; i < CP_SAMPLES; i++) series[i][0] = 0.3f + 0.0005f * (float)i, series[i][1] = 0.0f, series[i][2] = 0.025f;
  float a = 0.0f, b = 1.0f;
  CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES, &a) == CP_OK);
  CHECK(cp_calibration_value(c2, &series[0][0], CP_SAMPLES, &b) == CP_OK && a == b);
  CHECK(cp_learner_checkpoint(l, ck, sizeof ck, NULL) == CP_OK && cp_learner_checkpoint(l2, ck2, sizeof ck2, NULL) == CP_OK);
  CHECK(memcmp(ck, ck2, sizeof ck) == 0);
  calibrated[w / 2] ^= 1;
  CHECK(cp_learner_restore_calibrated(other_mem, CP_LEARNER_SIZE, cal_mem2, sizeof cal_mem2, calibrated, w, NULL) == CP_BAD_CHECKPOINT);
  CHECK(cp_calibration_value(c2, &series[0][0], CP_SAMPLES, &b) == CP_OK && a == b);
  CHECK(cp_learner_checkpoint(l2, ck2, sizeof ck2, NULL) == CP_OK && memcmp(ck, ck2, sizeof ck) == 0);
  CHECK(cp_learner_restore_calibrated(other_mem, CP_LEARNER_SIZE, NULL, sizeof cal_mem2, calibrated, w, NULL) == CP_NULL_POINTER);
}

/* Every call that takes a handle must answer CP_BAD_MEMORY for memory that holds none. */
static int every_call_is_bad_memory(CpLearner *l, CpTrial *t) {
  CpRequest q;
  CpLearnerOptions o;
  CpProgress p;
  static CpLearned best;
  size_t written = 0;
  float f3[3], s150[150];
  bool wants;
  uint32_t n, outcome;
  CpFaultCounts fc;
  CpTickInput in = tick_input(OBJECT, 1, OBJECT[0]);
  CpTickOutput out;
  memset(s150, 0, sizeof s150);
  CpStatus all[] = {
      cp_learner_next_request(l, &q),
      cp_learner_options(l, &o),
      cp_learner_progress(l, &p),
      cp_learner_best(l, &best),
      cp_learner_checkpoint(l, ck2, sizeof ck2, &written),
      cp_learner_submit_draw(l, CP_OK),
      cp_learner_submit_trial(l, 0, s150, 50, 0, CP_OK, NULL),
      cp_trial_wants_object(t, &wants),
      cp_trial_hold(t, f3),
      cp_trial_series(t, s150, 50, &n, &outcome, &fc),
      cp_trial_begin(t, OBJECT, CP_OK, f3),
      cp_trial_tick(t, &in, &out),
      cp_trial_retry(t, f3),
      cp_learner_work(l, 1, &wants),
  };
  for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
    if (all[i] != CP_BAD_MEMORY) {
      printf("    call %zu: %s\n", i, cp_status_str(all[i]));
      return 0;
    }
  }
  return 1;
}

static uint64_t rng_state = 0x9E3779B97F4A7C15u;
static uint8_t next_byte(void) {
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 7;
  rng_state ^= rng_state << 17;
  return (uint8_t)(rng_state >> 32);
}

static void regression_never_initialised_zeroed_or_garbage_memory_is_bad_memory(void) {
  const int fills[] = {0x00, 0xA5, 0xFF, 0x01};
  for (int c = 0; c < 4000; c++) {
    if (c < 4) {
      memset(learner_mem, fills[c], sizeof learner_mem);
      memset(trial_mem, fills[c], sizeof trial_mem);
    } else {
      for (size_t i = 0; i < sizeof learner_mem; i++) learner_mem[i] = next_byte();
      for (size_t i = 0; i < sizeof trial_mem; i++) trial_mem[i] = next_byte();
    }
    if (!every_call_is_bad_memory((CpLearner *)(void *)learner_mem, (CpTrial *)(void *)trial_mem)) {
      printf("    case %d\n", c);
      CHECK(0);
      return;
    }
  }
}

static void regression_a_misaligned_or_copied_handle_is_bad_memory(void) {
  init_learner();
  start_trial();
  for (int off = 1; off < 8; off++) {
    CHECK(every_call_is_bad_memory((CpLearner *)(void *)(learner_mem + off), (CpTrial *)(void *)(trial_mem + off)));
  }
  memcpy(other_mem, learner_mem, CP_LEARNER_SIZE);
  memcpy(other_trial, trial_mem, CP_TRIAL_SIZE);
  CHECK(every_call_is_bad_memory((CpLearner *)(void *)other_mem, (CpTrial *)(void *)other_trial));
  CpLearnerOptions bad = small_options();
  bad.iterations = 0;
  CHECK(cp_learner_init(learner_mem, CP_LEARNER_SIZE, &bad, 1) == CP_INVALID_CONFIG);
  CpRequest q;
  CHECK(cp_learner_next_request((CpLearner *)(void *)learner_mem, &q) == CP_BAD_MEMORY);
  CHECK(cp_learner_init(learner_mem, CP_LEARNER_SIZE - 1, &bad, 1) == CP_BAD_MEMORY);
  CHECK(cp_learner_init(learner_mem + 4, CP_LEARNER_SIZE, &bad, 1) == CP_BAD_MEMORY);
  CHECK(cp_learner_next_request(NULL, &q) == CP_NULL_POINTER);
}

static void regression_a_refused_restore_leaves_the_live_learner(void) {
  CpLearner *l = init_learner();
  CHECK(learn(l, 9) == CP_OK);
  size_t w = 0;
  CHECK(cp_learner_checkpoint(l, ck, sizeof ck, &w) == CP_OUT_OF_ORDER); /* mid-scoring */
  bool done = false;
  while (!done && cp_learner_work(l, 1, &done) == CP_OK) {
  }
  CHECK(cp_learner_checkpoint(l, ck, sizeof ck, &w) == CP_OK && w == CP_CHECKPOINT_SIZE);
  CpLearnerOptions o = small_options();
  for (size_t i = 0; i < CP_CHECKPOINT_SIZE; i += 61) {
    memcpy(ck2, ck, sizeof ck);
    ck2[i] ^= 0x08;
    CHECK(cp_learner_restore(learner_mem, CP_LEARNER_SIZE, ck2, sizeof ck2, &o) == CP_BAD_CHECKPOINT);
  }
  CHECK(cp_learner_restore(learner_mem, CP_LEARNER_SIZE, ck, sizeof ck - 1, NULL) == CP_BAD_CHECKPOINT);
  CpLearnerOptions other = o;
  other.actions = 4;
  CHECK(cp_learner_restore(learner_mem, CP_LEARNER_SIZE, ck, sizeof ck, &other) == CP_OPTIONS_MISMATCH);
  CHECK(cp_learner_checkpoint(l, ck2, sizeof ck2, &w) == CP_OK);
  CHECK(memcmp(ck, ck2, sizeof ck) == 0);
  CpLearnerOptions read;
  CHECK(cp_checkpoint_options(ck, sizeof ck, &read) == CP_OK && read.actions == o.actions && read.keep_best == o.keep_best);
}

static void regression_codes_outside_their_sets_are_refused(void) {
  CpLearnerOptions o = small_options();
  o.keep_best = 2;
  CHECK(cp_learner_init(learner_mem, CP_LEARNER_SIZE, &o, 1) == CP_INVALID_CONFIG);
  CpLearner *l = init_learner();
  CHECK(cp_learner_submit_draw(l, 99) == CP_INVALID_ARGUMENT);
  CHECK(cp_learner_submit_draw(l, CP_OK) == CP_OK);
  float s[CP_SAMPLES * 3];
  for (int i = 0; i < CP_SAMPLES; i++) memcpy(&s[3 * i], OBJECT, sizeof OBJECT);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 0, 99, NULL) == CP_INVALID_ARGUMENT);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 7, CP_OK, NULL) == CP_INVALID_ARGUMENT);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, -5, CP_OK, NULL) == CP_INVALID_ARGUMENT);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES + 1, 0, CP_OK, NULL) == CP_INVALID_ARGUMENT);
  s[4] = NAN;
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 0, CP_OK, NULL) == CP_INVALID_ARGUMENT);
  CpTrial *t = start_trial();
  float cmd[3];
  CHECK(cp_trial_begin(t, OBJECT, 42, cmd) == CP_INVALID_ARGUMENT);
  CHECK(cp_trial_begin(t, OBJECT, CP_OK, cmd) == CP_OK);
  CpTickInput in = tick_input(cmd, 0, OBJECT[0]);
  in.period_measured = 2;
  CpTickOutput out;
  CHECK(cp_trial_tick(t, &in, &out) == CP_INVALID_ARGUMENT);
  in.period_measured = 0;
  CHECK(cp_trial_tick(t, &in, &out) == CP_OK);
  /* On a sample tick a status code outside 0-6 is refused, and the trial goes on. */
  for (int i = 0; i < 20; i++) {
    bool wants = false;
    cp_trial_wants_object(t, &wants);
    CpTickInput k = tick_input(out.command, wants, OBJECT[0]);
    if (wants) {
      k.object_status = 99;
      CHECK(cp_trial_tick(t, &k, &out) == CP_INVALID_ARGUMENT);
      k.object_status = CP_OK;
    }
    CHECK(cp_trial_tick(t, &k, &out) == CP_OK);
  }
  CpTickInput z = tick_input(out.command, 0, OBJECT[0]);
  z.period = 0.0f;
  CHECK(cp_trial_tick(t, &z, &out) == CP_TIMEOUT);
}

static void regression_one_misuse_one_code(void) {
  CpLearner *l = init_learner();
  float s[CP_SAMPLES * 3];
  for (int i = 0; i < CP_SAMPLES; i++) memcpy(&s[3 * i], OBJECT, sizeof OBJECT);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 0, CP_OK, NULL) == CP_OUT_OF_ORDER);
  CHECK(cp_learner_submit_draw(l, CP_OK) == CP_OK);
  CHECK(cp_learner_submit_draw(l, CP_OK) == CP_OUT_OF_ORDER);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 0, CP_OK, NULL) == CP_OK);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 0, CP_OK, NULL) == CP_OUT_OF_ORDER);
  CHECK(learn(l, 100000) == CP_FINISHED);
  CHECK(cp_learner_submit_draw(l, CP_OK) == CP_FINISHED);
  CHECK(cp_learner_submit_trial(l, 0, s, CP_SAMPLES, 0, CP_OK, NULL) == CP_FINISHED);
  CpTrial *t = start_trial();
  CpTickInput in = tick_input(OBJECT, 0, OBJECT[0]);
  CpTickOutput out;
  CHECK(cp_trial_tick(t, &in, &out) == CP_OUT_OF_ORDER);
  CHECK(drive(t, OBJECT[0]) == CP_OK);
  CHECK(cp_trial_tick(t, &in, &out) == CP_FINISHED);
}

static void regression_series_mid_trial_or_into_a_short_buffer(void) {
  CpTrial *t = start_trial();
  float series[CP_SAMPLES][3];
  uint32_t n = 0, outcome = 0;
  CHECK(cp_trial_series(t, &series[0][0], CP_SAMPLES, &n, &outcome, NULL) == CP_OUT_OF_ORDER);
  CHECK(drive(t, OBJECT[0]) == CP_OK);
  CHECK(cp_trial_series(t, &series[0][0], CP_SAMPLES - 1, &n, &outcome, NULL) == CP_BUFFER_TOO_SMALL && n == CP_SAMPLES);
  CHECK(cp_trial_series(t, &series[0][0], CP_SAMPLES, &n, &outcome, NULL) == CP_OK && n == CP_SAMPLES);
}

/* Face pushes proposed for the first iteration: the first trial requested is the first push
   (it comes down behind the cube's near face), a late or bad proposal is refused. */
static void face_pushes_are_requested_first_and_bad_ones_refused(void) {
  CpLearnerOptions o = small_options();
  o.search_lead = 1;
  CHECK(cp_learner_init(learner_mem, CP_LEARNER_SIZE, &o, 7) == CP_OK);
  CpLearner *l = (CpLearner *)(void *)learner_mem;
  const float start[3] = {1.0f, 0.0f, 0.3f};
  const float nan_object[3] = {NAN, 0.0f, 0.125f};
  uint32_t proposed = 0;
  CHECK(cp_learner_propose_face(l, start, nan_object, 0.125f, &proposed) == CP_INVALID_ARGUMENT && proposed == 0);
  CHECK(cp_learner_propose_face(l, start, OBJECT, 0.125f, NULL) == CP_OK);
  CHECK(cp_learner_propose_face(l, start, OBJECT, 0.125f, &proposed) == CP_OK);
  uint32_t first = o.first_actions > o.actions ? o.first_actions : o.actions;
  CHECK(proposed == (first < CP_MAX_FACE_PUSHES ? first : CP_MAX_FACE_PUSHES));
  CpRequest q;
  CHECK(cp_learner_next_request(l, &q) == CP_OK && q.kind == CP_REQUEST_DRAW);
  CHECK(cp_learner_submit_draw(l, CP_OK) == CP_OK);
  CHECK(cp_learner_next_request(l, &q) == CP_OK && q.kind == CP_REQUEST_TRIAL);
  /* 0.05 m behind the face at x = 1.4 - 0.125, at the centre's height: (0.225, 0, -0.175). */
  CHECK(fabsf(q.action[0] - 0.225f) < 1e-5f && q.action[1] == 0.0f && fabsf(q.action[2] + 0.175f) < 1e-5f);
  CHECK(q.lead > o.lead_low && q.lead < o.lead_high);
  const float lead = 0.005f;
  CHECK(cp_learner_propose(l, ACTION, &lead, 1) == CP_OUT_OF_ORDER);
  CHECK(learn(l, 100000) == CP_FINISHED);
}

static void status_strings_name_every_code(void) {
  for (uint32_t c = 0; c <= CP_BAD_CALIBRATION; c++) CHECK(strncmp(cp_status_str(c), "CP_", 3) == 0);
  CHECK(strcmp(cp_status_str(CP_BAD_CALIBRATION + 1), "unknown status code") == 0);
  CHECK(strcmp(cp_status_str(0xFFFFFFFFu), "unknown status code") == 0);
  CHECK(cp_version() == CP_VERSION);
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: probes CALIBRATION.bin\n");
    return 2;
  }
  calibration_path = argv[1];
  run("regression_wants_object_is_answered_before_the_tick", regression_wants_object_is_answered_before_the_tick);
  run("regression_the_documented_host_loop_learns", regression_the_documented_host_loop_learns);
  run("regression_never_initialised_zeroed_or_garbage_memory_is_bad_memory", regression_never_initialised_zeroed_or_garbage_memory_is_bad_memory);
  run("regression_a_misaligned_or_copied_handle_is_bad_memory", regression_a_misaligned_or_copied_handle_is_bad_memory);
  run("regression_a_refused_restore_leaves_the_live_learner", regression_a_refused_restore_leaves_the_live_learner);
  run("regression_codes_outside_their_sets_are_refused", regression_codes_outside_their_sets_are_refused);
  run("regression_one_misuse_one_code", regression_one_misuse_one_code);
  run("regression_series_mid_trial_or_into_a_short_buffer", regression_series_mid_trial_or_into_a_short_buffer);
  run("status_strings_name_every_code", status_strings_name_every_code);
  run("a_learner_and_its_calibration_restore_together", a_learner_and_its_calibration_restore_together);
  run("face_pushes_are_requested_first_and_bad_ones_refused", face_pushes_are_requested_first_and_bad_ones_refused);
  printf("probes: %d passed, %d failed\n", passed, failed);
  return failed == 0 ? 0 : 1;
}
