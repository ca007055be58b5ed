#include "core/import/csv.h"

#include <charconv>
#include <cmath>

#include "core/file_io.h"

namespace rttloc::core {
namespace {

constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

std::string_view Trim(std::string_view text) {
  const size_t begin = text.find_first_not_of(" \t");
  if (begin == std::string_view::npos) return {};
  const size_t end = text.find_last_not_of(" \t");
  return text.substr(begin, end - begin + 1);
}

Error CsvError(const std::string& source, size_t line, size_t column, const std::string& what) {
  return MakeError(ErrorCode::kParse, source + ":" + std::to_string(line) + ": column " +
                                          std::to_string(column) + ": " + what);
}

}  // namespace

Result<CsvTable> ParseCsv(std::string_view text, const std::string& source,
                          CsvShortRows short_rows) {
  if (text.substr(0, kUtf8Bom.size()) == kUtf8Bom) text.remove_prefix(kUtf8Bom.size());
  std::vector<CsvRow> records;
  CsvRow record;
  std::string field;
  size_t line = 1;
  size_t pos = 0;
  // A record that holds nothing at all (an empty line) is skipped, not a row of one empty field.
  bool record_has_content = false;
  record.line = line;
  auto end_field = [&]() {
    record.fields.push_back(std::move(field));
    field.clear();
  };
  auto end_record = [&]() {
    if (record_has_content) {
      end_field();
      records.push_back(std::move(record));
    }
    record = CsvRow();
    field.clear();
    record_has_content = false;
  };
  // Consumes a line end at pos ("\r\n", "\n" or "\r"); false when there is none.
  auto consume_line_end = [&]() {
    if (pos >= text.size()) return false;
    if (text[pos] == '\r') {
      ++pos;
      if (pos < text.size() && text[pos] == '\n') ++pos;
    } else if (text[pos] == '\n') {
      ++pos;
    } else {
      return false;
    }
    ++line;
    return true;
  };
  while (pos < text.size()) {
    if (!record_has_content) record.line = line;
    const char c = text[pos];
    if (c == '"' && Trim(field).empty()) {
      // A quoted field: runs to the matching quote; "" is a literal quote.
      const size_t open_line = line;
      const size_t open_column = record.fields.size() + 1;
      field.clear();
      record_has_content = true;
      ++pos;
      bool closed = false;
      while (pos < text.size()) {
        if (text[pos] == '"') {
          if (pos + 1 < text.size() && text[pos + 1] == '"') {
            field.push_back('"');
            pos += 2;
            continue;
          }
          ++pos;
          closed = true;
          break;
        }
        if (text[pos] == '\r' || text[pos] == '\n') {
          const size_t before = pos;
          consume_line_end();
          field.append(text.substr(before, pos - before));
          continue;
        }
        field.push_back(text[pos++]);
      }
      if (!closed) {
        return CsvError(source, open_line, open_column,
                        "unterminated quote (the field opened here)");
      }
      while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
      if (pos < text.size() && text[pos] != ',' && text[pos] != '\r' && text[pos] != '\n') {
        std::string what = "unexpected character after a closing quote";
        if (open_line != line)
          what += " (the field opened at line " + std::to_string(open_line) + ")";
        return CsvError(source, line, open_column, what);
      }
      continue;
    }
    if (c == ',') {
      record_has_content = true;
      end_field();
      ++pos;
      continue;
    }
    if (consume_line_end()) {
      end_record();
      continue;
    }
    record_has_content = true;
    field.push_back(c);
    ++pos;
  }
  end_record();

  if (records.empty()) {
    return MakeError(ErrorCode::kParse, source + ": empty file (no header line)");
  }
  CsvTable table;
  for (const std::string& name : records.front().fields) table.header.emplace_back(Trim(name));
  for (size_t i = 1; i < records.size(); ++i) {
    CsvRow& row = records[i];
    if (short_rows == CsvShortRows::kPadWithEmpty && row.fields.size() < table.header.size()) {
      row.fields.resize(table.header.size());
    }
    if (row.fields.size() != table.header.size()) {
      return MakeError(ErrorCode::kParse, source + ":" + std::to_string(row.line) + ": " +
                                              std::to_string(row.fields.size()) + " fields, want " +
                                              std::to_string(table.header.size()) +
                                              " as in the header");
    }
    table.rows.push_back(std::move(row));
  }
  return table;
}

std::optional<double> ParseCsvNumber(std::string_view field) {
  std::string_view text = Trim(field);
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
    if (!text.empty() && text.front() == '-') return std::nullopt;
  }
  if (text.empty()) return std::nullopt;
  double value = 0.0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value, std::chars_format::general);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) return std::nullopt;
  return value;
}

Result<CsvTable> ReadCsvFile(const std::filesystem::path& path, CsvShortRows short_rows) {
  RTTLOC_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  return ParseCsv(text, path.string(), short_rows);
}

Error CsvLineError(const std::filesystem::path& file, size_t line, const std::string& what) {
  return MakeError(ErrorCode::kParse, file.string() + ":" + std::to_string(line) + ": " + what);
}

Error CsvFieldError(const std::filesystem::path& file, size_t line,
                    const std::vector<std::string>& header, size_t column,
                    const std::string& what) {
  return CsvLineError(
      file, line, "column " + std::to_string(column + 1) + " ('" + header[column] + "'): " + what);
}

Result<double> CsvNumberField(const std::filesystem::path& file, const CsvTable& table,
                              const CsvRow& row, size_t column) {
  const std::optional<double> value = ParseCsvNumber(row.fields[column]);
  if (!value) {
    return CsvFieldError(file, row.line, table.header, column,
                         "'" + row.fields[column] + "' is not a number");
  }
  return *value;
}

}  // namespace rttloc::core
