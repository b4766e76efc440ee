#include "fibreflow/base/files.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <system_error>

#include "fibreflow/base/errors.hpp"

namespace fibreflow {

namespace fs = std::filesystem;

LineFile::LineFile(const fs::path& path, bool append) : path_(path) {
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (append ? O_APPEND : O_TRUNC);
  fd_ = ::open(path.c_str(), flags, 0644);
  if (fd_ < 0)
    throw OutputError(
        fmt::format("{}: cannot open for writing: {}", path.string(), std::strerror(errno)));
  if (append) {
    struct stat info {};
    if (::fstat(fd_, &info) == 0) committed_ = static_cast<std::uint64_t>(info.st_size);
  }
}

LineFile::~LineFile() {
  if (fd_ < 0) return;
  try {
    flush();
  } catch (const OutputError&) {
    // Already cut back to whole lines; the error was or will be reported.
  }
  ::close(fd_);
}

void LineFile::write_line(std::string_view line) {
  buffer_.append(line);
  buffer_.push_back('\n');
}

void LineFile::flush() {
  std::size_t written = 0;
  while (written < buffer_.size()) {
    const ssize_t n = ::write(fd_, buffer_.data() + written, buffer_.size() - written);
    if (n > 0) {
      written += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    const int error = n < 0 ? errno : ENOSPC;
    // Cut back to the last whole line: a reader never sees half a row.
    const bool cut = ::ftruncate(fd_, static_cast<off_t>(committed_)) == 0;
    ::lseek(fd_, static_cast<off_t>(committed_), SEEK_SET);
    buffer_.clear();
    throw OutputError(fmt::format("{}: write failed: {}{}", path_.string(), std::strerror(error),
                                  cut ? " (the file ends at its last whole row)" : ""));
  }
  committed_ += buffer_.size();
  buffer_.clear();
}

void replace_file_atomically(const fs::path& target,
                             const std::function<void(const fs::path&)>& write) {
  // Unique per process (pid) and per call (counter): two processes, or two
  // threads, replacing one file never write the same temporary.
  static std::atomic<unsigned long> counter{0};
  const fs::path temporary =
      fmt::format("{}.tmp-{}-{}", target.string(), static_cast<long>(::getpid()), ++counter);
  auto remove_temporary = [&temporary]() {
    std::error_code ignored;
    fs::remove(temporary, ignored);
  };
  try {
    write(temporary);
  } catch (const OutputError& error) {
    remove_temporary();
    // Said of the file it was to replace, which is as it was: the
    // temporary's name and whole rows are not the user's concern.
    std::string reason = error.what();
    const std::string named = temporary.string() + ": ";
    if (reason.rfind(named, 0) == 0) reason.erase(0, named.size());
    const std::string cut = " (the file ends at its last whole row)";
    if (const auto at = reason.find(cut); at != std::string::npos) reason.erase(at, cut.size());
    throw OutputError(fmt::format("{}: not written ({}); an earlier one is left as it was",
                                  target.string(), reason));
  } catch (...) {
    remove_temporary();
    throw;
  }
  std::error_code ec;
  fs::rename(temporary, target, ec);
  if (ec) {
    remove_temporary();
    throw OutputError(fmt::format("{}: cannot replace: {}", target.string(), ec.message()));
  }
}

}  // namespace fibreflow
