#!/usr/bin/env bash
# Installs mrisph under a prefix (default /usr/local):
#   PREFIX/lib/libmrisph.so.X.Y.Z with the links libmrisph.so.SONAME (the ABI version: 0.Y for
#   0.x releases, X from 1.0 on) and libmrisph.so, libmrisph.a
#   PREFIX/include/mrisph.h, PREFIX/include/mrisph.f90 (Fortran module source)
#   PREFIX/lib/pkgconfig/mrisph.pc                  (pkg-config --cflags --libs mrisph)
#   PREFIX/lib/cmake/mrisph/mrisphConfig*.cmake     (find_package(mrisph) -> mrisph::mrisph)
# Usage: bash scripts/install.sh [PREFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
prefix="${1:-/usr/local}"
mkdir -p "$prefix"
prefix="$(cd "$prefix" && pwd)"
version="$(sed -n 's/^version *= *"\(.*\)"/\1/p' Cargo.toml | head -1)"
major="${version%%.*}"
minor="${version#*.}"
minor="${minor%%.*}"
# The ABI version names the soname (README, "Versions and ABI"): for 0.x the minor version.
if [ "$major" = 0 ]; then abi="0.$minor"; else abi="$major"; fi
cargo build --release --locked --lib
lib="$prefix/lib"
install -d "$lib/pkgconfig" "$lib/cmake/mrisph" "$prefix/include"
install -m 755 target/release/libmrisph.so "$lib/libmrisph.so.$version"
ln -sfn "libmrisph.so.$version" "$lib/libmrisph.so.$abi"
ln -sfn "libmrisph.so.$abi" "$lib/libmrisph.so"
install -m 644 target/release/libmrisph.a "$lib/libmrisph.a"
install -m 644 include/mrisph.h include/mrisph.f90 "$prefix/include/"

cat > "$lib/pkgconfig/mrisph.pc" <<PC
prefix=$prefix
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: mrisph
Description: Multi-resolution incompressible SPH with high-order operators
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -lmrisph
Libs.private: -lpthread -ldl -lm
PC

cat > "$lib/cmake/mrisph/mrisphConfig.cmake" <<CM
# mrisph CMake package: find_package(mrisph) gives the imported target mrisph::mrisph.
# Relocatable: paths are found from this file's location.
get_filename_component(_mrisph_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
if(NOT TARGET mrisph::mrisph)
  add_library(mrisph::mrisph SHARED IMPORTED)
  set_target_properties(mrisph::mrisph PROPERTIES
    IMPORTED_LOCATION "\${_mrisph_prefix}/lib/libmrisph.so.$version"
    IMPORTED_SONAME "libmrisph.so.$abi"
    INTERFACE_INCLUDE_DIRECTORIES "\${_mrisph_prefix}/include")
endif()
set(mrisph_FORTRAN_MODULE_SOURCE "\${_mrisph_prefix}/include/mrisph.f90")
unset(_mrisph_prefix)
CM

cat > "$lib/cmake/mrisph/mrisphConfigVersion.cmake" <<CV
# Compatible when the requested version has this ABI version (for 0.x the same major and minor
# version, CMake's SameMinorVersion; from 1.0 on the same major version) and is not newer than
# the installed one: a host built against 0.2 is refused by 0.3.
set(PACKAGE_VERSION "$version")
if(NOT PACKAGE_FIND_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
elseif(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
elseif("$major" STREQUAL "0")
  if(PACKAGE_FIND_VERSION_MAJOR STREQUAL "0" AND PACKAGE_FIND_VERSION_MINOR STREQUAL "$minor")
    set(PACKAGE_VERSION_COMPATIBLE TRUE)
  else()
    set(PACKAGE_VERSION_COMPATIBLE FALSE)
  endif()
elseif(PACKAGE_FIND_VERSION_MAJOR STREQUAL "$major")
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
else()
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
endif()
if(PACKAGE_VERSION_COMPATIBLE AND PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
  set(PACKAGE_VERSION_EXACT TRUE)
endif()
CV
echo "mrisph $version installed under $prefix"
