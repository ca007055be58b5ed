find_package(benchmark REQUIRED)
#Benchmarks are programs, not tests : they are built but never run by CTest.
    add_executable(grid_bench grid_bench.cpp)
        target_link_libraries(grid_bench PRIVATE rttloc::core benchmark::benchmark rttloc_flags)
