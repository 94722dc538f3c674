# WebAssembly build of the core (Debian emscripten 3.1.6; see ../shared/docs/toolchain.md).
# One ES module + .wasm serves browsers and Node (Node passes wasmBinary: toolchain P3/P4).
add_executable(longmotion_wasm bindings.cpp)
target_link_libraries(longmotion_wasm PRIVATE longmotion_core)
set_target_properties(longmotion_wasm PROPERTIES OUTPUT_NAME longmotion SUFFIX ".mjs"
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/wasm)
target_compile_options(longmotion_wasm PRIVATE -O3)
target_link_options(longmotion_wasm PRIVATE -O3 --bind -sMODULARIZE=1 -sEXPORT_ES6=1
  -sENVIRONMENT=web -sALLOW_MEMORY_GROWTH=1 -sEXPORT_NAME=createLongmotion -sFILESYSTEM=0)
