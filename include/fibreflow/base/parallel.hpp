// Many independent items (a population's fibres, a sweep's points) over the
// threads of one process and the ranks of an MPI job, with results written
// by one thread of one rank in index order (docs/population.md#parallel-runs).
//
// The item's result is a function of its index alone, so what is written is
// the same whatever the thread count, the rank count or the order in which
// items finish. Nothing is shared between the items but read-only state; the
// only lock is taken to hand a finished item's text over.
#pragma once

#include <functional>
#include <string>

namespace fibreflow {

/// The MPI job this process belongs to: MPI is started only when the
/// process was launched by mpirun (OpenMPI's or a PMI launcher's
/// environment), so a plain run never touches it. One per process.
class Ranks {
 public:
  Ranks(int& argc, char**& argv);
  ~Ranks();
  Ranks(const Ranks&) = delete;
  Ranks& operator=(const Ranks&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  /// Processes of this job on this machine (for the default thread count).
  int local_size() const { return local_size_; }
  /// Rank 0's value, on every rank (a no-op on one rank).
  long broadcast(long value) const;
  /// Ends every rank of the job with `status` (after rank 0 reported an error).
  [[noreturn]] void abort(int status) const;
  /// The one job of this process (nullptr before it is made).
  static const Ranks* current();

 private:
  int rank_ = 0;
  int size_ = 1;
  int local_size_ = 1;
  bool started_ = false;
};

/// Threads to use by default: the machine's cores over the job's ranks on it.
int default_threads(const Ranks* ranks);

/// Computes items [first, count): rank 0 hands out chunks of eight items
/// as ranks (its own threads included) run short, so that a rank with
/// slower items takes fewer; each rank's items are pulled one at a time by
/// `threads` threads. `commit(i, text)` is called on rank 0's calling thread in index
/// order, as soon as every item before i is in. After SIGINT or SIGTERM no
/// new item is started; items under way finish (or are dropped if they throw
/// Interrupted), the contiguous run of finished items is committed, and the
/// function returns. An exception from `compute` stops the run and is
/// rethrown (from another rank: rank 0 rethrows it as an Error with its
/// status). Returns the number of items committed (on rank 0; 0 elsewhere).
long run_in_index_order(long first, long count, int threads, const Ranks* ranks,
                        const std::function<std::string(long)>& compute,
                        const std::function<void(long, const std::string&)>& commit);

}  // namespace fibreflow
