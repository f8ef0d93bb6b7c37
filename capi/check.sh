#!/usr/bin/env bash
# The C API as its users build it: the release library, the C example track.c linked statically
# and dynamically (both must pass all their checks), the header compiled as strict C99, and a
# C++17 program (header_check.cpp) compiled with warnings as errors, linked and run.
#
# Run from anywhere (it works from the repository root); idempotent. The library is built as the
# test suite builds it (`--workspace --lib --tests`: the features `cargo test --workspace` turns
# on, the code generator's emission among them), so after `cargo test --workspace --release` the
# cargo step compiles nothing. `cargo build --release -p arcgen-c` (the README's) builds the same
# library without those test-only features; building that here cost CI a second compile of every
# arcgen crate (88 s).
set -euo pipefail
cd "$(dirname "$0")/.."

CC=${CC:-cc}
CXX=${CXX:-c++}
# What the static library needs besides libc. Measured with
# `cargo rustc --release -p arcgen-c --lib -- --print native-static-libs`
# (-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc); on glibc >= 2.34 only -lm is not in libc
# already, and the compiler driver adds libc and libgcc_s itself. -lpthread -ldl keep older
# glibc (Ubuntu 20.04) working.
LIBS=(-lpthread -ldl -lm)

cargo build --release --workspace --lib --tests
lib=target/release

echo "== C, static: track.c against $lib/libarcgen_c.a"
"$CC" -std=c11 -Wall -Wextra -Werror -O2 capi/examples/track.c -Icapi/include "$lib/libarcgen_c.a" "${LIBS[@]}" \
    -o target/track
target/track

echo "== C, shared: track.c against $lib/libarcgen_c.so"
"$CC" -std=c11 -Wall -Wextra -Werror -O2 capi/examples/track.c -Icapi/include -L"$lib" -larcgen_c -lm \
    -Wl,-rpath,"$PWD/$lib" -o target/track_shared
target/track_shared | tail -n 1

echo "== C99: the header alone, -pedantic"
"$CC" -std=c99 -Wall -Wextra -Werror -pedantic -fsyntax-only -x c capi/include/arcgen.h

echo "== C++17: header_check.cpp, -pedantic, linked statically"
"$CXX" -std=c++17 -Wall -Wextra -Werror -pedantic -fsyntax-only -Icapi/include capi/examples/header_check.cpp
"$CXX" -std=c++17 -Wall -Wextra -Werror -pedantic -O2 capi/examples/header_check.cpp -Icapi/include \
    "$lib/libarcgen_c.a" "${LIBS[@]}" -o target/header_check
target/header_check

echo "capi/check.sh: all C and C++ checks passed"
