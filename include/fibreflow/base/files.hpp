// Files that are never seen half-written (docs/outputs.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace fibreflow {

/// A text file written in whole lines; throws OutputError on any failure.
/// Lines are buffered until flush(), which writes them with one call (or,
/// if the system writes part, goes on until all are written). If a write
/// fails the file is truncated back to its size after the last successful
/// flush, so it always ends with a whole line.
class LineFile {
 public:
  /// Creates or truncates `path`. `append`: opens an existing file at its
  /// end instead (population outputs that grow across resumes).
  explicit LineFile(const std::filesystem::path& path, bool append = false);
  ~LineFile();  // flushes what is buffered, ignoring errors
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;
  void write_line(std::string_view line);  // appends '\n'
  void flush();
  /// Bytes in the file after the last successful flush.
  std::uint64_t size() const { return committed_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::uint64_t committed_ = 0;
  std::string buffer_;
};

/// Replaces `target` with what `write` puts in the path it is given: a
/// temporary beside the target, named uniquely per process and call, then
/// renamed over the target. Readers see the old file or the new one, never
/// part of one; concurrent writers never share a temporary. On failure the
/// temporary is removed and OutputError thrown (the target is untouched).
void replace_file_atomically(const std::filesystem::path& target,
                             const std::function<void(const std::filesystem::path&)>& write);

}  // namespace fibreflow
