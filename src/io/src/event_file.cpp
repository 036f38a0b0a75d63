#include "rallies/io/event_file.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "rallies/core/error.hpp"
#include "rallies/io/dat.hpp"
#include "rallies/io/evt2.hpp"
#include "rallies/io/evt21.hpp"
#include "rallies/io/evt2_writer.hpp"
#include "rallies/io/evt3.hpp"
#include "rallies/io/hdf5_events.hpp"

namespace rallies::io {

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kHeaderProbeBytes = std::size_t{1} << 20;
constexpr std::uint64_t kHdf5BlockEvents = std::uint64_t{1} << 16;

std::string lowerExtension(const fs::path& file) {
  std::string ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

/// The first bytes of a file (up to `n`); `at_eof` says whether that is all of it.
std::string readPrefix(const fs::path& file, std::size_t n, bool& at_eof) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error("cannot read '" + file.string() + "'");
  std::string buf(n, '\0');
  in.read(buf.data(), static_cast<std::streamsize>(n));
  buf.resize(static_cast<std::size_t>(in.gcount()));
  at_eof = buf.size() < n;
  return buf;
}

bool hasHdf5Signature(std::string_view prefix) {
  static constexpr char kSig[] = "\x89HDF\r\n\x1a\n";
  return prefix.size() >= 8 && std::memcmp(prefix.data(), kSig, 8) == 0;
}

SensorGeometry chooseGeometry(SensorGeometry from_file, const ReadOptions& opt,
                              const fs::path& file, const char* where) {
  if (from_file.valid()) {
    // A file that gives its size: a different one asked for is a mistake, not an override.
    if (opt.geometry && opt.geometry->valid() && !(*opt.geometry == from_file))
      throw Error(
          fmt::format("{}: {} gives the sensor as {}x{}, not the {}x{} asked for "
                      "(--geometry is for files without one)",
                      file.string(), where, from_file.width_px, from_file.height_px,
                      opt.geometry->width_px, opt.geometry->height_px));
    return from_file;
  }
  if (opt.geometry && opt.geometry->valid()) return *opt.geometry;
  throw Error(fmt::format("{}: {} gives no sensor geometry; give one (e.g. --geometry 1280x720)",
                          file.string(), where));
}

// ----- RAW and DAT: a decoder fed from a file buffer ---------------------------------------

class FileHandle {
 public:
  explicit FileHandle(const fs::path& file) : f_(std::fopen(file.string().c_str(), "rb")) {
    if (f_ == nullptr) throw Error("cannot read '" + file.string() + "'");
  }
  FileHandle(const FileHandle&) = delete;
  FileHandle& operator=(const FileHandle&) = delete;
  ~FileHandle() { std::fclose(f_); }
  [[nodiscard]] std::FILE* get() const { return f_; }

 private:
  std::FILE* f_;
};

template <class Decoder>
class StreamReader final : public EventReader {
 public:
  StreamReader(EventFileInfo info, std::unique_ptr<Decoder> decoder, std::size_t buffer_bytes)
      : EventReader(std::move(info)), file_(info_.path), decoder_(std::move(decoder)) {
    constexpr std::size_t w = Decoder::kWordBytes;
    buf_.resize(std::max<std::size_t>(64, buffer_bytes / w * w));
    offset_ = info_.data_offset;
    if (std::fseek(file_.get(), static_cast<long>(offset_), SEEK_SET) != 0) {
      throw Error("cannot seek in '" + info_.path.string() + "'");
    }
  }

  bool next(EventChunk& chunk) override {
    constexpr std::size_t w = Decoder::kWordBytes;
    chunk.clear();
    while (chunk.empty() && !done_) {
      const std::size_t got = std::fread(buf_.data() + have_, 1, buf_.size() - have_, file_.get());
      if (got == 0) {
        if (std::ferror(file_.get())) {
          throw Error(fmt::format("{}: read error at byte {}", info_.path.string(), offset_));
        }
        decoder_->finish(have_, offset_, w);
        done_ = true;
        break;
      }
      have_ += got;
      const std::size_t n_words = have_ / w;
      decoder_->decode(buf_.data(), n_words, offset_, chunk);
      offset_ += n_words * w;
      const std::size_t rest = have_ - n_words * w;
      if (rest > 0) std::memmove(buf_.data(), buf_.data() + n_words * w, rest);
      have_ = rest;
    }
    return !chunk.empty();
  }

  [[nodiscard]] const DecodeStats& stats() const override { return decoder_->stats(); }
  [[nodiscard]] double fractionRead() const override {
    const std::uint64_t data = info_.file_bytes > info_.data_offset
                                   ? info_.file_bytes - info_.data_offset
                                   : std::uint64_t{0};
    if (done_ || data == 0) return 1.0;
    return std::min(1.0, double(offset_ - info_.data_offset) / double(data));
  }

 private:
  FileHandle file_;
  std::unique_ptr<Decoder> decoder_;
  std::vector<std::byte> buf_;
  std::size_t have_ = 0;
  std::uint64_t offset_ = 0;
  bool done_ = false;
};

template <template <class> class Decoder, class... Args>
std::unique_ptr<EventReader> makeStreamReader(EventFileInfo info, const ReadOptions& opt,
                                              Args... args) {
  const DecodeOptions d{opt.skip_invalid, opt.validate};
  const std::string source = info.path.string();
  const SensorGeometry g = info.geometry;
  if (opt.validate) {
    return std::make_unique<StreamReader<Decoder<Validated>>>(
        std::move(info), std::make_unique<Decoder<Validated>>(g, d, source, args...),
        opt.buffer_bytes);
  }
  return std::make_unique<StreamReader<Decoder<Trusted>>>(
      std::move(info), std::make_unique<Decoder<Trusted>>(g, d, source, args...), opt.buffer_bytes);
}

// ----- HDF5 ---------------------------------------------------------------------------------

class Hdf5StreamReader final : public EventReader {
 public:
  Hdf5StreamReader(EventFileInfo info, std::unique_ptr<Hdf5EventReader> reader,
                   const ReadOptions& opt)
      : EventReader(std::move(info)), r_(std::move(reader)), opt_(opt) {
    end_event_ = r_->eventCount();
    end_trigger_ = r_->triggerCount();
  }

  /// Restricts reading to [t0, t1), located through the index.
  void restrict(TimeUs t0, TimeUs t1) {
    next_event_ = begin_event_ = r_->lowerBoundEvents(t0);
    end_event_ = std::max(next_event_, r_->lowerBoundEvents(t1));
    next_trigger_ = r_->lowerBoundTriggers(t0);
    end_trigger_ = std::max(next_trigger_, r_->lowerBoundTriggers(t1));
  }

  bool next(EventChunk& chunk) override {
    chunk.clear();
    while (chunk.empty() && (next_event_ < end_event_ || next_trigger_ < end_trigger_)) {
      const std::uint64_t first = next_event_;
      const std::uint64_t n = std::min(kHdf5BlockEvents, end_event_ - next_event_);
      r_->readEvents(first, n, chunk.events);
      next_event_ += n;
      stats_.words += n;
      // Triggers up to the last event time of this block (all of them after the last block),
      // so that events and triggers stay together in time.
      std::uint64_t trig_end = end_trigger_;
      if (next_event_ < end_event_ && !chunk.events.empty()) {
        const TimeUs lim = chunk.events.back().t_us;
        trig_end = lim == std::numeric_limits<TimeUs>::max()
                       ? end_trigger_
                       : std::min(r_->lowerBoundTriggers(lim + 1, next_trigger_), end_trigger_);
      }
      r_->readTriggers(next_trigger_, trig_end - next_trigger_, chunk.triggers);
      next_trigger_ = trig_end;
      if (opt_.validate) validate(chunk, first);
      stats_.events += chunk.events.size();
      stats_.triggers += chunk.triggers.size();
    }
    return !chunk.empty();
  }

  [[nodiscard]] const DecodeStats& stats() const override { return stats_; }
  [[nodiscard]] double fractionRead() const override {
    if (end_event_ <= begin_event_) return next_event_ >= end_event_ ? 1.0 : 0.0;
    return double(next_event_ - begin_event_) / double(end_event_ - begin_event_);
  }

 private:
  template <class What>
  void report(std::uint64_t index, const char* table, What&& what) {
    const std::string msg = fmt::format("{}: {} {}: {}", info_.path.string(), table, index, what());
    if (!opt_.skip_invalid) throw Error(msg);
    if (stats_.first_issue.empty()) stats_.first_issue = msg;
    ++stats_.invalid_events;
  }

  void validate(EventChunk& chunk, std::uint64_t first) {
    const SensorGeometry g = info_.geometry;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < chunk.events.size(); ++i) {
      const Event& e = chunk.events[i];
      const std::uint64_t index = first + i;
      if (e.t_us < 0) {
        report(index, "event",
               [&] { return fmt::format("event at the negative time t = {} us", e.t_us); });
        continue;
      }
      if (e.t_us < last_t_) {
        // After a jump ahead of more than 1 ms by the last event kept (in this chunk), two events
        // in a row that go on from before it show its time to be the damaged one
        // (docs/formats.md, "Bad files"): the first is dropped as going backwards, the second
        // undoes the jump.
        const bool from_before = jump_armed_ && kept > 0 && e.t_us >= before_last_t_;
        if (from_before && pending_ && e.t_us >= pending_t_) {
          const TimeUs jump_us = last_t_ - before_last_t_;
          report(last_kept_, "event", [&] {
            return fmt::format(
                "event time jumps the time {} us ahead, and events {} and {} go on from before "
                "it: a damaged event time{}",
                jump_us, pending_index_, index,
                opt_.skip_invalid ? " (undone: the event dropped)" : "");
          });
          ++stats_.damaged_jumps;
          --kept;
          last_t_ = before_last_t_;
          jump_armed_ = false;
          pending_ = false;
          // On to the checks below, as any event.
        } else {
          pending_ = from_before;
          pending_t_ = e.t_us;
          pending_index_ = index;
          const TimeUs last = last_t_;
          const TimeUs jump_us = from_before ? last_t_ - before_last_t_ : 0;
          const std::uint64_t jump_index = last_kept_;
          report(index, "event", [&] {
            std::string msg = fmt::format("time goes backwards: event at t = {} us after t = {} us",
                                          e.t_us, last);
            if (from_before)
              msg += fmt::format(
                  " (or event {} before it, which jumped the time {} us ahead, was "
                  "damaged)",
                  jump_index, jump_us);
            return msg;
          });
          continue;
        }
      }
      if (!g.contains(e.x, e.y)) {
        report(index, "event", [&] {
          return fmt::format("event at (x {}, y {}) outside the {}x{} sensor", e.x, e.y, g.width_px,
                             g.height_px);
        });
        continue;
      }
      if (e.p != 0 && e.p != 1) {
        report(index, "event",
               [&] { return fmt::format("event with polarity {} (expected 0 or 1)", e.p); });
        continue;
      }
      jump_armed_ =
          last_t_ != std::numeric_limits<TimeUs>::min() && e.t_us - last_t_ > kMinDamagedJumpUs;
      pending_ = false;
      before_last_t_ = last_t_;
      last_t_ = e.t_us;
      last_kept_ = index;
      chunk.events[kept++] = e;
    }
    chunk.events.resize(kept);
    kept = 0;
    for (std::size_t i = 0; i < chunk.triggers.size(); ++i) {
      const TriggerEvent& tr = chunk.triggers[i];
      if (tr.t_us < 0 || (tr.p != 0 && tr.p != 1) || tr.id < 0) {
        report(trigger_index_ + i, "trigger", [&] {
          return fmt::format(
              "trigger at t = {} us with value {} and id {} (expected a time of at "
              "least 0, value 0 or 1, id 0 or more)",
              tr.t_us, tr.p, tr.id);
        });
        continue;
      }
      if (tr.t_us < last_trigger_t_) {
        const TimeUs last = last_trigger_t_;
        report(trigger_index_ + i, "trigger", [&] {
          return fmt::format("time goes backwards: trigger at t = {} us after t = {} us", tr.t_us,
                             last);
        });
        continue;
      }
      last_trigger_t_ = tr.t_us;
      chunk.triggers[kept++] = tr;
    }
    trigger_index_ += chunk.triggers.size();
    chunk.triggers.resize(kept);
  }

  std::unique_ptr<Hdf5EventReader> r_;
  ReadOptions opt_;
  DecodeStats stats_;
  std::uint64_t begin_event_ = 0, next_event_ = 0, end_event_ = 0;
  std::uint64_t next_trigger_ = 0, end_trigger_ = 0;
  std::uint64_t trigger_index_ = 0;
  TimeUs last_t_ = std::numeric_limits<TimeUs>::min();
  // The undoing of one damaged event time (validate()).
  TimeUs before_last_t_ = std::numeric_limits<TimeUs>::min();  ///< last_t_ before its event
  std::uint64_t last_kept_ = 0;                                ///< index of last_t_'s event
  bool jump_armed_ = false;  ///< last_t_'s event jumped the time ahead by more than 1 ms
  bool pending_ = false;     ///< an event refused since went on from before that jump
  TimeUs pending_t_ = 0;
  std::uint64_t pending_index_ = 0;
  TimeUs last_trigger_t_ = std::numeric_limits<TimeUs>::min();
};

std::unique_ptr<Hdf5StreamReader> openHdf5(const fs::path& file, const ReadOptions& opt) {
  auto r = std::make_unique<Hdf5EventReader>(file);
  EventFileInfo info;
  info.path = file;
  info.format = EventFormat::Hdf5;
  info.geometry = chooseGeometry(r->geometry(), opt, file, "the 'geometry' attribute");
  info.metadata = r->metadata();
  info.file_bytes = fs::file_size(file);
  return std::make_unique<Hdf5StreamReader>(std::move(info), std::move(r), opt);
}

// ----- Writers ------------------------------------------------------------------------------

class Evt3FileWriter final : public EventWriter {
 public:
  Evt3FileWriter(const fs::path& file, SensorGeometry g, const Metadata& m) : w_(file, g, m) {}
  void write(std::span<const Event> events, std::span<const TriggerEvent> triggers) override {
    w_.writeTriggers(triggers);
    w_.write(events);
  }
  void close() override { w_.close(); }
  [[nodiscard]] EventFormat format() const override { return EventFormat::Evt3; }

 private:
  Evt3Writer w_;
};

class Evt2FileWriter final : public EventWriter {
 public:
  Evt2FileWriter(const fs::path& file, SensorGeometry g, const Metadata& m, Evt2WriterOptions o)
      : w_(file, g, m, o), format_(o.evt21 ? EventFormat::Evt21 : EventFormat::Evt2) {}
  void write(std::span<const Event> events, std::span<const TriggerEvent> triggers) override {
    w_.writeTriggers(triggers);
    w_.write(events);
  }
  void close() override { w_.close(); }
  [[nodiscard]] EventFormat format() const override { return format_; }

 private:
  Evt2Writer w_;
  EventFormat format_;
};

class Hdf5FileWriter final : public EventWriter {
 public:
  Hdf5FileWriter(const fs::path& file, SensorGeometry g, const Metadata& m) : w_(file, g, m) {}
  void write(std::span<const Event> events, std::span<const TriggerEvent> triggers) override {
    w_.write(events);
    w_.writeTriggers(triggers);
  }
  void close() override { w_.close(); }
  [[nodiscard]] EventFormat format() const override { return EventFormat::Hdf5; }

 private:
  Hdf5EventWriter w_;
};

}  // namespace

EventFormat detectEventFormat(const fs::path& file) {
  if (!fs::is_regular_file(file))
    throw Error("cannot read '" + file.string() + "' (" +
                (fs::is_directory(file) ? "a folder"
                 : fs::exists(file)     ? "not a file"
                                        : "missing") +
                ")");
  bool at_eof = false;
  const std::string prefix = readPrefix(file, 4096, at_eof);
  if (hasHdf5Signature(prefix)) return EventFormat::Hdf5;
  const std::string ext = lowerExtension(file);
  if (ext == ".hdf5" || ext == ".h5") throw Error(file.string() + ": not an HDF5 file");
  if (ext == ".dat") return EventFormat::Dat;
  const std::string head = readPrefix(file, kHeaderProbeBytes, at_eof);
  const RawHeader h = parseRawHeader(head, at_eof, file.string());
  if (ext != ".raw" && h.find("format") == nullptr && h.find("evt") == nullptr) {
    throw Error(file.string() +
                ": not a known event file (expected a .raw, .dat, .hdf5 or .h5 file)");
  }
  return rawFormat(h, file.string()).format;
}

std::unique_ptr<EventReader> openEventFile(const fs::path& file, const ReadOptions& opt) {
  const EventFormat format = detectEventFormat(file);
  if (format == EventFormat::Hdf5) return openHdf5(file, opt);

  bool at_eof = false;
  const std::string head = readPrefix(file, kHeaderProbeBytes, at_eof);
  const RawHeader h = parseRawHeader(head, at_eof, file.string());
  EventFileInfo info;
  info.path = file;
  info.format = format;
  info.metadata = cameraMetadata(h.entries);
  info.file_bytes = fs::file_size(file);
  if (format == EventFormat::Dat) {
    // The DAT container's own keys: its version, and the size (the geometry, carried as such).
    std::erase_if(info.metadata, [](const auto& kv) {
      return kv.first == "Version" || kv.first == "Width" || kv.first == "Height";
    });
    const DatLayout d = datLayout(h, head, file.string());
    info.geometry = chooseGeometry(d.geometry, opt, file, "the DAT header");
    info.data_offset = d.data_offset;
    return makeStreamReader<DatDecoder>(std::move(info), opt);
  }
  const RawFormat rf = rawFormat(h, file.string());
  info.geometry = chooseGeometry(rf.geometry, opt, file, "the RAW header");
  info.legacy_byte_order = opt.evt21_legacy.value_or(rf.legacy_byte_order);
  if (rf.format == EventFormat::Evt21 && !opt.evt21_legacy && !rf.byte_order_given) {
    // The first MiB of data tells the order.
    std::ifstream in(file, std::ios::binary);
    in.seekg(std::streamoff(h.size_bytes));
    std::vector<std::byte> data(kHeaderProbeBytes);
    in.read(reinterpret_cast<char*>(data.data()), std::streamsize(data.size()));
    data.resize(std::size_t(std::max<std::streamsize>(0, in.gcount())));
    if (const auto legacy = evt21::guessLegacyByteOrder(data)) info.legacy_byte_order = *legacy;
    info.byte_order_from_data = true;
  }
  info.time_base_us = rf.time_base_us;
  info.data_offset = h.size_bytes;
  const TimeUs base = rf.time_base_us;
  switch (rf.format) {
    case EventFormat::Evt2:
      return makeStreamReader<Evt2Decoder>(std::move(info), opt, base);
    case EventFormat::Evt21: {
      const bool legacy = info.legacy_byte_order;
      return makeStreamReader<Evt21Decoder>(std::move(info), opt, legacy, base);
    }
    default:
      return makeStreamReader<Evt3Decoder>(std::move(info), opt, base);
  }
}

DecodeStats forEachEventChunk(const fs::path& file, const ReadOptions& options,
                              const std::function<void(const EventChunk&)>& fn) {
  auto reader = openEventFile(file, options);
  EventChunk chunk;
  while (reader->next(chunk)) fn(chunk);
  return reader->stats();
}

EventChunk readEventFile(const fs::path& file, const ReadOptions& options, DecodeStats* stats) {
  EventChunk all;
  const DecodeStats s = forEachEventChunk(file, options, [&](const EventChunk& c) {
    all.events.insert(all.events.end(), c.events.begin(), c.events.end());
    all.triggers.insert(all.triggers.end(), c.triggers.begin(), c.triggers.end());
  });
  if (stats != nullptr) *stats = s;
  return all;
}

EventChunk readEventTimeRange(const fs::path& file, TimeUs t0, TimeUs t1,
                              const ReadOptions& options, DecodeStats* stats) {
  EventChunk out;
  if (detectEventFormat(file) == EventFormat::Hdf5) {
    auto reader = openHdf5(file, options);
    if (t1 > t0) reader->restrict(t0, t1);
    EventChunk chunk;
    while (t1 > t0 && reader->next(chunk)) {
      out.events.insert(out.events.end(), chunk.events.begin(), chunk.events.end());
      out.triggers.insert(out.triggers.end(), chunk.triggers.begin(), chunk.triggers.end());
    }
    if (stats != nullptr) *stats = reader->stats();
    return out;
  }
  auto reader = openEventFile(file, options);
  EventChunk chunk;
  while (t1 > t0 && reader->next(chunk)) {
    for (const Event& e : chunk.events) {
      if (e.t_us >= t0 && e.t_us < t1) out.events.push_back(e);
    }
    for (const TriggerEvent& tr : chunk.triggers) {
      if (tr.t_us >= t0 && tr.t_us < t1) out.triggers.push_back(tr);
    }
    // Decoded times never go backwards, so nothing after this chunk can fall before t1.
    const bool past_events = !chunk.events.empty() && chunk.events.back().t_us >= t1;
    const bool past_triggers = !chunk.triggers.empty() && chunk.triggers.back().t_us >= t1;
    if (options.validate && (past_events || past_triggers)) break;
  }
  if (stats != nullptr) *stats = reader->stats();
  return out;
}

std::optional<EventFormat> writerFormatByName(const fs::path& file) {
  const std::string ext = lowerExtension(file);
  if (ext == ".raw") return EventFormat::Evt3;
  if (ext == ".hdf5" || ext == ".h5") return EventFormat::Hdf5;
  return std::nullopt;
}

EventFormat writerFormatFor(const fs::path& file) {
  if (const auto f = writerFormatByName(file)) return *f;
  throw Error(file.string() +
              ": cannot tell the output format from the extension (use .raw for EVT 3.0 or "
              ".hdf5/.h5 for HDF5)");
}

std::unique_ptr<EventWriter> createEventWriter(const fs::path& file, EventFormat format,
                                               SensorGeometry geometry, const Metadata& metadata,
                                               bool evt21_legacy) {
  if (evt21_legacy && format != EventFormat::Evt21)
    throw Error(file.string() + ": the legacy byte order is an EVT 2.1 option");
  switch (format) {
    case EventFormat::Evt2:
      return std::make_unique<Evt2FileWriter>(file, geometry, metadata, Evt2WriterOptions{});
    case EventFormat::Evt21:
      return std::make_unique<Evt2FileWriter>(file, geometry, metadata,
                                              Evt2WriterOptions{true, evt21_legacy});
    case EventFormat::Evt3:
      return std::make_unique<Evt3FileWriter>(file, geometry, metadata);
    case EventFormat::Hdf5:
      return std::make_unique<Hdf5FileWriter>(file, geometry, metadata);
    default:
      throw Error(fmt::format("{}: rallies writes EVT 2.0, 2.1, 3.0 and HDF5, not {}",
                              file.string(), formatName(format)));
  }
}

ConvertSummary convertEventFile(const fs::path& in, const fs::path& out, EventFormat out_format,
                                const ReadOptions& options, bool out_evt21_legacy) {
  std::error_code ec;
  if (fs::exists(out) && fs::equivalent(in, out, ec)) {
    throw Error("input and output are the same file: '" + in.string() + "'");
  }
  // Before any work: the output can be a file, and the temporary file beside it is not someone
  // else's (a failed conversion removes it).
  if (fs::is_directory(out))
    throw Error("'" + out.string() + "' is a folder: give the output file's name");
  const fs::path part = out.string() + ".part";
  if (fs::exists(part))
    throw Error("'" + part.string() +
                "' exists (a conversion's temporary file, left by one that was killed?): remove "
                "it first");
  auto reader = openEventFile(in, options);
  ConvertSummary s;
  s.input = reader->info();
  s.output_format = out_format;
  try {
    auto writer =
        createEventWriter(part, out_format, s.input.geometry, s.input.metadata, out_evt21_legacy);
    EventChunk chunk;
    TimeUs t_first = std::numeric_limits<TimeUs>::max();
    TimeUs t_last = std::numeric_limits<TimeUs>::min();
    while (reader->next(chunk)) {
      for (const Event& e : chunk.events) {
        t_first = std::min(t_first, e.t_us);
        t_last = std::max(t_last, e.t_us);
      }
      for (const TriggerEvent& tr : chunk.triggers) {
        t_first = std::min(t_first, tr.t_us);
        t_last = std::max(t_last, tr.t_us);
      }
      writer->write(chunk.events, chunk.triggers);
      s.events_written += chunk.events.size();
      s.triggers_written += chunk.triggers.size();
    }
    writer->close();
    fs::rename(part, out);
    if (t_first <= t_last) {
      s.t_first_us = t_first;
      s.t_last_us = t_last;
    }
  } catch (const Error& e) {
    fs::remove(part, ec);
    // The writer's messages name the temporary file, now gone: name the output asked for.
    std::string msg = e.what();
    if (msg.starts_with(part.string())) msg = out.string() + msg.substr(part.string().size());
    throw Error(msg);
  } catch (...) {
    fs::remove(part, ec);
    throw;
  }
  s.stats = reader->stats();
  return s;
}

}  // namespace rallies::io
