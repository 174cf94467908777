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
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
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

}  // namespace

std::size_t CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  throw InputError(path + ": missing column '" + name + "'");
}

bool CsvTable::has_column(const std::string& name) const {
  for (const auto& h : header)
    if (h == name) return true;
  return false;
}

CsvTable read_csv(const std::string& path, bool allow_nonfinite) {
  return parse_csv(read_file(path), path, allow_nonfinite);
}

CsvTable parse_csv(const std::string& text, const std::string& path, bool allow_nonfinite) {
  std::istringstream in(text);
  CsvTable t;
  t.path = path;
  std::string line;
  std::size_t lineno = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;  // blank line
    if (!have_header) {
      t.header = split_fields(line);
      std::set<std::string> seen;
      for (const auto& h : t.header) {
        if (h.empty()) throw InputError(path + ":" + std::to_string(lineno) + ": empty column name in header");
        if (!seen.insert(h).second)
          throw InputError(path + ":" + std::to_string(lineno) + ": duplicate column '" + h + "'");
      }
      have_header = true;
      continue;
    }
    const auto fields = split_fields(line);
    if (fields.size() != t.header.size())
      throw InputError(path + ":" + std::to_string(lineno) + ": expected " + std::to_string(t.header.size()) +
                       " fields, got " + std::to_string(fields.size()));
    std::vector<double> row(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (!parse_double(fields[i], row[i]))
        throw InputError(path + ":" + std::to_string(lineno) + ": column '" + t.header[i] + "': '" + fields[i] +
                         "' is not a number");
      if (!allow_nonfinite && !std::isfinite(row[i]))
        throw InputError(path + ":" + std::to_string(lineno) + ": column '" + t.header[i] + "': value is not finite");
    }
    t.rows.push_back(std::move(row));
    t.line_numbers.push_back(lineno);
  }
  if (!have_header) throw InputError(path + ": empty file (expected a header row)");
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
  text_ += s;
  first_ = false;
  return *this;
}
void CsvWriter::end_row() {
  text_ += '\n';
  first_ = true;
}

}  // namespace dmpc
