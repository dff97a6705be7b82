find_package(GTest REQUIRED)
include(GoogleTest)

# Tests read shared data (meshes) from ../shared beside the checkout, and scenes from the project.
set(DRAPE_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "The shared reference folder")

# drape_test(NAME [OPENGL] [PREFIX P] SOURCES...). PREFIX starts each CTest name of the executable's
# tests (`ctest -R P`). OPENGL: the test draws through Mesa, whose driver is
# dlopen'ed and unloaded at exit, so LeakSanitizer reports the driver's allocations from an
# "<unknown module>" that no suppression can name. Those tests run with leak detection off; every
# other AddressSanitizer and UBSan check stays on, and the code they share with the other tests is
# leak-checked there.
function(drape_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "OPENGL" "PREFIX" "")
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE drape_io GTest::gtest_main drape_warnings)
  target_compile_definitions(${name} PRIVATE
    DRAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DRAPE_SHARED_DIR="${DRAPE_SHARED_DIR}"
    DRAPE_BINARY_DIR="${PROJECT_BINARY_DIR}"
    DRAPE_BINARY="$<TARGET_FILE:drape>")
  if(arg_OPENGL)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${arg_PREFIX}" PROPERTIES ENVIRONMENT
                         "ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=0:strict_string_checks=1")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${arg_PREFIX}")
  endif()
endfunction()

drape_test(test_sdf test_sdf.cpp)
drape_test(test_cloth test_cloth.cpp)
drape_test(test_parallel test_parallel.cpp)
drape_test(test_contact_search test_contact_search.cpp)
drape_test(test_contact_projection test_contact_projection.cpp)
drape_test(test_damping test_damping.cpp)
drape_test(test_physics test_physics.cpp)
drape_test(test_hierarchy test_hierarchy.cpp)
drape_test(test_scene test_scene.cpp)
drape_test(test_mesh_io test_mesh_io.cpp)
drape_test(test_cli test_cli.cpp)
drape_test(test_report OPENGL test_report.cpp)
target_link_libraries(test_report PRIVATE drape_render)
drape_test(test_level_set test_level_set.cpp)
drape_test(test_moving test_moving.cpp)
drape_test(test_robustness test_robustness.cpp)
drape_test(test_bench test_bench.cpp)
drape_test(test_view OPENGL PREFIX view: test_view.cpp)  # `ctest -R view` runs the viewer's tests
target_link_libraries(test_view PRIVATE drape_view)
if(TARGET drape_bullet)
  drape_test(test_bullet test_bullet.cpp)
  target_link_libraries(test_bullet PRIVATE drape_bullet)
endif()

# The soak test runs for minutes: built with the tests, run by hand (see the README), not by ctest.
add_executable(drape_soak soak.cpp)
target_link_libraries(drape_soak PRIVATE drape_io drape_warnings)
target_compile_definitions(drape_soak PRIVATE DRAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
