// The parse-only floor of `magcal calibrate` / `magcal heading`, and the timing
// splits of calibrate's first pass. bench/pipeline.py runs it on the same file as
// the CLI:
//     bench_parse_only LOG.csv [STAGE]
// STAGE (each includes the ones before it; default log):
//   csv         the raw CsvReader: split + number() on every field;
//   log         one LogReader pass: split, std::from_chars-class number parsing,
//               the log contract's validation, Euler → quaternion when needed
//               (THE FLOOR: nothing calibrate could skip);
//   samples     + the model field through the field cache (LogSampleReader);
//   accumulate  + CalibrationAccumulator::add (calibrate's first pass, all models);
//   quality     samples + QualityAccumulator::add with an identity calibration
//               (calibrate's last pass).
// Prints "stage=S records=N cpu_s=T evaluations=E checksum=X" (the checksum keeps
// the work from being optimised away; E = model evaluations, cache misses).
#include "csv_reader.hpp"
#include "errors.hpp"
#include "log_reader.hpp"
#include "log_samples.hpp"

#include <magcal/calibration_accumulator.hpp>
#include <magcal/quality.hpp>

#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <sys/resource.h>

using namespace magcal;
using namespace magcal::cli;

static double cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_parse_only LOG.csv [csv|log|samples|accumulate|quality]\n");
    return 2;
  }
  const std::string stage = argc > 2 ? argv[2] : "log";
  try {
    double sum = 0;
    long n = 0;
    std::size_t evaluations = 0;
    const double c0 = cpu_s();
    if (stage == "csv") {
      CsvReader csv(argv[1]);
      const std::size_t k = csv.header().size();
      while (csv.next_row())
        for (std::size_t i = 0; i < k; ++i) sum += csv.number(i, "x");
      n = csv.rows();
    } else if (stage == "log") {
      LogReader log(argv[1], LogOptions());
      LogRecord r;
      while (log.next(r)) sum += r.mag_uT.x() + r.q_nb.w() + r.lat_deg;
      n = log.summary().records;
    } else if (stage == "samples" || stage == "accumulate" || stage == "quality") {
      const ModelOptions mo;
      const ReferenceField model = load_model(mo);
      LogSampleReader reader(argv[1], LogOptions(), model, mo);
      LogSample ls;
      CalibrationAccumulator<double> acc;
      const Calibration<double> identity;
      QualityAccumulator<double> qacc(identity);
      while (reader.next(ls)) {
        if (stage == "accumulate")
          acc.add(ls.sample);
        else if (stage == "quality")
          qacc.add(ls.sample);
        sum += ls.sample.field_ned_uT.x();
      }
      if (stage == "accumulate") sum += acc.mean_field_norm();
      n = reader.summary().records;
      evaluations = reader.evaluations();
    } else {
      std::fprintf(stderr, "bench_parse_only: unknown stage '%s'\n", stage.c_str());
      return 2;
    }
    std::printf("stage=%s records=%ld cpu_s=%.3f evaluations=%zu checksum=%.6g\n", stage.c_str(), n, cpu_s() - c0,
                evaluations, sum);
  } catch (const InputError& e) {
    std::fprintf(stderr, "bench_parse_only: %s\n", e.located().c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_parse_only: %s\n", e.what());
    return 1;
  }
  return 0;
}
