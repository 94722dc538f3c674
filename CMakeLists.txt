cmake_minimum_required(VERSION 3.20)
project(longmotion VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LONGMOTION_TESTS "Build the Boost.Test suites" ON)
option(LONGMOTION_WERROR "Treat warnings as errors" OFF)
# Hardening builds (issue 12; scripts/test.sh uses both in build-asan with clang++):
#   LONGMOTION_SANITIZE: everything (core, CLI, tests) with AddressSanitizer + UndefinedBehaviorSanitizer;
#   LONGMOTION_FUZZ: also the libFuzzer targets in tests/fuzz (clang only; implies LONGMOTION_SANITIZE;
#   the core gets -fsanitize=fuzzer-no-link, which non-fuzzer executables link fine).
option(LONGMOTION_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(LONGMOTION_FUZZ "Build the libFuzzer targets in tests/fuzz (clang++)" OFF)
if(LONGMOTION_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LONGMOTION_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
  endif()
  set(LONGMOTION_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(LONGMOTION_SANITIZE AND NOT EMSCRIPTEN)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# x86-64-v3 (AVX2 + FMA): Eigen's GEMM in the PosePrior decoder of the MotionOptimizer runs ~3×
# faster than on the SSE2 baseline (longmotion bench). On by default when the machine that
# builds has those instructions (scripts/setup.sh builds where the CLI runs); OFF for a binary
# that must run on any x86-64.
set(LM_HOST_V3 OFF)
if(NOT EMSCRIPTEN AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND EXISTS /proc/cpuinfo)
  file(READ /proc/cpuinfo LM_CPUINFO)
  if(LM_CPUINFO MATCHES " avx2" AND LM_CPUINFO MATCHES " fma" AND LM_CPUINFO MATCHES " bmi2")
    set(LM_HOST_V3 ON)
  endif()
endif()
option(LONGMOTION_X86_64_V3 "Compile for x86-64-v3 (AVX2, FMA)" ${LM_HOST_V3})
if(LONGMOTION_X86_64_V3 AND NOT EMSCRIPTEN)
  add_compile_options(-march=x86-64-v3)
endif()
# sqrt without the errno check-and-call after each vsqrtss (nothing here reads errno); lets the
# optimizer's per-vertex loops keep square roots inline.
if(NOT EMSCRIPTEN)
  add_compile_options(-fno-math-errno)
endif()
# No a·b + c → fma contraction (GCC's default with -march=x86-64-v3): WebAssembly has no fused
# multiply-add, and the native CLI and the wasm module must round every product the same way to
# give the same motion bit for bit (with nn_gemm.cpp's fixed-order kernels and portable_math.h).
add_compile_options(-ffp-contract=off)
# Eigen scalar everywhere: its vectorized reductions (sum, dot, norm, 4×4 products) and
# transcendental packets sum and round differently from its scalar code, which is all Eigen has in
# WebAssembly. The heavy products go through nn_gemm.cpp's kernels (AVX natively) instead; the
# cost natively is ~7 % of a synthesis (longmotion bench). See wasm/README.md, "Same bits".
add_compile_definitions(EIGEN_DONT_VECTORIZE)

# ---------------------------------------------------------------- dependencies
# Native: Debian packages through their CMake configs. Emscripten: find_package
# is confined to the sysroot (toolchain.md P6), so headers are staged into a
# private include dir instead of adding /usr/include (which would pull glibc).
if(EMSCRIPTEN)
  set(LM_STAGED ${CMAKE_BINARY_DIR}/staged-include)
  file(MAKE_DIRECTORY ${LM_STAGED})
  foreach(h nanoflann.hpp tiny_gltf.h nlohmann)
    if(NOT EXISTS ${LM_STAGED}/${h})
      file(CREATE_LINK /usr/include/${h} ${LM_STAGED}/${h} SYMBOLIC)
    endif()
  endforeach()
  add_library(lm_deps INTERFACE)
  target_include_directories(lm_deps SYSTEM INTERFACE /usr/include/eigen3 ${LM_STAGED})
  target_compile_options(lm_deps INTERFACE -msimd128 -fexceptions)
  target_link_options(lm_deps INTERFACE -fexceptions)
else()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(nanoflann REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Threads REQUIRED)
  add_library(lm_deps INTERFACE)
  target_link_libraries(lm_deps INTERFACE Eigen3::Eigen nanoflann::nanoflann
                        nlohmann_json::nlohmann_json Threads::Threads)
endif()

# ---------------------------------------------------------------- core
# One source file per algorithm; new files in core/src are picked up on reconfigure.
file(GLOB LM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/src/*.cpp)
add_library(longmotion_core STATIC ${LM_CORE_SOURCES})
target_include_directories(longmotion_core PUBLIC ${CMAKE_SOURCE_DIR}/core/include)
target_link_libraries(longmotion_core PUBLIC lm_deps)
target_compile_definitions(longmotion_core PUBLIC LONGMOTION_VERSION="${PROJECT_VERSION}")
# tinygltf configuration, identical in every translation unit that includes <tiny_gltf.h> (the
# TinyGLTF class's inline members depend on it; the implementation is core/src/tinygltf_impl.cpp):
# no image codecs (no stb), no external images; no file system only in the wasm build.
target_compile_definitions(longmotion_core PUBLIC TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE
  TINYGLTF_NO_EXTERNAL_IMAGE $<$<BOOL:${EMSCRIPTEN}>:TINYGLTF_NO_FS>)
if(NOT MSVC)
  target_compile_options(longmotion_core PRIVATE -Wall -Wextra)
  if(LONGMOTION_WERROR)
    target_compile_options(longmotion_core PRIVATE -Werror)
  endif()
endif()

if(EMSCRIPTEN)
  add_subdirectory(wasm)
else()
  # ---------------------------------------------------------------- CLI
  file(GLOB LM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/*.cpp)
  add_executable(longmotion ${LM_CLI_SOURCES})
  target_link_libraries(longmotion PRIVATE longmotion_core)
  # a build tree's CLI finds the committed weights from any working directory
  target_compile_definitions(longmotion PRIVATE LONGMOTION_SOURCE_MODELS="${CMAKE_SOURCE_DIR}/models")
  target_compile_options(longmotion PRIVATE -Wall -Wextra)
  set_target_properties(longmotion PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

  if(LONGMOTION_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
  if(LONGMOTION_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
endif()
