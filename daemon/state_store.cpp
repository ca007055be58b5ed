#include "daemon/state_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <string_view>

#include "core/file_io.h"
#include "core/offset_state.h"
#include "daemon/posix.h"

namespace rttloc::daemon {

using core::Result;

namespace {

Result<void> WriteAll(int fd, std::string_view text, const std::string& name) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return SysError(name + ": write", errno);
    }
    if (n == 0) return SysError(name + ": write", EIO);
    done += static_cast<size_t>(n);
  }
  return core::Ok();
}

}  // namespace

Result<void> WriteFileAtomically(const std::filesystem::path& path, std::string_view text) {
  std::filesystem::path folder = path.parent_path();
  if (folder.empty()) folder = ".";
  const std::filesystem::path temporary = path.string() + ".tmp";
  const std::string temporary_name = temporary.string();
  // A stale temporary file from a crash is simply replaced (O_TRUNC).
  UniqueFd fd(
      ::open(temporary_name.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644));
  if (fd.get() < 0) return SysError(temporary_name + ": cannot create", errno);
  auto written = [&]() -> Result<void> {
    RTTLOC_RETURN_IF_ERROR(WriteAll(fd.get(), text, temporary_name));
    if (::fsync(fd.get()) != 0) return SysError(temporary_name + ": fsync", errno);
    if (fd.Close() != 0) return SysError(temporary_name + ": close", errno);
    if (::rename(temporary_name.c_str(), path.c_str()) != 0) {
      return SysError("cannot rename " + temporary_name + " to " + path.string(), errno);
    }
    return core::Ok();
  }();
  if (!written) {
    ::unlink(temporary_name.c_str());
    return written.error();
  }
  // The rename is durable only once the folder's entry is on disk.
  UniqueFd dir(::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir.get() < 0) return SysError(folder.string() + ": cannot open to fsync", errno);
  if (::fsync(dir.get()) != 0) return SysError(folder.string() + ": fsync", errno);
  return core::Ok();
}

std::string FirstDirectory(const char* directories) {
  if (directories == nullptr) return {};
  const std::string_view list(directories);
  return std::string(list.substr(0, list.find(':')));
}

std::filesystem::path OffsetStatePath(const DaemonOptions& options, const char* state_directory) {
  if (!options.state_file.empty()) return options.state_file;
  const std::string first = FirstDirectory(state_directory);
  if (first.empty()) return {};
  return std::filesystem::path(first) / "offsets.json";
}

LoadedOffsets LoadOffsetState(const std::filesystem::path& path, const std::string& site_name,
                              int64_t now_unix_s) {
  LoadedOffsets loaded;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) && !ec) {
    loaded.note = "no learned offsets yet (" + path.string() + " does not exist)";
    return loaded;
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    loaded.warning = "cannot read the learned offsets, starting without them: " + path.string() +
                     " is not a regular file";
    return loaded;
  }
  Result<std::string> text = core::ReadFileText(path);
  if (!text) {
    loaded.warning =
        "cannot read the learned offsets, starting without them: " + text.error().ToString();
    return loaded;
  }
  Result<core::OffsetState> state = core::ParseOffsetState(*text, path.string());
  if (!state) {
    const std::filesystem::path aside = path.string() + ".corrupt-" + std::to_string(now_unix_s);
    std::filesystem::rename(path, aside, ec);
    loaded.warning = "the learned offsets are corrupt (" + state.error().message + "); ";
    if (ec) {
      loaded.warning += "could not set the file aside (" + ec.message() + "), ";
    } else {
      loaded.warning += "set aside as " + aside.string() + ", ";
      loaded.set_aside = aside;
    }
    loaded.warning += "learning starts again";
    return loaded;
  }
  if (state->site_name != site_name) {
    loaded.warning = path.string() + " holds offsets learned on site '" + state->site_name +
                     "', not on '" + site_name + "': ignored (the next save replaces them)";
    return loaded;
  }
  loaded.state = std::move(*state);
  return loaded;
}

Result<void> SaveOffsetState(const std::filesystem::path& path, const core::OffsetState& state) {
  return WriteFileAtomically(path, core::OffsetStateToJson(state));
}

}  // namespace rttloc::daemon
