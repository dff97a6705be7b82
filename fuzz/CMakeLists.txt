# libFuzzer targets (the `fuzz` preset builds them with clang; scripts/fuzz.sh runs them).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DRAPE_BUILD_FUZZERS needs clang (libFuzzer): use the fuzz preset")
endif()

function(drape_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE drape_io drape_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

drape_fuzzer(fuzz_scene)     # scene files: JSON text -> load_scene
drape_fuzzer(fuzz_override)  # --set assignments on the built-in scene -> apply_override, parse_scene
drape_fuzzer(fuzz_obj)       # OBJ files -> read_obj, check_mesh
