/* Links the no_std core (through causal-probe-nostd-check) into a C program with no Rust
   runtime and runs a whole learning loop on the synthetic batch. Exit 0 when the final best
   reward is at least 0.9. */
#include <stdint.h>
#include <stdio.h>

int32_t causal_probe_selftest(uint64_t seed);

int main(void) {
    int32_t r = causal_probe_selftest(1);
    printf("no_std core selftest: final best reward %.3f\n", r / 1000.0);
    return r >= 900 ? 0 : 1;
}
