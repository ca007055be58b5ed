// A small strict CSV reader (RFC 4180 plus what real exports carry): a UTF-8 byte-order mark, CRLF,
// LF or CR line ends, quoted fields with "" escapes and embedded commas or line breaks. Every row
// must have as many fields as the header. Errors name the source, the line and the column.
#ifndef RTTLOC_CORE_IMPORT_CSV_H_
#define RTTLOC_CORE_IMPORT_CSV_H_

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"

namespace rttloc::core {

struct CsvRow {
  size_t line = 0;  // 1-based line of the file where the row starts
  std::vector<std::string> fields;
};

struct CsvTable {
  std::vector<std::string> header;  // the first row; names are trimmed of surrounding blanks
  std::vector<CsvRow> rows;         // the data rows; empty lines are skipped
};

// A row with fewer fields than the header is an error, or (kPadWithEmpty, for exports that drop
// trailing empty fields) read as if the missing fields were empty.
enum class CsvShortRows { kError, kPadWithEmpty };

Result<CsvTable> ParseCsv(std::string_view text, const std::string& source,
                          CsvShortRows short_rows = CsvShortRows::kError);

// A decimal number in C locale syntax ("-57.0", "1e-3", "+2"), blanks around it allowed; nullopt
// for anything else, including "nan" and "inf".
std::optional<double> ParseCsvNumber(std::string_view field);

// Reads `path` and parses it; errors name the file.
Result<CsvTable> ReadCsvFile(const std::filesystem::path& path,
                             CsvShortRows short_rows = CsvShortRows::kError);

// "file:line: what"
Error CsvLineError(const std::filesystem::path& file, size_t line, const std::string& what);
// "file:line: column N ('name'): what", N counted from 1.
Error CsvFieldError(const std::filesystem::path& file, size_t line,
                    const std::vector<std::string>& header, size_t column, const std::string& what);
// The row's field in `column` as a number (ParseCsvNumber), or an error naming the field.
Result<double> CsvNumberField(const std::filesystem::path& file, const CsvTable& table,
                              const CsvRow& row, size_t column);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_IMPORT_CSV_H_
