/* Links the no_std core (through causal-probe-nostd-check) into a C program with no Rust
   runtime and runs a whole learning loop on the synthetic batch. Exit 0 when the final best
   reward is at least 0.9. */
#include <stdint.h>
#include <stdio.h>

int32_t causal_probe_selftest(uint64_t seed);
int32_t causal_probe_selftest_trial(uint32_t trials, float scale);
int32_t causal_probe_selftest_checkpoint(uint64_t seed, uint32_t at);
int32_t causal_probe_selftest_machine(float scale);

int main(void) {
    int32_t r = causal_probe_selftest(1);
    int32_t t = causal_probe_selftest_trial(3, 1.0f);
    int32_t c = causal_probe_selftest_checkpoint(1, 7);
    int32_t m = causal_probe_selftest_machine(1.0f);
    printf("no_std core selftest: final best reward %.3f (%.3f with a checkpoint and restore after 7 iterations); "
           "monitored trial: %d samples; host-driven trial: %d samples\n", r / 1000.0, c / 1000.0, t, m);
    return r >= 900 && c == r && t == 50 && m == 50 ? 0 : 1;
}
