#pragma once
// Numeric tables in HDF5, for ground truth and labels: each table is a dataset of float64
// [rows, columns] (chunked, shuffle + deflate) with a string attribute `columns` naming the
// columns, comma-separated. Names may contain '/' to place tables in groups ("cameras/ev_a1").
#include <filesystem>
#include <string>
#include <vector>

namespace rallies::io {

struct Table {
  std::vector<std::string> columns;
  std::vector<double> values;  ///< row-major, rows() * columns.size()

  [[nodiscard]] std::size_t rows() const {
    return columns.empty() ? 0 : values.size() / columns.size();
  }
  [[nodiscard]] double at(std::size_t row, std::size_t col) const {
    return values[row * columns.size() + col];
  }
  /// Index of a column; throws Error naming the table's columns when absent.
  [[nodiscard]] std::size_t column(const std::string& name) const;
  void addRow(const std::vector<double>& row);  ///< throws Error on a wrong length
};

struct NamedTable {
  std::string name;
  Table table;
};

/// Writes the tables into a new file (replacing it). Throws Error if it cannot be written.
void writeTables(const std::filesystem::path& file, const std::vector<NamedTable>& tables);
/// Reads one table; throws Error naming the file and table when it is missing or malformed.
Table readTable(const std::filesystem::path& file, const std::string& name);
/// Names of the tables in a file (recursively through groups).
std::vector<std::string> listTables(const std::filesystem::path& file);

}  // namespace rallies::io
