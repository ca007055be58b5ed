#include "core/file_io.h"

#include <cerrno>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace rttloc::core {

Result<std::string> ReadFileText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorCode::kNotFound, path.string() + ": cannot open", errno);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return MakeError(ErrorCode::kIo, path.string() + ": read failed", errno);
  return buffer.str();
}

Result<void> WriteFileText(const std::filesystem::path& path, std::string_view text) {
  const std::filesystem::path temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return MakeError(ErrorCode::kIo, temporary.string() + ": cannot create", errno);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) return MakeError(ErrorCode::kIo, temporary.string() + ": write failed", errno);
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const int saved_errno = errno;
    std::remove(temporary.c_str());
    return MakeError(ErrorCode::kIo, path.string() + ": rename failed", saved_errno);
  }
  return Ok();
}

}  // namespace rttloc::core
