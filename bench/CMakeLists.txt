# Google Benchmark programs; figures go to docs/benchmarks.md with the machine and command.
add_executable(bench_physics bench_physics.cpp)
target_link_libraries(bench_physics PRIVATE rallies::physics benchmark::benchmark)
rallies_warnings(bench_physics)

add_executable(bench_event_sensor bench_event_sensor.cpp)
target_link_libraries(bench_event_sensor PRIVATE rallies::sim benchmark::benchmark)
rallies_warnings(bench_event_sensor)

add_executable(bench_track bench_track.cpp)
target_link_libraries(bench_track PRIVATE rallies::track benchmark::benchmark)
rallies_warnings(bench_track)

add_executable(bench_repr bench_repr.cpp)
target_link_libraries(bench_repr PRIVATE rallies::repr benchmark::benchmark)
rallies_warnings(bench_repr)
