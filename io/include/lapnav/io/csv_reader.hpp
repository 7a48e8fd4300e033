#pragma once
// The one reader of every CSV table the unit reads (docs/formats.md "CSV"): pose streams,
// hand-eye pairs, fiducial lists, times, camera poses, a session's frame list and the frame log.
// It takes what spreadsheets and Python's csv module write: LF or CRLF line ends, a UTF-8
// byte-order mark, spaces around a field, a field in double quotes (a quote inside it written
// twice). Blank lines and lines starting with '#' are skipped. The header must name the
// expected columns in order. Every error says where and what:
//   FILE:LINE: column 'NAME': what is wrong
// or `FILE:LINE: what is wrong` for a whole row.
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "lapnav/core/result.hpp"

namespace lapnav::io {

class CsvReader {
 public:
  // Opens `path` and checks its header against `columns`.
  static core::Result<CsvReader> open(const std::string& path, std::vector<std::string> columns);

  // Reads the next data row: true, false at the end of the file, or an error naming the line
  // (a row of the wrong length, an unterminated quote).
  core::Result<bool> next();
  // Calls `on_row()`, which returns a core::Status, for each data row; stops at the first error.
  template <class OnRow>
  core::Status each_row(OnRow&& on_row) {
    while (true) {
      auto more = next();
      if (!more) return more.error();
      if (!more.value()) return {};
      if (auto st = on_row(); !st) return st;
    }
  }

  std::size_t columns() const { return names_.size(); }
  const std::string& path() const { return path_; }
  long line() const { return line_number_; }
  std::string_view field(std::size_t column) const { return fields_[column]; }
  bool empty(std::size_t column) const { return fields_[column].empty(); }

  // The field as a finite number, a signed or an unsigned integer; the error names the column
  // and quotes the field.
  core::Result<double> number(std::size_t column) const;
  core::Result<std::int64_t> integer(std::size_t column) const;
  core::Result<std::uint32_t> unsigned_integer(std::size_t column) const;

  // `FILE:LINE: column 'NAME': what` (with the field quoted after `got` when `quote_field`).
  core::Error error(std::size_t column, std::string_view what, bool quote_field = false) const;
  // `FILE:LINE: what`.
  core::Error row_error(std::string_view what) const;

 private:
  CsvReader(std::string path, std::vector<std::string> names);
  // The next line that is neither blank nor a comment, split into fields_; false at the end.
  core::Result<bool> read_fields();

  std::string path_;
  std::vector<std::string> names_;
  std::unique_ptr<std::ifstream> in_;
  std::string text_;
  std::vector<std::string> fields_;
  long line_number_ = 0;
  bool read_failed_ = false;  // reported once; then the end
};

// Every data row of the table at `path` through `parse`, which takes the reader at that row and
// returns a core::Result<T>; the first error, the reader's or parse's, stops it.
template <class T, class Parse>
core::Result<std::vector<T>> read_csv_rows(const std::string& path, std::vector<std::string> columns, Parse&& parse) {
  auto opened = CsvReader::open(path, std::move(columns));
  if (!opened) return opened.error();
  const CsvReader& row = opened.value();
  std::vector<T> rows;
  auto read = opened.value().each_row([&]() -> core::Status {
    core::Result<T> parsed = parse(row);
    if (!parsed) return parsed.error();
    rows.push_back(std::move(parsed.value()));
    return {};
  });
  if (!read) return read.error();
  return rows;
}

// Splits one CSV line (without its line end) into `fields`, trimmed and unquoted; false for an
// unterminated quote or text after a closing quote.
bool split_csv_line(std::string_view line, std::vector<std::string>& fields);

}  // namespace lapnav::io
