#include "log_samples.hpp"

#include "errors.hpp"

#include <condition_variable>
#include <deque>
#include <exception>
#include <iostream>
#include <mutex>
#include <thread>
#include <vector>

namespace magcal::cli {

/// The second thread: runs LogReader::next() into batches, at most `depth` ahead.
struct LogSampleReader::Prefetch {
  struct Batch {
    std::vector<LogRecord> records;
    LogSummary summary;        // the reader's counters after the batch's last row
    std::exception_ptr error;  // thrown after the batch's rows (the reader stopped there)
    bool end{false};           // no batch follows
  };
  static constexpr std::size_t depth = 2;

  std::mutex m;
  std::condition_variable cv;
  std::deque<Batch> queue;
  bool stop{false};
  Batch current;
  std::size_t pos{0};
  bool have_current{false};
  LogSummary summary;  // the consumer's view
  std::thread thread;

  void run(LogReader& reader) {
    for (;;) {
      Batch b;
      b.records.reserve(reader_batch_records);
      try {
        LogRecord r;
        while (b.records.size() < reader_batch_records) {
          if (!reader.next(r)) {
            b.end = true;
            break;
          }
          b.records.push_back(r);
        }
      } catch (...) {
        b.error = std::current_exception();
        b.end = true;
      }
      b.summary = reader.summary();
      const bool end = b.end;
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return stop || queue.size() < depth; });
        if (stop) return;
        queue.push_back(std::move(b));
      }
      cv.notify_all();
      if (end) return;
    }
  }

  /// The next record, false at the end; rethrows the reader's error in its place.
  bool next(LogRecord& r) {
    for (;;) {
      if (have_current && pos < current.records.size()) {
        r = current.records[pos++];
        ++summary.records;
        return true;
      }
      if (have_current) {
        const long records = summary.records;
        summary = current.summary;
        summary.records = records;
        if (current.error) std::rethrow_exception(current.error);
        if (current.end) return false;
      }
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return !queue.empty(); });
      current = std::move(queue.front());
      queue.pop_front();
      pos = 0;
      have_current = true;
      lock.unlock();
      cv.notify_all();
    }
  }

  ~Prefetch() {
    {
      std::lock_guard<std::mutex> lock(m);
      stop = true;
    }
    cv.notify_all();
    if (thread.joinable()) thread.join();
  }
};

std::string validity_location(const std::string& file, const LogRecord& r, const ReferenceField& model) {
  const long column = !model.time_in_range(r.decimal_year) ? r.date_column : r.alt_column;
  return file + ":" + std::to_string(r.line) + (column > 0 ? ":" + std::to_string(column) : std::string()) + ": ";
}

LogSampleReader::LogSampleReader(const std::string& path, const LogOptions& log_opts, const ReferenceField& model,
                                 const ModelOptions& model_opts, bool warnings, bool reader_thread)
    : reader_(path, log_opts, warnings ? stderr_warnings() : LogWarningHandler()),
      field_(model),
      model_opts_(model_opts),
      model_(model),
      warned_(!warnings) {
  if (reader_thread) {
    prefetch_ = std::make_unique<Prefetch>();
    prefetch_->summary = reader_.summary();
    prefetch_->thread = std::thread([p = prefetch_.get(), this] { p->run(reader_); });
  }
}

LogSampleReader::~LogSampleReader() = default;

const LogSummary& LogSampleReader::summary() const {
  return prefetch_ ? prefetch_->summary : reader_.summary();
}

bool LogSampleReader::next_record(LogRecord& r) { return prefetch_ ? prefetch_->next(r) : reader_.next(r); }

void LogSampleReader::set_time_offset(double offset_s) {
  shift_ = offset_s != 0.0 ? std::make_unique<AttitudeShifter<double, LogSample>>(offset_s) : nullptr;
}

bool LogSampleReader::next(LogSample& out) {
  if (!shift_) return next_unshifted(out);
  Eigen::Quaterniond q;
  bool heading = true;
  for (;;) {
    if (shift_->pop(out, q, heading)) {
      out.record.q_nb = q;
      out.record.has_heading = heading;
      out.sample.q_nb = q;
      out.sample.has_reference_heading = heading;
      return true;
    }
    if (shift_input_done_) return false;
    LogSample in;
    if (next_unshifted(in)) {
      shift_->push(in, in.record.time_s, in.sample.q_nb, in.sample.has_reference_heading);
    } else {
      shift_->finish();
      shift_input_done_ = true;
    }
  }
}

bool LogSampleReader::next_unshifted(LogSample& out) {
  if (!next_record(out.record)) return false;
  const LogRecord& r = out.record;
  // The validity depends only on date and height: check when either changed.
  if (!have_last_ || r.decimal_year != last_year_ || r.alt_m != last_alt_) {
    if (!within_validity(model_, r.decimal_year, r.alt_m)) {  // the message is built only here
      const std::string where = validity_location(reader_.file(), r, model_);
      if (check_validity(model_, model_opts_, r.decimal_year, r.alt_m, where) && !warned_) {
        std::cerr << "magcal: warning: " << where << validity_problem(model_, r.decimal_year, r.alt_m)
                  << " (extrapolated: --allow-extrapolation)\n";
        warned_ = true;
      }
    }
    have_last_ = true;
    last_year_ = r.decimal_year;
    last_alt_ = r.alt_m;
  }
  const FieldValue* v = nullptr;
  try {
    v = &field_.evaluate(r.decimal_year, r.lat_deg, r.lon_deg, r.alt_m);
  } catch (const ReferenceFieldError& e) {
    throw InputError(reader_.file(), r.line, 0, e.what());
  }
  Sample<double>& s = out.sample;
  s.time_s = r.time_s;
  s.mag_raw_uT = r.mag_uT;
  s.q_nb = r.q_nb;
  s.field_ned_uT = v->ned_uT();
  s.has_reference_heading = r.has_heading;
  out.declination_deg = v->declination_deg;
  return true;
}

}  // namespace magcal::cli
