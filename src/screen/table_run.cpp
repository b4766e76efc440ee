#include "screen/table_run.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <sstream>

#include "fibreflow/base/errors.hpp"
#include "fibreflow/base/interrupt.hpp"
#include "fibreflow/version.hpp"

namespace fibreflow::detail {
namespace fs = std::filesystem;
namespace {

// The first input that differs between two echoes, as "[table] key: was
// A, now B" (or the key only when it is in one of them).
std::string first_difference(const nlohmann::ordered_json& was, const nlohmann::ordered_json& now,
                             const std::string& where = "") {
  if (was.is_object() && now.is_object()) {
    for (const auto& [key, value] : was.items()) {
      const std::string at = where.empty() ? key : where + "." + key;
      if (!now.contains(key)) return at + ": not given now";
      if (value.dump() != now[key].dump()) return first_difference(value, now[key], at);
    }
    for (const auto& [key, value] : now.items())
      if (!was.contains(key)) return (where.empty() ? key : where + "." + key) + ": new";
  }
  const auto shorten = [](std::string text) {
    return text.size() > 60 ? text.substr(0, 57) + "..." : text;
  };
  return fmt::format("{}: was {}, now {}", where.empty() ? "the inputs" : where,
                     shorten(was.dump()), shorten(now.dump()));
}

using Clock = std::chrono::steady_clock;

/// The whole rows of an existing table: checks the header and that row k is
/// item k; cuts off a last line without its newline. Returns the row count.
long existing_rows(const fs::path& path, const std::string& header) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const std::size_t newline = text.rfind('\n');
  const std::size_t whole = newline == std::string::npos ? 0 : newline + 1;
  if (whole < text.size() && ::truncate(path.c_str(), static_cast<off_t>(whole)) != 0)
    throw OutputError(fmt::format("{}: cannot cut off its unfinished last row", path.string()));
  if (whole == 0) return -1;  // empty (cut back to nothing): rewritten from the header
  std::istringstream lines(text.substr(0, whole));
  std::string line;
  if (!std::getline(lines, line) || line != header)
    throw InputError(fmt::format("{}: its header is not this run's: cannot resume", path.string()));
  const std::size_t fields = split_csv(header).size();
  long rows = 0;
  while (std::getline(lines, line)) {
    const std::vector<std::string> row = split_csv(line);
    if (row.size() != fields || row[0] != std::to_string(rows))
      throw InputError(fmt::format("{}:{}: expected the row of item {}: cannot resume",
                                   path.string(), rows + 2, rows));
    ++rows;
  }
  return rows;
}

}  // namespace

std::string csv_field(std::string text) {
  for (char& c : text)
    if (c == ',' || c == '\n' || c == '\r' || c == '"') c = ' ';
  return text;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma == std::string::npos ? comma : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

std::vector<std::vector<std::string>> read_table_rows(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw OutputError(fmt::format("{}: cannot read", path.string()));
  std::vector<std::vector<std::string>> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line))
    if (!line.empty()) rows.push_back(split_csv(line));
  return rows;
}

TableRun::TableRun(const fs::path& folder, std::string table_name, std::string header, long count,
                   nlohmann::ordered_json inputs, const std::string& command, bool resume,
                   const Ranks* ranks, int threads)
    : folder_(folder),
      table_name_(std::move(table_name)),
      header_(std::move(header)),
      count_(count),
      ranks_(ranks),
      root_(!ranks || ranks->is_root()),
      rank_count_(ranks ? ranks->size() : 1),
      threads_(threads > 0 ? threads : default_threads(ranks)),
      started_(Clock::now()) {
  // Rank 0 claims and finds where to start; the others learn it (a
  // negative value: rank 0 stopped with that status).
  if (root_) {
    try {
      claim_.emplace(folder, resume, fmt::format("use --resume to continue its {}", command));
      const fs::path summary_path = folder / "summary.json";
      std::error_code ec;
      if (resume && fs::exists(summary_path, ec)) {
        // Only this command's own run is resumed: a run's, a sweep's or a
        // population's folder is not another command's to continue.
        std::ifstream in(summary_path, std::ios::binary);
        const auto previous = nlohmann::ordered_json::parse(in, nullptr, false);
        const std::string theirs =
            previous.is_object() ? previous.value("command", std::string("run")) : std::string();
        if (previous.is_discarded() || !previous.is_object())
          throw InputError(fmt::format("{}: unreadable: cannot resume", summary_path.string()));
        if (theirs != command)
          throw InputError(fmt::format(
              "{}: the folder holds the output of fibreflow {}, not of a {}: cannot resume it "
              "as one; write to another folder",
              folder.string(), theirs, command));
      } else if (resume) {
        // No summary: only a folder this command claimed and left before
        // writing anything (its lock file alone) may be resumed.
        for (const fs::directory_entry& entry : fs::directory_iterator(folder, ec))
          if (entry.path().filename() != ".fibreflow.lock")
            throw InputError(fmt::format(
                "{}: the folder holds no {} summary (summary.json) but other files ({}): cannot "
                "resume it; write to another folder",
                folder.string(), command, entry.path().filename().string()));
      }
      if (resume && fs::exists(table_path())) {
        std::ifstream in(summary_path, std::ios::binary);
        const auto previous = nlohmann::ordered_json::parse(in, nullptr, false);
        if (previous.is_discarded() || !previous.contains("inputs"))
          throw InputError(
              fmt::format("{}: missing or unreadable: cannot resume", summary_path.string()));
        // Compared as written: the summary holds the inputs as dumped.
        const nlohmann::ordered_json now = nlohmann::ordered_json::parse(inputs.dump());
        if (previous["inputs"].dump() != now.dump())
          throw InputError(fmt::format(
              "{}: the {} in this folder was run from other inputs ({}): resume it with the same "
              "case file, or write to another folder",
              folder.string(), command, first_difference(previous["inputs"], now)));
        const long rows = existing_rows(table_path(), header_);
        first_ = std::min(std::max(rows, 0L), count_);
      }
    } catch (const Error& error) {
      if (ranks_) ranks_->broadcast(-static_cast<long>(error.status()));
      throw;
    } catch (...) {
      if (ranks_) ranks_->broadcast(-static_cast<long>(ExitStatus::internal_error));
      throw;
    }
    if (ranks_) ranks_->broadcast(first_);
  } else {
    first_ = ranks_->broadcast(0);
    if (first_ < 0)
      throw Error("stopped: rank 0 reported an error", static_cast<ExitStatus>(-first_));
  }
  done_ = first_;
  summary_["tool"] = "fibreflow";
  summary_["version"] = std::string(version);
  summary_["command"] = command;
  summary_["status"] = "running";
  summary_["finished"] = false;
  summary_["inputs"] = std::move(inputs);
  summary_["threads"] = threads_;
  summary_["ranks"] = rank_count_;
  summary_["items"] = count_;
  summary_["resumed_from"] = first_;
}

void TableRun::check_kept_rows(
    const std::function<std::string(long, const std::vector<std::string>&)>& check) const {
  if (!root_ || first_ == 0) return;
  std::ifstream in(table_path(), std::ios::binary);
  std::string line;
  std::getline(in, line);  // the header, checked when the run was claimed
  for (long index = 0; index < first_ && std::getline(in, line); ++index) {
    const std::string problem = check(index, split_csv(line));
    if (!problem.empty())
      throw InputError(fmt::format(
          "{}:{}: {}: cannot resume (a row edited, or not this run's); remove the rows from "
          "this one on, or write to another folder",
          table_path().string(), index + 2, problem));
  }
}

void TableRun::abandon() {
  std::error_code ec;
  if (claim_ && first_ == 0 && !fs::exists(table_path(), ec)) claim_->abandon();
}

void TableRun::write_summary(const std::string& status) {
  summary_["status"] = status;
  summary_["finished"] = status != "running";
  summary_["items_done"] = done_;
  write_json_atomically(folder_ / "summary.json", summary_);
}

void TableRun::start() {
  if (!root_) return;
  write_summary("running");
  const bool append = first_ > 0;  // else (new, or found empty) from the header
  table_.emplace(table_path(), append);
  if (!append) {
    table_->write_line(header_);
    table_->flush();
  }
}

long TableRun::run(const std::function<std::string(long)>& compute, const std::string& what,
                   const std::function<void(long, long)>& progress) {
  auto last_progress = Clock::now();
  long committed = 0;
  try {
    committed = run_in_index_order(
        first_, count_, threads_, ranks_, compute, [&](long, const std::string& row) {
          table_->write_line(row);
          table_->flush();
          ++done_;
          const auto now = Clock::now();
          if (progress && std::chrono::duration<double>(now - last_progress).count() >= 1.0) {
            last_progress = now;
            progress(done_, count_);
          }
        });
  } catch (const std::exception& error) {
    fail(error.what());
    throw;
  }
  const double wall = std::chrono::duration<double>(Clock::now() - started_).count();
  summary_["run_now"] = committed;
  summary_["wall_time_s"] = wall;
  summary_["items_per_second"] = wall > 0 ? static_cast<double>(committed) / wall : 0.0;
  if (root_ && done_ < count_) {
    const int signal_number = interrupt_signal() ? interrupt_signal() : SIGTERM;
    summary_["interrupted"] = {{"signal", signal_number == SIGINT ? "SIGINT" : "SIGTERM"},
                               {"items_done", done_}};
    write_summary("interrupted");
    throw Interrupted(signal_number,
                      fmt::format("after {} of {} {} ({} holds them; --resume runs the rest)",
                                  done_, count_, what, table_name_));
  }
  if (!root_ && interrupt_signal() != 0)
    throw Interrupted(interrupt_signal(), std::string("on a rank that writes nothing"));
  if (table_) table_->flush();
  return committed;
}

void TableRun::complete(const std::string& status) {
  if (root_) write_summary(status);
}

void TableRun::fail(const std::string& reason) {
  if (!root_) return;
  summary_["failure"] = {{"reason", reason}};
  try {
    write_summary("failed");
  } catch (const OutputError&) {
    // A full disk: the essentials in place, inputs included, so that a
    // --resume can still check them.
    overwrite_json_in_place(folder_ / "summary.json", {{"status", "failed"},
                                                       {"finished", true},
                                                       {"inputs", summary_["inputs"]},
                                                       {"items_done", done_},
                                                       {"failure", {{"reason", reason}}}});
  }
}

}  // namespace fibreflow::detail
