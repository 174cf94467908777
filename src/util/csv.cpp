#include "dropout_mpc/util/csv.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

namespace dmpc {

namespace {

std::vector<std::string> split_fields(const std::string& line) {
  // RFC 4180 within a line: a field in double quotes may hold commas, and "" is one quote.
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur.push_back('"');
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur.push_back(c);
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  for (auto& f : out) {  // trim blanks
    const auto b = f.find_first_not_of(" \t");
    const auto e = f.find_last_not_of(" \t");
    f = (b == std::string::npos) ? std::string() : f.substr(b, e - b + 1);
  }
  return out;
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  const char* first = s.data();
  if (*first == '+') ++first;
  const char* last = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(first, last, v);
  return ec == std::errc() && ptr == last;
}

std::size_t column_index(const std::vector<std::string>& header, const std::string& path, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  throw InputError(path + ": missing column '" + name + "'");
}

}  // namespace

std::size_t CsvTable::column(const std::string& name) const { return column_index(header, path, name); }

bool CsvTable::has_column(const std::string& name) const {
  for (const auto& h : header)
    if (h == name) return true;
  return false;
}

namespace {

/// The one CSV reader: the header (checked), then `on_row(fields, line)` for each non-blank row
/// with the header's number of fields.
template <class OnRow>
std::vector<std::string> parse_rows(const std::string& text, const std::string& path, OnRow on_row) {
  std::istringstream in(text);
  std::vector<std::string> header;
  std::string line;
  std::size_t lineno = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;  // blank line
    if (!have_header) {
      header = split_fields(line);
      std::set<std::string> seen;
      for (const auto& h : header) {
        if (h.empty()) throw InputError(path + ":" + std::to_string(lineno) + ": empty column name in header");
        if (!seen.insert(h).second)
          throw InputError(path + ":" + std::to_string(lineno) + ": duplicate column '" + h + "'");
      }
      have_header = true;
      continue;
    }
    auto fields = split_fields(line);
    if (fields.size() != header.size())
      throw InputError(path + ":" + std::to_string(lineno) + ": expected " + std::to_string(header.size()) +
                       " fields, got " + std::to_string(fields.size()));
    on_row(header, std::move(fields), lineno);
  }
  if (!have_header) throw InputError(path + ": empty file (expected a header row)");
  return header;
}

}  // namespace

CsvTable read_csv(const std::string& path, bool allow_nonfinite) {
  return parse_csv(read_file(path), path, allow_nonfinite);
}

CsvTable parse_csv(const std::string& text, const std::string& path, bool allow_nonfinite) {
  CsvTable t;
  t.path = path;
  t.header = parse_rows(
      text, path, [&](const std::vector<std::string>& header, std::vector<std::string> fields, std::size_t lineno) {
        std::vector<double> row(fields.size());
        for (std::size_t i = 0; i < fields.size(); ++i) {
          if (!parse_double(fields[i], row[i]))
            throw InputError(path + ":" + std::to_string(lineno) + ": column '" + header[i] + "': '" + fields[i] +
                             "' is not a number");
          if (!allow_nonfinite && !std::isfinite(row[i]))
            throw InputError(path + ":" + std::to_string(lineno) + ": column '" + header[i] + "': value is not finite");
        }
        t.rows.push_back(std::move(row));
        t.line_numbers.push_back(lineno);
      });
  return t;
}

std::size_t TextCsvTable::column(const std::string& name) const { return column_index(header, path, name); }

double TextCsvTable::number(std::size_t row, std::size_t col) const {
  double v = 0.0;
  if (!parse_double(rows[row][col], v))
    throw InputError(path + ":" + std::to_string(line_numbers[row]) + ": column '" + header[col] + "': '" +
                     rows[row][col] + "' is not a number");
  return v;
}

long long TextCsvTable::integer(std::size_t row, std::size_t col) const {
  const std::string& f = rows[row][col];
  long long v = 0;
  auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
  if (f.empty() || ec != std::errc() || ptr != f.data() + f.size())
    throw InputError(path + ":" + std::to_string(line_numbers[row]) + ": column '" + header[col] + "': '" + f +
                     "' is not an integer");
  return v;
}

TextCsvTable read_text_csv(const std::string& path) { return parse_text_csv(read_file(path), path); }

TextCsvTable parse_text_csv(const std::string& text, const std::string& path) {
  TextCsvTable t;
  t.path = path;
  t.header =
      parse_rows(text, path, [&](const std::vector<std::string>&, std::vector<std::string> fields, std::size_t lineno) {
        t.rows.push_back(std::move(fields));
        t.line_numbers.push_back(lineno);
      });
  return t;
}

std::string format_double(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == 0.0) v = 0.0;  // print -0 as 0
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  (void)ec;
  return std::string(buf, ptr);
}

CsvWriter::CsvWriter(const std::vector<std::string>& header) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (i) text_ += ',';
    text_ += header[i];
  }
  text_ += '\n';
}

void CsvWriter::row(const std::vector<double>& values) {
  for (double v : values) field(v);
  end_row();
}

CsvWriter& CsvWriter::field(double v) { return field(format_double(v)); }
CsvWriter& CsvWriter::field(long long v) { return field(std::to_string(v)); }
CsvWriter& CsvWriter::field(const std::string& s) {
  if (!first_) text_ += ',';
  if (s.find_first_of(",\"") == std::string::npos) {
    text_ += s;
  } else {  // RFC 4180: quoted, its quotes doubled (a grid value [0.5,0.5], a message)
    text_ += '"';
    for (const char c : s) text_ += c == '"' ? std::string("\"\"") : std::string(1, c);
    text_ += '"';
  }
  first_ = false;
  return *this;
}
void CsvWriter::end_row() {
  text_ += '\n';
  first_ = true;
}

}  // namespace dmpc
