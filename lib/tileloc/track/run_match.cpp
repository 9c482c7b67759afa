#include "tileloc/track/run_match.hpp"

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "tileloc/core/errors.hpp"
#include "tileloc/match/record.hpp"
#include "tileloc/track/tracker.hpp"

namespace tileloc {

namespace {

std::optional<Pose2> record_prior(const Json& rec, const Where& w) {
  if (!rec.contains("prior")) return std::nullopt;
  return Pose2{require_number(rec, "prior.x", w), require_number(rec, "prior.y", w),
               require_number(rec, "prior.theta", w)};
}

struct Job {
  Json rec;
  Where where;
  long index = 0;
  std::optional<Pose2> prior;
  std::exception_ptr error;
  MatchResult result;
  bool done = false;
};

// Reads the next record into j; false at the end of the input. A record without a prior is an
// input error unless the tracker supplies one.
bool read_job(RecordReader& in, Job& j, long& index, bool tracking) {
  if (!in.next(j.rec)) return false;
  j.where = in.where();
  j.index = index++;
  j.prior = record_prior(j.rec, j.where);
  if (!j.prior && !tracking)
    throw InputError(j.where.file, j.where.line, "prior",
                     "missing (frames without a prior need tracking mode: --odom and --start)");
  return true;
}

class Emitter {
 public:
  Emitter(RecordWriter& out, InvalidRecords& invalid, RunMatchStats& stats)
      : out_(out), invalid_(invalid), stats_(stats) {}
  void emit(const Job& j) {
    if (j.error) {
      invalid_.skip(j.error);
      return;
    }
    out_.write(j.rec);
    ++stats_.matched;
    stats_.failed += !j.result.ok;
  }

 private:
  RecordWriter& out_;
  InvalidRecords& invalid_;
  RunMatchStats& stats_;
};

// One record at a time: tracking mode (the next prior depends on this match), or one thread.
void run_sequential(RecordReader& in, const FrameMatcher& matcher, const RunMatchOptions& opt, Emitter& emit,
                    InvalidRecords& invalid, RunMatchStats& stats) {
  std::optional<PoseTracker> tracker;
  if (opt.tracking) {
    const TrackingOptions& t = *opt.tracking;
    tracker.emplace(t.odometry, t.start, std::nullopt, t.noise, t.start_cov);
    tracker->set_gate_reset(t.gate_reset, t.gate_reset_time);
  }
  FrameWorkspace ws;
  long index = 0;
  for (;;) {
    Job j;
    try {
      if (!read_job(in, j, index, tracker.has_value())) break;
    } catch (const InputError&) {
      invalid.skip(std::current_exception());
      continue;
    }
    try {
      if (!tracker) {
        j.result = matcher.match(j.rec, j.where, j.index, *j.prior, std::nullopt, ws);
      } else {
        const double t = require_number(j.rec, "t", j.where);
        std::optional<std::array<double, 9>> prior_cov;
        if (!j.prior) {
          j.prior = tracker->prior_at(t, j.where.file + ":" + std::to_string(j.where.line) + ": t");
          std::array<double, 9> cov;
          Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(cov.data()) = tracker->prior_cov();
          prior_cov = cov;
        }
        j.result = matcher.match(j.rec, j.where, j.index, *j.prior, prior_cov, ws);
        if (j.result.ok) {
          const CredibilityResult c = assess_match(view_of(j.result), opt.tracking->cred);
          const bool ok = match_trusted(c);
          const std::array<double, 9> r = measurement_covariance(c);
          tracker->update(t, j.result.pose, ok, Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data()),
                          c.prior_gated);
          stats.trusted += ok;
        }
      }
    } catch (...) {
      j.error = std::current_exception();
    }
    emit.emit(j);
  }
  if (tracker) stats.gate_resets = tracker->gate_resets();
}

// Independent frames on a pool of workers. This thread reads; a writer thread emits the records in
// input order as soon as the oldest one is done, so a record leaves within one frame's work of the
// frames before it. At most `window` records are in flight (read and not yet written).
class ParallelRun {
 public:
  ParallelRun(const FrameMatcher& matcher, int threads, Emitter& emit)
      : matcher_(matcher), threads_(threads), window_(static_cast<size_t>(threads) * 2), emit_(emit) {}

  void run(RecordReader& in, InvalidRecords& invalid) {
    std::vector<std::thread> workers;
    std::vector<FrameWorkspace> ws(static_cast<size_t>(threads_));
    for (int t = 0; t < threads_; ++t) workers.emplace_back([this, &ws, t] { work(ws[static_cast<size_t>(t)]); });
    std::thread writer([this] { write(); });
    std::exception_ptr read_error;
    try {
      read(in, invalid);
    } catch (...) {
      read_error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      reading_done_ = true;
      if (read_error) abort_ = true;
    }
    cv_.notify_all();
    writer.join();
    for (auto& w : workers) w.join();
    if (read_error) std::rethrow_exception(read_error);
    if (write_error_) std::rethrow_exception(write_error_);
  }

 private:
  void read(RecordReader& in, InvalidRecords& invalid) {
    long index = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [this] { return abort_ || jobs_.size() < window_; });
        if (abort_) return;
      }
      Job j;
      try {
        if (!read_job(in, j, index, false)) return;
      } catch (const InputError&) {
        invalid.skip(std::current_exception());  // rethrows unless skipping
        continue;
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        jobs_.push_back(std::move(j));  // a deque keeps references to the other jobs valid
      }
      cv_.notify_all();
    }
  }

  void work(FrameWorkspace& ws) {
    for (;;) {
      Job* j = nullptr;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [this] { return abort_ || started_ < jobs_.size() || (reading_done_ && started_ == jobs_.size()); });
        if (abort_ || started_ == jobs_.size()) return;
        j = &jobs_[started_++];
      }
      try {
        j->result = matcher_.match(j->rec, j->where, j->index, *j->prior, std::nullopt, ws);
      } catch (...) {
        j->error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        j->done = true;
      }
      cv_.notify_all();
    }
  }

  void write() {
    for (;;) {
      Job j;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [this] { return abort_ || (!jobs_.empty() && jobs_.front().done) || (reading_done_ && jobs_.empty()); });
        if (abort_ || jobs_.empty()) return;
        j = std::move(jobs_.front());
        jobs_.pop_front();
        --started_;
      }
      cv_.notify_all();
      try {
        emit_.emit(j);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu_);
        write_error_ = std::current_exception();
        abort_ = true;
      }
      if (write_error_) {
        cv_.notify_all();
        return;
      }
    }
  }

  const FrameMatcher& matcher_;
  const int threads_;
  const size_t window_;
  Emitter& emit_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;  // read, in input order; the first started_ of them handed to a worker
  size_t started_ = 0;
  bool reading_done_ = false, abort_ = false;
  std::exception_ptr write_error_;
};

}  // namespace

RunMatchStats run_match(RecordReader& in, RecordWriter& out, const RunMatchOptions& opt) {
  const FrameMatcher matcher(opt.frame, in.base_dir());
  RunMatchStats stats;
  InvalidRecords invalid(opt.input.skip_invalid);
  Emitter emit(out, invalid, stats);
  if (opt.tracking || opt.threads <= 1) {
    run_sequential(in, matcher, opt, emit, invalid, stats);
  } else {
    ParallelRun(matcher, opt.threads, emit).run(in, invalid);
  }
  stats.skipped = invalid.count();
  invalid.report();
  return stats;
}

}  // namespace tileloc
