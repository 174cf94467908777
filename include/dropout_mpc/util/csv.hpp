#pragma once
/// @file csv.hpp
/// Minimal CSV I/O: a header row of names, then rows of numbers (or of text fields). Numbers are written
/// with std::to_chars (shortest round-trip representation), so reading a file back gives the
/// same doubles bit for bit.
#include <string>
#include <vector>

namespace dmpc {

/// A numeric table read from CSV.
struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::vector<std::size_t> line_numbers;  ///< 1-based file line of each row
  /// Index of the named column; throws InputError naming the file if it is missing.
  std::size_t column(const std::string& name) const;
  bool has_column(const std::string& name) const;
};

/// Reads a numeric CSV. Throws InputError "<path>:<line>: ..." for an unreadable file, an empty
/// file, a duplicate column, a row with the wrong number of fields or a field that is not a
/// finite number (unless allow_nonfinite).
CsvTable read_csv(const std::string& path, bool allow_nonfinite = false);

/// Parses CSV text with the rules of read_csv; `origin` names it in errors.
CsvTable parse_csv(const std::string& text, const std::string& origin, bool allow_nonfinite = false);

/// A CSV read as text fields, for files with string columns (solves.csv's member and status).
struct TextCsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> line_numbers;  ///< 1-based file line of each row
  /// Index of the named column; throws InputError naming the file if it is missing.
  std::size_t column(const std::string& name) const;
  /// The field as a number / an integer; throws InputError "<path>:<line>: column 'c': ..." if it is not one.
  double number(std::size_t row, std::size_t col) const;
  long long integer(std::size_t row, std::size_t col) const;
};

/// Reads a CSV with the header and row rules of read_csv, keeping every field as text.
TextCsvTable read_text_csv(const std::string& path);
TextCsvTable parse_text_csv(const std::string& text, const std::string& origin);

/// Shortest round-trip text of a double ("nan", "inf", "-inf" for non-finite values).
std::string format_double(double v);

/// Builds CSV text in memory; write it with write_file_atomic.
class CsvWriter {
 public:
  explicit CsvWriter(const std::vector<std::string>& header);
  /// Appends a row of numbers.
  void row(const std::vector<double>& values);
  /// Appends one field (number) of the current row; call end_row() after the last field.
  CsvWriter& field(double v);
  CsvWriter& field(long long v);
  CsvWriter& field(const std::string& s);
  void end_row();
  const std::string& text() const { return text_; }

 private:
  std::string text_;
  bool first_ = true;
};

}  // namespace dmpc
