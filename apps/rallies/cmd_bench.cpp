// rallies bench sim: wall seconds per recorded second of the simulator on this machine.
#include <fmt/format.h>

#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <iostream>
#include <optional>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/sim/frame_camera_sim.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::cli {
namespace {

struct BenchArgs {
  double seconds = 1.0;
  int jobs = 2;
  std::uint64_t seed = 7;
  TimeUs player_slow_step_us = sim::EventCameraSimOptions{}.player_slow_step_us;
  bool json = false;
  bool no_frames = false;
  bool no_slow_tiles = false;
  bool quiet = false;
};

/// CPU seconds (user + system) of this process so far, all threads.
double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void runSim(const BenchArgs& a) {
  const std::filesystem::path config_dir = RALLIES_CONFIG_DIR;
  const Rig rig = loadRig(config_dir / "lab_a.yaml");
  const auto preset = sim::loadPreset(config_dir / "presets" / "elite.yaml");
  const sim::RallyGenerator gen(preset, physics::Environment{}, a.seed);
  // The first rally that lasts long enough, from its second shot on (players moving).
  sim::Rally rally = gen.generate(0);
  std::size_t rally_index = 0;
  for (std::size_t k = 1; k < 50 && (rally.shots.size() < 2 || rally.duration_s() < a.seconds + 1);
       ++k) {
    rally = gen.generate(k);
    rally_index = k;
  }
  const auto look = sim::labLook('A');
  const sim::DynamicScene scene(rally, sim::makePlayers(rally, a.seed), look);
  const double t_start = rally.shots.size() > 1 ? rally.shots[1].t_s : rally.trajectory.startTime();
  const double t_end = std::min(rally.trajectory.endTime(), t_start + a.seconds);
  const TimeUs t0 = TimeUs(std::llround(t_start * 1e6)), t1 = TimeUs(std::llround(t_end * 1e6));
  const double recorded = double(t1 - t0) / 1e6;  // on the microsecond grid simulated
  if (recorded < a.seconds - 1e-3)
    std::cerr << fmt::format(
        "bench sim: note: no rally of seed {} among its first 50 lasts {:.2f} s after its second "
        "shot; rally {} gives {:.2f} s, which are simulated\n",
        a.seed, a.seconds, rally_index, recorded);
  const auto events = rig.indicesOf(CameraKind::Event);
  sim::EventCameraSimOptions opt;
  opt.player_slow_step_us = a.player_slow_step_us;
  opt.slow_tiles = !a.no_slow_tiles;

  // Progress by case: (a), (b), then (c).
  Progress bar("bench sim", a.no_frames ? 2.0 : 3.0, !a.quiet && !a.json);
  // (a) one event camera, one thread (renderer set-up excluded and reported apart).
  auto s0 = std::chrono::steady_clock::now();
  const sim::CameraRenderer r0(rig.cameras[events.at(0)], sim::staticScene(look), look);
  const double setup = secondsSince(s0);
  s0 = std::chrono::steady_clock::now();
  const auto rec0 = sim::simulateEventCamera(r0, scene, sim::EventSensorConfig{}, 1, t0, t1, opt);
  const double one = secondsSince(s0);
  bar.update(1.0, "(a) done");

  // (b) all event cameras over `jobs` threads, interleaved in chunks of simulated time, set-up
  // included.
  s0 = std::chrono::steady_clock::now();
  const double cpu0 = cpuSeconds();
  std::vector<std::optional<sim::CameraRenderer>> renderers(events.size());
  std::atomic<std::uint64_t> total_events{0};
  sim::simulateEventCameras(
      events.size(),
      [&](std::size_t k) {
        renderers[k].emplace(rig.cameras[events[k]], sim::staticScene(look), look);
        return sim::EventCameraSimulation(*renderers[k], scene, sim::EventSensorConfig{}, 1 + k, t0,
                                          t1, opt);
      },
      [&](std::size_t k, sim::EventCameraRecording&& rec) {
        total_events += rec.events.size();
        renderers[k].reset();
      },
      a.jobs);
  const double all = secondsSince(s0);
  const double all_cpu = cpuSeconds() - cpu0;
  bar.update(2.0, "(b) done");

  // (c) all frame cameras at their trigger rate over `jobs` threads, set-up included.
  const auto frames = rig.indicesOf(CameraKind::Frame);
  s0 = std::chrono::steady_clock::now();
  std::atomic<std::size_t> next{0};
  std::atomic<std::uint64_t> n_frames{0};
  const auto frame_worker = [&] {
    for (std::size_t k = next++; k < frames.size(); k = next++) {
      const CameraModel& cam = rig.cameras[frames[k]];
      const sim::CameraRenderer r(cam, sim::staticScene(look), look);
      const double period = 1.0 / cam.frame_rate_hz;
      for (double t = std::ceil(t_start / period) * period; t < t_end; t += period) {
        (void)sim::renderBayerFrame(r, scene, t, sim::FrameCameraSimOptions{}, k);
        ++n_frames;
      }
    }
  };
  std::vector<std::thread> pool;
  if (!a.no_frames) {
    for (int i = 1; i < a.jobs; ++i) pool.emplace_back(frame_worker);
    frame_worker();
    for (auto& t : pool) t.join();
  }
  const double all_frames = secondsSince(s0);
  if (!a.no_frames) bar.update(3.0, "(c) done");
  bar.finish();

  nlohmann::json j{
      {"lab", "A"},
      {"preset", "elite"},
      {"seed", a.seed},
      {"rally", rally_index},
      {"seconds_asked", a.seconds},
      {"recorded_s", recorded},
      {"machine_threads", std::thread::hardware_concurrency()},
      {"jobs", a.jobs},
      {"one_event_camera_wall_s_per_recorded_s", one / recorded},
      {"one_event_camera_setup_s", setup},
      {"one_event_camera_events_per_s", double(rec0.events.size()) / recorded},
      {"one_event_camera_slow_step_share",
       rec0.sim.steps ? double(rec0.sim.slow_steps) / double(rec0.sim.steps) : 0.0},
      {"one_event_camera_rendered_px_per_s", double(rec0.sim.rendered_pixels) / recorded},
      {"player_slow_step_us", a.player_slow_step_us},
      {"slow_tiles", opt.slow_tiles},
      {"all_event_cameras", events.size()},
      {"all_event_cameras_wall_s_per_recorded_s", all / recorded},
      {"all_event_cameras_events_per_s", double(total_events) / recorded},
      {"all_event_cameras_cpu_s_per_recorded_s", all_cpu / recorded},
      {"frame_cameras", frames.size()},
      {"frames", n_frames.load()},
      {"frame_cameras_wall_s_per_recorded_s",
       a.no_frames ? nlohmann::json() : nlohmann::json(all_frames / recorded)},
      {"target_all_event_cameras_wall_s_per_recorded_s", 8.0}};
  if (a.json) {
    emitJson(j);
    return;
  }
  Table t({"case", "wall s per recorded s", "notes"});
  t.row({"(a) 1 event camera, 1 thread", fmt::format("{:.2f}", one / recorded),
         fmt::format("+ {:.2f} s set-up (background render), {:.2f} Mev/s", setup,
                     double(rec0.events.size()) / recorded * 1e-6)});
  const std::string threads = fmt::format("{} thread{}", a.jobs, a.jobs == 1 ? "" : "s");
  t.row({fmt::format("(b) {} event cameras, {}", events.size(), threads),
         fmt::format("{:.2f}", all / recorded),
         fmt::format("set-up included ({} x about (a)'s), {:.2f} CPU s per recorded s; target "
                     "<= 8",
                     events.size(), all_cpu / recorded)});
  if (!a.no_frames) {
    t.row({fmt::format("(c) {} frame cameras, {}", frames.size(), threads),
           fmt::format("{:.2f}", all_frames / recorded),
           fmt::format("{} frames of 1440x1080, set-up included", n_frames.load())});
  }
  std::cout << fmt::format(
                   "lab A, elite rally {} of seed {}, {:.2f} s recorded from its second shot; "
                   "players' slow step {} us, slow tiles {}\n",
                   rally_index, a.seed, recorded, a.player_slow_step_us,
                   opt.slow_tiles ? "on" : "off")
            << t.str();
}

}  // namespace

void addBenchCommand(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  auto* bench = app.add_subcommand("bench", "Speed measurements on this machine");
  bench->require_subcommand(1);
  auto* s =
      bench->add_subcommand("sim", "Simulator: wall seconds per recorded second, lab A elite");
  s->add_option("--seconds", a->seconds,
                "Recorded seconds to simulate, from the second shot of the seed's first rally "
                "that lasts that long (of its first 50; otherwise the last of them, with a note: "
                "elite rallies last up to about 12 s). Cases (b) and (c) include their "
                "renderers' set-up (case (a) gives it apart): below about 1 s it dominates them, "
                "and they do not compare with (a)")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  s->add_option("--jobs", a->jobs, "Threads for cases (b) and (c)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  addWholeNumberOption(s, "--seed", a->seed, "Rally seed");
  s->add_option("--player-slow-step-us", a->player_slow_step_us,
                "Render period of players while they barely move (1000: render every 1 ms)")
      ->check(CLI::Range(1000, 10000))
      ->capture_default_str();
  s->add_flag("--no-slow-tiles", a->no_slow_tiles,
              "Render every marked tile at every step (as rallies simulate --no-slow-tiles)");
  s->add_flag("--no-frames", a->no_frames, "Skip case (c), the frame cameras");
  s->add_flag("--quiet", a->quiet, "No progress bar");
  s->add_flag("--json", a->json, "Print JSON");
  s->callback([a] { runSim(*a); });
  addBenchDetectCommand(*bench);
}

}  // namespace rallies::cli
