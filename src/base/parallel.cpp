#include "fibreflow/base/parallel.hpp"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"

#ifdef FIBREFLOW_HAVE_MPI
#include <mpi.h>
#endif

namespace fibreflow {
namespace {

const Ranks* the_ranks = nullptr;
constexpr long chunk = 8;
constexpr int tag_result = 1, tag_done = 2, tag_error = 3;

[[maybe_unused]] bool launched_by_mpirun() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(name)) return true;
  return false;
}

/// The items of one rank, computed by its threads; finished texts are
/// collected under one lock for the rank's main thread to take.
class RankWork {
 public:
  RankWork(std::vector<long> items, int threads, const std::function<std::string(long)>& compute)
      : items_(std::move(items)), compute_(compute) {
    const int n = std::max(1, std::min<int>(threads, static_cast<int>(items_.size())));
    running_ = n;
    try {
      for (int k = 0; k < n; ++k) workers_.emplace_back([this] { work(); });
    } catch (...) {
      // A thread the system would not start: stop and join those that did.
      stop_ = true;
      for (auto& worker : workers_) worker.join();
      throw;
    }
  }
  ~RankWork() {
    stop_ = true;
    for (auto& worker : workers_) worker.join();
  }

  /// Waits up to `timeout` for news; moves the finished items out. Returns
  /// false once every worker has ended and nothing is left.
  bool take(std::map<long, std::string>& out, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, timeout, [this] { return !ready_.empty() || running_ == 0; });
    const bool moved = !ready_.empty();
    out.merge(ready_);
    if (error_) std::rethrow_exception(error_);
    return running_ > 0 || moved;
  }

 private:
  void work() {
    for (;;) {
      if (stop_ || interrupt_signal() != 0) break;
      const std::size_t k = next_.fetch_add(1);
      if (k >= items_.size()) break;
      try {
        std::string text = compute_(items_[k]);
        const std::lock_guard lock(mutex_);
        ready_.emplace(items_[k], std::move(text));
      } catch (const Interrupted&) {
        break;  // this item is dropped; a resume computes it
      } catch (...) {
        const std::lock_guard lock(mutex_);
        if (!error_) error_ = std::current_exception();
        stop_ = true;
        break;
      }
      changed_.notify_one();
    }
    const std::lock_guard lock(mutex_);
    --running_;
    changed_.notify_one();
  }

  std::vector<long> items_;
  const std::function<std::string(long)>& compute_;
  std::atomic<std::size_t> next_{0};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<long, std::string> ready_;  // guarded by mutex_
  std::exception_ptr error_;           // guarded by mutex_
  int running_ = 0;                    // guarded by mutex_
  std::vector<std::thread> workers_;
};

}  // namespace

Ranks::Ranks(int& argc, char**& argv) {
  the_ranks = this;
#ifdef FIBREFLOW_HAVE_MPI
  if (launched_by_mpirun()) {
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    started_ = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    // The ranks sharing this machine, whatever the launcher.
    MPI_Comm node;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node);
    MPI_Comm_size(node, &local_size_);
    MPI_Comm_free(&node);
  }
#else
  (void)argc;
  (void)argv;
#endif
}

Ranks::~Ranks() {
#ifdef FIBREFLOW_HAVE_MPI
  if (started_) MPI_Finalize();
#endif
  the_ranks = nullptr;
}

const Ranks* Ranks::current() {
  return the_ranks;
}

long Ranks::broadcast(long value) const {
#ifdef FIBREFLOW_HAVE_MPI
  if (started_) MPI_Bcast(&value, 1, MPI_LONG, 0, MPI_COMM_WORLD);
#endif
  return value;
}

void Ranks::abort(int status) const {
#ifdef FIBREFLOW_HAVE_MPI
  if (started_ && size_ > 1) MPI_Abort(MPI_COMM_WORLD, status);
#endif
  std::exit(status);
}

int default_threads(const Ranks* ranks) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int local = ranks ? ranks->local_size() : 1;
  return std::max(1, cores / std::max(1, local));
}

long run_in_index_order(long first, long count, int threads, const Ranks* ranks,
                        const std::function<std::string(long)>& compute,
                        const std::function<void(long, const std::string&)>& commit) {
  const int rank = ranks ? ranks->rank() : 0;
  const int size = ranks ? ranks->size() : 1;
  std::vector<long> mine;
  for (long i = first; i < count; ++i)
    if ((i / chunk) % size == rank) mine.push_back(i);
  std::optional<RankWork> work_or_none;
  std::string start_error;
  try {
    work_or_none.emplace(std::move(mine), threads, compute);
  } catch (const std::exception& error) {
    if (size == 1) throw;
    start_error = error.what();
  }
  std::map<long, std::string> pending;
  long next = first;
  auto commit_ready = [&]() {
    for (auto it = pending.begin(); it != pending.end() && it->first == next;
         it = pending.erase(it)) {
      commit(it->first, it->second);
      ++next;
    }
  };
  if (size == 1) {
    RankWork& work = *work_or_none;
    try {
      while (work.take(pending, std::chrono::milliseconds(100))) commit_ready();
    } catch (...) {
      commit_ready();  // the items finished in order before the failing one are kept
      throw;
    }
    commit_ready();
    return next - first;
  }
#ifdef FIBREFLOW_HAVE_MPI
  if (rank != 0) {
    // Send each finished item to rank 0, then say this rank is done.
    std::string error = start_error;
    int error_status = start_error.empty() ? 0 : static_cast<int>(ExitStatus::internal_error);
    if (work_or_none) try {
        RankWork& work = *work_or_none;
        std::map<long, std::string> finished;
        for (;;) {
          const bool more = work.take(finished, std::chrono::milliseconds(20));
          for (const auto& [index, text] : finished) {
            std::string message(sizeof(long), '\0');
            std::memcpy(message.data(), &index, sizeof(long));
            message += text;
            MPI_Send(message.data(), static_cast<int>(message.size()), MPI_BYTE, 0, tag_result,
                     MPI_COMM_WORLD);
          }
          finished.clear();
          if (!more) break;
        }
      } catch (const Error& e) {
        error = e.what();
        error_status = static_cast<int>(e.status());
      } catch (const std::exception& e) {
        error = e.what();
        error_status = static_cast<int>(ExitStatus::internal_error);
      } catch (...) {
        error = "unknown error";
        error_status = static_cast<int>(ExitStatus::internal_error);
      }
    if (!error.empty()) {
      std::string message(sizeof(int), '\0');
      std::memcpy(message.data(), &error_status, sizeof(int));
      message += error;
      MPI_Send(message.data(), static_cast<int>(message.size()), MPI_BYTE, 0, tag_error,
               MPI_COMM_WORLD);
    }
    MPI_Send(nullptr, 0, MPI_BYTE, 0, tag_done, MPI_COMM_WORLD);
    return 0;
  }
  // Rank 0: its own items and the others' messages, committed in order.
  int others = size - 1;
  std::string remote_error;
  int remote_status = 0;
  bool own_done = !work_or_none;
  if (!start_error.empty()) {
    remote_error = "rank 0: " + start_error;
    remote_status = static_cast<int>(ExitStatus::internal_error);
  }
  while (others > 0 || !own_done) {
    if (!own_done) own_done = !work_or_none->take(pending, std::chrono::milliseconds(2));
    int flag = 1;
    while (flag) {
      MPI_Status status;
      MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
      if (!flag) break;
      int bytes = 0;
      MPI_Get_count(&status, MPI_BYTE, &bytes);
      std::string message(static_cast<std::size_t>(bytes), '\0');
      MPI_Recv(message.data(), bytes, MPI_BYTE, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD,
               MPI_STATUS_IGNORE);
      if (status.MPI_TAG == tag_result) {
        long index = 0;
        std::memcpy(&index, message.data(), sizeof(long));
        pending.emplace(index, message.substr(sizeof(long)));
      } else if (status.MPI_TAG == tag_error) {
        std::memcpy(&remote_status, message.data(), sizeof(int));
        if (remote_error.empty())
          remote_error = fmt::format("rank {}: {}", status.MPI_SOURCE, message.substr(sizeof(int)));
      } else {
        --others;
      }
    }
    if (remote_error.empty()) commit_ready();
    if (own_done && others > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (!remote_error.empty()) throw Error(remote_error, static_cast<ExitStatus>(remote_status));
  commit_ready();
  return next - first;
#else
  throw std::logic_error("run_in_index_order: more than one rank without MPI");
#endif
}

}  // namespace fibreflow
