// Private to rallies_io: what the event and frame files share (opening, string attributes).
#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "hdf5_handle.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/hdf5_events.hpp"

namespace rallies::io::hdf5 {

namespace {
// libhdf5 1.10, after a read fails inside a damaged compressed chunk, keeps memory in its free
// lists that its exit-time shutdown cannot release, and prints "HDF5: infinite loop closing
// library" at exit. Every handle rallies opens is closed by its owner (tests check
// openHdf5Objects() after errors), so the shutdown has nothing to flush: skip it. This must run
// before the first HDF5 call, hence a static initialiser of this file, which every reader and
// writer links.
[[maybe_unused]] const bool kNoExitShutdown = (H5dont_atexit(), true);
}  // namespace

Plist creationList(hid_t cls) {
  Plist p(H5Pcreate(cls));
  H5Pset_obj_track_times(p.get(), false);
  return p;
}

File openForReading(const std::filesystem::path& file, const char* open_failure) {
  if (!std::filesystem::exists(file)) throw Error("cannot read '" + file.string() + "'");
  if (H5Fis_hdf5(file.string().c_str()) <= 0) throw Error(file.string() + ": not an HDF5 file");
  File f(H5Fopen(file.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!f.ok()) throw Error(file.string() + ": " + open_failure);
  return f;
}

bool writeStringAttr(hid_t obj, const char* name, const std::string& value) {
  Type t(H5Tcopy(H5T_C_S1));
  H5Tset_size(t.get(), std::max<std::size_t>(1, value.size()));
  H5Tset_strpad(t.get(), H5T_STR_NULLTERM);
  Space s(H5Screate(H5S_SCALAR));
  Attr a(H5Acreate2(obj, name, t.get(), s.get(), H5P_DEFAULT, H5P_DEFAULT));
  std::string buf = value;
  buf.resize(std::max<std::size_t>(1, value.size()), '\0');
  return a.ok() && H5Awrite(a.get(), t.get(), buf.data()) >= 0;
}

bool readStringAttr(hid_t attr, std::string& out) {
  Type ft(H5Aget_type(attr));
  if (H5Tget_class(ft.get()) != H5T_STRING) return false;
  Space s(H5Aget_space(attr));
  if (!s.ok() || H5Sget_simple_extent_npoints(s.get()) != 1) return false;
  if (H5Tis_variable_str(ft.get()) > 0) {
    Type mt(H5Tcopy(H5T_C_S1));
    H5Tset_size(mt.get(), H5T_VARIABLE);
    char* p = nullptr;
    if (H5Aread(attr, mt.get(), &p) < 0) return false;
    out = p != nullptr ? p : "";
    H5free_memory(p);
    return true;
  }
  const std::size_t n = H5Tget_size(ft.get());
  std::string buf(n, '\0');
  Type mt(H5Tcopy(H5T_C_S1));
  H5Tset_size(mt.get(), n);
  if (H5Aread(attr, mt.get(), buf.data()) < 0) return false;
  buf.resize(std::strlen(buf.c_str()));
  out = buf;
  return true;
}

}  // namespace rallies::io::hdf5

namespace rallies::io {

std::int64_t openHdf5Objects() {
  // Objects of open files (the files, datasets, groups, named types, attributes), and the
  // dataspaces, which belong to no file (the library keeps none of its own).
  hsize_t spaces = 0;
  if (H5Inmembers(H5I_DATASPACE, &spaces) < 0) spaces = 0;
  return std::int64_t(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL)) + std::int64_t(spaces);
}

}  // namespace rallies::io
