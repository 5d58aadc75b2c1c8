# Benchmarks: one executable per bench/bench_*.cpp. They print ratios measured in one run;
# they are not tests.
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE caustic_passes caustic_scenes)
  target_compile_definitions(${name} PRIVATE CAUSTIC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
