/* The factor's value through the C API, as a flight computer reads it: loads the stored
   calibration given as the first argument (core/ffi/tests/data/calibration.bin, written by the
   core: a curve fitted on objects whose series move 0.001 * v * i / 50 m along x at sample i,
   for values v of 10 to 49), reads the value of such series, and refuses bad bytes and misuse.
   Prints each value read with 9 digits (scripts/c_api.sh compares x86-64 with big-endian
   PowerPC line by line) and exits non-zero on any failure. Build with -ffp-contract=off, so
   that the series are the same floats on every target. */
#include "causal_probe.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#ifdef __cplusplus
#define ALIGNED(n) alignas(n)
#else
#define ALIGNED(n) _Alignas(n)
#endif

ALIGNED(16) static unsigned char mem[CP_CALIBRATION_SIZE + 16];
static uint8_t stored[CP_CALIBRATION_STORED_SIZE + 1];
static float series[CP_SAMPLES][3];
static int failures;

#define CHECK(c)                                                        \
  do {                                                                  \
    if (!(c)) {                                                         \
      printf("%s:%d: check failed: %s\n", __FILE__, __LINE__, #c);      \
      failures++;                                                       \
    }                                                                   \
  } while (0)

static void fill(float v) {
  for (int i = 0; i < CP_SAMPLES; i++) {
    series[i][0] = 0.3f + 0.001f * v * (float)i / 50.0f;
    series[i][1] = 0.0f;
    series[i][2] = 0.025f;
  }
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s STORED_CALIBRATION\n", argv[0]);
    return 2;
  }
  FILE *f = fopen(argv[1], "rb");
  if (!f) {
    perror(argv[1]);
    return 2;
  }
  size_t len = fread(stored, 1, sizeof stored, f);
  fclose(f);
  CHECK(len == CP_CALIBRATION_STORED_SIZE);
  CHECK(cp_calibration_size() <= CP_CALIBRATION_SIZE && cp_calibration_align() <= CP_CALIBRATION_ALIGN);
  const CpCalibration *c = (const CpCalibration *)(void *)mem;
  float value = -1.0f;
  fill(20.0f);
  CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES, &value) == CP_BAD_MEMORY); /* not loaded */
  CHECK(cp_calibration_load(mem, sizeof mem, stored, len) == CP_OK);
  static const float probes[] = {12.0f, 20.5f, 27.5f, 33.25f, 47.0f};
  for (size_t k = 0; k < sizeof probes / sizeof probes[0]; k++) {
    fill(probes[k]);
    CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES, &value) == CP_OK);
    CHECK(fabsf(value - probes[k]) < 0.6f);
    printf("value of an object at %.2f: %.9g\n", (double)probes[k], (double)value);
  }
  /* Misuse: another length, a non-finite sample, no output, no calibration: nothing written. */
  value = -1.0f;
  CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES - 1, &value) == CP_INVALID_ARGUMENT);
  series[3][1] = NAN;
  CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES, &value) == CP_INVALID_ARGUMENT);
  CHECK(value == -1.0f);
  CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES, NULL) == CP_NULL_POINTER);
  CHECK(cp_calibration_value(NULL, &series[0][0], CP_SAMPLES, &value) == CP_NULL_POINTER);
  CHECK(cp_calibration_load(mem, sizeof mem, NULL, len) == CP_NULL_POINTER);
  CHECK(cp_calibration_load(mem, 16, stored, len) == CP_BAD_MEMORY);
  CHECK(cp_calibration_load(mem + 4, sizeof mem - 4, stored, len) == CP_BAD_MEMORY);
  /* Bad bytes: truncated, one flipped bit; the memory then holds no live calibration. */
  CHECK(cp_calibration_load(mem, sizeof mem, stored, len - 1) == CP_BAD_CALIBRATION);
  fill(20.0f);
  CHECK(cp_calibration_value(c, &series[0][0], CP_SAMPLES, &value) == CP_BAD_MEMORY);
  stored[len / 2] ^= 0x08;
  CHECK(cp_calibration_load(mem, sizeof mem, stored, len) == CP_BAD_CALIBRATION);
  CHECK(strncmp(cp_status_str(CP_BAD_CALIBRATION), "CP_BAD_CALIBRATION", 18) == 0);
  printf("calibration: %s\n", failures ? "FAILED" : "ok");
  return failures ? 1 : 0;
}
