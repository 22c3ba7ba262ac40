# Builds the C, C++ and Fortran drivers of mrisph against the library and registers them with
# ctest.
#
#   cmake -S c_examples -B target/ctest -DCMAKE_BUILD_TYPE=Release
#   cmake --build target/ctest
#   ctest --test-dir target/ctest --output-on-failure
#
# The library is built by cargo (release profile) as part of the build. C is required; C++ and
# Fortran are optional languages: their drivers and tests are built and registered when a
# compiler is found (a message says when one is not). The VTK read-back test needs Python 3
# with the vtk module, the image checks Python 3.
cmake_minimum_required(VERSION 3.16)
project(mrisph_examples C)
# scripts/test-all.sh sets it: there a missing optional part is an error, not a skipped test.
option(MRISPH_REQUIRE_ALL "fail when the C++ or Fortran compiler, Python's VTK or valgrind is missing" OFF)
function(mrisph_optional_missing what)
  if(MRISPH_REQUIRE_ALL)
    message(FATAL_ERROR "mrisph: ${what} (MRISPH_REQUIRE_ALL is ON)")
  else()
    message(STATUS "mrisph: ${what}")
  endif()
endfunction()
include(CheckLanguage)
check_language(CXX)
if(CMAKE_CXX_COMPILER)
  enable_language(CXX)
else()
  mrisph_optional_missing("no C++ compiler found: the C++ driver and header check are skipped")
endif()
check_language(Fortran)
if(CMAKE_Fortran_COMPILER)
  enable_language(Fortran)
else()
  mrisph_optional_missing("no Fortran compiler found: the Fortran driver is skipped")
endif()
find_package(Python3 COMPONENTS Interpreter)
set(MRISPH_PYTHON_VTK FALSE)
if(Python3_Interpreter_FOUND)
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import vtkmodules.vtkIOXML" RESULT_VARIABLE vtk_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(vtk_missing EQUAL 0)
    set(MRISPH_PYTHON_VTK TRUE)
  else()
    mrisph_optional_missing("Python 3 lacks the vtk module: the VTK read-back test is skipped")
  endif()
else()
  mrisph_optional_missing("no Python 3: the VTK read-back and image checks are skipped")
endif()

get_filename_component(MRISPH_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(MRISPH_TARGET_DIR "${MRISPH_ROOT}/target" CACHE PATH "cargo target directory")
set(MRISPH_LIBRARY "${MRISPH_TARGET_DIR}/release/${CMAKE_SHARED_LIBRARY_PREFIX}mrisph${CMAKE_SHARED_LIBRARY_SUFFIX}")
find_program(CARGO cargo REQUIRED)

# The library's soname names its ABI version (README, "Versions and ABI"): for 0.x
# libmrisph.so.0.MINOR, from 1.0 on libmrisph.so.MAJOR. The link beside the library lets the
# drivers find it.
file(STRINGS "${MRISPH_ROOT}/Cargo.toml" mrisph_version_line REGEX "^version = " LIMIT_COUNT 1)
string(REGEX REPLACE "^version = \"([0-9]+)\\.([0-9]+)\\..*" "\\1;\\2" mrisph_version_parts "${mrisph_version_line}")
list(GET mrisph_version_parts 0 MRISPH_VERSION_MAJOR)
list(GET mrisph_version_parts 1 MRISPH_VERSION_MINOR)
if(MRISPH_VERSION_MAJOR EQUAL 0)
  set(MRISPH_SONAME "${CMAKE_SHARED_LIBRARY_PREFIX}mrisph${CMAKE_SHARED_LIBRARY_SUFFIX}.0.${MRISPH_VERSION_MINOR}")
else()
  set(MRISPH_SONAME "${CMAKE_SHARED_LIBRARY_PREFIX}mrisph${CMAKE_SHARED_LIBRARY_SUFFIX}.${MRISPH_VERSION_MAJOR}")
endif()
add_custom_target(mrisph_cargo ALL
  COMMAND "${CARGO}" build --release --locked --lib --manifest-path "${MRISPH_ROOT}/Cargo.toml"
          --target-dir "${MRISPH_TARGET_DIR}"
  COMMAND "${CMAKE_COMMAND}" -E create_symlink "${CMAKE_SHARED_LIBRARY_PREFIX}mrisph${CMAKE_SHARED_LIBRARY_SUFFIX}"
          "${MRISPH_TARGET_DIR}/release/${MRISPH_SONAME}"
  BYPRODUCTS "${MRISPH_LIBRARY}"
  WORKING_DIRECTORY "${MRISPH_ROOT}"
  COMMENT "Building libmrisph with cargo (release)"
  USES_TERMINAL)

add_library(mrisph SHARED IMPORTED GLOBAL)
set_target_properties(mrisph PROPERTIES
  IMPORTED_LOCATION "${MRISPH_LIBRARY}"
  IMPORTED_SONAME "${MRISPH_SONAME}"
  INTERFACE_INCLUDE_DIRECTORIES "${MRISPH_ROOT}/include")
add_dependencies(mrisph mrisph_cargo)

set(STRICT_C_FLAGS -std=c99 -Wall -Wextra -Werror -pedantic)
set(STRICT_CXX_FLAGS -Wall -Wextra -Werror -pedantic)

function(mrisph_c_driver name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE mrisph m)
  target_compile_options(${name} PRIVATE ${STRICT_C_FLAGS})
endfunction()

enable_testing()

# The discretisation benchmark (docs/method.md, "Benchmark 1"); fails when any of its 32 figures is more than 1 %
# off the README's table, or on an output error.
mrisph_c_driver(discretization)
add_test(NAME discretization
  COMMAND discretization --threads 2 "${CMAKE_CURRENT_BINARY_DIR}/discretization_out")

# The wall-bounded cases (docs/method.md, "Benchmarks 3 to 6"; docs/walls.md) at a small size
# and a short time: they must set up, step, write every output file and meet the bounds of
# their figures (--check; a figure no run gives fails too). The sizes are reduced, so the
# bounds are tied to what these runs measured (docs/walls.md gives the targets at full size):
# - channel (H/16, to 0.3 H^2/nu, MR fixed and hybrid): largest velocity rel L2 against the
#   series solution 2.05e-2 (MR fixed at t = 0.05; target 2e-2 at H/32), bound 3e-2; wall-normal
#   RMS 2.6e-5 U, bound the target 1e-3 U (the flow is not steady yet at 0.3: not checked);
# - tank (a/8 fine, to 2 sqrt(H/g), all four runs): pressure rel L2 below the flagged surface
#   at most 4.5e-8 (target 1e-2), bound 1e-6; max |u| / sqrt(gH) at most 4.1e-9 (target 1e-3),
#   bound 1e-7; surface drift at most 7.1e-10, bound 1e-8; no particle outside;
# - standing wave (L/40, 2 linear periods: the fit needs 1.5): fitted period 1.0205 of linear
#   theory (target 2 % at L/80; L/40 is coarser), bound 3 %; the fit's residual 0.002 A, bound
#   0.1 A (above it the record is no standing wave);
# - dam break (a/16 fine, to T = 3): worst front lead in 0.5 <= T <= 3 +18.1 % against
#   Koshizuka-Oka and +14.4 % against Martin-Moyce (the model's front leads the experiments:
#   targets 10 % and 15 % not met at full size either), bounds 25 % and 20 %; it reaches T = 3;
#   no fluid leaves the tank through a wall.
mrisph_c_driver(wall_cases)
foreach(case_args IN ITEMS
        "poiseuille;--runs;mr_fixed,mr_hybrid;--n;16;--t-end;0.3;--check;velocity_rel_l2<=3e-2;--check;wall_normal_rms_over_u<=1e-3"
        "tank;--n;16;--t-end;2;--check;pressure_rel_l2<=1e-6;--check;max_speed_over_sqrt_gh<=1e-7;--check;surface_drift<=1e-8;--check;outside<=0"
        "wave;--runs;uniform;--n;40;--t-end;2;--check;fitted_period_error<=0.03;--check;fit_residual_over_a<=0.1"
        "dam;--runs;uniform;--n;16;--t-end;3;--check;reached_T>=2.999;--check;front_vs_koshizuka_oka<=0.25;--check;front_vs_martin_moyce<=0.2;--check;outside_through_wall<=0")
  list(GET case_args 0 case_name)
  list(REMOVE_AT case_args 0)
  add_test(NAME wall_cases_${case_name}
    COMMAND wall_cases --case ${case_name} ${case_args} --threads 2
            --out "${CMAKE_CURRENT_BINARY_DIR}/wall_cases_${case_name}")
endforeach()

# The README's C example.
mrisph_c_driver(quickstart)
add_test(NAME quickstart COMMAND quickstart)

# The header compiles cleanly as C99 and as C++ (-Wall -Wextra -Werror -pedantic), the
# version macros agree with the run-time version, and a set's dimension is the one asked for
# at creation (2 by default, 3 through mrisph_particles_create_dim; 4 is refused).
mrisph_c_driver(header_check)
add_test(NAME header_c99 COMMAND header_check)
if(CMAKE_CXX_COMPILER)
  add_executable(header_check_cxx header_check.cpp)
  target_link_libraries(header_check_cxx PRIVATE mrisph)
  target_compile_options(header_check_cxx PRIVATE ${STRICT_CXX_FLAGS})
  set_target_properties(header_check_cxx PROPERTIES CXX_STANDARD 11 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  add_test(NAME header_cxx COMMAND header_check_cxx)
endif()

# The Taylor-Green vortex (docs/method.md, "Benchmark 2") in its short form: resolution scale 0.4 (4,000
# particles), 10 steps, every mode, with checks on the energy and the pressure error (measured: E_k ratio
# 0.99913 to 0.99930, pressure rel L2 2.07e-2 to 2.66e-2).
mrisph_c_driver(taylor_green)
add_test(NAME taylor_green_short
  COMMAND taylor_green --scale 0.4 --t-end 0.01875 --threads 2 --min-energy 0.999 --max-pressure 0.03
          --out "${CMAKE_CURRENT_BINARY_DIR}/taylor_green_out")

# The Taylor-Green vortex extruded along z through the 3-D C ABI (mrisph_particles_create_dim,
# a fluid box periodic along x, y and z: 20 x 20 x 8 = 3,200 particles, nu = 1e-2, 10 steps),
# checked against the exact solution: max |w| <= 1e-3 U (measured 7.4e-11) and
# |E_k / E_k,exact - 1| <= 1.5e-2 (measured 1.08e-2; the exact decay is 0.888); then a 3-D
# checkpoint saved, loaded with mrisph_solver_load_dim(path, 3) and compared field by field bit
# for bit, before and after one more step, and refused when loaded as 2-D.
mrisph_c_driver(taylor_green_3d)
add_test(NAME taylor_green_3d
  COMMAND taylor_green_3d --check --threads 2 --out "${CMAKE_CURRENT_BINARY_DIR}")
set_tests_properties(taylor_green_3d PROPERTIES TIMEOUT 120)

# C++17 through the wrapper cpp/mrisph.hpp (RAII handles, exceptions, buffers D values wide):
# in 2-D an exact Laplacian and five Taylor-Green steps; in 3-D an exact Hessian, five steps of
# the Taylor-Green vortex extruded along z (24 x 24 x 8 particles, periodic along x, y and z)
# with w and the energy checked, and a checkpoint loaded back as 3-D and refused as 2-D.
if(CMAKE_CXX_COMPILER)
  add_executable(taylor_green_cxx cpp/taylor_green.cpp)
  target_link_libraries(taylor_green_cxx PRIVATE mrisph)
  target_compile_options(taylor_green_cxx PRIVATE ${STRICT_CXX_FLAGS})
  set_target_properties(taylor_green_cxx PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  add_test(NAME cxx_taylor_green COMMAND taylor_green_cxx "${CMAKE_CURRENT_BINARY_DIR}")
endif()

# Fortran through iso_c_binding: the module in include/mrisph.f90, a short Taylor-Green case
# with its figures of merit checked, a wrong mode that must give a status and a message, and the
# vortex extruded along z through mrisph_particles_create_dim(3) (20 x 20 x 8 particles, five
# steps: max |w| 6.2e-11, bound 1e-3 U; E_k 4.9e-3 below the exact decay, bound 7e-3).
if(CMAKE_Fortran_COMPILER)
  add_executable(taylor_green_fortran "${MRISPH_ROOT}/include/mrisph.f90" fortran/taylor_green.f90)
  target_link_libraries(taylor_green_fortran PRIVATE mrisph)
  target_compile_options(taylor_green_fortran PRIVATE -std=f2008 -Wall -Wextra -Werror)
  add_test(NAME fortran_taylor_green COMMAND taylor_green_fortran)
endif()

# VTK output read back with the VTK library's own readers (Python vtk), arrays compared with
# mrisph_solver_get_field; a bad path must give MRISPH_ERROR_IO.
mrisph_c_driver(vtk_output)
if(MRISPH_PYTHON_VTK)
  add_test(NAME vtk_readback
    COMMAND "${CMAKE_COMMAND}" -E env "PYTHON=${Python3_EXECUTABLE}"
            sh "${CMAKE_CURRENT_SOURCE_DIR}/vtk_check.sh" "$<TARGET_FILE:vtk_output>" "${CMAKE_CURRENT_BINARY_DIR}/vtk_out")
endif()

# Installing: a prefix with the library, headers, pkg-config and CMake package files; a tiny
# out-of-tree C program built against it both ways and run from another directory.
find_program(PKG_CONFIG_EXECUTABLE pkg-config)
if(PKG_CONFIG_EXECUTABLE)
  add_test(NAME install_consumer
    COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/install/test-install.sh" "${CMAKE_CURRENT_BINARY_DIR}/install_test")
  set_tests_properties(install_consumer PROPERTIES TIMEOUT 900)
else()
  message(STATUS "mrisph: no pkg-config: the install test is skipped")
endif()

# The drivers' PNG maps exist, have the expected size and are not blank.
set_tests_properties(discretization PROPERTIES FIXTURES_SETUP discretization_output)
set_tests_properties(taylor_green_short PROPERTIES FIXTURES_SETUP taylor_green_output)
if(Python3_Interpreter_FOUND)
add_test(NAME discretization_images
  COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/png_check.py" 400 2
          "${CMAKE_CURRENT_BINARY_DIR}/discretization_out/error_dGdx_zeroth.png"
          "${CMAKE_CURRENT_BINARY_DIR}/discretization_out/error_dGdx_high.png"
          "${CMAKE_CURRENT_BINARY_DIR}/discretization_out/error_lapG_zeroth.png"
          "${CMAKE_CURRENT_BINARY_DIR}/discretization_out/error_lapG_high.png")
set_tests_properties(discretization_images PROPERTIES FIXTURES_REQUIRED discretization_output)
add_test(NAME taylor_green_images
  COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/png_check.py" 400 3
          "${CMAKE_CURRENT_BINARY_DIR}/taylor_green_out/pressure_t0.019.png"
          "${CMAKE_CURRENT_BINARY_DIR}/taylor_green_out/pressure_error_t0.019.png")
set_tests_properties(taylor_green_images PROPERTIES FIXTURES_REQUIRED taylor_green_output)
endif()

# The hostile-input suite: random call sequences with hostile arguments against every function
# of mrisph.h. Its table of functions and of each one's documented statuses is generated from
# the header at build time (hostile_table.py), which also checks that the library exports
# exactly the header's functions; a function without a call case in hostile.c fails the build.
# Plain, under AddressSanitizer + UndefinedBehaviorSanitizer (leak detection on), and under
# valgrind (definite leaks and memory errors fail the test).
if(Python3_Interpreter_FOUND)
  set(MRISPH_HOSTILE_TABLE "${CMAKE_CURRENT_BINARY_DIR}/hostile_table.h")
  add_custom_command(OUTPUT "${MRISPH_HOSTILE_TABLE}"
    COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/hostile_table.py"
            "${MRISPH_ROOT}/include/mrisph.h" "${MRISPH_HOSTILE_TABLE}"
            --library "${MRISPH_LIBRARY}" --nm "${CMAKE_NM}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/hostile_table.py" "${MRISPH_ROOT}/include/mrisph.h" "${MRISPH_LIBRARY}" mrisph_cargo
    COMMENT "Generating the hostile suite's table of functions and statuses from mrisph.h")
  add_custom_target(hostile_table DEPENDS "${MRISPH_HOSTILE_TABLE}")
  mrisph_c_driver(hostile)
  target_include_directories(hostile PRIVATE "${CMAKE_CURRENT_BINARY_DIR}")
  add_dependencies(hostile hostile_table)
  add_test(NAME hostile COMMAND hostile 100000 1 "${CMAKE_CURRENT_BINARY_DIR}")
  add_executable(hostile_asan hostile.c)
  target_include_directories(hostile_asan PRIVATE "${CMAKE_CURRENT_BINARY_DIR}")
  add_dependencies(hostile_asan hostile_table)
  target_link_libraries(hostile_asan PRIVATE mrisph m)
  target_compile_options(hostile_asan PRIVATE ${STRICT_C_FLAGS} -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(hostile_asan PRIVATE -fsanitize=address,undefined)
  add_test(NAME hostile_asan COMMAND hostile_asan 30000 2 "${CMAKE_CURRENT_BINARY_DIR}")
  set_tests_properties(hostile_asan PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1")
  find_program(VALGRIND valgrind)
  if(VALGRIND)
    add_test(NAME hostile_valgrind
      COMMAND "${VALGRIND}" --error-exitcode=1 --max-threads=4000 --leak-check=full --errors-for-leak-kinds=definite
              --show-leak-kinds=definite -q "$<TARGET_FILE:hostile>" 5000 3 "${CMAKE_CURRENT_BINARY_DIR}")
    set_tests_properties(hostile_valgrind PROPERTIES TIMEOUT 600)
  else()
    mrisph_optional_missing("no valgrind: the hostile suite's valgrind run is skipped")
  endif()
else()
  mrisph_optional_missing("no Python 3: the hostile suite (its table is generated from mrisph.h) is skipped")
endif()
