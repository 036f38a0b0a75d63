#pragma once
// Private to rallies_io: RAII owners of HDF5 identifiers, and a guard that keeps HDF5 from
// printing its error stack (our errors say what went wrong).
#include <hdf5.h>

#include <filesystem>
#include <string>

namespace rallies::io::hdf5 {

/// Owns an HDF5 identifier.
template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = -1;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }
  void reset() {
    if (id_ >= 0) Close(id_);
    id_ = -1;
  }
  [[nodiscard]] hid_t get() const { return id_; }
  /// Gives up ownership.
  hid_t release() {
    const hid_t id = id_;
    id_ = -1;
    return id;
  }
  [[nodiscard]] bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
};
using File = Handle<H5Fclose>;
using Group = Handle<H5Gclose>;
using Dataset = Handle<H5Dclose>;
using Space = Handle<H5Sclose>;
using Type = Handle<H5Tclose>;
using Plist = Handle<H5Pclose>;
using Attr = Handle<H5Aclose>;

/// Keeps HDF5 from printing its error stack; our errors say what went wrong.
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

/// An object creation property list of class `cls` (H5P_DATASET_CREATE, H5P_GROUP_CREATE)
/// without modification times, so that the same content always gives the same bytes.
Plist creationList(hid_t cls);
/// Opens an HDF5 file read-only; throws an Error when it is missing ("cannot read 'FILE'"), not
/// HDF5 ("FILE: not an HDF5 file") or cannot be opened ("FILE: " + open_failure). Call it under a
/// QuietErrors.
File openForReading(const std::filesystem::path& file, const char* open_failure);
/// Writes a scalar fixed-length string attribute `name` on `obj`; false on failure.
bool writeStringAttr(hid_t obj, const char* name, const std::string& value);
/// Reads a scalar string attribute (fixed or variable length); false if it is not one.
bool readStringAttr(hid_t attr, std::string& out);

}  // namespace rallies::io::hdf5
