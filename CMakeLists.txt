cmake_minimum_required(VERSION 3.25)
project(caustic VERSION 0.9.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CAUSTIC_NATIVE "Build for this CPU (-march=native); the default is portable x86-64-v2" OFF)
option(CAUSTIC_BUILD_TESTS "Build the test suite" ON)
option(CAUSTIC_BUILD_BENCH "Build the benchmarks" ON)
option(CAUSTIC_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang)" OFF)
set(CAUSTIC_SANITIZE "" CACHE STRING
    "Sanitizers to build with, e.g. address,undefined (empty: none)")

add_compile_options(-Wall -Wextra -Wpedantic -Wno-unused-parameter)
# No fused multiply-add contraction: the path tracer's four-lane code must round exactly as its
# one-path reference does (passes/path_lanes.cpp), on any -march.
add_compile_options(-ffp-contract=off)
if(CAUSTIC_NATIVE)
  add_compile_options(-march=native)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=x86-64-v2)
endif()

if(CAUSTIC_SANITIZE)
  # Every report is an error: UBSan stops at its first finding as ASan does.
  add_compile_options(-fsanitize=${CAUSTIC_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${CAUSTIC_SANITIZE})
endif()
if(CAUSTIC_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CAUSTIC_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
if(CAUSTIC_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(embree 3 REQUIRED)
find_package(flann CONFIG REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
# stb (Debian's libstb: compiled stb_image and stb_image_write) for PNG and other 8-bit files.
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
# OpenImageIO (every other image format, the TextureSystem) only in a plugin opened with dlopen
# where it is used (core/oiio.h): its library pulls in about 260 shared libraries, whose loading
# costs every process that links it (docs/architecture.md). pkg-config, not its CMake config,
# which needs openimageio-tools and names a missing include folder (shared dependencies.md).
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

# One static library per folder; a folder with no sources yet is an interface library.
function(caustic_library name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${folder}/*.cpp)
  if(sources)
    add_library(${name} STATIC ${sources})
    target_link_libraries(${name} PUBLIC ${ARGN})
  else()
    add_library(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE ${ARGN})
  endif()
endfunction()

# The version text (core/version.h): the project version and the git commit, rewritten at
# build time by cmake/version.cmake whenever the commit changes.
set(CAUSTIC_VERSION_CPP ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_custom_target(caustic_version_text
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${CAUSTIC_VERSION_CPP}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CAUSTIC_VERSION_CPP}
  COMMENT "caustic version text")
add_library(caustic_version STATIC ${CAUSTIC_VERSION_CPP})
add_dependencies(caustic_version caustic_version_text)
target_include_directories(caustic_version PUBLIC ${CMAKE_SOURCE_DIR})

# core/: math, sampling, BSDFs, lights, camera, film, image I/O, Embree, threading, stats.
caustic_library(caustic_core core embree TBB::tbb OpenEXR::OpenEXR PkgConfig::STB
                nlohmann_json::nlohmann_json caustic_version)
target_include_directories(caustic_core PUBLIC ${CMAKE_SOURCE_DIR})
# oiio/: the OpenImageIO plugin, libcaustic_oiio.so beside the command (installed in
# lib/caustic); core/oiio.cpp opens it.
add_library(caustic_oiio MODULE oiio/plugin.cpp)
target_include_directories(caustic_oiio PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(caustic_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(caustic_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                      CXX_VISIBILITY_PRESET hidden)
target_compile_definitions(caustic_core PRIVATE
  CAUSTIC_OIIO_PLUGIN="${CMAKE_BINARY_DIR}/libcaustic_oiio.so")
# photon/: the shooting pass and the photon maps (depends on core only).
caustic_library(caustic_photon photon caustic_core flann::flann_cpp)
# lightmaps/: atlas, texel baking, filtering.
caustic_library(caustic_lightmaps lightmaps caustic_core caustic_photon)
# radiosity/: elements on the lightmap texels, form factors, links, solvers.
caustic_library(caustic_radiosity radiosity caustic_core caustic_lightmaps)
# scenes/: the glTF loader and the scene analysis (its pilot shoots photons).
caustic_library(caustic_scenes scenes caustic_core caustic_photon TinyGLTF::TinyGLTF)
# passes/: one render pass per file.
caustic_library(caustic_passes passes caustic_core caustic_photon caustic_lightmaps caustic_radiosity
                caustic_scenes)
# study/: the bias-and-variance suite (caustic study), driving passes through render().
caustic_library(caustic_study study caustic_passes caustic_scenes)

# app/: the caustic command.
file(GLOB APP_SOURCES CONFIGURE_DEPENDS app/*.cpp)
add_executable(caustic ${APP_SOURCES})
target_link_libraries(caustic PRIVATE caustic_passes caustic_scenes caustic_study)
target_compile_definitions(caustic PRIVATE
  CAUSTIC_DEFAULT_SCENE="${CMAKE_SOURCE_DIR}/scenes/cornell-box/cornell-box.gltf")
set_target_properties(caustic PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
add_dependencies(caustic caustic_oiio)

# cmake --install build --prefix P: P/bin/caustic, P/lib/caustic/libcaustic_oiio.so, and under P/share/caustic the shipped scenes
# (the installed command's default scene: ../share/caustic/scenes from its own folder), the
# docs and the README.
include(GNUInstallDirs)
install(TARGETS caustic RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS caustic_oiio LIBRARY DESTINATION lib/caustic)
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/caustic/scenes
        FILES_MATCHING PATTERN "*.gltf" PATTERN "*.glb" PATTERN "*.bin" PATTERN "*.png"
        PATTERN "*.jpg" PATTERN "*.md")
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/caustic/docs)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/caustic)

if(CAUSTIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAUSTIC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CAUSTIC_FUZZ)
  add_subdirectory(fuzz)
endif()
