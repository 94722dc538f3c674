// The one translation unit that holds the tinygltf 2.7 implementation, for the native and the
// WebAssembly build alike. Everyone else only includes <tiny_gltf.h>.
// No image decoding/encoding (no stb); no file system under Emscripten (GLBs go through memory).
#include <fstream>  // P7: TINYGLTF_NO_FS alone leaves std::ofstream incomplete

// The configuration macros come from CMake (PUBLIC on longmotion_core) so that every includer
// of <tiny_gltf.h> sees the same TinyGLTF class; the fallbacks below only matter outside CMake.
#define TINYGLTF_IMPLEMENTATION
#ifndef TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE
#endif
#ifndef TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#endif
#ifndef TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#endif
#if defined(__EMSCRIPTEN__) && !defined(TINYGLTF_NO_FS)
#define TINYGLTF_NO_FS
#endif
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wshadow"
#endif
#include <tiny_gltf.h>  // found on a SYSTEM include path (native /usr/include, wasm staged dir)
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
