# libFuzzer harnesses (configure with clang and -DCAUSTIC_FUZZ=ON; see docs/hard-cases.md).
# Each links the library code it exercises, compiled with -fsanitize=fuzzer-no-link and the
# CAUSTIC_SANITIZE sanitizers; -fsanitize=fuzzer adds libFuzzer's main.
add_executable(fuzz_loader fuzz_loader.cpp)
target_link_libraries(fuzz_loader PRIVATE caustic_scenes)
target_link_options(fuzz_loader PRIVATE -fsanitize=fuzzer)

file(GLOB APP_LIBRARY_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/app/*.cpp)
list(FILTER APP_LIBRARY_SOURCES EXCLUDE REGEX "/main\\.cpp$")
add_executable(fuzz_cli fuzz_cli.cpp ${APP_LIBRARY_SOURCES})
target_link_libraries(fuzz_cli PRIVATE caustic_passes caustic_scenes caustic_study)
target_compile_definitions(fuzz_cli PRIVATE
  CAUSTIC_DEFAULT_SCENE="${CMAKE_SOURCE_DIR}/scenes/cornell-box/cornell-box.gltf")
target_link_options(fuzz_cli PRIVATE -fsanitize=fuzzer)
