find_package(benchmark REQUIRED)
#Benchmarks are programs, not tests : they are built but never run by CTest.
    add_executable(grid_bench grid_bench.cpp)
        target_link_libraries(grid_bench PRIVATE rttloc::core benchmark::benchmark rttloc_flags)
# rttlocd end to end (latency to the Updated signal, RSS, CPU): see BENCHMARKS.md.
add_executable(daemon_bench daemon_bench.cpp)
target_link_libraries(daemon_bench PRIVATE rttloc::systemd CLI11::CLI11 rttloc_flags)
