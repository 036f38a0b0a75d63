// HDF5 frame files through the HDF5 C API.
#include "rallies/io/hdf5_frames.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "hdf5_handle.hpp"
#include "rallies/core/error.hpp"

namespace rallies::io {

namespace {

using namespace hdf5;  // Handle types and QuietErrors (hdf5_handle.hpp)

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw Error(file.string() + ": " + what);
}

bool validPattern(const std::string& p) {
  return p == "RGGB" || p == "BGGR" || p == "GRBG" || p == "GBRG";
}

/// Checks what a frame file can hold; empty when fine, else the problem.
std::string checkInfo(const FrameFileInfo& info) {
  if (info.width_px <= 0 || info.height_px <= 0 || info.width_px > 65535 ||
      info.height_px > 65535) {
    return fmt::format("bad frame size {}x{}", info.width_px, info.height_px);
  }
  if (info.bit_depth < 1 || info.bit_depth > 16) {
    return fmt::format("bad bit depth {} (expected 1 to 16)", info.bit_depth);
  }
  if (!validPattern(info.bayer_pattern)) {
    return "unknown Bayer pattern '" + info.bayer_pattern + "' (expected RGGB, BGGR, GRBG or GBRG)";
  }
  if (!(info.exposure_us >= 0) || !std::isfinite(info.exposure_us)) {
    return fmt::format("bad exposure {} us", info.exposure_us);
  }
  return {};
}

bool writeNumberAttr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type,
                     const void* value) {
  Space s(H5Screate(H5S_SCALAR));
  Attr a(H5Acreate2(obj, name, file_type, s.get(), H5P_DEFAULT, H5P_DEFAULT));
  return a.ok() && H5Awrite(a.get(), mem_type, value) >= 0;
}

/// Opens attribute `name` of `obj` if it exists.
Attr openAttr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return Attr();
  return Attr(H5Aopen(obj, name, H5P_DEFAULT));
}

bool singleValue(hid_t attr) {
  Space s(H5Aget_space(attr));
  return s.ok() && H5Sget_simple_extent_npoints(s.get()) == 1;
}

/// Reads a scalar integer attribute; false if it is not one.
bool readIntAttr(hid_t attr, std::int64_t& out) {
  Type ft(H5Aget_type(attr));
  if (H5Tget_class(ft.get()) != H5T_INTEGER || !singleValue(attr)) return false;
  return H5Aread(attr, H5T_NATIVE_INT64, &out) >= 0;
}

/// Reads a scalar number attribute (integer or float); false if it is not one.
bool readNumberAttr(hid_t attr, double& out) {
  Type ft(H5Aget_type(attr));
  const H5T_class_t c = H5Tget_class(ft.get());
  if ((c != H5T_INTEGER && c != H5T_FLOAT) || !singleValue(attr)) return false;
  return H5Aread(attr, H5T_NATIVE_DOUBLE, &out) >= 0;
}

/// Dimensions of a dataset (empty on failure).
std::vector<hsize_t> dimsOf(hid_t ds) {
  Space s(H5Dget_space(ds));
  const int rank = s.ok() ? H5Sget_simple_extent_ndims(s.get()) : -1;
  if (rank < 0) return {};
  std::vector<hsize_t> d(std::size_t(rank), 0);
  if (rank > 0) H5Sget_simple_extent_dims(s.get(), d.data(), nullptr);
  return d;
}

std::string shapeText(const std::vector<hsize_t>& d) {
  std::string s = "[";
  for (std::size_t i = 0; i < d.size(); ++i) s += (i ? ", " : "") + std::to_string(d[i]);
  return s + "]";
}

/// Opens a dataset at `name`, or an invalid handle when there is no dataset there.
Dataset openDataset(hid_t file, const char* name) {
  if (H5Lexists(file, name, H5P_DEFAULT) <= 0) return Dataset();
  const hid_t obj = H5Oopen(file, name, H5P_DEFAULT);
  if (obj < 0) return Dataset();
  if (H5Iget_type(obj) != H5I_DATASET) {
    H5Oclose(obj);
    return Dataset();
  }
  return Dataset(obj);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Writer

struct Hdf5FrameWriter::Impl {
  std::filesystem::path path;
  FrameFileInfo info;
  File file;
  Dataset frames, triggers;
  std::uint64_t n = 0;
  TimeUs last_trigger = std::numeric_limits<TimeUs>::min();
  std::uint16_t max_value = 0;
};

Hdf5FrameWriter::Hdf5FrameWriter(const std::filesystem::path& file, FrameFileInfo info,
                                 Hdf5FrameWriterOptions options)
    : impl_(std::make_unique<Impl>()) {
  QuietErrors quiet;
  Impl& m = *impl_;
  m.path = file;
  m.info = std::move(info);
  if (const std::string problem = checkInfo(m.info); !problem.empty()) fail(file, problem);
  m.max_value = std::uint16_t((1u << m.info.bit_depth) - 1u);
  m.file = File(H5Fcreate(file.string().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  if (!m.file.ok()) throw Error("cannot create HDF5 file '" + file.string() + "'");
  const hid_t root = m.file.get();
  const std::int32_t width = m.info.width_px, height = m.info.height_px, bits = m.info.bit_depth;
  if (!writeNumberAttr(root, "width", H5T_STD_I32LE, H5T_NATIVE_INT32, &width) ||
      !writeNumberAttr(root, "height", H5T_STD_I32LE, H5T_NATIVE_INT32, &height) ||
      !writeNumberAttr(root, "bit_depth", H5T_STD_I32LE, H5T_NATIVE_INT32, &bits) ||
      !writeNumberAttr(root, "exposure_us", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                       &m.info.exposure_us) ||
      !writeStringAttr(root, "bayer_pattern", m.info.bayer_pattern) ||
      !writeStringAttr(root, "camera_name", m.info.camera_name)) {
    fail(file, "cannot write the attributes");
  }
  const int level = std::clamp(options.deflate_level, 0, 9);
  {
    const hsize_t dims[3] = {0, hsize_t(height), hsize_t(width)};
    const hsize_t maxdims[3] = {H5S_UNLIMITED, hsize_t(height), hsize_t(width)};
    Space space(H5Screate_simple(3, dims, maxdims));
    Plist dcpl = creationList(H5P_DATASET_CREATE);
    // Tiles: a reader of a region decompresses only the tiles it touches.
    const hsize_t rows = hsize_t(std::min(height, kFrameChunkRows));
    const hsize_t cols = hsize_t(std::min(width, kFrameChunkCols));
    H5Pset_chunk(dcpl.get(), 3, std::array<hsize_t, 3>{1, rows, cols}.data());
    if (options.shuffle) H5Pset_shuffle(dcpl.get());
    if (level > 0) H5Pset_deflate(dcpl.get(), unsigned(level));
    m.frames = Dataset(H5Dcreate2(root, "frames", H5T_STD_U16LE, space.get(), H5P_DEFAULT,
                                  dcpl.get(), H5P_DEFAULT));
  }
  {
    const hsize_t dims[1] = {0};
    const hsize_t maxdims[1] = {H5S_UNLIMITED};
    Space space(H5Screate_simple(1, dims, maxdims));
    Plist dcpl = creationList(H5P_DATASET_CREATE);
    const hsize_t chunk[1] = {1024};
    H5Pset_chunk(dcpl.get(), 1, chunk);
    if (options.shuffle) H5Pset_shuffle(dcpl.get());
    if (level > 0) H5Pset_deflate(dcpl.get(), unsigned(level));
    m.triggers = Dataset(H5Dcreate2(root, "trigger_us", H5T_STD_I64LE, space.get(), H5P_DEFAULT,
                                    dcpl.get(), H5P_DEFAULT));
  }
  if (!m.frames.ok() || !m.triggers.ok()) fail(file, "cannot create the datasets");
}

Hdf5FrameWriter::~Hdf5FrameWriter() {
  try {
    close();
  } catch (...) {
    // Errors are only reported by an explicit close().
  }
}

void Hdf5FrameWriter::write(TimeUs trigger_us, std::span<const std::uint16_t> frame) {
  Impl& m = *impl_;
  if (!m.file.ok()) fail(m.path, "write after close");
  const std::size_t w = std::size_t(m.info.width_px), h = std::size_t(m.info.height_px);
  if (frame.size() != w * h) {
    fail(m.path, fmt::format("frame {} has {} values, expected {}x{} = {}", m.n, frame.size(), w, h,
                             w * h));
  }
  if (m.n > 0 && trigger_us <= m.last_trigger) {
    fail(m.path, fmt::format("frame {}: trigger time {} us is not after the previous one ({} us)",
                             m.n, trigger_us, m.last_trigger));
  }
  const auto it =
      std::find_if(frame.begin(), frame.end(), [&](std::uint16_t v) { return v > m.max_value; });
  if (it != frame.end()) {
    const auto i = std::size_t(it - frame.begin());
    fail(m.path, fmt::format("frame {}: value {} at (x {}, y {}) does not fit {} bits", m.n, *it,
                             i % w, i / w, m.info.bit_depth));
  }
  QuietErrors quiet;
  {
    const hsize_t size[3] = {m.n + 1, h, w};
    if (H5Dset_extent(m.frames.get(), size) < 0) fail(m.path, "cannot extend /frames");
    Space fs(H5Dget_space(m.frames.get()));
    const hsize_t start[3] = {m.n, 0, 0};
    const hsize_t count[3] = {1, h, w};
    H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start, nullptr, count, nullptr);
    Space ms(H5Screate_simple(3, count, nullptr));
    if (H5Dwrite(m.frames.get(), H5T_NATIVE_UINT16, ms.get(), fs.get(), H5P_DEFAULT, frame.data()) <
        0) {
      fail(m.path, fmt::format("cannot write frame {}", m.n));
    }
  }
  {
    const hsize_t size[1] = {m.n + 1};
    if (H5Dset_extent(m.triggers.get(), size) < 0) fail(m.path, "cannot extend /trigger_us");
    Space fs(H5Dget_space(m.triggers.get()));
    const hsize_t start[1] = {m.n};
    const hsize_t count[1] = {1};
    H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start, nullptr, count, nullptr);
    Space ms(H5Screate_simple(1, count, nullptr));
    const std::int64_t t = trigger_us;
    if (H5Dwrite(m.triggers.get(), H5T_NATIVE_INT64, ms.get(), fs.get(), H5P_DEFAULT, &t) < 0) {
      fail(m.path, fmt::format("cannot write the trigger time of frame {}", m.n));
    }
  }
  m.last_trigger = trigger_us;
  ++m.n;
}

void Hdf5FrameWriter::close() {
  Impl& m = *impl_;
  if (!m.file.ok()) return;
  QuietErrors quiet;
  m.frames.reset();
  m.triggers.reset();
  if (H5Fclose(m.file.release()) < 0) fail(m.path, "cannot close the HDF5 file");
}

std::uint64_t Hdf5FrameWriter::framesWritten() const {
  return impl_->n;
}
const FrameFileInfo& Hdf5FrameWriter::info() const {
  return impl_->info;
}

// ---------------------------------------------------------------------------------------------
// Reader

struct Hdf5FrameReader::Impl {
  std::filesystem::path path;
  File file;
  Dataset frames;
  FrameFileInfo info;
  std::uint64_t n = 0;
  std::vector<TimeUs> triggers;
};

Hdf5FrameReader::Hdf5FrameReader(const std::filesystem::path& file)
    : impl_(std::make_unique<Impl>()) {
  QuietErrors quiet;
  Impl& m = *impl_;
  m.path = file;
  m.file = openForReading(file, "cannot open the HDF5 file (truncated or damaged)");
  const hid_t root = m.file.get();

  // /frames: uint16 [N, H, W].
  m.frames = openDataset(root, "/frames");
  if (!m.frames.ok()) fail(file, "no /frames dataset (not a frame file)");
  {
    Type ft(H5Dget_type(m.frames.get()));
    if (H5Tget_class(ft.get()) != H5T_INTEGER || H5Tget_size(ft.get()) > 2 ||
        H5Tget_sign(ft.get()) != H5T_SGN_NONE) {
      fail(file, "/frames does not hold unsigned 8- or 16-bit integers (expected uint16)");
    }
  }
  const auto dims = dimsOf(m.frames.get());
  if (dims.size() != 3) {
    fail(file, fmt::format("/frames has shape {}, expected [N, height, width]", shapeText(dims)));
  }
  m.n = dims[0];

  // Attributes.
  const auto intAttr = [&](const char* name, std::int64_t lo, std::int64_t hi) {
    const Attr a = openAttr(root, name);
    if (!a.ok()) fail(file, fmt::format("no attribute '{}'", name));
    std::int64_t v = 0;
    if (!readIntAttr(a.get(), v)) fail(file, fmt::format("attribute '{}' is not an integer", name));
    if (v < lo || v > hi) {
      fail(file, fmt::format("attribute '{}' = {} is out of range [{}, {}]", name, v, lo, hi));
    }
    return int(v);
  };
  m.info.width_px = intAttr("width", 1, 65535);
  m.info.height_px = intAttr("height", 1, 65535);
  m.info.bit_depth = intAttr("bit_depth", 1, 16);
  if (dims[1] != hsize_t(m.info.height_px) || dims[2] != hsize_t(m.info.width_px)) {
    fail(file, fmt::format("/frames has shape {}, but the attributes give {}x{} (width x height); "
                           "expected [N, {}, {}]",
                           shapeText(dims), m.info.width_px, m.info.height_px, m.info.height_px,
                           m.info.width_px));
  }
  if (const Attr a = openAttr(root, "bayer_pattern"); a.ok()) {
    if (!readStringAttr(a.get(), m.info.bayer_pattern) || !validPattern(m.info.bayer_pattern)) {
      fail(file, "attribute 'bayer_pattern' is not one of RGGB, BGGR, GRBG, GBRG");
    }
  }
  if (const Attr a = openAttr(root, "camera_name"); a.ok()) {
    if (!readStringAttr(a.get(), m.info.camera_name)) {
      fail(file, "attribute 'camera_name' is not a string");
    }
  }
  if (const Attr a = openAttr(root, "exposure_us"); a.ok()) {
    if (!readNumberAttr(a.get(), m.info.exposure_us)) {
      fail(file, "attribute 'exposure_us' is not a number");
    }
  }

  // /trigger_us: int64 [N], strictly increasing.
  Dataset trig = openDataset(root, "/trigger_us");
  if (!trig.ok()) fail(file, "no /trigger_us dataset");
  {
    Type ft(H5Dget_type(trig.get()));
    if (H5Tget_class(ft.get()) != H5T_INTEGER) fail(file, "/trigger_us does not hold integers");
  }
  const auto tdims = dimsOf(trig.get());
  if (tdims.size() != 1) {
    fail(file, fmt::format("/trigger_us has shape {}, expected [N]", shapeText(tdims)));
  }
  if (tdims[0] != m.n) {
    fail(file, fmt::format("/trigger_us has {} entries for {} frames", tdims[0], m.n));
  }
  m.triggers.resize(std::size_t(m.n));
  if (m.n > 0 &&
      H5Dread(trig.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, m.triggers.data()) < 0) {
    fail(file, "cannot read /trigger_us");
  }
  for (std::size_t i = 1; i < m.triggers.size(); ++i) {
    if (m.triggers[i] <= m.triggers[i - 1]) {
      fail(file, fmt::format("/trigger_us is not increasing at frame {} ({} us after {} us)", i,
                             m.triggers[i], m.triggers[i - 1]));
    }
  }
}

Hdf5FrameReader::~Hdf5FrameReader() = default;

const std::filesystem::path& Hdf5FrameReader::path() const {
  return impl_->path;
}
const FrameFileInfo& Hdf5FrameReader::info() const {
  return impl_->info;
}
std::uint64_t Hdf5FrameReader::frameCount() const {
  return impl_->n;
}
const std::vector<TimeUs>& Hdf5FrameReader::triggerTimes() const {
  return impl_->triggers;
}

void Hdf5FrameReader::readFrame(std::uint64_t index, std::span<std::uint16_t> out) const {
  readRegion(index, 0, 0, impl_->info.width_px, impl_->info.height_px, out);
}

void Hdf5FrameReader::readRegion(std::uint64_t index, int x0, int y0, int x1, int y1,
                                 std::span<std::uint16_t> out) const {
  const Impl& m = *impl_;
  if (index >= m.n) {
    fail(m.path, fmt::format("frame {} does not exist ({} frames)", index, m.n));
  }
  const auto w = hsize_t(m.info.width_px), h = hsize_t(m.info.height_px);
  if (out.size() != w * h) {
    fail(m.path, fmt::format("frame buffer of {} values for {}x{} frames", out.size(), w, h));
  }
  if (x0 < 0 || y0 < 0 || x1 > int(w) || y1 > int(h) || x0 >= x1 || y0 >= y1) {
    fail(m.path, fmt::format("region [{}, {}) x [{}, {}) is not inside a {}x{} frame", x0, x1, y0,
                             y1, w, h));
  }
  QuietErrors quiet;
  Space fs(H5Dget_space(m.frames.get()));
  const hsize_t start[3] = {index, hsize_t(y0), hsize_t(x0)};
  const hsize_t count[3] = {1, hsize_t(y1 - y0), hsize_t(x1 - x0)};
  if (H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0) {
    fail(m.path, fmt::format("cannot select a region of frame {}", index));
  }
  // The same region of the caller's whole-frame buffer.
  const hsize_t full[3] = {1, h, w};
  Space ms(H5Screate_simple(3, full, nullptr));
  const hsize_t mstart[3] = {0, hsize_t(y0), hsize_t(x0)};
  if (H5Sselect_hyperslab(ms.get(), H5S_SELECT_SET, mstart, nullptr, count, nullptr) < 0 ||
      H5Dread(m.frames.get(), H5T_NATIVE_UINT16, ms.get(), fs.get(), H5P_DEFAULT, out.data()) < 0) {
    fail(m.path, fmt::format("cannot read a region of frame {} of /frames", index));
  }
}

std::vector<std::uint16_t> Hdf5FrameReader::readFrame(std::uint64_t index) const {
  std::vector<std::uint16_t> out(std::size_t(impl_->info.width_px) *
                                 std::size_t(impl_->info.height_px));
  readFrame(index, out);
  return out;
}

std::uint64_t Hdf5FrameReader::lowerBound(TimeUs t_us) const {
  const auto& t = impl_->triggers;
  return std::uint64_t(std::lower_bound(t.begin(), t.end(), t_us) - t.begin());
}

std::optional<std::uint64_t> Hdf5FrameReader::findFrame(TimeUs trigger_us) const {
  const std::uint64_t i = lowerBound(trigger_us);
  if (i < impl_->n && impl_->triggers[std::size_t(i)] == trigger_us) return i;
  return std::nullopt;
}

std::vector<std::uint16_t> Hdf5FrameReader::readFrameAt(TimeUs trigger_us) const {
  const auto i = findFrame(trigger_us);
  if (!i) fail(impl_->path, fmt::format("no frame triggered at {} us", trigger_us));
  return readFrame(*i);
}

}  // namespace rallies::io
