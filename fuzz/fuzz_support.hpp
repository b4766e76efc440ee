// What the fuzz targets share (fuzz/README.md).
//
// InputFile: the readers under test take a path, so each execution's bytes
// go to a memfd (no disk, private to the process, so parallel jobs never
// collide), opened by its /proc/self/fd path. Without memfd, a per-process
// file in /tmp, removed at exit.
//
// install_warning_sink: warnings are collected, not printed (a write to
// stderr per execution would cost more than the parse); each must say
// something.
#pragma once

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fibreflow/base/errors.hpp"

namespace fuzzing {

[[noreturn]] inline void fatal(const char* what) {
  std::perror(what);
  std::abort();
}

class InputFile {
 public:
  explicit InputFile(const char* name) {
    fd_ = static_cast<int>(memfd_create(name, 0));
    if (fd_ >= 0) {
      path_ = "/proc/self/fd/" + std::to_string(fd_);
    } else {
      path_ = std::string("/tmp/") + name + "-" + std::to_string(getpid());
      fd_ = open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
      if (fd_ < 0) fatal("fuzz: cannot create the input file");
      unlink_ = true;
    }
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  ~InputFile() {
    close(fd_);
    if (unlink_) unlink(path_.c_str());
  }
  /// Replaces the file's contents with `size` bytes; returns its path.
  const std::string& write(const std::uint8_t* data, std::size_t size) {
    if (ftruncate(fd_, 0) != 0) fatal("fuzz: ftruncate");
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) fatal("fuzz: pwrite");
      done += static_cast<std::size_t>(n);
    }
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  bool unlink_ = false;
  std::string path_;
};

/// Once per process: warnings go to a handler that aborts on an empty one.
inline void install_warning_sink(const char* target) {
  static const bool installed = [target] {
    fibreflow::set_warning_handler([target](const std::string& message) {
      if (message.empty()) {
        std::fprintf(stderr, "%s: an empty warning\n", target);
        std::abort();
      }
    });
    return true;
  }();
  (void)installed;
}

}  // namespace fuzzing
