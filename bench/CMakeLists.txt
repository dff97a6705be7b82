add_executable(drape_bench bench_kernels.cpp)
target_link_libraries(drape_bench PRIVATE drape_core benchmark::benchmark drape_warnings)
