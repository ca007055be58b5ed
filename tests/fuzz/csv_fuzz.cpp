// CSV text (the data set importers' input): parsed strictly and with short rows padded; every field
// of a parsed table read as a number.
#include "core/import/csv.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::core;
  const std::string_view text = rttloc::fuzz::AsText(data, size);
  for (CsvShortRows mode : {CsvShortRows::kError, CsvShortRows::kPadWithEmpty}) {
    auto table = ParseCsv(text, "fuzz.csv", mode);
    if (!table) continue;
    for (const CsvRow& row : table->rows) {
      if (row.fields.size() != table->header.size()) {
        rttloc::fuzz::Fail("a row as wide as the header", std::to_string(row.line));
      }
      for (const std::string& field : row.fields) (void)ParseCsvNumber(field);
    }
  }
  return 0;
}
