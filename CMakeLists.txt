cmake_minimum_required(VERSION 3.25)
project(drape VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Stable SDF-based cloth-solid contact in sub-stepped PBD")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DRAPE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DRAPE_BUILD_APPS "Build the drape command-line tool" ON)
option(DRAPE_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
option(DRAPE_BUILD_FUZZERS "Build the libFuzzer targets (clang, the fuzz preset)" OFF)

# Every drape target gets the same warnings; -Werror stays off so new compilers do not break users.
add_library(drape_warnings INTERFACE)
target_compile_options(drape_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(assimp REQUIRED)
include(cmake/openvdb_target.cmake)  # OpenVDB::openvdb

include(GNUInstallDirs)

# ---- drape::core: geometry/SDF -> cloth -> constraints -> contacts -> response -> stepper -> metrics
add_library(drape_core
  src/core/sdf.cpp
  src/core/level_set.cpp
  src/core/motion.cpp
  src/core/cloth.cpp
  src/core/constraints.cpp
  src/core/damping.cpp
  src/core/hierarchy.cpp
  src/core/contact_search.cpp
  src/core/contact_response.cpp
  src/core/contact_projection.cpp
  src/core/stepper.cpp
  src/core/metrics.cpp)
add_library(drape::core ALIAS drape_core)
set_target_properties(drape_core PROPERTIES EXPORT_NAME core OUTPUT_NAME drape_core)
target_include_directories(drape_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(drape_core PUBLIC Eigen3::Eigen TBB::tbb PRIVATE $<BUILD_INTERFACE:drape_warnings>)
# No errno from sqrt: GCC then drops the check of each result for a negative argument (a compare and
# a branch on every root of the search and the projections, in the hot loops) and can vectorise
# loops that take roots. IEEE results are the same; the core never reads errno.
# No fused multiply-adds either (they exist only with -march flags that enable FMA): the search's
# four-lane closed forms (src/core/lanes.hpp) give the scalar code's bits only while both round
# each product.
target_compile_options(drape_core PRIVATE -fno-math-errno -ffp-contract=off)
target_compile_features(drape_core PUBLIC cxx_std_20)

# ---- drape::io: scenes (JSON), meshes, run directories. Depends on core, never the reverse.
add_library(drape_io
  src/io/scene.cpp
  src/io/mesh_io.cpp
  src/io/mesh_check.cpp
  src/io/solid_mesh.cpp
  src/io/level_set.cpp
  src/io/run.cpp
  src/io/run_dir.cpp
  src/io/ply_reader.cpp
  src/io/checkpoint.cpp)
add_library(drape::io ALIAS drape_io)
set_target_properties(drape_io PROPERTIES EXPORT_NAME io OUTPUT_NAME drape_io)
target_link_libraries(drape_io PUBLIC drape_core nlohmann_json::nlohmann_json
                      PRIVATE tinyobjloader::tinyobjloader assimp::assimp OpenVDB::openvdb
                              $<BUILD_INTERFACE:drape_warnings>)
target_compile_definitions(drape_io PRIVATE DRAPE_VERSION="${PROJECT_VERSION}")

# ---- drape::render: OpenGL 3.3 drawing (headless through EGL), shared by `drape render` and a
# viewer. Depends on core only; the core never depends on it.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(PNG REQUIRED)
add_library(drape_render
  src/render/image.cpp
  src/render/geometry.cpp
  src/render/context.cpp
  src/render/renderer.cpp
  src/render/offscreen.cpp)
add_library(drape::render ALIAS drape_render)
set_target_properties(drape_render PROPERTIES EXPORT_NAME render OUTPUT_NAME drape_render)
target_link_libraries(drape_render PUBLIC drape_core
                      PRIVATE OpenGL::OpenGL OpenGL::EGL PNG::PNG $<BUILD_INTERFACE:drape_warnings>)

# ---- drape::report: products made from runs (rendered run directories, `drape compare` reports).
# Depends on io and render; plots come from tools/plot_compare.py (python3-matplotlib) at run time.
add_library(drape_report
  src/report/process.cpp
  src/report/document.cpp
  src/report/render_run.cpp
  src/report/compare.cpp)
add_library(drape::report ALIAS drape_report)
set_target_properties(drape_report PROPERTIES EXPORT_NAME report OUTPUT_NAME drape_report)
target_link_libraries(drape_report PUBLIC drape_io drape_render PRIVATE $<BUILD_INTERFACE:drape_warnings>)
target_compile_definitions(drape_report PRIVATE
  DRAPE_VERSION="${PROJECT_VERSION}"
  DRAPE_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/plot_compare.py"
  DRAPE_INSTALLED_PLOT_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/drape/plot_compare.py")
install(FILES tools/plot_compare.py DESTINATION ${CMAKE_INSTALL_DATADIR}/drape)

# ---- drape::view: what the interactive viewer needs that is no window: its scripted input and its
# orbiting camera. The window itself (GLFW, Dear ImGui) is `drape view`, in apps/drape.
add_library(drape_view
  src/view/script.cpp
  src/view/orbit.cpp
  src/view/overlay.cpp)
add_library(drape::view ALIAS drape_view)
set_target_properties(drape_view PROPERTIES EXPORT_NAME view OUTPUT_NAME drape_view)
target_link_libraries(drape_view PUBLIC drape_render PRIVATE $<BUILD_INTERFACE:drape_warnings>)

# ---- drape::bullet: the reference scenes run in Bullet's btSoftBody, measured by drape's own
# MetricsRecorder (`drape-bullet`, `drape bench --vs bullet`). Built only where libbullet-dev is
# installed; Debian's BulletConfig.cmake names a library the package does not ship, so pkg-config
# is the way in. DRAPE_HAVE_BULLET tells users of the target it is there.
find_package(PkgConfig REQUIRED)
pkg_check_modules(bullet QUIET IMPORTED_TARGET bullet>=3)
if(bullet_FOUND)
  message(STATUS "Bullet ${bullet_VERSION}: building drape::bullet and drape-bullet")
  add_library(drape_bullet src/bullet/bullet_cloth.cpp)
  add_library(drape::bullet ALIAS drape_bullet)
  set_target_properties(drape_bullet PROPERTIES EXPORT_NAME bullet OUTPUT_NAME drape_bullet)
  target_link_libraries(drape_bullet PUBLIC drape_io drape_core PRIVATE PkgConfig::bullet $<BUILD_INTERFACE:drape_warnings>)
  target_compile_definitions(drape_bullet PUBLIC DRAPE_HAVE_BULLET=1)
else()
  message(STATUS "Bullet not found (libbullet-dev): no drape::bullet, no drape-bullet")
endif()

if(DRAPE_BUILD_APPS)
  find_package(CLI11 REQUIRED)
  # drape view: GLFW for the window, Debian's Dear ImGui (its GLFW and OpenGL 3 backends are in libimgui.a)
  find_package(glfw3 3.3 REQUIRED)
  pkg_check_modules(imgui REQUIRED IMPORTED_TARGET imgui)
  add_executable(drape apps/drape/main.cpp apps/drape/run_command.cpp apps/drape/render_command.cpp
                 apps/drape/compare_command.cpp apps/drape/sdf_command.cpp apps/drape/view_command.cpp
                 apps/drape/bench_command.cpp apps/drape/bench.cpp apps/drape/drops_command.cpp
                 apps/drape/progress.cpp)
  # drape_bullet (built where Debian's libbullet-dev is found) defines DRAPE_HAVE_BULLET for
  # `drape bench --vs bullet`; the generator expression links it wherever in this file it is defined.
  target_link_libraries(drape PRIVATE drape_io drape_report drape_view CLI11::CLI11 glfw PkgConfig::imgui
                        $<TARGET_NAME_IF_EXISTS:drape_bullet> drape_warnings)
  # `drape bench --scenes NAME` reads NAME.json from the source tree's scenes/, or the installed ones.
  target_compile_definitions(drape PRIVATE DRAPE_VERSION="${PROJECT_VERSION}"
    DRAPE_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes"
    DRAPE_INSTALLED_SCENES_DIR="${CMAKE_INSTALL_FULL_DATADIR}/drape/scenes")
  set_target_properties(drape PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  install(TARGETS drape RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # mesh.json names a mesh the build tree generates, which is not installed.
  install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/drape/scenes PATTERN mesh.json EXCLUDE)
  if(bullet_FOUND)
    add_executable(drape-bullet apps/drape_bullet/main.cpp)
    target_link_libraries(drape-bullet PRIVATE drape_bullet CLI11::CLI11 drape_warnings)
    set_target_properties(drape-bullet PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
    install(TARGETS drape-bullet RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()

# The closed mesh of scenes/mesh.json, generated at build time (see tools/make_torus_knot.cpp).
add_executable(drape_make_torus_knot tools/make_torus_knot.cpp)
target_link_libraries(drape_make_torus_knot PRIVATE drape_io drape_warnings)
set(DRAPE_TORUS_KNOT ${CMAKE_BINARY_DIR}/meshes/torus_knot.obj)
add_custom_command(OUTPUT ${DRAPE_TORUS_KNOT}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/meshes
  COMMAND drape_make_torus_knot ${DRAPE_TORUS_KNOT}
  DEPENDS drape_make_torus_knot
  COMMENT "Generating meshes/torus_knot.obj")
add_custom_target(drape_meshes ALL DEPENDS ${DRAPE_TORUS_KNOT})

add_executable(drape_example_minimal examples/minimal.cpp)
target_link_libraries(drape_example_minimal PRIVATE drape_core drape_warnings)

if(DRAPE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_test(NAME example_minimal COMMAND drape_example_minimal)
  # find_package(drape) from outside the tree, against an installed copy.
  add_test(NAME package_find_package COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_BINARY_DIR}/package-test
    -DGENERATOR=${CMAKE_GENERATOR} -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}" "-DLINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
    -P ${PROJECT_SOURCE_DIR}/tests/package_test.cmake)
endif()

if(DRAPE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(DRAPE_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()

# ---- CMake package: find_package(drape) gives drape::core, drape::io, drape::render,
# drape::report, drape::view and, where Bullet was found, drape::bullet.
include(CMakePackageConfigHelpers)
set(DRAPE_PACKAGE_TARGETS drape_core drape_io drape_render drape_report drape_view)
set(DRAPE_PACKAGE_HAS_BULLET ${bullet_FOUND})
if(bullet_FOUND)
  list(APPEND DRAPE_PACKAGE_TARGETS drape_bullet)
endif()
install(TARGETS ${DRAPE_PACKAGE_TARGETS} EXPORT drapeTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/drape DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT drapeTargets NAMESPACE drape:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/drape)
configure_package_config_file(cmake/drapeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/drapeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/drape)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/drapeConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/drapeConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/drapeConfigVersion.cmake
              cmake/openvdb_target.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/drape)
