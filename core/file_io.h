// Whole-file reads and writes with errors that name the path.
#ifndef RTTLOC_CORE_FILE_IO_H_
#define RTTLOC_CORE_FILE_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "core/result.h"

namespace rttloc::core {

Result<std::string> ReadFileText(const std::filesystem::path& path);
// Writes "<path>.tmp" and renames it over `path`, so readers never see half a file.
Result<void> WriteFileText(const std::filesystem::path& path, std::string_view text);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_FILE_IO_H_
