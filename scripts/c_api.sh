#!/usr/bin/env bash
# The C API end to end (.ci/run): the no_std static library and its panic-free link proof,
# the C flight app as C11 and C++17, the misuse probes under AddressSanitizer and UBSan, the
# factor's value from a stored calibration, the rate-group C++ component, and the same bytes
# on a big-endian CPU: the flight app built for 32-bit PowerPC runs under user-mode QEMU and
# resumes a checkpoint written on x86-64, and the other way round; the stored calibration
# reads the same values on both. Needs gcc, g++, gcc-powerpc-linux-gnu, libc6-dev-powerpc-cross, qemu-user
# and the Rust target powerpc-unknown-linux-gnu (.ci/run installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/c-api
mkdir -p "$out"
build_lib() { # the library for target $1 (empty: the host)
  cargo rustc -q -p causal-probe-ffi --profile nostd --features panic-handler --crate-type staticlib ${1:+--target "$1"}
}
flags=(-Wall -Wextra -Werror -O2 -Icore/ffi/include)
# Link order: the C objects, the C library's libm, then the Rust archive. The archive carries
# compiler_builtins' own math symbols (sqrtf...); on targets whose prebuilt Rust libraries are
# built to unwind (linux-gnu), those come with unwind tables naming rust_eh_personality, which
# a no_std library does not define. With libm first, the C code's sqrtf is the C library's and
# that member is never pulled in.
link_tail=(-lm -x none)

echo "-- x86-64: library, panic-free link proof, flight app (C11, C++17)"
build_lib ""
lib=target/nostd/libcausal_probe_ffi.a
for cc in "gcc -std=c11" "g++ -std=c++17 -x c++"; do
  # The panic handler calls a symbol defined nowhere: the link succeeds only if no panic
  # path survives in the linked flight code.
  if ! $cc "${flags[@]}" -o "$out/flight_app" core/ffi/examples/flight_app.c "${link_tail[@]}" "$lib" -lm -lpthread -Wl,--gc-sections; then
    echo "$cc: the C API does not build, or a panic path is linked (undefined causal_probe_panic_path_is_linked)" >&2
    exit 1
  fi
  "$out/flight_app"
done
"$out/flight_app" --face
"$out/flight_app" --save "$out/x86_64.state"

echo "-- misuse probes under AddressSanitizer and UBSan (C11, C++17)"
for cc in "gcc -std=c11" "g++ -std=c++17 -x c++"; do
  $cc "${flags[@]/-O2/-O1}" -g -fsanitize=address,undefined -fno-sanitize-recover=all -o "$out/probes" \
    core/ffi/tests/probes.c "${link_tail[@]}" "$lib" -lm -lpthread
  "$out/probes" core/ffi/tests/data/calibration.bin
done

echo "-- the factor's value from a stored calibration (C11 under the sanitizers, C++17)"
cal=core/ffi/tests/data/calibration.bin
for cc in "gcc -std=c11" "g++ -std=c++17 -x c++"; do
  $cc "${flags[@]/-O2/-O1}" -ffp-contract=off -g -fsanitize=address,undefined -fno-sanitize-recover=all \
    -o "$out/calibration" core/ffi/tests/calibration.c "${link_tail[@]}" "$lib" -lm -lpthread
  "$out/calibration" "$cal" > "$out/calibration.x86_64.txt"
done
cat "$out/calibration.x86_64.txt"

echo "-- the rate-group component (C++17), from docs/integration.md"
g++ -std=c++17 "${flags[@]}" -o "$out/rate_group" core/ffi/examples/rate_group.cpp "${link_tail[@]}" "$lib" -lm -Wl,--gc-sections
(cd "$out" && ./rate_group)

echo "-- 32-bit big-endian PowerPC under qemu-ppc: the same bytes both ways"
build_lib powerpc-unknown-linux-gnu
ppc=target/powerpc-unknown-linux-gnu/nostd/libcausal_probe_ffi.a
powerpc-linux-gnu-gcc -std=c11 "${flags[@]}" -o "$out/flight_app.ppc" core/ffi/examples/flight_app.c "${link_tail[@]}" "$ppc" -lm -lpthread -Wl,--gc-sections
qemu=(qemu-ppc -L /usr/powerpc-linux-gnu)
"${qemu[@]}" "$out/flight_app.ppc" --resume "$out/x86_64.state"
"${qemu[@]}" "$out/flight_app.ppc" --save "$out/powerpc.state"
"$out/flight_app" --resume "$out/powerpc.state"
cmp "$out/x86_64.state" "$out/powerpc.state"
echo "x86-64 and PowerPC wrote the same state file, byte for byte ($(stat -c %s "$out/x86_64.state") bytes)"
powerpc-linux-gnu-gcc -std=c11 "${flags[@]}" -ffp-contract=off -o "$out/calibration.ppc" core/ffi/tests/calibration.c "${link_tail[@]}" "$ppc" -lm -lpthread -Wl,--gc-sections
"${qemu[@]}" "$out/calibration.ppc" "$cal" > "$out/calibration.powerpc.txt"
cmp "$out/calibration.x86_64.txt" "$out/calibration.powerpc.txt"
echo "x86-64 and PowerPC read the same values from the same stored calibration, bit for bit"
