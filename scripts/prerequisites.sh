# Prerequisites of the README's two commands, sourced by scripts/test-all.sh and
# scripts/taylor-green.sh. `require main` needs Rust (cargo) and a C compiler only;
# `require tests` also needs CMake, a C++ compiler, gfortran, pkg-config, valgrind and Python 3
# with the vtk module (VTK's own readers check the output files). What is missing is installed when this
# user can (Debian packages as root or with passwordless sudo; the vtk wheel with pip, into the
# user's site when not root); otherwise the function prints exactly what to install and exits
# with status 1 before anything is built.

mrisph_missing_message() {
  echo "mrisph: cannot run $1 on this machine: $2" >&2
  shift 2
  for line in "$@"; do echo "  $line" >&2; done
  exit 1
}

# Installs Debian packages, or returns 1 when that is not possible here.
mrisph_apt_install() {
  local sudo=""
  if [ "$(id -u)" != 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
      sudo="sudo -n"
    else
      return 1
    fi
  fi
  command -v apt-get >/dev/null 2>&1 || return 1
  echo "mrisph: installing $* (Debian packages)"
  export DEBIAN_FRONTEND=noninteractive
  # Standard output is quiet; apt's errors stay visible.
  $sudo apt-get update -qq >/dev/null || return 1
  $sudo apt-get install -y -qq --no-install-recommends "$@" >/dev/null || return 1
}

# Installs Python's vtk module with pip, or returns 1.
mrisph_pip_install_vtk() {
  echo "mrisph: installing the Python vtk module (pip)"
  local user=""
  [ "$(id -u)" != 0 ] && user="--user"
  python3 -m pip install --quiet $user vtk >/dev/null 2>&1 ||
    python3 -m pip install --quiet $user --break-system-packages vtk >/dev/null 2>&1 ||
    return 1
  python3 -c "import vtkmodules.vtkIOXML" >/dev/null 2>&1
}

require() {
  local what="$1"
  local job="the main job"
  [ "$what" = tests ] && job="the test suite"
  command -v cargo >/dev/null 2>&1 ||
    mrisph_missing_message "$job" "cargo (Rust) is not on PATH" \
      "install Rust >= 1.89: curl https://sh.rustup.rs -sSf | sh"
  local cc="${CC:-cc}"
  command -v "$cc" >/dev/null 2>&1 ||
    mrisph_missing_message "$job" "no C compiler ($cc)" \
      "sudo apt-get install -y --no-install-recommends gcc libc6-dev"
  [ "$what" = tests ] || return 0

  # Debian packages: tool -> package.
  local packages=()
  command -v cmake >/dev/null 2>&1 || packages+=(cmake)
  command -v c++ >/dev/null 2>&1 || packages+=(g++)
  command -v gfortran >/dev/null 2>&1 || packages+=(gfortran)
  command -v pkg-config >/dev/null 2>&1 || packages+=(pkgconf)
  command -v valgrind >/dev/null 2>&1 || packages+=(valgrind)
  if ! command -v python3 >/dev/null 2>&1; then
    packages+=(python3 python3-pip)
  elif ! python3 -c "import vtkmodules.vtkIOXML" >/dev/null 2>&1 &&
    ! python3 -m pip --version >/dev/null 2>&1; then
    packages+=(python3-pip)
  fi
  if [ ${#packages[@]} -gt 0 ]; then
    mrisph_apt_install "${packages[@]}" ||
      mrisph_missing_message "$job" "missing ${packages[*]}, and they cannot be installed here (no root or no network)" \
        "sudo apt-get install -y --no-install-recommends ${packages[*]}" \
        "then run the command again"
  fi
  if ! python3 -c "import vtkmodules.vtkIOXML" >/dev/null 2>&1; then
    mrisph_pip_install_vtk ||
      mrisph_missing_message "$job" "Python 3 lacks the vtk module, and pip cannot install it here" \
        "python3 -m pip install --user vtk" \
        "then run the command again"
  fi
  return 0
}

# Builds the library (release) and the C driver c_examples/$1.c into target/main/$1, linked
# with an rpath to the library (its soname, libmrisph.so.0.MINOR for 0.x releases and
# libmrisph.so.MAJOR from 1.0 on, is a link beside it).
build_c_driver() {
  cargo build --release --locked --lib
  local lib="$PWD/target/release"
  local version major minor soname
  version="$(sed -n 's/^version *= *"\(.*\)"/\1/p' Cargo.toml | head -1)"
  major="${version%%.*}"
  minor="${version#*.}"
  minor="${minor%%.*}"
  if [ "$major" = 0 ]; then soname="libmrisph.so.0.$minor"; else soname="libmrisph.so.$major"; fi
  ln -sf libmrisph.so "$lib/$soname"
  mkdir -p target/main
  "${CC:-cc}" -O2 -std=c99 -Wall -Wextra -Iinclude "c_examples/$1.c" -L"$lib" -lmrisph -lm \
    -Wl,-rpath,"$lib" -o "target/main/$1"
}
