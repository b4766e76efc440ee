// libFuzzer target: the flow-field importers (fuzz/README.md).
//
// One target for both readers: they share the harness (input -> file ->
// NodalField -> GriddedFlowField -> samples) and the downstream checks. The
// first input byte selects the reader and its options, the rest is the file:
//   bit 0: 0 = read_vtk_legacy, 1 = read_csv_field
//   bit 1: (VTK) vector_name "velocity" instead of "" (first VECTORS)
//   bit 2: (VTK) mask_name "mask" instead of "solid"
// so the seeds start with '0' (VTK defaults) or '1' (CSV).
//
// The readers take a path: the bytes go to a memfd (no disk, unique per
// process, so parallel jobs do not collide) opened by its /proc/self/fd path.
// Only fibreflow::InputError may come out; anything else is a bug.
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/flow/gridded_flow.hpp"

namespace {

[[noreturn]] void fatal(const char* what) {
  std::perror(what);
  std::abort();
}

// A file holding the current input; created once per process.
class InputFile {
 public:
  InputFile() {
    fd_ = static_cast<int>(memfd_create("fibreflow-fuzz-flow", 0));
    if (fd_ >= 0) {
      path_ = "/proc/self/fd/" + std::to_string(fd_);
    } else {  // no memfd: a per-process file in /tmp
      path_ = "/tmp/fibreflow-fuzz-flow-" + std::to_string(getpid());
      fd_ = open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
      if (fd_ < 0) fatal("fuzz_flow_import: cannot create the input file");
      unlink_ = true;
    }
  }
  ~InputFile() {
    close(fd_);
    if (unlink_) unlink(path_.c_str());
  }
  const std::string& write(const std::uint8_t* data, std::size_t size) {
    if (ftruncate(fd_, 0) != 0) fatal("fuzz_flow_import: ftruncate");
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) fatal("fuzz_flow_import: pwrite");
      done += static_cast<std::size_t>(n);
    }
    return path_;
  }

 private:
  int fd_ = -1;
  bool unlink_ = false;
  std::string path_;
};

void exercise(fibreflow::NodalField field) {
  using fibreflow::Vec2;
  const double x0 = field.x.empty() ? 0.0 : field.x.front();
  const double x1 = field.x.empty() ? 1.0 : field.x.back();
  const double y0 = field.y.empty() ? 0.0 : field.y.front();
  const double y1 = field.y.empty() ? 1.0 : field.y.back();
  const fibreflow::GriddedFlowField flow(std::move(field), "fuzzed field");  // may throw InputError
  const Vec2 points[] = {
      {0.5 * x0 + 0.5 * x1, 0.5 * y0 + 0.5 * y1},  // centre
      {x0, y0},
      {x1, y1},
      {x0, y1},
      {x1, y0},                                    // corners (last cell edges)
      {0.3 * x0 + 0.7 * x1, 0.9 * y0 + 0.1 * y1},  // somewhere inside
      {x1 + 1.0, y0},
      {x0, y0 - 1.0},  // outside
  };
  for (const Vec2& p : points) {
    const Vec2 u = flow.velocity(p, 0.0);
    const fibreflow::FlowSample s = flow.sample(p, 0.0);
    const bool inside = flow.contains(p);
    (void)flow.in_fluid(p);
    if (!inside && (u != Vec2::Zero() || s.velocity != Vec2::Zero())) {
      std::fprintf(stderr, "fuzz_flow_import: nonzero velocity outside the grid\n");
      std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static InputFile file;
  const std::uint8_t selector = data[0];
  const std::string& path = file.write(data + 1, size - 1);
  try {
    if (selector & 1) {
      exercise(fibreflow::read_csv_field(path));
    } else {
      const std::string vector_name = (selector & 2) ? "velocity" : "";
      const std::string mask_name = (selector & 4) ? "mask" : "solid";
      exercise(fibreflow::read_vtk_legacy(path, vector_name, mask_name));
    }
  } catch (const fibreflow::InputError&) {
    // Rejected with a message: the expected outcome for bad input.
  }
  return 0;
}
