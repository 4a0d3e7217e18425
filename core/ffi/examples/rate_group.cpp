// A minimal flight-software component around the causal-probe C API, in the shape of an F'
// active component: a rate group calls its schedIn handler at 240 Hz, and every activation
// does one bounded thing (one control tick of a trial, one learner call, one slice of an
// action's scoring, or one checkpoint). All memory is static; the checkpoint and the host
// state beside it go to a file standing in for non-volatile memory; halfway the component
// "reboots" (its RAM is zeroed) and comes back from that file. docs/integration.md walks
// through it; .ci/run builds it with -Wall -Wextra -Werror and runs it.
//
// It learns on the reference options (20 iterations, 20 actions, 16 environments) against a
// toy plant (a kinematic arm pushing a light cube twice as far as a heavy one), once straight
// through and once with the reboot, and exits 0 only if both learn the same action bit for
// bit and the action classifies 64 new objects. Its budget: no activation over half the
// 4.17 ms control period on a 200 MHz processor, 416,667 instructions; docs/budget.md counts
// the instructions of each kind of call (the checkpoint, about 235,000, is the largest). It
// prints the CPU time of each kind of activation on this machine (CLOCK_THREAD_CPUTIME_ID:
// median, 99.9th percentile and maximum; the maxima carry the machine's scheduling noise).
#include "causal_probe.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace {

constexpr double kPeriod = 1.0 / 240.0;
constexpr float kCubeHalf = 0.125f;        // the reference cube and effector (docs/integration.md)
constexpr float kEffectorRadius = 0.05f;
constexpr const char *kNvm = "rate_group.nvm";
constexpr int kBins = 2000;

double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// The toy plant: the arm is where it was commanded; the effector pushes the cube in the
// ground plane by its overlap (class 0) or half of it (class 1).
struct Plant {
  float angles[3] = {0, 0, 0};
  float cube[3] = {0, 0, 0};
  int cls = 0;
  void present(int c, const float start[3]) {
    cls = c;
    cube[0] = 1.4f;
    cube[1] = 0.0f;
    cube[2] = kCubeHalf;
    std::memcpy(angles, start, sizeof angles);
  }
  void command(const float q[3]) {
    std::memcpy(angles, q, sizeof angles);
    float e[3];
    if (cp_forward_kinematics(angles, e) != CP_OK || e[2] > 2 * kCubeHalf + kEffectorRadius) return;
    float dx = cube[0] - e[0], dy = cube[1] - e[1], d = std::sqrt(dx * dx + dy * dy);
    float reach = kCubeHalf + kEffectorRadius;
    if (d < reach && d > 1e-6f) {
      float push = (reach - d) * (cls == 0 ? 1.0f : 0.5f);
      cube[0] += push * dx / d;
      cube[1] += push * dy / d;
    }
  }
};

// What survives a reboot: the checkpoint and the host state taken with it.
struct Nvm {
  uint32_t trials = 0;  // seeds each trial's sensor noise
  uint8_t checkpoint[CP_CHECKPOINT_SIZE] = {};
};

enum Kind { kTickCall, kDrawCall, kStartCall, kSubmitCall, kWorkCall, kCheckpointCall, kKinds };
const char *const kKindNames[kKinds] = {"trial tick", "draw", "trial start", "submit trial", "work slice", "checkpoint"};

class CausalProbeComponent {
 public:
  // A power cycle: every byte of the component's RAM is lost.
  void power_cycle() {
    std::memset(learner_mem_, 0, sizeof learner_mem_);
    std::memset(trial_mem_, 0, sizeof trial_mem_);
    nvm_ = Nvm{};
    plant_ = Plant{};
    phase_ = kRequest;
    std::memset(command_, 0, sizeof command_);
    environment_ = trials_ = 0;
    status_ = CP_OK;
    finished_ = false;
    activations_ = 0;
    for (double &w : worst_) w = 0;
    nvm_seconds_ = worst_nvm_ = 0;
    std::memset(histogram_, 0, sizeof histogram_);
  }

  // Boot: a fresh learner, or the one in NVM.
  CpStatus init(bool from_nvm) {
    CpLearnerOptions o;
    cp_learner_options_default(&o);
    std::memset(learner_mem_, 0, sizeof learner_mem_);
    phase_ = kRequest;
    if (!from_nvm) {
      trials_ = 0;
      return cp_learner_init(learner_mem_, sizeof learner_mem_, &o, 11);
    }
    std::FILE *f = std::fopen(kNvm, "rb");
    bool ok = f && std::fread(&nvm_, sizeof nvm_, 1, f) == 1;
    if (f) std::fclose(f);
    if (!ok) return CP_BAD_CHECKPOINT;
    trials_ = nvm_.trials;
    return cp_learner_restore(learner_mem_, sizeof learner_mem_, nvm_.checkpoint, sizeof nvm_.checkpoint, &o);
  }

  // One activation of the 240 Hz rate group.
  void schedIn() {
    if (status_ != CP_OK || finished_) return;
    double t0 = cpu_now();
    nvm_seconds_ = 0;
    Kind kind = step();
    // The NVM write is the storage driver's, not the component's: timed apart.
    double dt = cpu_now() - t0 - nvm_seconds_;
    if (dt > worst_[kind]) worst_[kind] = dt;
    histogram_[kind][dt < 0 ? 0 : dt >= kBins * 1e-6 ? kBins - 1 : int(dt * 1e6)]++;
    if (nvm_seconds_ > worst_nvm_) worst_nvm_ = nvm_seconds_;
    activations_++;
  }

  bool finished() const { return finished_ || status_ != CP_OK; }
  CpStatus status() const { return status_; }
  uint64_t activations() const { return activations_; }
  double worst(int k) const { return worst_[k]; }
  double worst_nvm() const { return worst_nvm_; }
  // The activation time (us) of kind `k` that a fraction `q` of its activations stay within.
  int quantile_us(int k, double q) const {
    uint64_t n = 0, seen = 0;
    for (int b = 0; b < kBins; b++) n += histogram_[k][b];
    for (int b = 0; b < kBins; b++) {
      seen += histogram_[k][b];
      if (double(seen) >= q * double(n)) return b + 1;
    }
    return kBins;
  }
  uint64_t count(int k) const {
    uint64_t n = 0;
    for (int b = 0; b < kBins; b++) n += histogram_[k][b];
    return n;
  }
  CpLearner *learner() { return reinterpret_cast<CpLearner *>(learner_mem_); }

  // Runs the learned action on an object of class `cls` to the end: its series.
  CpStatus trial(const float action[9], float lead, int cls, uint64_t noise, float series[CP_SAMPLES][3], uint32_t *n) {
    CpStatus s = begin(action, lead, cls, noise);
    while (s == CP_OK && phase_ == kTrial) s = tick();
    uint32_t outcome = 0;
    if (s == CP_OK) s = cp_trial_series(trial_handle(), &series[0][0], CP_SAMPLES, n, &outcome, nullptr);
    return s == CP_OK && outcome != CP_OK ? CP_OTHER : s;
  }

 private:
  enum Phase { kRequest, kTrial, kSubmit, kCheckpoint };

  CpTrial *trial_handle() { return reinterpret_cast<CpTrial *>(trial_mem_); }

  Kind step() {
    switch (phase_) {
      case kTrial:
        status_ = tick();
        return kTickCall;
      case kSubmit:
        status_ = submit();
        return kSubmitCall;
      case kCheckpoint:
        status_ = checkpoint();
        return kCheckpointCall;
      case kRequest:
        break;
    }
    CpRequest q;
    CpStatus s = cp_learner_next_request(learner(), &q);
    if (s == CP_FINISHED) {
      finished_ = true;
      return kDrawCall;
    }
    if (s != CP_OK) {
      status_ = s;
      return kDrawCall;
    }
    if (q.kind == CP_REQUEST_DRAW) {
      status_ = cp_learner_submit_draw(learner(), CP_OK);  // the plant sets out q.count objects
      phase_ = kCheckpoint;
      return kDrawCall;
    }
    if (q.kind == CP_REQUEST_WORK) {
      bool done = false;
      status_ = cp_learner_work(learner(), 1, &done);
      if (done) phase_ = kCheckpoint;
      return kWorkCall;
    }
    environment_ = q.environment;
    status_ = begin(q.action, q.lead, int(q.environment % 2), 1000u + trials_);
    trials_++;
    return kStartCall;
  }

  CpStatus begin(const float action[9], float lead, int cls, uint64_t noise) {
    float start[3], cmd[3];
    CpStatus s = cp_trial_start(trial_mem_, sizeof trial_mem_, action, lead, noise, start);
    if (s != CP_OK) return s;
    plant_.present(cls, start);
    s = cp_trial_begin(trial_handle(), plant_.cube, CP_OK, cmd);
    std::memcpy(command_, cmd, sizeof command_);
    phase_ = kTrial;
    return s;
  }

  // One control period: the command goes out, the plant moves, the measurements come back.
  CpStatus tick() {
    plant_.command(command_);
    bool wants = false;
    CpStatus s = cp_trial_wants_object(trial_handle(), &wants);
    if (s != CP_OK) return s;
    CpTickInput in{};
    in.period = float(kPeriod);
    in.period_measured = 1;
    std::memcpy(in.angles, plant_.angles, sizeof in.angles);
    if (wants) {
      std::memcpy(in.object, plant_.cube, sizeof in.object);
      in.object_status = CP_OK;
    }
    CpTickOutput out{};
    s = cp_trial_tick(trial_handle(), &in, &out);
    std::memcpy(command_, out.command, sizeof command_);
    if (s == CP_OK && out.done) phase_ = kSubmit;
    if (s != CP_OK && s <= CP_OTHER) {  // a fault: hold, then retry while retries remain
      float hold[3], start[3];
      cp_trial_hold(trial_handle(), hold);
      plant_.command(hold);
      if (cp_trial_retry(trial_handle(), start) == CP_OK) {
        float cmd[3];
        plant_.present(plant_.cls, start);
        s = cp_trial_begin(trial_handle(), plant_.cube, CP_OK, cmd);
        std::memcpy(command_, cmd, sizeof command_);
      } else {
        phase_ = kSubmit;  // failed for good: the learner counts it
        s = CP_OK;
      }
    }
    return s;
  }

  CpStatus submit() {
    float series[CP_SAMPLES][3];
    uint32_t n = 0, outcome = 0;
    CpFaultCounts faults{};
    CpStatus s = cp_trial_series(trial_handle(), &series[0][0], CP_SAMPLES, &n, &outcome, &faults);
    if (s == CP_OK) s = cp_learner_submit_trial(learner(), environment_, &series[0][0], n, int(environment_ % 2), outcome, &faults);
    CpRequest next;
    bool work = cp_learner_next_request(learner(), &next) == CP_OK && next.kind == CP_REQUEST_WORK;
    phase_ = work ? kRequest : kCheckpoint;
    return s;
  }

  CpStatus checkpoint() {
    phase_ = kRequest;
    CpStatus s = cp_learner_checkpoint(learner(), nvm_.checkpoint, sizeof nvm_.checkpoint, nullptr);
    nvm_.trials = trials_;
    double t0 = cpu_now();
    std::FILE *f = std::fopen(kNvm, "wb");  // a rover writes this to its NVM
    bool ok = f && std::fwrite(&nvm_, sizeof nvm_, 1, f) == 1;
    if (f && std::fclose(f) != 0) ok = false;
    nvm_seconds_ = cpu_now() - t0;
    return s == CP_OK && !ok ? CP_OTHER : s;
  }

  alignas(CP_LEARNER_ALIGN) unsigned char learner_mem_[CP_LEARNER_SIZE] = {};
  alignas(CP_TRIAL_ALIGN) unsigned char trial_mem_[CP_TRIAL_SIZE] = {};
  Nvm nvm_{};
  Plant plant_{};
  Phase phase_ = kRequest;
  float command_[3] = {0, 0, 0};
  uint32_t environment_ = 0, trials_ = 0;
  CpStatus status_ = CP_OK;
  bool finished_ = false;
  uint64_t activations_ = 0;
  double worst_[kKinds] = {};
  double nvm_seconds_ = 0, worst_nvm_ = 0;
  uint64_t histogram_[kKinds][kBins] = {};  // 1-us bins of activation CPU time
};

static CausalProbeComponent component;  // static storage, as a flight framework lays it out

// The rate-group driver: schedIn at 240 Hz of virtual time (back to back here), with a reboot
// after `reboot_at` activations (0: none). Returns the learned action.
CpStatus fly(uint64_t reboot_at, CpLearned *best, double worst[kKinds], uint64_t *activations) {
  component.power_cycle();
  CpStatus s = component.init(false);
  uint64_t total = 0;
  for (int k = 0; k < kKinds; k++) worst[k] = 0;
  while (s == CP_OK && !component.finished()) {
    component.schedIn();
    if (++total == reboot_at) {
      for (int k = 0; k < kKinds; k++) worst[k] = std::fmax(worst[k], component.worst(k));
      component.power_cycle();  // all RAM lost, NVM kept
      s = component.init(true);
    }
  }
  for (int k = 0; k < kKinds; k++) worst[k] = std::fmax(worst[k], component.worst(k));
  *activations = total;
  if (s == CP_OK) s = component.status();
  return s == CP_OK ? cp_learner_best(component.learner(), best) : s;
}

bool same(const CpLearned &a, const CpLearned &b) {
  return std::memcmp(a.action, b.action, sizeof a.action) == 0 && std::memcmp(&a.lead, &b.lead, sizeof a.lead) == 0 && std::memcmp(a.centroids, b.centroids, sizeof a.centroids) == 0 &&
         std::memcmp(&a.reward, &b.reward, sizeof a.reward) == 0 && a.iteration == b.iteration && a.swapped == b.swapped;
}

}  // namespace

int main() {
  static_assert(CP_VERSION_MAJOR == 4, "written against version 4 of the C API");
  if (cp_learner_size() > CP_LEARNER_SIZE || cp_trial_size() > CP_TRIAL_SIZE || cp_version() >> 16 != CP_VERSION_MAJOR) {
    std::printf("this library does not match the header\n");
    return 1;
  }
  CpLearned plain{}, rebooted{};
  double worst_a[kKinds], worst_b[kKinds];
  uint64_t n_a = 0, n_b = 0;
  CpStatus a = fly(0, &plain, worst_a, &n_a);
  std::printf("activations of the uninterrupted run, CPU time on this machine (clock_gettime, us):\n");
  std::printf("  %-12s %10s %8s %8s %8s\n", "kind", "count", "median", "99.9%", "max");
  for (int k = 0; k < kKinds; k++) {
    std::printf("  %-12s %10llu %8d %8d %8.1f\n", kKindNames[k], (unsigned long long)component.count(k), component.quantile_us(k, 0.5),
                component.quantile_us(k, 0.999), 1e6 * worst_a[k]);
  }
  CpStatus b = fly(n_a / 2, &rebooted, worst_b, &n_b);
  int correct = 0;
  for (int k = 0; k < 64 && a == CP_OK; k++) {
    float series[CP_SAMPLES][3];
    uint32_t n = 0;
    int cls = k % 2, got = -1;
    if (component.trial(plain.action, plain.lead, cls, 9000u + uint64_t(k), series, &n) == CP_OK &&
        cp_classify(&plain, &series[0][0], n, &got) == CP_OK && got == cls) {
      correct++;
    }
  }
  bool identical = a == CP_OK && b == CP_OK && same(plain, rebooted);
  std::printf("rate-group component: %llu activations at 240 Hz (%.0f s of flight), reward %.3f; rebooted after %llu: %s (%s); "
              "%d of 64 new objects classified right\n",
              (unsigned long long)n_a, double(n_a) * kPeriod, double(plain.reward), (unsigned long long)(n_a / 2),
              identical ? "identical result" : "DIFFERENT", cp_status_str(b), correct);
  double worst = 0;
  for (int k = 0; k < kKinds; k++) worst = std::fmax(worst, std::fmax(worst_a[k], worst_b[k]));
  std::printf("worst activation of both runs: %.1f us CPU on this machine (the period is %.0f us); "
              "NVM file write beside it: %.1f us\n",
              1e6 * worst, 1e6 * kPeriod, 1e6 * component.worst_nvm());
  return identical && correct >= 58 ? 0 : 1;
}
