# WebAssembly build of the core (Debian emscripten 3.1.6; see ../shared/docs/toolchain.md) and the
# embind layer of the JS package (bindings.cpp: body; api.cpp: scenes, models, synthesis).
# One ES module + .wasm serves browsers, workers and Node: the glue is built for web,worker
# (toolchain P4: the 3.1.6 node glue breaks in ES modules) and index.mjs hands it the .wasm bytes
# in Node (P3) and a locateFile next to the glue in browsers. Core and bindings compile with
# -O3 -msimd128 -fexceptions (lm_deps; C++ catches every lm::Error at the API boundary).
# After the build, longmotion.mjs/.wasm are also copied into wasm/dist/ (git-ignored), where
# wasm/index.mjs looks first, so the package works in place and through `npm install ./wasm`.
add_executable(longmotion_wasm bindings.cpp api.cpp)
target_link_libraries(longmotion_wasm PRIVATE longmotion_core)
set_target_properties(longmotion_wasm PROPERTIES OUTPUT_NAME longmotion SUFFIX ".mjs"
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/wasm)
target_compile_options(longmotion_wasm PRIVATE -O3)
# Link (Binaryen) at -O1, after -O3 objects: Binaryen's -O2/-O3 module passes made the default
# 6 s synthesis ~45 % slower in V8 (node wasm/bench.mjs: -O1 0.98 s, -O2 1.35 s, -O3 1.43 s,
# -Os 1.34 s; the optimizer's backward pass 0.30 vs 0.63 s), for a .wasm 10 % larger (1.66 vs
# 1.50 MB). The last -O on the link line wins over CMAKE_CXX_FLAGS_RELEASE's -O3.
target_link_options(longmotion_wasm PRIVATE -O1 --bind -sMODULARIZE=1 -sEXPORT_ES6=1
  -sENVIRONMENT=web,worker -sALLOW_MEMORY_GROWTH=1 -sMAXIMUM_MEMORY=4GB -sEXPORT_NAME=createLongmotion
  -sFILESYSTEM=0)
add_custom_command(TARGET longmotion_wasm POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_SOURCE_DIR}/dist
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_BINARY_DIR}/wasm/longmotion.mjs
          ${CMAKE_BINARY_DIR}/wasm/longmotion.wasm ${CMAKE_CURRENT_SOURCE_DIR}/dist/
  VERBATIM)
