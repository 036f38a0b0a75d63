// rallies import: a recording folder from real cameras' files and their rig (sim::importRecording),
// so that label, detect, train, track, stats and render read it as they read a simulated one.
// rallies import-frames: a frame file (formats.md, "Frame files") from a frame camera's raw
// Bayer images (PNG, PGM, TIFF) and their trigger times.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <unistd.h>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/sim/import.hpp"
#include "rallies/sim/recording.hpp"

#include <opencv2/imgcodecs.hpp>

namespace rallies::cli {
namespace {

struct ImportArgs {
  std::string rig, out, lab = "own", evt21_byte_order;
  std::vector<std::string> events, frames;
  bool symlink = false, json = false, quiet = false;
};

std::vector<std::pair<std::string, std::filesystem::path>> cameraFiles(
    const std::vector<std::string>& args, const char* option) {
  std::vector<std::pair<std::string, std::filesystem::path>> out;
  for (const std::string& a : args) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.size())
      throw UsageError(fmt::format("{} {}: expected CAMERA=FILE", option, a));
    out.emplace_back(a.substr(0, eq), a.substr(eq + 1));
  }
  return out;
}

nlohmann::json fileJson(const sim::ImportedFile& f, const char* count_key) {
  nlohmann::json j = {
      {"camera", f.camera},
      {"source", f.source.string()},
      {"file", f.file},
      {count_key, f.count},
      {"first_us", f.first_us},
      {"last_us", f.last_us},
      {"converted", f.converted.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.converted)}};
  if (std::string(count_key) == "events") {
    j["triggers"] = f.triggers;
  } else {
    j["trigger_offset_us"] =
        f.trigger_offset_us ? nlohmann::json(*f.trigger_offset_us) : nlohmann::json(nullptr);
    j["trigger_offset_camera"] =
        f.trigger_offset_us ? nlohmann::json(f.trigger_offset_camera) : nlohmann::json(nullptr);
  }
  return j;
}

void runImport(const ImportArgs& a) {
  sim::ImportConfig cfg;
  cfg.rig_file = a.rig;
  cfg.lab = a.lab;
  if (!sim::validLabName(a.lab))
    throw UsageError("--lab '" + a.lab + "': use 1 to 32 letters, digits, '_' or '-'");
  cfg.event_files = cameraFiles(a.events, "--events");
  cfg.frame_files = cameraFiles(a.frames, "--frames");
  cfg.symlink = a.symlink;
  cfg.evt21_legacy = evt21ByteOrder(a.evt21_byte_order);
  std::vector<std::filesystem::path> event_paths;
  for (const auto& [camera, file] : cfg.event_files) event_paths.push_back(file);
  checkEvt21ByteOrderApplies(a.evt21_byte_order, event_paths);
  cfg.version = RALLIES_VERSION;
  const auto progress = [&](const sim::ImportedFile& f) {
    if (!a.quiet)
      std::cerr << fmt::format(
          "import: {}: {} read, {} {} over {:.3f} s{}\n", f.camera, f.source.string(), f.count,
          f.file.rfind("events/", 0) == 0 ? "events" : "frames",
          double(f.last_us - f.first_us) * 1e-6,
          f.converted.empty() ? std::string() : " (to be converted to " + f.converted + ")");
  };
  const sim::ImportSummary s = sim::importRecording(cfg, a.out, progress);
  // An event camera whose events share no time with the other files is on another clock.
  for (const auto& f : s.event_files) {
    if (!f.shares_time)
      std::cerr << fmt::format(
          "import: warning: {}'s events ({} .. {} us) share no time with the other files: is it "
          "on the same clock?\n",
          f.camera, f.first_us, f.last_us);
  }
  // Frames or an event camera timed on another clock than the events would put every label in
  // the wrong place.
  constexpr double kTriggerWarnUs = 100;
  for (const auto* files : {&s.event_files, &s.frame_files})
    for (const auto& f : *files)
      if (f.trigger_offset_us && std::abs(*f.trigger_offset_us) > kTriggerWarnUs)
        std::cerr << fmt::format(
            "import: warning: {}'s trigger {} lie a median {:.0f} us from the trigger edges {} "
            "recorded: are they on one clock?\n",
            f.camera, files == &s.event_files ? "edges" : "times", *f.trigger_offset_us,
            f.trigger_offset_camera);
  if (a.json) {
    nlohmann::json j = {{"recording", a.out},
                        {"lab", a.lab},
                        {"start_us", s.start_us},
                        {"end_us", s.end_us},
                        {"event_cameras", nlohmann::json::array()},
                        {"frame_cameras", nlohmann::json::array()}};
    for (const auto& f : s.event_files) j["event_cameras"].push_back(fileJson(f, "events"));
    for (const auto& f : s.frame_files) j["frame_cameras"].push_back(fileJson(f, "frames"));
    emitJson(j);
    return;
  }
  Table t({"camera", "kind", "file", "events / frames", "first (us)", "last (us)", "converted",
           "triggers / trigger offset (us)"});
  for (const auto* files : {&s.event_files, &s.frame_files})
    for (const auto& f : *files)
      t.row({f.camera, files == &s.event_files ? "event" : "frame", f.file, std::to_string(f.count),
             std::to_string(f.first_us), std::to_string(f.last_us),
             f.converted.empty() ? "-" : "to EVT 3.0",
             files == &s.event_files
                 ? std::to_string(f.triggers)
                 : (f.trigger_offset_us ? fmt::format("{:+.0f}", *f.trigger_offset_us) : "-")});
  std::cout << fmt::format("recording {} (lab {}): {:.3f} s from t = {} us, {} files {}\n", a.out,
                           a.lab, double(s.end_us - s.start_us) * 1e-6, s.start_us,
                           s.event_files.size() + s.frame_files.size(),
                           a.symlink ? "linked" : "copied")
            << t.str();
}

struct FramesArgs {
  std::vector<std::string> images;
  std::string times, camera, bayer = "RGGB", out;
  int bit_depth = 0;  // 0: from the images (a PGM's maxval, 8 for 8-bit images, else 12)
  double exposure_us = 0;
  bool msb_aligned = false, quiet = false;
};

// Names compared with their runs of digits as numbers ("f2" < "f10"), then as text.
bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      std::size_t i1 = i, j1 = j;
      while (i1 < a.size() && std::isdigit(static_cast<unsigned char>(a[i1])) != 0) ++i1;
      while (j1 < b.size() && std::isdigit(static_cast<unsigned char>(b[j1])) != 0) ++j1;
      // Compare the numbers without their leading zeros: by length, then digit by digit.
      std::size_t a0 = i, b0 = j;
      while (a0 + 1 < i1 && a[a0] == '0') ++a0;
      while (b0 + 1 < j1 && b[b0] == '0') ++b0;
      const std::string_view na(a.data() + a0, i1 - a0), nb(b.data() + b0, j1 - b0);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = i1;
      j = j1;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if ((a.size() - i) != (b.size() - j)) return a.size() - i < b.size() - j;
  return a < b;
}

// The images named, or those of a folder (.png, .pgm, .tif, .tiff), in natural name order.
std::vector<std::filesystem::path> imageFiles(const std::vector<std::string>& args) {
  namespace fs = std::filesystem;
  if (args.size() == 1 && fs::is_directory(args[0])) {
    std::vector<fs::path> out;
    for (const auto& e : fs::directory_iterator(args[0])) {
      std::string ext = e.path().extension().string();
      for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (e.is_regular_file() &&
          (ext == ".png" || ext == ".pgm" || ext == ".tif" || ext == ".tiff"))
        out.push_back(e.path());
    }
    // Natural order: img_2 before img_10, as a camera's frame counter numbers them.
    std::sort(out.begin(), out.end(), [](const fs::path& a, const fs::path& b) {
      return naturalLess(a.filename().string(), b.filename().string());
    });
    if (out.empty()) throw Error("'" + args[0] + "' holds no .png, .pgm or .tif images");
    return out;
  }
  std::vector<fs::path> out;
  for (const auto& a : args) {
    if (!fs::exists(a)) throw Error("'" + a + "': no such file");
    if (!fs::is_regular_file(a)) throw Error("'" + a + "' is not a file");
    out.emplace_back(a);
  }
  return out;
}

// One trigger time (us, integer) per line; a first line that is not a number is a header; blank
// lines and lines starting with '#' are skipped.
std::vector<TimeUs> readTriggerTimes(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw Error("cannot read '" + file + "'");
  std::vector<TimeUs> out;
  std::string line;
  bool first_content = true;
  for (int n = 1; std::getline(in, line); ++n) {
    if (n == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 BOM
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto last = line.find_last_not_of(" \t\r");
    const std::string text = line.substr(first, last - first + 1);
    std::size_t used = 0;
    long long v = 0;
    if (text.size() > 1 && text[0] == '-' && std::all_of(text.begin() + 1, text.end(), [](char ch) {
          return std::isdigit(static_cast<unsigned char>(ch)) != 0;
        }))
      throw Error(
          fmt::format("{}:{}: {} us: a trigger time may not be negative (the rig's clock "
                      "counts from 0)",
                      file, n, text));
    bool number = !text.empty() && (std::isdigit(static_cast<unsigned char>(text[0])) != 0);
    if (number) {
      try {
        v = std::stoll(text, &used);
      } catch (const std::exception&) {
        number = false;
      }
    }
    // A header: the first line, if it holds letters (a negative time is no header).
    const bool header_line = first_content && std::any_of(text.begin(), text.end(), [](char ch) {
                               return std::isalpha(static_cast<unsigned char>(ch)) != 0;
                             });
    first_content = false;
    if (!number || used != text.size()) {
      if (header_line) continue;
      if (text.find_first_of(",;\t ") != std::string::npos)
        throw Error(
            fmt::format("{}:{}: '{}': expected one trigger time (whole microseconds) per "
                        "line, found several fields",
                        file, n, text));
      throw Error(
          fmt::format("{}:{}: '{}' is not a trigger time in whole microseconds", file, n, text));
    }
    if (v > sim::kMaxRecordingTimeUs)
      throw Error(fmt::format("{}:{}: {} us is beyond 1e15 us", file, n, v));
    if (!out.empty() && TimeUs(v) <= out.back())
      throw Error(fmt::format("{}:{}: {} us is not after the previous trigger ({} us)", file, n, v,
                              out.back()));
    out.push_back(TimeUs(v));
  }
  return out;
}

// A PGM's maxval (its header's third number), or 0 for a file that is not a PGM.
unsigned pgmMaxval(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  char magic[2] = {};
  if (!in.read(magic, 2) || magic[0] != 'P' || (magic[1] != '5' && magic[1] != '2')) return 0;
  unsigned fields[3] = {};
  for (unsigned& f : fields) {
    int c = in.get();
    // Whitespace and '#' comments up to the end of their line.
    while (c != EOF && (std::isspace(c) != 0 || c == '#')) {
      if (c == '#')
        while (c != EOF && c != '\n' && c != '\r') c = in.get();
      c = in.get();
    }
    if (c == EOF || std::isdigit(c) == 0) return 0;
    unsigned long long v = 0;
    while (c != EOF && std::isdigit(c) != 0 && v <= 0xFFFFFF) {
      v = v * 10 + unsigned(c - '0');
      c = in.get();
    }
    f = unsigned(std::min<unsigned long long>(v, 0xFFFFFF));
  }
  return fields[2] >= 1 && fields[2] <= 65535 ? fields[2] : 0;
}

// Bits needed for values up to `maxval`.
int bitsFor(unsigned maxval) {
  int bits = 1;
  while ((1u << bits) - 1u < maxval) ++bits;
  return bits;
}

// cv::imread, whose decoders print a damaged image's problem on the standard error (OpenCV's
// own text through std::cerr, libpng's through C stdio) and return an empty matrix: what they
// said is caught at the file descriptor and goes into one error line instead.
cv::Mat readImage(const std::string& name) {
  std::fflush(stderr);
  std::FILE* said = std::tmpfile();
  const int saved = said ? ::dup(2) : -1;
  const bool captured = saved >= 0 && ::dup2(::fileno(said), 2) >= 0;
  const auto restore = [&] {
    if (!captured) return;
    std::cerr.flush();
    std::fflush(stderr);
    ::dup2(saved, 2);
    ::close(saved);
  };
  cv::Mat m;
  try {
    m = cv::imread(name, cv::IMREAD_UNCHANGED);
  } catch (...) {
    restore();
    if (said) std::fclose(said);
    throw;
  }
  restore();
  std::string text;
  if (said) {
    std::rewind(said);
    char buf[512];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, said)) > 0;) text.append(buf, n);
    std::fclose(said);
  }
  if (!m.empty()) return m;
  if (!cv::haveImageReader(name))
    throw Error(name + ": not an image this build reads (PNG, PGM, TIFF)");
  std::string why;
  if (const auto at = text.find("error: ("); at != std::string::npos) {
    // OpenCV's "... error: (-2:Unspecified error) WHAT in function 'F'": keep WHAT.
    why = text.substr(text.find(')', at) + 1);
    why = why.substr(0, why.find(" in function"));
  } else if (const auto png = text.find("libpng error: "); png != std::string::npos) {
    why = text.substr(png + 14);
    why = why.substr(0, why.find('\n'));
  } else {
    why = text.substr(0, text.find('\n'));
  }
  while (!why.empty() && std::isspace(static_cast<unsigned char>(why.back()))) why.pop_back();
  while (!why.empty() && std::isspace(static_cast<unsigned char>(why.front()))) why.erase(0, 1);
  throw Error(name + ": a damaged or truncated image" + (why.empty() ? "" : " (" + why + ")"));
}

void runImportFrames(FramesArgs a) {
  if (!validCameraName(a.camera))
    throw UsageError("--camera '" + a.camera +
                     "': use 1 to 64 letters, digits, '_', '-' or '.' (not first), as a rig names "
                     "its cameras");
  prepareOutputFile(a.out, "--out");
  const auto images = imageFiles(a.images);
  // Without --bit-depth: a PGM's maxval gives it (every PGM must agree); an 8-bit image is 8 bits,
  // another 12 (the common raw depth).
  std::string depth_from = fmt::format("--bit-depth {}", a.bit_depth);
  // The values' depth in their top bits is not the stored one: no image says it.
  if (a.msb_aligned && a.bit_depth == 0)
    throw UsageError(
        "--msb-aligned needs --bit-depth: the images' depth (and a PGM's maxval) is that of the "
        "stored values, not of the values in their top bits");
  if (a.bit_depth == 0) {
    if (const unsigned m = pgmMaxval(images.front()); m != 0) {
      a.bit_depth = bitsFor(m);
      depth_from = fmt::format("from the PGM maxval {}; --bit-depth sets another", m);
      for (const auto& f : images)
        if (const unsigned mf = pgmMaxval(f); mf != m)
          throw Error(fmt::format(
              "{}: {} where {} has maxval {}: give --bit-depth for images of mixed depths",
              f.string(), mf == 0 ? std::string("not a PGM") : fmt::format("maxval {}", mf),
              images.front().string(), m));
    } else {
      // A PGM later on gives a depth of its own, which the first image's kind would override.
      for (const auto& f : images)
        if (const unsigned mf = pgmMaxval(f); mf != 0)
          throw Error(fmt::format(
              "{}: a PGM (maxval {}) where {} is not one: give --bit-depth for images of mixed "
              "kinds",
              f.string(), mf, images.front().string()));
      const cv::Mat first = readImage(images.front().string());
      a.bit_depth = !first.empty() && first.depth() == CV_8U ? 8 : 12;
      depth_from = a.bit_depth == 8 ? "8-bit images" : "the default; --bit-depth sets another";
    }
  }
  const auto times = readTriggerTimes(a.times);
  if (times.size() != images.size())
    throw Error(
        fmt::format("{} images but {} trigger times in {}", images.size(), times.size(), a.times));
  io::FrameFileInfo info;
  info.bit_depth = a.bit_depth;
  info.bayer_pattern = a.bayer;
  info.camera_name = a.camera;
  info.exposure_us = a.exposure_us;
  const std::filesystem::path out = a.out, part = a.out + ".part";
  if (std::filesystem::exists(out))
    throw Error("'" + a.out + "' exists: give a new name (frame files are not overwritten)");
  std::optional<io::Hdf5FrameWriter> w;
  std::vector<std::uint16_t> frame;
  unsigned max_value = 0;
  try {
    for (std::size_t k = 0; k < images.size(); ++k) {
      const std::string name = images[k].string();
      const cv::Mat m = readImage(name);
      if (m.channels() != 1)
        throw Error(fmt::format("{}: {} channels; a raw Bayer image has one", name, m.channels()));
      if (m.depth() != CV_8U && m.depth() != CV_16U)
        throw Error(name + ": not 8- or 16-bit unsigned");
      if (m.depth() == CV_8U && (a.bit_depth > 8 || a.msb_aligned))
        throw Error(fmt::format("{}: an 8-bit image for --bit-depth {}{}", name, a.bit_depth,
                                a.msb_aligned ? " --msb-aligned" : ""));
      if (!w) {
        info.width_px = m.cols;
        info.height_px = m.rows;
        w.emplace(part, info);
      } else if (m.cols != info.width_px || m.rows != info.height_px) {
        throw Error(fmt::format("{}: {}x{}, but the first image is {}x{}", name, m.cols, m.rows,
                                info.width_px, info.height_px));
      }
      frame.resize(std::size_t(m.cols) * std::size_t(m.rows));
      const int shift = a.msb_aligned ? 16 - a.bit_depth : 0;
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) {
          const unsigned v =
              m.depth() == CV_8U ? m.at<std::uint8_t>(y, x) : m.at<std::uint16_t>(y, x);
          if ((v & ((1u << shift) - 1u)) != 0)
            throw Error(
                fmt::format("{}: pixel ({}, {}) = {} has bits below the top {} "
                            "(--msb-aligned would lose them)",
                            name, x, y, v, a.bit_depth));
          if ((v >> shift) >= (1u << a.bit_depth))
            throw Error(fmt::format("{}: pixel ({}, {}) = {} does not fit {} bits{}", name, x, y, v,
                                    a.bit_depth,
                                    shift == 0 && m.depth() == CV_16U
                                        ? " (a larger --bit-depth, or --msb-aligned for values "
                                          "in the top bits)"
                                        : ""));
          frame[std::size_t(y) * std::size_t(m.cols) + std::size_t(x)] = std::uint16_t(v >> shift);
        }
      for (const std::uint16_t v : frame) max_value = std::max<unsigned>(max_value, v);
      w->write(times[k], frame);
      if (!a.quiet && ((k + 1) % 200 == 0 || k + 1 == images.size()))
        std::cerr << fmt::format("import-frames: {} / {} frames\n", k + 1, images.size());
    }
    w->close();
    std::filesystem::rename(part, out);
    // Values far below the bit depth's range: a wrong --bit-depth makes every frame look dark
    // to the labelling's ball detector.
    if (a.bit_depth > 8 && max_value < (1u << (a.bit_depth - 3)))
      std::cerr << fmt::format(
          "import-frames: warning: the largest value of all {} frames is {}, under 1/8 of the {} "
          "bits' range ({}): is that the camera's bit depth?\n",
          images.size(), max_value, a.bit_depth, depth_from);
  } catch (...) {
    w.reset();
    std::error_code ec;
    std::filesystem::remove(part, ec);
    throw;
  }
  std::cout << fmt::format("wrote {}: {} frames of {}x{} ({} bits, {}), camera {}, {} .. {} us\n",
                           a.out, images.size(), info.width_px, info.height_px, a.bit_depth,
                           a.bayer, a.camera, times.front(), times.back());
}

}  // namespace

void addImportCommand(CLI::App& app) {
  auto f = std::make_shared<FramesArgs>();
  auto* frames = app.add_subcommand(
      "import-frames",
      "Make a frame file (HDF5, formats.md) from a frame camera's raw Bayer images (PNG, PGM or "
      "TIFF, one channel, 8 or 16 bit) and their trigger times, for rallies import");
  frames->add_option("images", f->images, "Image files in trigger order, or one folder of them")
      ->required();
  frames
      ->add_option("--times", f->times,
                   "Trigger times (us, the event cameras' clock), one per line and image")
      ->required()
      ->check(CLI::ExistingFile);
  frames->add_option("--camera", f->camera, "The camera's name in the rig")->required();
  frames
      ->add_option("--bit-depth", f->bit_depth,
                   "Bits per raw value (default: a PGM's maxval, 8 for 8-bit images, else 12)")
      ->check(CLI::Range(1, 16));
  frames->add_option("--bayer", f->bayer, "Bayer pattern of the mosaic")
      ->check(CLI::IsMember({"RGGB", "BGGR", "GRBG", "GBRG"}))
      ->capture_default_str();
  frames->add_option("--exposure-us", f->exposure_us, "Exposure time (us)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  frames->add_flag("--msb-aligned", f->msb_aligned,
                   "16-bit images hold the values in their top bits (shifted down by 16 - bits)");
  frames->add_option("--out", f->out, "Frame file to write (.h5)")->required();
  frames->add_flag("--quiet", f->quiet, "No progress output");
  frames->callback([f] { runImportFrames(*f); });

  auto a = std::make_shared<ImportArgs>();
  auto* cmd = app.add_subcommand(
      "import",
      "Make a recording folder from real cameras' event and frame files and their rig, for label, "
      "detect, train, track, stats and render");
  cmd->add_option("--rig", a->rig, "Rig file the cameras were calibrated in (formats.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--events", a->events,
                  "CAMERA=FILE for each event camera (RAW EVT 2.0/2.1/3.0, DAT, HDF5)")
      ->required();
  cmd->add_option("--frames", a->frames,
                  "CAMERA=FILE for each frame camera (frame HDF5 files, formats.md)");
  cmd->add_option("--out", a->out, "Recording folder to write (new, or empty)")->required();
  cmd->add_option("--lab", a->lab, "The recording's lab name (letters, digits, '_', '-')")
      ->capture_default_str();
  cmd->add_flag("--symlink", a->symlink,
                "Link to the files (absolute paths) instead of copying them");
  addEvt21ByteOrderOption(cmd, a->evt21_byte_order);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->add_flag("--quiet", a->quiet, "No progress output");
  cmd->callback([a] { runImport(*a); });
}

}  // namespace rallies::cli
