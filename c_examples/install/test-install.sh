#!/bin/sh
# Installs mrisph into a fresh prefix, builds c_examples/install/consumer against it with
# pkg-config and with CMake's find_package, and runs both programs from another directory.
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
work="$1"
rm -rf "$work"
mkdir -p "$work/elsewhere"
prefix="$work/prefix"
bash "$here/../../scripts/install.sh" "$prefix"

# pkg-config
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
libdir="$(pkg-config --variable=libdir mrisph)"
cc -std=c99 -Wall -Wextra -Werror $(pkg-config --cflags mrisph) "$here/consumer/main.c" \
   $(pkg-config --libs mrisph) -Wl,-rpath,"$libdir" -o "$work/consumer_pkgconfig"

# CMake find_package
cmake -S "$here/consumer" -B "$work/cmake_build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$work/cmake_build" > /dev/null

# Run from another directory; both must find the library through its soname.
cd "$work/elsewhere"
"$work/consumer_pkgconfig"
"$work/cmake_build/consumer"
readelf -d "$work/consumer_pkgconfig" | grep -q 'NEEDED.*libmrisph.so.0' || { echo "consumer does not record libmrisph.so.0"; exit 1; }
echo "install test passed"
