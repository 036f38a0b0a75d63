// HDF5 event files through the HDF5 C API. Events are converted to and from Prophesee's record
// layout here, so that the library never has to convert compound types member by member.
#include "rallies/io/hdf5_events.hpp"

#include <hdf5.h>

#include "hdf5_handle.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::io {

namespace {

using namespace hdf5;  // NOLINT(google-build-using-namespace): private helpers of this module

constexpr unsigned kEcfFilterId = 0x8ECF;
constexpr const char* kFileVersion = "1.0";
constexpr const char* kFileFormat = "DEFLATE";

// Record layouts of Prophesee's files (C layout: t is 8-byte aligned). The padding is spelled out
// and zeroed: HDF5 writes a record's bytes as they are when memory and file layouts agree, so
// implicit padding would put whatever the heap held into the file.
struct CdRecord {
  std::uint16_t x;
  std::uint16_t y;
  std::int16_t p;
  std::uint16_t pad = 0;
  std::int64_t t;
};
static_assert(sizeof(CdRecord) == 16 && offsetof(CdRecord, t) == 8);
struct IndexRecord {
  std::uint64_t id;
  std::int64_t ts;
};
static_assert(sizeof(IndexRecord) == 16);
struct TriggerRecord {
  std::int16_t p;
  std::array<std::int16_t, 3> pad0{};
  std::int64_t t;
  std::int16_t id;
  std::array<std::int16_t, 3> pad1{};
};
static_assert(sizeof(TriggerRecord) == 24 && offsetof(TriggerRecord, t) == 8 &&
              offsetof(TriggerRecord, id) == 16);

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw Error(file.string() + ": " + what);
}

Type cdType(bool file_type) {
  Type t(H5Tcreate(H5T_COMPOUND, sizeof(CdRecord)));
  H5Tinsert(t.get(), "x", HOFFSET(CdRecord, x), file_type ? H5T_STD_U16LE : H5T_NATIVE_UINT16);
  H5Tinsert(t.get(), "y", HOFFSET(CdRecord, y), file_type ? H5T_STD_U16LE : H5T_NATIVE_UINT16);
  H5Tinsert(t.get(), "p", HOFFSET(CdRecord, p), file_type ? H5T_STD_I16LE : H5T_NATIVE_INT16);
  H5Tinsert(t.get(), "t", HOFFSET(CdRecord, t), file_type ? H5T_STD_I64LE : H5T_NATIVE_INT64);
  return t;
}
Type indexType(bool file_type) {
  Type t(H5Tcreate(H5T_COMPOUND, sizeof(IndexRecord)));
  H5Tinsert(t.get(), "id", HOFFSET(IndexRecord, id), file_type ? H5T_STD_U64LE : H5T_NATIVE_UINT64);
  H5Tinsert(t.get(), "ts", HOFFSET(IndexRecord, ts), file_type ? H5T_STD_I64LE : H5T_NATIVE_INT64);
  return t;
}
Type triggerType(bool file_type) {
  Type t(H5Tcreate(H5T_COMPOUND, sizeof(TriggerRecord)));
  H5Tinsert(t.get(), "p", HOFFSET(TriggerRecord, p), file_type ? H5T_STD_I16LE : H5T_NATIVE_INT16);
  H5Tinsert(t.get(), "t", HOFFSET(TriggerRecord, t), file_type ? H5T_STD_I64LE : H5T_NATIVE_INT64);
  H5Tinsert(t.get(), "id", HOFFSET(TriggerRecord, id),
            file_type ? H5T_STD_I16LE : H5T_NATIVE_INT16);
  return t;
}
/// A compound with the single int64 member `name`, to read one field of the records.
Type fieldType(const char* name) {
  Type t(H5Tcreate(H5T_COMPOUND, sizeof(std::int64_t)));
  H5Tinsert(t.get(), name, 0, H5T_NATIVE_INT64);
  return t;
}

/// Writes a string attribute; throws on failure.
void putStringAttr(hid_t obj, const std::string& name, const std::string& value) {
  if (!hdf5::writeStringAttr(obj, name.c_str(), value)) {
    throw Error("cannot write HDF5 attribute '" + name + "'");
  }
}

/// Creates an empty, extendible, chunked 1-D dataset.
Dataset createTable(hid_t loc, const char* name, hid_t type, std::size_t chunk,
                    const Hdf5WriterOptions& opt) {
  const hsize_t dims[1] = {0};
  const hsize_t maxdims[1] = {H5S_UNLIMITED};
  Space space(H5Screate_simple(1, dims, maxdims));
  Plist dcpl = creationList(H5P_DATASET_CREATE);
  const hsize_t chunk_dims[1] = {chunk};
  H5Pset_chunk(dcpl.get(), 1, chunk_dims);
  if (opt.shuffle) H5Pset_shuffle(dcpl.get());
  if (opt.deflate_level > 0) H5Pset_deflate(dcpl.get(), unsigned(std::min(9, opt.deflate_level)));
  return Dataset(H5Dcreate2(loc, name, type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
}

/// Appends `n` records of memory type `type` to a 1-D dataset of current length `size`.
bool appendRows(hid_t ds, hid_t type, std::uint64_t size, const void* data, std::size_t n) {
  if (n == 0) return true;
  const hsize_t new_size[1] = {size + n};
  if (H5Dset_extent(ds, new_size) < 0) return false;
  Space fs(H5Dget_space(ds));
  const hsize_t start[1] = {size};
  const hsize_t count[1] = {n};
  H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start, nullptr, count, nullptr);
  Space ms(H5Screate_simple(1, count, nullptr));
  return H5Dwrite(ds, type, ms.get(), fs.get(), H5P_DEFAULT, data) >= 0;
}

/// Reads rows [first, first + n) of a 1-D dataset into `data` (memory type `type`).
bool readRows(hid_t ds, hid_t type, std::uint64_t first, std::size_t n, void* data) {
  if (n == 0) return true;
  Space fs(H5Dget_space(ds));
  const hsize_t start[1] = {first};
  const hsize_t count[1] = {n};
  if (H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0) {
    return false;
  }
  Space ms(H5Screate_simple(1, count, nullptr));
  return H5Dread(ds, type, ms.get(), fs.get(), H5P_DEFAULT, data) >= 0;
}

// A chunked dataset's chunk size must agree with its chunks as stored: libhdf5 1.10 reads past
// its buffers (and crashes) when a damaged layout message gives another size. The first chunks'
// offsets must be multiples of the size, and there must not be more chunks than the rows need.
void checkChunks(hid_t ds, const std::filesystem::path& file, const char* name) {
  Plist dcpl(H5Dget_create_plist(ds));
  if (!dcpl.ok() || H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return;
  hsize_t dim[1] = {0};
  const auto damaged = [&](const std::string& what) {
    fail(file, fmt::format("{}: {} (a damaged chunk layout)", name, what));
  };
  if (H5Pget_chunk(dcpl.get(), 1, dim) != 1 || dim[0] == 0) damaged("no readable chunk size");
  Space space(H5Dget_space(ds));
  hsize_t rows[1] = {0};
  if (H5Sget_simple_extent_ndims(space.get()) != 1) return;  // refused by its reader
  H5Sget_simple_extent_dims(space.get(), rows, nullptr);
  hsize_t chunks = 0;
  if (H5Dget_num_chunks(ds, space.get(), &chunks) < 0) damaged("its chunks cannot be counted");
  if (chunks > (rows[0] + dim[0] - 1) / dim[0])
    damaged(fmt::format("{} chunks stored for {} rows in chunks of {}", chunks, rows[0], dim[0]));
  for (hsize_t i = 0; i < std::min<hsize_t>(chunks, 4); ++i) {
    hsize_t offset[1] = {0};
    unsigned mask = 0;
    haddr_t addr = 0;
    hsize_t bytes = 0;
    if (H5Dget_chunk_info(ds, space.get(), i, offset, &mask, &addr, &bytes) < 0)
      damaged(fmt::format("chunk {} cannot be located", i));
    if (offset[0] % dim[0] != 0)
      damaged(fmt::format("chunk {} starts at row {}, not on its chunk size of {} rows", i,
                          offset[0], dim[0]));
  }
}

std::uint64_t rowCount(hid_t ds) {
  Space s(H5Dget_space(ds));
  hsize_t dims[1] = {0};
  if (H5Sget_simple_extent_ndims(s.get()) != 1) return 0;
  H5Sget_simple_extent_dims(s.get(), dims, nullptr);
  return dims[0];
}

bool hasMember(hid_t type, const char* name) {
  return H5Tget_class(type) == H5T_COMPOUND && H5Tget_member_index(type, name) >= 0;
}

TimeUs floorDiv(TimeUs a, TimeUs b) {
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Writer

struct Hdf5EventWriter::Impl {
  std::filesystem::path path;
  SensorGeometry geometry;
  Hdf5WriterOptions options;
  File file;
  Dataset events, indexes, triggers;
  Type cd_mem, index_mem, trigger_mem;
  std::vector<CdRecord> cd_buf;
  std::vector<IndexRecord> index_buf;
  std::vector<TriggerRecord> trigger_buf;
  std::uint64_t n_events = 0, n_events_stored = 0;
  std::uint64_t n_index_stored = 0;
  std::uint64_t n_triggers = 0, n_triggers_stored = 0;
  TimeUs last_t = std::numeric_limits<TimeUs>::min();
  TimeUs last_trigger_t = std::numeric_limits<TimeUs>::min();
  bool have_index = false;
  TimeUs next_index_ts = 0;

  void flushEvents() {
    if (!appendRows(events.get(), cd_mem.get(), n_events_stored, cd_buf.data(), cd_buf.size())) {
      fail(path, "cannot append to /CD/events");
    }
    n_events_stored += cd_buf.size();
    cd_buf.clear();
    flushIndex();
  }
  void flushIndex() {
    if (!appendRows(indexes.get(), index_mem.get(), n_index_stored, index_buf.data(),
                    index_buf.size())) {
      fail(path, "cannot append to /CD/indexes");
    }
    n_index_stored += index_buf.size();
    index_buf.clear();
  }
  void flushTriggers() {
    if (!appendRows(triggers.get(), trigger_mem.get(), n_triggers_stored, trigger_buf.data(),
                    trigger_buf.size())) {
      fail(path, "cannot append to /EXT_TRIGGER/events");
    }
    n_triggers_stored += trigger_buf.size();
    trigger_buf.clear();
  }
};

Hdf5EventWriter::Hdf5EventWriter(const std::filesystem::path& file, SensorGeometry geometry,
                                 const Metadata& metadata, Hdf5WriterOptions options)
    : impl_(std::make_unique<Impl>()) {
  QuietErrors quiet;
  Impl& m = *impl_;
  m.path = file;
  m.geometry = geometry;
  m.options = options;
  m.options.chunk_events = std::max<std::size_t>(1, options.chunk_events);
  if (!geometry.valid() || geometry.width_px > 65535 || geometry.height_px > 65535) {
    fail(file, fmt::format("bad sensor geometry {}x{}", geometry.width_px, geometry.height_px));
  }
  m.file = File(H5Fcreate(file.string().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  if (!m.file.ok()) throw Error("cannot create HDF5 file '" + file.string() + "'");
  const hid_t root = m.file.get();
  putStringAttr(root, "version", kFileVersion);
  putStringAttr(root, "geometry", fmt::format("{}x{}", geometry.width_px, geometry.height_px));
  putStringAttr(root, "format", kFileFormat);
  for (const auto& [k, v] : cameraMetadata(metadata)) {
    if (k.empty() || k == "version" || k == "format") continue;
    if (H5Aexists(root, k.c_str()) > 0) continue;
    putStringAttr(root, k, v);
  }
  const Plist gcpl = creationList(H5P_GROUP_CREATE);
  Group cd(H5Gcreate2(root, "CD", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT));
  Group ext(H5Gcreate2(root, "EXT_TRIGGER", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT));
  if (!cd.ok() || !ext.ok()) fail(file, "cannot create groups");
  m.events = createTable(cd.get(), "events", cdType(true).get(), m.options.chunk_events, m.options);
  m.indexes = createTable(cd.get(), "indexes", indexType(true).get(), 4096, m.options);
  m.triggers = createTable(ext.get(), "events", triggerType(true).get(), 4096, m.options);
  if (!m.events.ok() || !m.indexes.ok() || !m.triggers.ok()) fail(file, "cannot create datasets");
  {
    Space s(H5Screate(H5S_SCALAR));
    Attr a(H5Acreate2(m.indexes.get(), "offset", H5T_STD_I64LE, s.get(), H5P_DEFAULT, H5P_DEFAULT));
    const std::int64_t zero = 0;
    if (!a.ok() || H5Awrite(a.get(), H5T_NATIVE_INT64, &zero) < 0) {
      fail(file, "cannot write the index offset attribute");
    }
  }
  m.cd_mem = cdType(false);
  m.index_mem = indexType(false);
  m.trigger_mem = triggerType(false);
  m.cd_buf.reserve(m.options.chunk_events);
}

Hdf5EventWriter::~Hdf5EventWriter() {
  try {
    close();
  } catch (...) {
    // Errors are only reported by an explicit close().
  }
}

void Hdf5EventWriter::write(std::span<const Event> events) {
  Impl& m = *impl_;
  if (!m.file.ok()) fail(m.path, "write after close");
  QuietErrors quiet;
  for (const Event& e : events) {
    // What the reader refuses is not written (docs/formats.md, "Bad files").
    if (e.t_us < 0) {
      fail(m.path, fmt::format("event {} at the negative time t = {} us (event files start at t = "
                               "0)",
                               m.n_events, e.t_us));
    }
    if (e.t_us < m.last_t) {
      fail(m.path, fmt::format("event {} at t = {} us is out of time order (after t = {} us); "
                               "events must be time-sorted",
                               m.n_events, e.t_us, m.last_t));
    }
    if (!m.geometry.contains(e.x, e.y) || (e.p != 0 && e.p != 1)) {
      fail(m.path, fmt::format("event {} at t = {} us: (x {}, y {}, p {}) is not a pixel of the "
                               "{}x{} sensor with polarity 0 or 1",
                               m.n_events, e.t_us, e.x, e.y, e.p, m.geometry.width_px,
                               m.geometry.height_px));
    }
    // The index has a row per 2 ms, events or not: an hour without any event (a
    // sensor emits noise events every few microseconds) is a damaged time, refused before it
    // writes millions of rows.
    constexpr TimeUs kMaxGapUs = 3'600'000'000;
    if (m.have_index && e.t_us - m.next_index_ts > kMaxGapUs) {
      fail(m.path, fmt::format("event {} at t = {} us comes {:.1f} h after the previous one (t = "
                               "{} us): a damaged time? (the file's 2 ms index would need {} "
                               "rows for the gap; at most 1 h without events is written)",
                               m.n_events, e.t_us, double(e.t_us - m.last_t) / 3.6e9, m.last_t,
                               (e.t_us - m.next_index_ts) / kHdf5IndexPeriodUs));
    }
    m.last_t = e.t_us;
    if (!m.have_index) {
      m.have_index = true;
      m.next_index_ts = floorDiv(e.t_us, kHdf5IndexPeriodUs) * kHdf5IndexPeriodUs;
    }
    while (m.next_index_ts <= e.t_us) {
      m.index_buf.push_back({m.n_events, m.next_index_ts});
      m.next_index_ts += kHdf5IndexPeriodUs;
      if (m.index_buf.size() >= (std::size_t{1} << 16)) m.flushIndex();
    }
    m.cd_buf.push_back({e.x, e.y, e.p, 0, e.t_us});
    ++m.n_events;
    if (m.cd_buf.size() >= m.options.chunk_events) m.flushEvents();
  }
}

void Hdf5EventWriter::writeTriggers(std::span<const TriggerEvent> triggers) {
  Impl& m = *impl_;
  if (!m.file.ok()) fail(m.path, "write after close");
  QuietErrors quiet;
  for (const TriggerEvent& tr : triggers) {
    if (tr.t_us < 0 || (tr.p != 0 && tr.p != 1) || tr.id < 0) {
      fail(m.path, fmt::format("trigger {} at t = {} us with value {} and id {}: expected a time "
                               "of at least 0, value 0 or 1, id 0 or more",
                               m.n_triggers, tr.t_us, tr.p, tr.id));
    }
    if (tr.t_us < m.last_trigger_t) {
      fail(m.path, fmt::format("trigger {} at t = {} us is out of time order (after t = {} us)",
                               m.n_triggers, tr.t_us, m.last_trigger_t));
    }
    m.last_trigger_t = tr.t_us;
    m.trigger_buf.push_back({tr.p, {}, tr.t_us, tr.id, {}});
    ++m.n_triggers;
    if (m.trigger_buf.size() >= 4096) m.flushTriggers();
  }
}

void Hdf5EventWriter::close() {
  Impl& m = *impl_;
  if (!m.file.ok()) return;
  QuietErrors quiet;
  try {
    m.flushEvents();
    m.flushTriggers();
  } catch (...) {
    m.events.reset();
    m.indexes.reset();
    m.triggers.reset();
    m.file.reset();
    throw;
  }
  m.events.reset();
  m.indexes.reset();
  m.triggers.reset();
  if (H5Fclose(m.file.release()) < 0) fail(m.path, "cannot close the HDF5 file");
}

std::uint64_t Hdf5EventWriter::eventsWritten() const {
  return impl_->n_events;
}
std::uint64_t Hdf5EventWriter::triggersWritten() const {
  return impl_->n_triggers;
}

// ---------------------------------------------------------------------------------------------
// Reader

struct Hdf5EventReader::Impl {
  std::filesystem::path path;
  File file;
  Dataset events, indexes, triggers;
  Type cd_mem, index_mem, trigger_mem, t_only;
  SensorGeometry geometry;
  Metadata metadata;
  std::uint64_t n_events = 0, n_index = 0, n_triggers = 0;

  std::vector<std::int64_t> times(hid_t ds, std::uint64_t first, std::size_t n) const {
    std::vector<std::int64_t> t(n);
    if (!readRows(ds, t_only.get(), first, n, t.data())) fail(path, "cannot read event times");
    return t;
  }
  /// First row in [lo, hi) of `ds` with time >= t, assuming sorted times (hi if none).
  std::uint64_t bisect(hid_t ds, std::uint64_t lo, std::uint64_t hi, TimeUs t) const {
    constexpr std::uint64_t kBlock = 4096;
    while (hi - lo > kBlock) {
      const std::uint64_t mid = lo + (hi - lo) / 2;
      if (times(ds, mid, 1)[0] < t) {
        lo = mid + 1;
      } else {
        hi = mid;
      }
    }
    const auto block = times(ds, lo, std::size_t(hi - lo));
    return lo + std::uint64_t(std::lower_bound(block.begin(), block.end(), t) - block.begin());
  }
};

Hdf5EventReader::Hdf5EventReader(const std::filesystem::path& file)
    : impl_(std::make_unique<Impl>()) {
  QuietErrors quiet;
  Impl& m = *impl_;
  m.path = file;
  m.file = openForReading(file, "cannot open the HDF5 file");
  m.events = Dataset(H5Dopen2(m.file.get(), "/CD/events", H5P_DEFAULT));
  if (!m.events.ok()) fail(file, "no /CD/events dataset (not an event file in Prophesee's layout)");
  {
    Type ft(H5Dget_type(m.events.get()));
    for (const char* member : {"x", "y", "p", "t"}) {
      if (!hasMember(ft.get(), member)) {
        fail(file, fmt::format("/CD/events has no member '{}' (expected x, y, p, t)", member));
      }
    }
    Plist dcpl(H5Dget_create_plist(m.events.get()));
    const int n_filters = H5Pget_nfilters(dcpl.get());
    for (int i = 0; i < n_filters; ++i) {
      unsigned flags = 0;
      std::size_t n_values = 0;
      std::array<char, 64> name{};
      const H5Z_filter_t id = H5Pget_filter2(dcpl.get(), unsigned(i), &flags, &n_values, nullptr,
                                             name.size(), name.data(), nullptr);
      if (id >= 0 && H5Zfilter_avail(id) <= 0) {
        fail(file, id == H5Z_filter_t(kEcfFilterId)
                       ? std::string("/CD/events is compressed with Prophesee's ECF codec (HDF5 "
                                     "filter 0x8ECF), which this HDF5 library lacks: install "
                                     "the hdf5_ecf plugin (HDF5_PLUGIN_PATH) or re-export the "
                                     "file without ECF")
                       : fmt::format("/CD/events uses HDF5 filter {} ('{}'), which this HDF5 "
                                     "library lacks",
                                     id, name.data()));
      }
    }
  }
  checkChunks(m.events.get(), file, "/CD/events");
  m.n_events = rowCount(m.events.get());
  if (H5Lexists(m.file.get(), "/CD/indexes", H5P_DEFAULT) > 0) {
    m.indexes = Dataset(H5Dopen2(m.file.get(), "/CD/indexes", H5P_DEFAULT));
    Type ft(m.indexes.ok() ? H5Dget_type(m.indexes.get()) : -1);
    if (m.indexes.ok() && hasMember(ft.get(), "id") && hasMember(ft.get(), "ts")) {
      checkChunks(m.indexes.get(), file, "/CD/indexes");
      m.n_index = rowCount(m.indexes.get());
    } else {
      m.indexes.reset();
    }
  }
  if (H5Lexists(m.file.get(), "/EXT_TRIGGER", H5P_DEFAULT) > 0 &&
      H5Lexists(m.file.get(), "/EXT_TRIGGER/events", H5P_DEFAULT) > 0) {
    m.triggers = Dataset(H5Dopen2(m.file.get(), "/EXT_TRIGGER/events", H5P_DEFAULT));
    if (m.triggers.ok()) {
      Type ft(H5Dget_type(m.triggers.get()));
      for (const char* member : {"p", "t", "id"}) {
        if (!hasMember(ft.get(), member)) {
          fail(file,
               fmt::format("/EXT_TRIGGER/events has no member '{}' (expected p, t, id)", member));
        }
      }
      checkChunks(m.triggers.get(), file, "/EXT_TRIGGER/events");
      m.n_triggers = rowCount(m.triggers.get());
    } else {
      // Named but unreadable: its triggers would be lost without a word.
      fail(file, "/EXT_TRIGGER/events cannot be opened (a damaged file?)");
    }
  }
  m.cd_mem = cdType(false);
  m.index_mem = indexType(false);
  m.trigger_mem = triggerType(false);
  m.t_only = fieldType("t");

  // Root attributes: geometry, and the string metadata. The visitor only collects them: an
  // exception must not unwind through the HDF5 library's iteration.
  const auto visit = [](hid_t loc, const char* name, const H5A_info_t*, void* data) -> herr_t {
    auto& out = *static_cast<Metadata*>(data);
    try {
      Attr a(H5Aopen(loc, name, H5P_DEFAULT));
      std::string value;
      if (!a.ok() || !readStringAttr(a.get(), value)) return 0;
      out.emplace_back(name, std::move(value));
    } catch (...) {
      return -1;  // a damaged size (bad_alloc, length_error): stop iterating, an error after
    }
    return 0;
  };
  Metadata attrs;
  hsize_t idx = 0;
  if (H5Aiterate2(m.file.get(), H5_INDEX_NAME, H5_ITER_INC, &idx, visit, &attrs) < 0)
    fail(file, "cannot read the file's root attributes");
  for (auto& [key, value] : attrs) {
    if (key == "geometry") {
      m.geometry = parseGeometry(value);
    } else if (key != "version" && key != "format") {
      m.metadata.emplace_back(key, std::move(value));
    }
  }
}

Hdf5EventReader::~Hdf5EventReader() = default;

const std::filesystem::path& Hdf5EventReader::path() const {
  return impl_->path;
}
SensorGeometry Hdf5EventReader::geometry() const {
  return impl_->geometry;
}
const Metadata& Hdf5EventReader::metadata() const {
  return impl_->metadata;
}
std::uint64_t Hdf5EventReader::eventCount() const {
  return impl_->n_events;
}
std::uint64_t Hdf5EventReader::triggerCount() const {
  return impl_->n_triggers;
}
bool Hdf5EventReader::hasIndex() const {
  return impl_->indexes.ok() && impl_->n_index > 0;
}

void Hdf5EventReader::readEvents(std::uint64_t first, std::uint64_t count,
                                 std::vector<Event>& out) const {
  const Impl& m = *impl_;
  if (first >= m.n_events) return;
  const auto n = std::size_t(std::min(count, m.n_events - first));
  QuietErrors quiet;
  std::vector<CdRecord> buf(n);
  if (!readRows(m.events.get(), m.cd_mem.get(), first, n, buf.data())) {
    fail(m.path, fmt::format("cannot read /CD/events [{}, {})", first, first + n));
  }
  out.reserve(out.size() + n);
  for (const CdRecord& r : buf) out.push_back({r.t, r.x, r.y, r.p});
}

void Hdf5EventReader::readTriggers(std::uint64_t first, std::uint64_t count,
                                   std::vector<TriggerEvent>& out) const {
  const Impl& m = *impl_;
  if (first >= m.n_triggers) return;
  const auto n = std::size_t(std::min(count, m.n_triggers - first));
  QuietErrors quiet;
  std::vector<TriggerRecord> buf(n);
  if (!readRows(m.triggers.get(), m.trigger_mem.get(), first, n, buf.data())) {
    fail(m.path, fmt::format("cannot read /EXT_TRIGGER/events [{}, {})", first, first + n));
  }
  out.reserve(out.size() + n);
  for (const TriggerRecord& r : buf) out.push_back({r.t, r.p, r.id});
}

TimeUs Hdf5EventReader::eventTime(std::uint64_t i) const {
  QuietErrors quiet;
  return impl_->times(impl_->events.get(), i, 1)[0];
}

std::uint64_t Hdf5EventReader::lowerBoundEvents(TimeUs t) const {
  const Impl& m = *impl_;
  if (m.n_events == 0) return 0;
  QuietErrors quiet;
  std::uint64_t lo = 0, hi = m.n_events;
  if (hasIndex()) {
    // Entry k covers [ts_k, ts_k + period): the answer lies between ids k and k + 1.
    IndexRecord first{};
    if (readRows(m.indexes.get(), m.index_mem.get(), 0, 1, &first)) {
      const TimeUs k = floorDiv(t - first.ts, kHdf5IndexPeriodUs);
      std::uint64_t a = 0, b = m.n_events;
      bool usable = true;
      if (k >= 0) {
        const auto ku = std::uint64_t(k);
        std::array<IndexRecord, 2> e{};
        const std::size_t n = ku + 1 < m.n_index ? 2 : (ku < m.n_index ? 1 : 0);
        if (n == 0) {
          IndexRecord last{};
          usable =
              readRows(m.indexes.get(), m.index_mem.get(), m.n_index - 1, 1, &last) && last.ts <= t;
          a = last.id;
        } else {
          usable = readRows(m.indexes.get(), m.index_mem.get(), ku, n, e.data()) && e[0].ts <= t &&
                   (n == 1 || e[1].ts > t);
          a = e[0].id;
          if (n == 2) b = e[1].id;
        }
      } else {
        b = first.id;
      }
      // Check the bounds against the events themselves; a foreign index may mean otherwise.
      usable = usable && a <= b && b <= m.n_events &&
               (a == 0 || m.times(m.events.get(), a - 1, 1)[0] < t) &&
               (b == m.n_events || m.times(m.events.get(), b, 1)[0] >= t);
      if (usable) {
        lo = a;
        hi = b;
      }
    }
  }
  return m.bisect(m.events.get(), lo, hi, t);
}

std::uint64_t Hdf5EventReader::lowerBoundTriggers(TimeUs t, std::uint64_t from) const {
  const Impl& m = *impl_;
  if (from >= m.n_triggers) return m.n_triggers;
  QuietErrors quiet;
  return m.bisect(m.triggers.get(), from, m.n_triggers, t);
}

EventChunk Hdf5EventReader::readTimeRange(TimeUs t0, TimeUs t1) const {
  EventChunk out;
  if (t1 <= t0) return out;
  const std::uint64_t a = lowerBoundEvents(t0);
  const std::uint64_t b = lowerBoundEvents(t1);
  readEvents(a, b - a, out.events);
  const std::uint64_t ta = lowerBoundTriggers(t0);
  const std::uint64_t tb = lowerBoundTriggers(t1);
  readTriggers(ta, tb - ta, out.triggers);
  return out;
}

}  // namespace rallies::io
