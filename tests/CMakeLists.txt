find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tests/test_*.cpp, so that each area builds and fails on its own.
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE caustic_passes caustic_scenes GTest::gtest GTest::gtest_main)
  if(name MATCHES "study")
    target_link_libraries(${name} PRIVATE caustic_study)
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CAUSTIC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CAUSTIC_BINARY="$<TARGET_FILE:caustic>")
  add_dependencies(${name} caustic)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
