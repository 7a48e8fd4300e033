// The one CSV reader (docs/formats.md "CSV"): each quirk of what spreadsheets and Python's csv
// module write, and each error naming the file, the line and the column.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lapnav/io/csv_reader.hpp"

namespace lapnav::io {
namespace {

class CsvReaderTest : public ::testing::Test {
 protected:
  std::string write(const std::string& bytes) {
    std::ofstream(path_, std::ios::binary) << bytes;
    return path_;
  }
  // Every row's fields, or the first error's message.
  std::vector<std::vector<std::string>> rows(const std::string& bytes, std::vector<std::string> columns,
                                             std::string* error = nullptr) {
    std::vector<std::vector<std::string>> out;
    auto r = CsvReader::open(write(bytes), std::move(columns));
    if (!r) {
      if (error) *error = r.error().message;
      return out;
    }
    auto st = r.value().each_row([&]() -> core::Status {
      std::vector<std::string> fields;
      for (std::size_t c = 0; c < r.value().columns(); ++c) fields.emplace_back(r.value().field(c));
      out.push_back(fields);
      return {};
    });
    if (!st && error) *error = st.error().message;
    return out;
  }
  void TearDown() override { std::filesystem::remove(path_); }
  // One file a process: ctest runs each test as a process of its own, several at once.
  const std::string path_ = ::testing::TempDir() + "csv_reader_test_" + std::to_string(::getpid()) + ".csv";
};

using Rows = std::vector<std::vector<std::string>>;

TEST_F(CsvReaderTest, LineEndsOfEitherKindGiveTheSameRows) {
  const Rows expected{{"F1", "1.5"}, {"F2", "-2"}};
  EXPECT_EQ(rows("name,x_mm\nF1,1.5\nF2,-2\n", {"name", "x_mm"}), expected);
  EXPECT_EQ(rows("name,x_mm\r\nF1,1.5\r\nF2,-2\r\n", {"name", "x_mm"}), expected);
  EXPECT_EQ(rows("name,x_mm\r\nF1,1.5\r\nF2,-2", {"name", "x_mm"}), expected);  // no final line end
}

TEST_F(CsvReaderTest, AByteOrderMarkBeforeTheHeaderIsSkipped) {
  EXPECT_EQ(rows("\xEF\xBB\xBFname,x_mm\r\nF1,1.5\r\n", {"name", "x_mm"}), (Rows{{"F1", "1.5"}}));
}

TEST_F(CsvReaderTest, SpacesAroundFieldsGoAndQuotedFieldsKeepTheirs) {
  EXPECT_EQ(rows(" name , x_mm \n  F1 ,\t1.5 \n\" a, \"\"b\"\" \" , 2\n,\n", {"name", "x_mm"}),
            (Rows{{"F1", "1.5"}, {" a, \"b\" ", "2"}, {"", ""}}));
}

TEST_F(CsvReaderTest, BlankAndCommentLinesAreSkippedButCounted) {
  std::string error;
  rows("# made by hand\nname,x_mm\n\n   \n# a note\nF1,1\nF2,x\n", {"name", "x_mm"}, &error);
  EXPECT_EQ(error, "");  // fields are text until a caller asks for a number
  auto r = CsvReader::open(write("# made by hand\nname,x_mm\n\n   \n# a note\nF1,1\nF2,x\n"), {"name", "x_mm"});
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r.value().next().value());
  EXPECT_EQ(r.value().line(), 6);
  ASSERT_TRUE(r.value().next().value());
  EXPECT_EQ(r.value().line(), 7);
  EXPECT_EQ(r.value().number(1).error().message, path_ + ":7: column 'x_mm': expected a finite number, got 'x'");
  EXPECT_FALSE(r.value().next().value());
}

TEST_F(CsvReaderTest, AWrongHeaderNamesTheColumnThatDiffers) {
  std::string error;
  rows("name,x,y_mm\n", {"name", "x_mm", "y_mm"}, &error);
  EXPECT_EQ(error, path_ + ":1: expected the header name,x_mm,y_mm: column 2 is 'x', expected 'x_mm'");
  rows("name,x_mm\n", {"name", "x_mm", "y_mm"}, &error);
  EXPECT_EQ(error, path_ + ":1: expected the header name,x_mm,y_mm: 3 columns, got 2");
  rows("", {"name"}, &error);
  EXPECT_EQ(error, path_ + ": empty, expected the header name");
  rows("# only a comment\r\n\r\n", {"name"}, &error);
  EXPECT_EQ(error, path_ + ": empty, expected the header name");
}

TEST_F(CsvReaderTest, ARowOfTheWrongLengthOrAnOpenQuoteNamesItsLine) {
  std::string error;
  rows("a,b\n1,2\n1,2,3\n", {"a", "b"}, &error);
  EXPECT_EQ(error, path_ + ":3: expected 2 columns, got 3");
  rows("a,b\n1\n", {"a", "b"}, &error);
  EXPECT_EQ(error, path_ + ":2: expected 2 columns, got 1");
  rows("a,b\n\"1,2\n", {"a", "b"}, &error);
  EXPECT_EQ(error, path_ + ":2: a quoted field is not closed where its column ends");
  rows("a,b\n\"1\"x,2\n", {"a", "b"}, &error);
  EXPECT_EQ(error, path_ + ":2: a quoted field is not closed where its column ends");
}

TEST_F(CsvReaderTest, ARowErrorLeavesTheNextRowReadable) {
  auto r = CsvReader::open(write("a,b\n1\n3,4\n"), {"a", "b"});
  ASSERT_TRUE(r);
  EXPECT_FALSE(r.value().next());
  auto more = r.value().next();
  ASSERT_TRUE(more && more.value());
  EXPECT_EQ(r.value().field(0), "3");
  EXPECT_EQ(r.value().line(), 3);
}

TEST_F(CsvReaderTest, NumbersAreWholeFiniteAndInRange) {
  auto r =
      CsvReader::open(write("t_ns,x_mm,frame\n-12,1e3,7\n1.5,nan,-1\n99999999999999999999,inf,4294967296\n 8 , 2 ,0\n"),
                      {"t_ns", "x_mm", "frame"});
  ASSERT_TRUE(r);
  CsvReader& row = r.value();
  ASSERT_TRUE(row.next().value());
  EXPECT_EQ(row.integer(0).value(), -12);
  EXPECT_EQ(row.number(1).value(), 1000.0);
  EXPECT_EQ(row.unsigned_integer(2).value(), 7u);
  ASSERT_TRUE(row.next().value());
  EXPECT_EQ(row.integer(0).error().message, path_ + ":3: column 't_ns': expected an integer, got '1.5'");
  EXPECT_EQ(row.number(1).error().message, path_ + ":3: column 'x_mm': expected a finite number, got 'nan'");
  EXPECT_EQ(row.unsigned_integer(2).error().message,
            path_ + ":3: column 'frame': expected an unsigned integer, got '-1'");
  ASSERT_TRUE(row.next().value());
  EXPECT_FALSE(row.integer(0));
  EXPECT_FALSE(row.number(1));
  EXPECT_FALSE(row.unsigned_integer(2));
  ASSERT_TRUE(row.next().value());
  EXPECT_EQ(row.integer(0).value(), 8);
  EXPECT_EQ(row.number(1).value(), 2.0);
}

TEST_F(CsvReaderTest, AFileThatCannotBeReadSaysSo) {
  auto r = CsvReader::open(::testing::TempDir() + "no-such-file.csv", {"a"});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, ::testing::TempDir() + "no-such-file.csv: cannot be read (No such file or directory)");
}

}  // namespace
}  // namespace lapnav::io
