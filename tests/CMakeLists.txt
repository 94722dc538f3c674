# Every tests/test_*.cpp is one Boost.Test executable and one CTest test.
find_package(Boost 1.74 REQUIRED COMPONENTS unit_test_framework)
find_package(ZLIB REQUIRED)   # tests cross-check our inflate against zlib
file(GLOB LM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${LM_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE longmotion_core Boost::unit_test_framework ZLIB::ZLIB)
  add_dependencies(${name} longmotion)  # end-to-end tests run the CLI
  target_compile_definitions(${name} PRIVATE
    LM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" LM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name} --log_level=test_suite)
  set(env "LONGMOTION_CLI=${CMAKE_BINARY_DIR}/longmotion;LM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  if(LONGMOTION_SANITIZE)
    # ASan + UBSan (build-asan) run 3-10x slower: tests skip wall-clock budgets when LM_SANITIZER is set
    list(APPEND env "LM_SANITIZER=1")
    set_tests_properties(${name} PROPERTIES TIMEOUT 3000)
  endif()
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${env}")
endforeach()
