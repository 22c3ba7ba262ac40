#!/usr/bin/env bash
# Installs mrisph under a prefix (default /usr/local):
#   PREFIX/lib/libmrisph.so.X.Y.Z with the links libmrisph.so.X and libmrisph.so, libmrisph.a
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
cargo build --release --locked --lib
lib="$prefix/lib"
install -d "$lib/pkgconfig" "$lib/cmake/mrisph" "$prefix/include"
install -m 755 target/release/libmrisph.so "$lib/libmrisph.so.$version"
ln -sfn "libmrisph.so.$version" "$lib/libmrisph.so.$major"
ln -sfn "libmrisph.so.$major" "$lib/libmrisph.so"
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
    IMPORTED_SONAME "libmrisph.so.$major"
    INTERFACE_INCLUDE_DIRECTORIES "\${_mrisph_prefix}/include")
endif()
set(mrisph_FORTRAN_MODULE_SOURCE "\${_mrisph_prefix}/include/mrisph.f90")
unset(_mrisph_prefix)
CM

cat > "$lib/cmake/mrisph/mrisphConfigVersion.cmake" <<CV
# Compatible when the major version matches and the installed version is not older.
set(PACKAGE_VERSION "$version")
if(PACKAGE_FIND_VERSION_MAJOR STREQUAL "$major" AND NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
elseif(NOT PACKAGE_FIND_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
else()
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
endif()
CV
echo "mrisph $version installed under $prefix"
