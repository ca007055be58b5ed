#include "core/import/csv.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rttloc::core {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(CsvTest, StripsByteOrderMarkAndReadsCrlfRows) {
  auto table = ParseCsv("\xEF\xBB\xBF,x,y\r\nAP1,-14.44,-11.03\r\nAP2,0,0\r\n", "t.csv");
  ASSERT_TRUE(table) << table.error().message;
  EXPECT_THAT(table->header, ElementsAre("", "x", "y"));
  ASSERT_EQ(table->rows.size(), 2u);
  EXPECT_THAT(table->rows[0].fields, ElementsAre("AP1", "-14.44", "-11.03"));
  EXPECT_EQ(table->rows[0].line, 2u);
  EXPECT_THAT(table->rows[1].fields, ElementsAre("AP2", "0", "0"));
  EXPECT_EQ(table->rows[1].line, 3u);
}

TEST(CsvTest, AcceptsLfAndLoneCrLineEndsAndAMissingFinalLineEnd) {
  auto table = ParseCsv("a,b\n1,2\r3,4", "t.csv");
  ASSERT_TRUE(table) << table.error().message;
  ASSERT_EQ(table->rows.size(), 2u);
  EXPECT_THAT(table->rows[0].fields, ElementsAre("1", "2"));
  EXPECT_THAT(table->rows[1].fields, ElementsAre("3", "4"));
  EXPECT_EQ(table->rows[1].line, 3u);
}

TEST(CsvTest, QuotedFieldsKeepCommasEscapedQuotesAndLineBreaks) {
  auto table = ParseCsv(
      "t,truth,note\r\n0,\"[-2.4, -14.43]\",\"say \"\"hi\"\"\"\r\n1,\"two\r\nlines\",x\r\n"
      "2,\"\",y\r\n",
      "t.csv");
  ASSERT_TRUE(table) << table.error().message;
  ASSERT_EQ(table->rows.size(), 3u);
  EXPECT_THAT(table->rows[0].fields, ElementsAre("0", "[-2.4, -14.43]", "say \"hi\""));
  EXPECT_THAT(table->rows[1].fields, ElementsAre("1", "two\r\nlines", "x"));
  EXPECT_EQ(table->rows[1].line, 3u);
  // The line break inside the quotes counts, so the next row starts on line 5.
  EXPECT_THAT(table->rows[2].fields, ElementsAre("2", "", "y"));
  EXPECT_EQ(table->rows[2].line, 5u);
}

TEST(CsvTest, SkipsEmptyLinesButKeepsEmptyFields) {
  auto table = ParseCsv("a,b\n\n,\n\r\n1,\n", "t.csv");
  ASSERT_TRUE(table) << table.error().message;
  ASSERT_EQ(table->rows.size(), 2u);
  EXPECT_THAT(table->rows[0].fields, ElementsAre("", ""));
  EXPECT_EQ(table->rows[0].line, 3u);
  EXPECT_THAT(table->rows[1].fields, ElementsAre("1", ""));
  EXPECT_EQ(table->rows[1].line, 5u);
}

TEST(CsvTest, TrimsHeaderNamesOnly) {
  auto table = ParseCsv(" a , b\n 1 ,2\n", "t.csv");
  ASSERT_TRUE(table) << table.error().message;
  EXPECT_THAT(table->header, ElementsAre("a", "b"));
  EXPECT_THAT(table->rows[0].fields, ElementsAre(" 1 ", "2"));
}

TEST(CsvTest, RejectsARowWithTheWrongNumberOfFieldsNamingItsLine) {
  auto table = ParseCsv("a,b,c\n1,2,3\n4,5\n", "walk.csv");
  ASSERT_FALSE(table);
  EXPECT_EQ(table.error().code, ErrorCode::kParse);
  EXPECT_EQ(table.error().message, "walk.csv:3: 2 fields, want 3 as in the header");
}

TEST(CsvTest, PadsShortRowsWithEmptyFieldsOnlyWhenAsked) {
  auto table = ParseCsv("a,b,c\n1,2\n4,5,6\n", "04.csv", CsvShortRows::kPadWithEmpty);
  ASSERT_TRUE(table) << table.error().ToString();
  EXPECT_THAT(table->rows[0].fields, ElementsAre("1", "2", ""));
  EXPECT_THAT(table->rows[1].fields, ElementsAre("4", "5", "6"));
  auto longer = ParseCsv("a,b\n1,2,3\n", "04.csv", CsvShortRows::kPadWithEmpty);
  ASSERT_FALSE(longer);
  EXPECT_EQ(longer.error().message, "04.csv:2: 3 fields, want 2 as in the header");
}

TEST(CsvTest, RejectsAnUnterminatedQuoteNamingWhereItOpened) {
  auto table = ParseCsv("a,b\n1,2\n3,\"[1, 2]\n4,5\n", "walk.csv");
  ASSERT_FALSE(table);
  EXPECT_EQ(table.error().message,
            "walk.csv:3: column 2: unterminated quote (the field opened here)");
}

TEST(CsvTest, RejectsTextAfterAClosingQuote) {
  auto table = ParseCsv("a,b\n\"1\"x,2\n", "walk.csv");
  ASSERT_FALSE(table);
  EXPECT_EQ(table.error().message,
            "walk.csv:2: column 1: unexpected character after a closing quote");
}

TEST(CsvTest, RejectsAnEmptyFile) {
  for (const char* text : {"", "\xEF\xBB\xBF", "\r\n\n"}) {
    auto table = ParseCsv(text, "empty.csv");
    ASSERT_FALSE(table);
    EXPECT_THAT(table.error().message, HasSubstr("empty.csv: empty file"));
  }
}

TEST(CsvTest, ParsesNumbersStrictly) {
  EXPECT_EQ(ParseCsvNumber("-57.0"), -57.0);
  EXPECT_EQ(ParseCsvNumber(" 239.876795 "), 239.876795);
  EXPECT_EQ(ParseCsvNumber("+2"), 2.0);
  EXPECT_EQ(ParseCsvNumber("1e-3"), 1e-3);
  EXPECT_EQ(ParseCsvNumber("0"), 0.0);
  EXPECT_FALSE(ParseCsvNumber(""));
  EXPECT_FALSE(ParseCsvNumber("  "));
  EXPECT_FALSE(ParseCsvNumber("abc"));
  EXPECT_FALSE(ParseCsvNumber("1.5m"));
  EXPECT_FALSE(ParseCsvNumber("1,5"));
  EXPECT_FALSE(ParseCsvNumber("nan"));
  EXPECT_FALSE(ParseCsvNumber("inf"));
  EXPECT_FALSE(ParseCsvNumber("+"));
  EXPECT_FALSE(ParseCsvNumber("+-1"));
}

}  // namespace
}  // namespace rttloc::core
