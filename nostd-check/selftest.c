/* Links the no_std core (through causal-probe-nostd-check) into a C program with no Rust
   runtime and runs a whole learning loop on the synthetic batch. Exit 0 when the final best
   reward is at least 0.9. */
#include <stdint.h>
#include <stdio.h>

int32_t causal_probe_selftest(uint64_t seed);
int32_t causal_probe_selftest_trial(uint32_t trials, float scale);

int main(void) {
    int32_t r = causal_probe_selftest(1);
    int32_t t = causal_probe_selftest_trial(3, 1.0f);
    printf("no_std core selftest: final best reward %.3f; monitored trial: %d samples\n", r / 1000.0, t);
    return r >= 900 && t == 50 ? 0 : 1;
}
