#!/bin/sh
# Installs mrisph into a fresh prefix, builds c_examples/install/consumer against it with
# pkg-config and with CMake's find_package, and runs both programs from another directory. Also
# checks the ABI rules (README, "Versions and ABI"): the library's soname is the ABI version's
# (libmrisph.so.0.MINOR for 0.x) and the consumer records it; find_package refuses a request for
# another ABI version (0.2, 0.1) or a newer version; a program built with a mismatched ABI
# version is refused by mrisph_check_abi at start-up.
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
work="$1"
rm -rf "$work"
mkdir -p "$work/elsewhere"
prefix="$work/prefix"
bash "$here/../../scripts/install.sh" "$prefix"
version="$(sed -n 's/^version *= *"\(.*\)"/\1/p' "$here/../../Cargo.toml" | head -1)"
major="${version%%.*}"
minor="${version#*.}"
minor="${minor%%.*}"
if [ "$major" = 0 ]; then soname="libmrisph.so.0.$minor" abi=$minor; else soname="libmrisph.so.$major" abi=$major; fi

# The installed library carries the ABI's soname, and the link of that name exists.
readelf -d "$prefix/lib/libmrisph.so.$version" | grep -q "SONAME.*\[$soname\]" ||
  { echo "the installed library's soname is not $soname"; exit 1; }
[ -e "$prefix/lib/$soname" ] || { echo "no link $soname in $prefix/lib"; exit 1; }

# pkg-config
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
libdir="$(pkg-config --variable=libdir mrisph)"
[ "$(pkg-config --modversion mrisph)" = "$version" ] || { echo "pkg-config version is not $version"; exit 1; }
cc -std=c99 -Wall -Wextra -Werror $(pkg-config --cflags mrisph) "$here/consumer/main.c" \
   $(pkg-config --libs mrisph) -Wl,-rpath,"$libdir" -o "$work/consumer_pkgconfig"
# The same program as if compiled against a header of another ABI version.
cc -std=c99 -Wall -Wextra -Werror -DCONSUMER_HEADER_ABI=$((abi - 1)) $(pkg-config --cflags mrisph) \
   "$here/consumer/main.c" $(pkg-config --libs mrisph) -Wl,-rpath,"$libdir" -o "$work/consumer_mismatched"

# CMake find_package: this version is found; another ABI version or a newer one is refused.
cmake -S "$here/consumer" -B "$work/cmake_build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release \
  -DMRISPH_REQUEST="$major.$minor" > /dev/null
cmake --build "$work/cmake_build" > /dev/null
for request in "$major.$((minor - 1))" 0.1 "$major.$((minor + 1))"; do
  if cmake -S "$here/consumer" -B "$work/cmake_refused" -DCMAKE_PREFIX_PATH="$prefix" \
       -DMRISPH_REQUEST="$request" > "$work/cmake_refused.log" 2>&1; then
    echo "find_package(mrisph $request) accepted mrisph $version"; exit 1
  fi
  # Refused for its version: the installed config was found and named, but not accepted.
  grep -q "considered but not accepted" "$work/cmake_refused.log" &&
    grep -q "mrisphConfig.cmake, version: $version" "$work/cmake_refused.log" ||
    { cat "$work/cmake_refused.log"; echo "find_package(mrisph $request) failed for another reason"; exit 1; }
  rm -rf "$work/cmake_refused"
done

# Run from another directory; both must find the library through its soname.
cd "$work/elsewhere"
"$work/consumer_pkgconfig"
"$work/cmake_build/consumer"
status=0
"$work/consumer_mismatched" 2> "$work/mismatched.err" || status=$?
[ "$status" = 3 ] && grep -q "ABI version $((abi - 1))" "$work/mismatched.err" ||
  { cat "$work/mismatched.err"; echo "a program built for another ABI version was not refused (status $status)"; exit 1; }
for program in "$work/consumer_pkgconfig" "$work/cmake_build/consumer"; do
  readelf -d "$program" | grep -q "NEEDED.*\[$soname\]" || { echo "$program does not record $soname"; exit 1; }
done
echo "install test passed (soname $soname)"
