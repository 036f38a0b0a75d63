# Google Benchmark programs; figures go to docs/benchmarks.md with the machine and command.
# rallies_bench(name module): bench_<name> from bench_<name>.cpp, linked to rallies::<module>.
function(rallies_bench name module)
  add_executable(bench_${name} bench_${name}.cpp)
  target_link_libraries(bench_${name} PRIVATE rallies::${module} benchmark::benchmark)
  rallies_warnings(bench_${name})
endfunction()

rallies_bench(physics physics)
rallies_bench(event_sensor sim)
rallies_bench(track track)
rallies_bench(repr repr)
rallies_bench(render sim)
rallies_bench(io io)
