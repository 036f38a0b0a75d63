#include "rallies/io/hdf5_tables.hpp"

#include <hdf5.h>

#include <filesystem>
#include <sstream>

#include "hdf5_handle.hpp"
#include "rallies/core/error.hpp"

namespace rallies::io {

using namespace hdf5;  // NOLINT(google-build-using-namespace): private helpers of this module

std::size_t Table::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return i;
  }
  std::string list;
  for (const auto& c : columns) list += (list.empty() ? "" : ", ") + c;
  throw Error("table has no column '" + name + "' (columns: " + list + ")");
}

void Table::addRow(const std::vector<double>& row) {
  if (row.size() != columns.size()) {
    throw Error("table row has " + std::to_string(row.size()) + " values for " +
                std::to_string(columns.size()) + " columns");
  }
  values.insert(values.end(), row.begin(), row.end());
}

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) {
    if (s.find(',') != std::string::npos) throw Error("column name '" + s + "' contains a comma");
    out += (out.empty() ? "" : ",") + s;
  }
  return out;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(s);
  while (std::getline(is, cur, ',')) out.push_back(cur);
  return out;
}

void ensureGroups(hid_t file, const std::string& name) {
  std::size_t pos = 0;
  while ((pos = name.find('/', pos + 1)) != std::string::npos) {
    const std::string group = name.substr(0, pos);
    if (H5Lexists(file, group.c_str(), H5P_DEFAULT) <= 0) {
      Group g(H5Gcreate2(file, group.c_str(), H5P_DEFAULT, creationList(H5P_GROUP_CREATE).get(),
                         H5P_DEFAULT));
      if (!g.ok()) throw Error("cannot create group '" + group + "'");
    }
  }
}

herr_t collect(hid_t group, const char* name, const H5L_info_t*, void* data) {
  auto* out = static_cast<std::pair<std::vector<std::string>*, std::string>*>(data);
  H5O_info_t info;
  if (H5Oget_info_by_name2(group, name, &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return 0;
  const std::string full = out->second.empty() ? name : out->second + "/" + name;
  if (info.type == H5O_TYPE_DATASET) {
    out->first->push_back(full);
  } else if (info.type == H5O_TYPE_GROUP) {
    Group g(H5Gopen2(group, name, H5P_DEFAULT));
    std::pair<std::vector<std::string>*, std::string> sub{out->first, full};
    H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &sub);
  }
  return 0;
}

}  // namespace

void writeTables(const std::filesystem::path& path, const std::vector<NamedTable>& tables) {
  QuietErrors quiet;
  File file(H5Fcreate(path.string().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  if (!file.ok()) throw Error(path.string() + ": cannot create HDF5 file");
  for (const auto& [name, table] : tables) {
    const std::string where = path.string() + ": table '" + name + "'";
    if (table.columns.empty()) throw Error(where + " has no columns");
    if (table.values.size() % table.columns.size() != 0) throw Error(where + " is ragged");
    ensureGroups(file.get(), name);
    const hsize_t dims[2] = {hsize_t(table.rows()), hsize_t(table.columns.size())};
    Space space(H5Screate_simple(2, dims, nullptr));
    Plist dcpl = creationList(H5P_DATASET_CREATE);
    if (dims[0] > 0) {
      const hsize_t chunk[2] = {std::min<hsize_t>(dims[0], 4096), dims[1]};
      H5Pset_chunk(dcpl.get(), 2, chunk);
      H5Pset_shuffle(dcpl.get());
      H5Pset_deflate(dcpl.get(), 4);
    }
    Dataset ds(H5Dcreate2(file.get(), name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                          dcpl.get(), H5P_DEFAULT));
    if (!ds.ok()) throw Error(where + ": cannot create dataset");
    if (dims[0] > 0 && H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                                table.values.data()) < 0) {
      throw Error(where + ": write failed");
    }
    const std::string cols = join(table.columns);
    Type st(H5Tcopy(H5T_C_S1));
    H5Tset_size(st.get(), cols.size() + 1);
    Space scalar(H5Screate(H5S_SCALAR));
    Attr attr(H5Acreate2(ds.get(), "columns", st.get(), scalar.get(), H5P_DEFAULT, H5P_DEFAULT));
    if (!attr.ok() || H5Awrite(attr.get(), st.get(), cols.c_str()) < 0) {
      throw Error(where + ": cannot write the columns attribute");
    }
  }
  if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) throw Error(path.string() + ": flush failed");
}

Table readTable(const std::filesystem::path& path, const std::string& name) {
  QuietErrors quiet;
  const std::string where = path.string() + ": table '" + name + "'";
  if (!std::filesystem::is_regular_file(path))
    throw Error("cannot read '" + path.string() + "' (missing, or not a file)");
  if (H5Fis_hdf5(path.string().c_str()) <= 0) throw Error(path.string() + ": not an HDF5 file");
  File file(H5Fopen(path.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.ok()) throw Error(path.string() + ": cannot open the HDF5 file (truncated or damaged)");
  if (H5Lexists(file.get(), name.c_str(), H5P_DEFAULT) <= 0) throw Error(where + " not found");
  Dataset ds(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT));
  if (!ds.ok()) throw Error(where + " is not a dataset");
  Space space(H5Dget_space(ds.get()));
  if (H5Sget_simple_extent_ndims(space.get()) != 2) throw Error(where + " is not 2-dimensional");
  hsize_t dims[2];
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  Table t;
  Attr attr(H5Aopen(ds.get(), "columns", H5P_DEFAULT));
  if (!attr.ok()) throw Error(where + " has no 'columns' attribute");
  Type at(H5Aget_type(attr.get()));
  if (H5Tget_class(at.get()) != H5T_STRING) throw Error(where + ": 'columns' is not a string");
  std::string cols(H5Tget_size(at.get()), '\0');
  H5Aread(attr.get(), at.get(), cols.data());
  cols.resize(cols.find('\0') == std::string::npos ? cols.size() : cols.find('\0'));
  t.columns = split(cols);
  if (t.columns.size() != dims[1]) {
    throw Error(where + ": " + std::to_string(t.columns.size()) + " column names for " +
                std::to_string(dims[1]) + " columns");
  }
  t.values.resize(std::size_t(dims[0] * dims[1]));
  if (!t.values.empty() &&
      H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.values.data()) < 0) {
    throw Error(where + ": read failed");
  }
  return t;
}

std::vector<std::string> listTables(const std::filesystem::path& path) {
  QuietErrors quiet;
  if (!std::filesystem::is_regular_file(path))
    throw Error("cannot read '" + path.string() + "' (missing, or not a file)");
  if (H5Fis_hdf5(path.string().c_str()) <= 0) throw Error(path.string() + ": not an HDF5 file");
  File file(H5Fopen(path.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file.ok()) throw Error(path.string() + ": cannot open the HDF5 file (truncated or damaged)");
  std::vector<std::string> out;
  std::pair<std::vector<std::string>*, std::string> ctx{&out, ""};
  H5Literate(file.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &ctx);
  return out;
}

}  // namespace rallies::io
