#include "lapnav/io/csv_reader.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace lapnav::io {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ",") + n;
  return out;
}

// A number in a quoted field may still carry spaces around it.
template <class T>
bool parse_whole(std::string_view text, T& out) {
  text = trim(text);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size();
}

}  // namespace

bool split_csv_line(std::string_view line, std::vector<std::string>& fields) {
  std::size_t n = 0;
  std::size_t i = 0;
  while (true) {
    if (n == fields.size()) fields.emplace_back();
    std::string& field = fields[n++];
    field.clear();
    while (i < line.size() && is_space(line[i])) ++i;
    if (i < line.size() && line[i] == '"') {
      for (++i;; ++i) {
        if (i == line.size()) return false;  // no closing quote
        if (line[i] != '"') {
          field += line[i];
        } else if (i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          break;
        }
      }
      ++i;
      while (i < line.size() && is_space(line[i])) ++i;
      if (i < line.size() && line[i] != ',') return false;  // text after the closing quote
    } else {
      const std::size_t comma = std::min(line.find(',', i), line.size());
      field = trim(line.substr(i, comma - i));
      i = comma;
    }
    if (i == line.size()) break;
    ++i;  // the comma
  }
  fields.resize(n);
  return true;
}

CsvReader::CsvReader(std::string path, std::vector<std::string> names)
    : path_(std::move(path)), names_(std::move(names)), in_(std::make_unique<std::ifstream>(path_, std::ios::binary)) {}

core::Result<CsvReader> CsvReader::open(const std::string& path, std::vector<std::string> columns) {
  CsvReader r(path, std::move(columns));
  if (!*r.in_) return core::invalid(path + ": cannot be read (" + std::strerror(errno) + ")");
  const std::string expected = joined(r.names_);
  auto got = r.read_fields();
  if (!got) return got.error();
  if (!got.value()) return core::invalid(path + ": empty, expected the header " + expected);
  if (r.fields_.size() != r.names_.size())
    return r.row_error("expected the header " + expected + ": " + std::to_string(r.names_.size()) + " columns, got " +
                       std::to_string(r.fields_.size()));
  for (std::size_t c = 0; c < r.names_.size(); ++c)
    if (r.fields_[c] != r.names_[c])
      return r.row_error("expected the header " + expected + ": column " + std::to_string(c + 1) + " is '" +
                         r.fields_[c] + "', expected '" + r.names_[c] + "'");
  return r;
}

core::Result<bool> CsvReader::read_fields() {
  while (std::getline(*in_, text_)) {
    ++line_number_;
    std::string_view line = text_;
    if (line_number_ == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (trim(line).empty() || trim(line).front() == '#') continue;
    if (!split_csv_line(line, fields_)) return row_error("a quoted field is not closed where its column ends");
    return true;
  }
  if (in_->bad() && !read_failed_) {
    read_failed_ = true;
    return core::invalid(path_ + ": read failed after line " + std::to_string(line_number_));
  }
  return false;
}

core::Result<bool> CsvReader::next() {
  auto got = read_fields();
  if (!got || !got.value()) return got;
  if (fields_.size() != names_.size())
    return row_error("expected " + std::to_string(names_.size()) + " columns, got " + std::to_string(fields_.size()));
  return true;
}

core::Result<double> CsvReader::number(std::size_t column) const {
  double v = 0;
  if (!parse_whole(field(column), v) || !std::isfinite(v)) return error(column, "expected a finite number", true);
  return v;
}

core::Result<std::int64_t> CsvReader::integer(std::size_t column) const {
  std::int64_t v = 0;
  if (!parse_whole(field(column), v)) return error(column, "expected an integer", true);
  return v;
}

core::Result<std::uint32_t> CsvReader::unsigned_integer(std::size_t column) const {
  std::uint32_t v = 0;
  if (!parse_whole(field(column), v)) return error(column, "expected an unsigned integer", true);
  return v;
}

core::Error CsvReader::error(std::size_t column, std::string_view what, bool quote_field) const {
  std::string m = path_ + ":" + std::to_string(line_number_) + ": column '" + names_[column] + "': ";
  m += what;
  if (quote_field) m += ", got '" + fields_[column] + "'";
  return core::invalid(std::move(m));
}

core::Error CsvReader::row_error(std::string_view what) const {
  return core::invalid(path_ + ":" + std::to_string(line_number_) + ": " + std::string(what));
}

}  // namespace lapnav::io
