#include "fibreflow/base/parallel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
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
constexpr int tag_result = 1, tag_done = 2, tag_error = 3, tag_request = 4, tag_chunk = 5;

[[maybe_unused]] bool launched_by_mpirun() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(name)) return true;
  return false;
}

/// The items of one rank, computed by its threads. Items are supplied in
/// chunks as they are handed out (all at once in one process; by rank 0,
/// on request, under MPI), pulled one at a time by the threads; finished
/// texts are collected under one lock for the rank's main thread to take.
class RankWork {
 public:
  RankWork(int threads, const std::function<std::string(long)>& compute) : compute_(compute) {
    const int n = std::max(1, threads);
    threads_ = n;
    running_ = n;
    try {
      for (int k = 0; k < n; ++k) workers_.emplace_back([this] { work(); });
    } catch (...) {
      // A thread the system would not start: stop and join those that did.
      {
        const std::lock_guard lock(mutex_);
        stop_ = true;
      }
      wake_.notify_all();
      for (auto& worker : workers_) worker.join();
      throw;
    }
  }
  ~RankWork() {
    {
      const std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
  }

  int threads() const { return threads_; }
  /// Adds items [begin, end) to the queue: a range, whatever its length
  /// (a population's count does not grow the memory).
  void supply(long begin, long end) {
    if (begin >= end) return;
    {
      const std::lock_guard lock(mutex_);
      queue_.emplace_back(begin, end);
      queued_ += end - begin;
    }
    wake_.notify_all();
  }
  /// No more items will come: the threads end when the queue is empty.
  void finish_supply() {
    {
      const std::lock_guard lock(mutex_);
      supply_finished_ = true;
    }
    wake_.notify_all();
  }
  bool supply_finished() const {
    const std::lock_guard lock(mutex_);
    return supply_finished_;
  }
  /// Items waiting for a thread.
  long queued() const {
    const std::lock_guard lock(mutex_);
    return queued_;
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
      long item = 0;
      {
        std::unique_lock lock(mutex_);
        // Wait for an item, the supply's end or a stop; look at the
        // interrupt flag now and then (a signal handler cannot notify).
        while (!stop_ && queued_ == 0 && !supply_finished_ && interrupt_signal() == 0)
          wake_.wait_for(lock, std::chrono::milliseconds(50));
        if (stop_ || interrupt_signal() != 0 || queued_ == 0) break;
        std::pair<long, long>& front = queue_.front();
        item = front.first++;
        --queued_;
        if (front.first == front.second) queue_.pop_front();
      }
      try {
        std::string text = compute_(item);
        const std::lock_guard lock(mutex_);
        ready_.emplace(item, std::move(text));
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

  const std::function<std::string(long)>& compute_;
  int threads_ = 1;
  mutable std::mutex mutex_;
  std::condition_variable changed_, wake_;
  std::deque<std::pair<long, long>> queue_;  // ranges [begin, end), guarded by mutex_
  long queued_ = 0;                          // items left in them, guarded by mutex_
  bool supply_finished_ = false;             // guarded by mutex_
  bool stop_ = false;                        // guarded by mutex_
  std::map<long, std::string> ready_;        // guarded by mutex_
  std::exception_ptr error_;                 // guarded by mutex_
  int running_ = 0;                          // guarded by mutex_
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

#ifdef FIBREFLOW_HAVE_MPI
namespace {

// Results on their way to rank 0, sent without blocking: a blocking send
// waits, spinning in MPI's progress loop, until rank 0's main thread takes
// the message, and on a machine with as many busy threads as cores that
// spin took a fifth of a rank's worker's time. Each message is kept until
// its send completes; MPI delivers them in the order they were posted.
class Outgoing {
 public:
  Outgoing() = default;
  Outgoing(const Outgoing&) = delete;
  Outgoing& operator=(const Outgoing&) = delete;
  ~Outgoing() { wait_all(); }

  void send(std::string message, int tag) {
    pending_.push_back({std::move(message), MPI_REQUEST_NULL});
    Pending& last = pending_.back();
    MPI_Isend(last.message.data(), static_cast<int>(last.message.size()), MPI_BYTE, 0, tag,
              MPI_COMM_WORLD, &last.request);
  }
  /// Frees the messages whose sends have completed, oldest first.
  void collect() {
    while (!pending_.empty()) {
      int done = 0;
      MPI_Test(&pending_.front().request, &done, MPI_STATUS_IGNORE);
      if (!done) break;
      pending_.pop_front();
    }
  }
  void wait_all() {
    for (Pending& p : pending_) MPI_Wait(&p.request, MPI_STATUS_IGNORE);
    pending_.clear();
  }

 private:
  struct Pending {
    std::string message;
    MPI_Request request;
  };
  std::deque<Pending> pending_;  // a deque: elements stay where they are
};

}  // namespace
#endif

long run_in_index_order(long first, long count, int threads, const Ranks* ranks,
                        const std::function<std::string(long)>& compute,
                        const std::function<void(long, const std::string&)>& commit) {
  const int rank = ranks ? ranks->rank() : 0;
  const int size = ranks ? ranks->size() : 1;
  // Threads beyond the items would only wait.
  const int useful = static_cast<int>(std::clamp<long>(count - first, 1, std::max(1, threads)));
  std::optional<RankWork> work_or_none;
  std::string start_error;
  try {
    work_or_none.emplace(useful, compute);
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
    work.supply(first, count);
    work.finish_supply();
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
  // Dynamic distribution: rank 0 hands out chunks of `chunk` items, to its
  // own threads and to each rank that asks, as they run short; a rank asks
  // again while it still has a chunk's work queued, so that no thread
  // waits for the round trip.
  auto keep_fed = [](RankWork& work) { return work.queued() < work.threads() + chunk; };
  if (rank != 0) {
    std::string error = start_error;
    int error_status = start_error.empty() ? 0 : static_cast<int>(ExitStatus::internal_error);
    if (work_or_none) try {
        RankWork& work = *work_or_none;
        std::map<long, std::string> finished;
        Outgoing outgoing;
        bool asked = false, exhausted = false;
        for (;;) {
          if (!exhausted && !asked && keep_fed(work)) {
            if (interrupt_signal() != 0) {
              exhausted = true;
              work.finish_supply();
            } else {
              MPI_Send(nullptr, 0, MPI_BYTE, 0, tag_request, MPI_COMM_WORLD);
              asked = true;
            }
          }
          int flag = 0;
          if (asked) MPI_Iprobe(0, tag_chunk, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
          if (flag) {
            long range[2] = {0, 0};
            MPI_Recv(range, 2, MPI_LONG, 0, tag_chunk, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            asked = false;
            if (range[0] >= range[1]) {
              exhausted = true;
              work.finish_supply();
            } else {
              work.supply(range[0], range[1]);
            }
          }
          const bool more = work.take(finished, std::chrono::milliseconds(asked ? 1 : 20));
          for (const auto& [index, text] : finished) {
            std::string message(sizeof(long), '\0');
            std::memcpy(message.data(), &index, sizeof(long));
            message += text;
            outgoing.send(std::move(message), tag_result);
          }
          finished.clear();
          outgoing.collect();
          if (!more && exhausted) break;
          if (!more && !exhausted && !asked) {
            // The threads stopped (an error or an interrupt) before the
            // supply ended: say so to rank 0 by asking no more.
            break;
          }
        }
        outgoing.wait_all();
        // A request still open is answered by rank 0; take the answer so
        // that no message is left behind.
        if (asked) {
          long range[2] = {0, 0};
          MPI_Recv(range, 2, MPI_LONG, 0, tag_chunk, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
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
  // Rank 0: hands out chunks, runs its own, and commits everyone's in order.
  int others = size - 1;
  std::string remote_error;
  int remote_status = 0;
  bool own_done = !work_or_none;
  long handed = first;  // the next item not yet handed out
  auto hand_out = [&]() -> std::pair<long, long> {
    // Nothing more after an interrupt or an error: the run is ending.
    if (interrupt_signal() != 0 || !remote_error.empty() || handed >= count) return {0, 0};
    const long begin = handed;
    handed = std::min(count, handed + chunk);
    return {begin, handed};
  };
  if (!start_error.empty()) {
    remote_error = "rank 0: " + start_error;
    remote_status = static_cast<int>(ExitStatus::internal_error);
  }
  while (others > 0 || !own_done) {
    if (!own_done) {
      RankWork& work = *work_or_none;
      if (!work.supply_finished() && keep_fed(work)) {
        const auto [begin, end] = hand_out();
        if (begin < end) {
          work.supply(begin, end);
        } else {
          work.finish_supply();
        }
      }
      own_done = !work.take(pending, std::chrono::milliseconds(1));
    }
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
      if (status.MPI_TAG == tag_request) {
        const auto [begin, end] = hand_out();
        long range[2] = {begin, end};
        MPI_Send(range, 2, MPI_LONG, status.MPI_SOURCE, tag_chunk, MPI_COMM_WORLD);
      } else if (status.MPI_TAG == tag_result) {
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
