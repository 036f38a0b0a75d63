// Event files: writing and reading one million events in each format rallies writes (EVT 3.0,
// EVT 2.1, EVT 2.0, HDF5), in Mev/s, with the bytes per event. The stream is synthetic: half
// the events isolated pixels at random, half runs of 2 to 12 neighbours on a row at one time
// stamp (an edge crossing the sensor), 1.5 Mev/s, so the vector encodings have some to group.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "rallies/io/event_file.hpp"

namespace rallies::io {
namespace {

namespace fs = std::filesystem;

const std::vector<Event>& stream() {
  static const std::vector<Event> ev = [] {
    std::mt19937_64 rng(3);
    std::uniform_int_distribution<int> ux(0, 1267), uy(0, 719), up(0, 1), run(2, 12);
    std::exponential_distribution<double> gap(1.5);  // events per us
    std::vector<Event> out;
    double t = 0;
    while (out.size() < 1'000'000) {
      t += gap(rng);
      const auto x = std::uint16_t(ux(rng)), y = std::uint16_t(uy(rng));
      const auto p = std::int16_t(up(rng));
      const int n = (out.size() / 7) % 2 ? run(rng) : 1;
      for (int k = 0; k < n; ++k) out.push_back({TimeUs(t), std::uint16_t(x + k), y, p});
    }
    return out;
  }();
  return ev;
}

struct Case {
  EventFormat format;
  bool legacy;
  const char* ext;
};

fs::path fileFor(const Case& c) {
  return fs::temp_directory_path() /
         (std::string("rallies_bench_io_") + std::string(formatName(c.format)) +
          (c.legacy ? "_legacy" : "") + c.ext);
}

void write(const Case& c) {
  auto w = createEventWriter(fileFor(c), c.format, SensorGeometry{1280, 720},
                             {{"serial_number", "bench"}}, c.legacy);
  w->write(stream(), {});
  w->close();
}

void writeBench(benchmark::State& state, Case c) {
  (void)stream();
  for (auto _ : state) write(c);
  const double n = double(stream().size());
  state.counters["Mev/s"] =
      benchmark::Counter(n * 1e-6 * double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["bytes/event"] = double(fs::file_size(fileFor(c))) / n;
}

void readBench(benchmark::State& state, Case c) {
  write(c);
  std::size_t events = 0;
  for (auto _ : state) {
    events = 0;
    forEachEventChunk(fileFor(c), ReadOptions{},
                      [&](const EventChunk& chunk) { events += chunk.events.size(); });
    benchmark::DoNotOptimize(events);
  }
  if (events != stream().size()) state.SkipWithError("read back another number of events");
  state.counters["Mev/s"] = benchmark::Counter(double(events) * 1e-6 * double(state.iterations()),
                                               benchmark::Counter::kIsRate);
  fs::remove(fileFor(c));
}

const Case kEvt3{EventFormat::Evt3, false, ".raw"};
const Case kEvt21{EventFormat::Evt21, false, ".raw"};
const Case kEvt21Legacy{EventFormat::Evt21, true, ".raw"};
const Case kEvt2{EventFormat::Evt2, false, ".raw"};
const Case kHdf5{EventFormat::Hdf5, false, ".hdf5"};

BENCHMARK_CAPTURE(writeBench, evt3, kEvt3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(writeBench, evt21, kEvt21)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(writeBench, evt21_legacy, kEvt21Legacy)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(writeBench, evt2, kEvt2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(writeBench, hdf5, kHdf5)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(readBench, evt3, kEvt3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(readBench, evt21, kEvt21)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(readBench, evt21_legacy, kEvt21Legacy)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(readBench, evt2, kEvt2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(readBench, hdf5, kHdf5)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rallies::io

BENCHMARK_MAIN();
