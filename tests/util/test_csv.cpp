#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using test::error_of;

TEST(Csv, WriterPrintsShortestRoundTripNumbersAndReaderGetsTheSameBits) {
  CsvWriter w({"a", "b", "c"});
  const double third = 1.0 / 3.0, tiny = 5e-324, big = 1.7976931348623157e308;
  w.row({third, -0.0, 0.1});
  w.field(tiny).field(big).field(static_cast<long long>(-42)).end_row();
  w.row({NAN, INFINITY, -INFINITY});
  EXPECT_EQ(w.text(), "a,b,c\n0.3333333333333333,0,0.1\n5e-324,1.7976931348623157e+308,-42\nnan,inf,-inf\n");
  const CsvTable t = parse_csv(w.text(), "mem.csv", true);
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0][0], third);  // bit for bit, not approximately
  EXPECT_EQ(t.rows[1][0], tiny);
  EXPECT_EQ(t.rows[1][1], big);
  EXPECT_EQ(t.rows[1][2], -42.0);
  EXPECT_TRUE(std::isnan(t.rows[2][0]));
  EXPECT_EQ(t.rows[2][2], -INFINITY);
  EXPECT_EQ(t.line_numbers, (std::vector<std::size_t>{2, 3, 4}));
  EXPECT_EQ(t.column("c"), 2u);
}

TEST(Csv, BadTablesNameTheOriginLineAndColumn) {
  EXPECT_EQ(error_of([] { parse_csv("", "f.csv"); }), "f.csv: empty file (expected a header row)");
  EXPECT_EQ(error_of([] { parse_csv("a,a\n1,2\n", "f.csv"); }), "f.csv:1: duplicate column 'a'");
  EXPECT_EQ(error_of([] { parse_csv("a,,b\n", "f.csv"); }), "f.csv:1: empty column name in header");
  EXPECT_EQ(error_of([] { parse_csv("a,b\n1,2\n\n3\n", "f.csv"); }), "f.csv:4: expected 2 fields, got 1");
  EXPECT_EQ(error_of([] { parse_csv("a,b\n1,x\n", "f.csv"); }), "f.csv:2: column 'b': 'x' is not a number");
  EXPECT_EQ(error_of([] { parse_csv("a\nnan\n", "f.csv"); }), "f.csv:2: column 'a': value is not finite");
  EXPECT_EQ(error_of([] { parse_csv("a\n1\n", "f.csv").column("z"); }), "f.csv: missing column 'z'");
  // Blanks around fields and CRLF line ends are accepted.
  const CsvTable t = parse_csv(" a , b \r\n 1 , +2 \r\n", "f.csv");
  EXPECT_EQ(t.header, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t.rows[0], (std::vector<double>{1.0, 2.0}));
}

TEST(Csv, TextTableKeepsStringColumnsAndConvertsOnRequest) {
  const TextCsvTable t = parse_text_csv("step,member,cost,status\n0,nn,1.5,ok\n0,3,nan,failed\n", "solves.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0][t.column("member")], "nn");
  EXPECT_EQ(t.rows[1][t.column("status")], "failed");
  EXPECT_EQ(t.integer(1, t.column("member")), 3);
  EXPECT_EQ(t.number(0, t.column("cost")), 1.5);
  EXPECT_TRUE(std::isnan(t.number(1, t.column("cost"))));
  EXPECT_EQ(error_of([&] { t.integer(0, t.column("member")); }),
            "solves.csv:2: column 'member': 'nn' is not an integer");
  EXPECT_EQ(error_of([&] { t.integer(0, t.column("cost")); }), "solves.csv:2: column 'cost': '1.5' is not an integer");
  EXPECT_EQ(error_of([&] { t.number(0, t.column("status")); }), "solves.csv:2: column 'status': 'ok' is not a number");
  // The same header and row rules as the numeric reader.
  EXPECT_EQ(error_of([] { parse_text_csv("a,b\n1\n", "g.csv"); }), "g.csv:2: expected 2 fields, got 1");
  EXPECT_EQ(error_of([] { parse_text_csv("a,a\n", "g.csv"); }), "g.csv:1: duplicate column 'a'");
}

// A field with a comma or a quote is written quoted (RFC 4180) and read back as it was: a sweep's
// grid value [0.5,0.5] is one column of summary.csv.
TEST(Csv, FieldsWithCommasOrQuotesRoundTrip) {
  CsvWriter w({"job", "mpc.R_delta", "note"});
  w.field("a").field("[0.5,0.5]").field("say \"hi\"").end_row();
  w.field("b").field(1.5).field("").end_row();
  EXPECT_EQ(w.text(), "job,mpc.R_delta,note\na,\"[0.5,0.5]\",\"say \"\"hi\"\"\"\nb,1.5,\n");
  const TextCsvTable t = parse_text_csv(w.text(), "s.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0][1], "[0.5,0.5]");
  EXPECT_EQ(t.rows[0][2], "say \"hi\"");
  EXPECT_EQ(t.number(1, 1), 1.5);
}

}  // namespace
}  // namespace dmpc
