# libFuzzer targets: one tests/fuzz/fuzz_<reader>.cpp each, built with
# -fsanitize=fuzzer,address,undefined when LONGMOTION_FUZZ=ON (clang++). Seed corpora are made by
# our own writers at build time: the fuzz_seeds target runs make_seeds into <build>/fuzz-seeds/<reader>/.
# scripts/fuzz.sh runs them (CI: a few seconds each; locally: -max_total_time=600).
file(GLOB LM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(LM_FUZZ_TARGETS "")
foreach(src ${LM_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE longmotion_core)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  list(APPEND LM_FUZZ_TARGETS ${name})
endforeach()

add_executable(make_seeds make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE longmotion_core ZLIB::ZLIB)
target_include_directories(make_seeds PRIVATE ${CMAKE_SOURCE_DIR}/tests)
find_package(ZLIB REQUIRED)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/fuzz-seeds/.stamp
  COMMAND make_seeds ${CMAKE_BINARY_DIR}/fuzz-seeds
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_BINARY_DIR}/fuzz-seeds/.stamp
  DEPENDS make_seeds COMMENT "fuzz seed corpora (our own writers)")
add_custom_target(fuzz_seeds ALL DEPENDS ${CMAKE_BINARY_DIR}/fuzz-seeds/.stamp)
add_custom_target(fuzz DEPENDS ${LM_FUZZ_TARGETS} fuzz_seeds)
