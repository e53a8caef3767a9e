#pragma once
/// @file time_offset.hpp
/// @brief The time offset between the magnetometer stream and the reference
/// attitude stream of a log: estimating it from the data (TimeOffsetAccumulator,
/// estimate_time_offset) and applying it by re-pairing each magnetometer reading
/// with the attitude interpolated at its shifted time (AttitudeShifter).
///
/// Design notes (how it works, defaults and their reasons): docs/design/time_offset.md.

#include "magcal/calibration.hpp"
#include "magcal/frames.hpp"
#include "magcal/lsq_solver.hpp"
#include "magcal/precompiled.hpp"
#include "magcal/sample.hpp"
#include "magcal/small_dense.hpp"
#include "magcal/status.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <deque>
#include <string>
#include <utility>

namespace magcal {

/// Options of the time-offset estimate and of the re-pairing.
template <class Scalar> struct TimeOffsetOptions {
  /// Longest interval (s) between consecutive samples that a central difference
  /// or an interpolation may span; longer ones are gaps. The central difference
  /// over ±Δt scales the rate of a rotation at ω by sinc(ωΔt): 0.966 at
  /// ω = 3 rad/s and Δt = 0.15 s (a 3 % bias of δ), 0.999 at 50 Hz.
  Scalar max_interval_s{Scalar(0.15)};
  /// Half-span (s) of the central difference for ḣ: the nearest samples at least
  /// this long before and after each sample. The rate noise of a noisy reference
  /// attitude falls as 1/span and dilutes δ by noise²/(rate² + noise²): with 1° of
  /// white heading noise at 50 Hz the neighbour difference (±0.02 s) loses 20 % of
  /// δ, ±0.06 s 3 %; the span's own sinc(ωΔ) bias is 0.4 % at ω = 3 rad/s and
  /// Δ = 0.05 s. At most window_capacity − 1 samples are spanned (above 600 Hz the
  /// span is shorter).
  Scalar half_span_s{Scalar(0.05)};
  /// Block length (s) for the correlated-noise standard error. 4 s spans a few
  /// gait cycles; on the Inria recordings σ grows from 1 s to 4 s blocks and
  /// then stays within its own scatter.
  Scalar block_s{Scalar(4)};
  /// Fewest blocks for a standard error (8 blocks: the σ estimate has 7 degrees
  /// of freedom, about ±27 %); fewer: not determined.
  long min_blocks{8};
  /// Largest standard error (s) for which the offset counts as determined:
  /// 10 ms resolves the Nexus 5's 27 ms lag at about 3σ; above it, applying the
  /// estimate may add as much error as it removes.
  Scalar max_stddev_s{Scalar(0.01)};
  /// Re-estimates after the first one in estimate_time_offset() (each re-pairs
  /// the samples with the estimate so far); 1 reaches the 0.1 ms level on the
  /// Inria recordings.
  int iterations{1};
};

/// A time-offset estimate (docs/design/time_offset.md for the sign convention).
template <class Scalar> struct TimeOffsetEstimate {
  Status status{Status::invalid_input};  ///< ok, or why no estimate exists
  std::string reason;       ///< why not ok, or why not determined (empty when determined)
  bool determined{false};   ///< ok, enough blocks, and stddev_s ≤ max_stddev_s
  Scalar offset_s{0};       ///< δ (s): a reading at t reflects the attitude at t + δ
  /// Standard error of δ (s) from blocks (correlated noise), 0 when not
  /// available (a first pass without a calibration, or too few blocks).
  Scalar stddev_s{0};
  Scalar white_stddev_s{0};  ///< standard error of δ (s) if the residuals were white
  long samples{0};           ///< samples with a central difference (used)
  long skipped{0};           ///< samples without one (ends of the log, gaps, non-finite values)
  long blocks{0};            ///< blocks of the standard error
  Scalar field_rate_rms_uT_s{0};  ///< RMS of |ḣ| (µT/s): how much the field turned in the body frame
  Scalar residual_rms_uT{0};      ///< RMS residual per axis of the joint fit (µT)
  Scalar residual_rms_no_offset_uT{0};  ///< RMS residual per axis of the affine fit without δ (µT)
  /// The affine part (M, c) of the joint fit as a Calibration (fit = affine).
  Calibration<Scalar> calibration{Calibration<Scalar>::identity()};
  bool ok() const { return status == Status::ok; }  ///< status is Status::ok
};

/// One pass of the time-offset estimate: feed the samples of one log in time
/// order (add()), then solve(). O(1) memory, no allocation in add().
template <class Scalar> class TimeOffsetAccumulator {
 public:
  /// A first pass: the joint fit only (stddev_s stays 0).
  explicit TimeOffsetAccumulator(const TimeOffsetOptions<Scalar>& options = TimeOffsetOptions<Scalar>())
      : opt_(options) {}
  /// A pass with a calibration (normally the previous pass's): adds the
  /// residual form and the block standard error.
  /// @param calibration calibrated = soft_iron·(raw − bias), µT
  /// @param options see TimeOffsetOptions
  TimeOffsetAccumulator(const Calibration<Scalar>& calibration, const TimeOffsetOptions<Scalar>& options)
      : opt_(options), cal_(calibration), has_cal_(true) {}

  /// Adds the next sample (non-decreasing time_s). Samples with a non-finite
  /// value or a zero quaternion break the chain of differences (skipped).
  /// The sample's reference heading flag is not used: a rotation of the tilt
  /// alone also turns the field in the body frame.
  void add(const Sample<Scalar>& s) {
    ++added_;
    const Scalar qn = s.q_nb.norm();
    if (!detail::all_finite(s.mag_raw_uT) || !detail::all_finite(s.field_ned_uT) || !detail::all_finite(s.q_nb.coeffs()) ||
        !(qn > Scalar(1e-6)) || !std::isfinite(s.time_s)) {
      restart_window();  // the chain of differences starts over after it
      return;
    }
    const Vector3<Scalar> h = s.field_body_uT();
    if (!have_norm_) {
      o_ = s.mag_raw_uT - h;
      const Scalar f = s.field_ned_uT.norm();
      s0_ = f > 0 ? f : Scalar(1);
      have_norm_ = true;
    }
    if (n_win_ > 0 && !interval_ok(at(n_win_ - 1).t, s.time_s)) restart_window();  // a gap: start over
    if (n_win_ == window_capacity) {  // full: the oldest goes (the span shrinks at very high rates)
      head_ = (head_ + 1) & (window_capacity - 1);
      --n_win_;
      if (mid_ > 0) --mid_;
    }
    win_[(head_ + n_win_) & (window_capacity - 1)] = Win{s.time_s, s.mag_raw_uT, h};
    ++n_win_;
    advance_window();
  }

  /// The estimate from the samples so far (see TimeOffsetEstimate). Status:
  /// too_few_samples (fewer differences than unknowns), rank_deficient (the field did not turn
  /// in the body frame, or M and δ cannot be separated), invalid_input.
  TimeOffsetEstimate<Scalar> solve() const;

  long samples() const { return n_; }  ///< samples with a central difference so far
  /// Unknowns of the joint fit (M, c, δ): solve() needs at least this many samples.
  static constexpr long unknowns = 13;
  /// Σ |ḣ|² / |F|² over the samples so far (1/s²): what they tell about δ. It grows
  /// only while the field turns in the body frame, and the variance of δ scales
  /// with its inverse, so a new solve() is worth it only once it has grown.
  Scalar information() const { return sww_; }

 private:
  struct Win {
    Scalar t{0};
    Vector3<Scalar> raw{Vector3<Scalar>::Zero()}, h{Vector3<Scalar>::Zero()};
  };
  /// Samples kept for the central differences (a ring, oldest first).
  static constexpr int window_capacity = 64;  // a power of two: the ring index is a mask
  static_assert((window_capacity & (window_capacity - 1)) == 0, "window_capacity must be a power of two");
  const Win& at(int i) const { return win_[(head_ + i) & (window_capacity - 1)]; }
  void restart_window() { n_win_ = head_ = mid_ = 0; }
  /// Accumulates every middle sample whose neighbours at ±half_span_s are in the
  /// window, then drops the samples no later middle needs.
  void advance_window() {
    const Scalar H = opt_.half_span_s;
    while (mid_ < n_win_ - 1) {
      const Win& m = at(mid_);
      const Win& newest = at(n_win_ - 1);
      if (newest.t - m.t < H) return;  // its later neighbour has not come yet
      int lo = -1;
      for (int i = mid_ - 1; i >= 0; --i)
        if (m.t - at(i).t >= H) { lo = i; break; }
      if (lo < 0 && mid_ > 0 && n_win_ == window_capacity) lo = 0;  // the window cannot span more
      if (lo >= 0) {
        int hi = mid_ + 1;
        while (at(hi).t - m.t < H) ++hi;
        accumulate(m, (at(hi).h - at(lo).h) / (at(hi).t - at(lo).t));
      }
      ++mid_;
      // Keep the latest sample at least H before the next middle, and what follows.
      int keep = 0;
      for (int i = mid_ - 1; i >= 0; --i)
        if (at(mid_).t - at(i).t >= H) { keep = i; break; }
      head_ = (head_ + keep) & (window_capacity - 1);
      n_win_ -= keep;
      mid_ -= keep;
    }
  }
  bool interval_ok(Scalar a, Scalar b) const { return b - a > 0 && b - a <= opt_.max_interval_s; }
  void accumulate(const Win& m, const Vector3<Scalar>& hdot);
  void close_block();

  TimeOffsetOptions<Scalar> opt_;
  Calibration<Scalar> cal_{Calibration<Scalar>::identity()};
  bool has_cal_{false};
  Win win_[window_capacity];
  int n_win_{0}, head_{0}, mid_{0};
  long added_{0};
  bool have_norm_{false};
  Vector3<Scalar> o_{Vector3<Scalar>::Zero()};
  Scalar s0_{1};
  // Sufficient statistics in normalised units u = (raw − o)/s0, v = h/s0, w = ḣ/s0 (1/s).
  long n_{0};
  Vector3<Scalar> su_{Vector3<Scalar>::Zero()}, sv_{Vector3<Scalar>::Zero()}, sw_{Vector3<Scalar>::Zero()};
  Matrix3<Scalar> suu_{Matrix3<Scalar>::Zero()}, suv_{Matrix3<Scalar>::Zero()}, suw_{Matrix3<Scalar>::Zero()};
  Scalar svv_{0}, swv_{0}, sww_{0};
  // Residual form with the given calibration (µT, s): Σ r·ḣ, Σ |ḣ|², and per block.
  Scalar prh_{0}, phh_{0};
  Scalar block_start_{0}, bp_{0}, bq_{0};
  bool in_block_{false};
  long blocks_{0};
  Scalar spp_{0}, spq_{0}, sqq_{0};
};

template <class Scalar>
void TimeOffsetAccumulator<Scalar>::accumulate(const Win& m, const Vector3<Scalar>& hdot) {
  const Vector3<Scalar> u = (m.raw - o_) / s0_, v = m.h / s0_, w = hdot / s0_;
  ++n_;
  su_ += u;
  sv_ += v;
  sw_ += w;
  for (int j = 0; j < 3; ++j)  // coefficient loops: an Eigen outer product is a template family of its own
    for (int i = 0; i < 3; ++i) {
      suu_(i, j) += u(i) * u(j);
      suv_(i, j) += u(i) * v(j);
      suw_(i, j) += u(i) * w(j);
    }
  svv_ += v.squaredNorm();
  swv_ += w.dot(v);
  sww_ += w.squaredNorm();
  if (!has_cal_) return;
  if (in_block_ && m.t - block_start_ >= opt_.block_s) close_block();
  if (!in_block_) {
    in_block_ = true;
    block_start_ = m.t;
  }
  const Vector3<Scalar> r = cal_.apply(m.raw) - m.h;
  const Scalar p = r.dot(hdot), q = hdot.squaredNorm();
  prh_ += p;
  phh_ += q;
  bp_ += p;
  bq_ += q;
}

template <class Scalar> void TimeOffsetAccumulator<Scalar>::close_block() {
  spp_ += bp_ * bp_;
  spq_ += bp_ * bq_;
  sqq_ += bq_ * bq_;
  ++blocks_;
  bp_ = bq_ = Scalar(0);
  in_block_ = false;
}

template <class Scalar> TimeOffsetEstimate<Scalar> TimeOffsetAccumulator<Scalar>::solve() const {
  TimeOffsetEstimate<Scalar> e;
  e.samples = n_;
  e.skipped = added_ - n_;
  constexpr int P = static_cast<int>(unknowns);
  if (n_ < P) {
    e.status = Status::too_few_samples;
    e.reason = std::to_string(n_) + " samples with a central difference < " + std::to_string(unknowns) + " unknowns";
    return e;
  }
  // Normal equations of v_k = M_k·u − c_k − δ w_k over k = 0..2 and all samples;
  // x = (M row-major, c, δ). Plain arrays (column-major, small_dense.hpp): a
  // fixed 13×13 Eigen matrix with its blocks instantiates a family of templates.
  Scalar N[P * P] = {}, b[P] = {};
  const auto N_at = [&N](int i, int j) -> Scalar& { return N[i + P * j]; };
  const Scalar n = Scalar(n_);
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) N_at(3 * k + i, 3 * k + j) = suu_(i, j);
      N_at(3 * k + i, 9 + k) = -su_(i);
      N_at(3 * k + i, 12) = -suw_(i, k);
      b[3 * k + i] = suv_(i, k);
    }
    N_at(9 + k, 9 + k) = n;
    N_at(9 + k, 12) = sw_(k);
    b[9 + k] = -sv_(k);
  }
  N_at(12, 12) = sww_;
  b[12] = -swv_;
  for (int j = 0; j < P; ++j)  // the lower triangle from the upper one
    for (int i = j + 1; i < P; ++i) N_at(i, j) = N_at(j, i);
  e.field_rate_rms_uT_s = s0_ * std::sqrt(sww_ / n);
  // R = Lᵀ with RᵀR = N (Cholesky), z = R⁻ᵀ b = L⁻¹ b, RSS = yᵀy − |z|²: the
  // project's common least-squares finish gives rank, condition and (RᵀR)⁻¹.
  Scalar L[P * P];
  if (!(sww_ > 0) || !detail::cholesky_lower(N, P, L)) {
    e.status = Status::rank_deficient;
    e.reason = !(sww_ > 0) ? "the field did not turn in the body frame (no rotation): the offset is not observable"
                           : "the affine parameters and the offset cannot be separated (too little rotation)";
    return e;
  }
  Scalar z[P];
  detail::forward_substitute(L, P, b, z);
  Scalar z2 = 0, z2_12 = 0;  // |z|², |z_1..12|²
  for (int i = 0; i < P; ++i) {
    z2 += z[i] * z[i];
    if (i < 12) z2_12 += z[i] * z[i];
  }
  // The common finish (shared with the fit's solvers): R = Lᵀ.
  Scalar R[P * P];
  for (int j = 0; j < P; ++j)
    for (int i = 0; i < P; ++i) R[i + P * j] = L[j + P * i];
  const Scalar rss = std::max(Scalar(0), svv_ - z2);
  const detail::LsqCore<Scalar> sol =
      detail::finish_core<Scalar>(R, P, z, 1, &rss, 3 * n_, Scalar(3) * n, default_rank_tolerance<Scalar>());
  if (sol.status != Status::ok) {
    e.status = sol.status;
    e.reason = "offset and affine parameters: " + sol.reason + " (too little rotation)";
    return e;
  }
  e.offset_s = sol.x(12, 0);
  e.white_stddev_s = std::sqrt(std::max(Scalar(0), sol.sigma2(0) * sol.cov_unit(12, 12)));
  e.residual_rms_uT = s0_ * sol.residual_rms(0);
  // The affine fit without δ: the leading 12×12 block of the same factor.
  // (the leading 12×12 block of an upper Cholesky factor is the factor of the
  // leading block of N, so its RSS is yᵀy − |z_1..12|²).
  e.residual_rms_no_offset_uT = s0_ * std::sqrt(std::max(Scalar(0), svv_ - z2_12) / (Scalar(3) * n));
  Matrix3<Scalar> M, Mi;
  Vector3<Scalar> c;
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 3; ++j) M(k, j) = sol.x(3 * k + j, 0);
    c(k) = sol.x(9 + k, 0);
  }
  if (detail::full_pivot_inverse(M.data(), 3, Mi.data())) {
    // v = M u − c  ⇔  h = M (raw − o) − s0 c = M (raw − bias), bias = o + s0 M⁻¹ c.
    e.calibration.fit = FitKind::affine;
    e.calibration.soft_iron = M;
    e.calibration.bias_uT = o_ + s0_ * (Mi * c);
  }
  e.status = Status::ok;
  if (!has_cal_) {
    e.reason = "no block standard error without a calibration (first pass)";
    return e;
  }
  // Residual form and its block standard error; the offset reported stays the
  // joint one (equal to the residual form when the calibration is this pass's own).
  TimeOffsetAccumulator tmp = *this;
  if (tmp.in_block_) tmp.close_block();
  e.blocks = tmp.blocks_;
  if (tmp.blocks_ < opt_.min_blocks || !(phh_ > 0)) {
    char b2[160];
    std::snprintf(b2, sizeof b2, "too short for a standard error: %ld blocks of %.3g s < %ld", tmp.blocks_,
                  double(opt_.block_s), opt_.min_blocks);
    e.reason = b2;
    return e;
  }
  const Scalar dr = prh_ / phh_;
  const Scalar B = Scalar(tmp.blocks_);
  const Scalar var_r =
      std::max(Scalar(0), tmp.spp_ - 2 * dr * tmp.spq_ + dr * dr * tmp.sqq_) / (phh_ * phh_) * (B / (B - 1));
  // Variance inflation of δ by the affine parameters: (N⁻¹)_δδ · Σ|w|² ≥ 1.
  const Scalar vif = std::max(Scalar(1), sol.cov_unit(12, 12) * sww_);
  e.stddev_s = std::sqrt(var_r * vif);
  e.determined = e.stddev_s <= opt_.max_stddev_s;
  if (!e.determined) {
    char b2[200];
    std::snprintf(b2, sizeof b2, "standard error %.3g ms > %.3g ms: too little or too slow rotation",
                  double(e.stddev_s * 1000), double(opt_.max_stddev_s * 1000));
    e.reason = b2;
  } else {
    e.reason.clear();
  }
  return e;
}

/// Re-pairs a stream of magnetometer readings with the attitude stream of the
/// same rows shifted in time: each item pushed at time t gets the attitude
/// slerped (frames.hpp) between the two rows that bracket t + δ.
///
/// Ends and gaps: an item whose t + δ lies before the first row or after the
/// last row has no bracketing pair and is **dropped** (not clamped: a clamped
/// attitude would be off by δ × the rotation rate), as is one whose bracketing
/// rows are more than max_interval_s apart (a gap in the reference). At most
/// about |δ| × rate items are dropped at each end.
///
/// Memory: O(|δ| × rate) items (those waiting for a later attitude when δ > 0,
/// and the attitudes of the last |δ| seconds when δ < 0); the deques allocate.
/// @tparam Item what travels with each reading (a Sample, a log row, ...)
template <class Scalar, class Item = Sample<Scalar>> class AttitudeShifter {
 public:
  /// @param offset_s δ (s): the reading at t is paired with the attitude at t + δ
  /// @param max_interval_s longest interval (s) between bracketing rows
  explicit AttitudeShifter(Scalar offset_s, Scalar max_interval_s = TimeOffsetOptions<Scalar>().max_interval_s)
      : offset_s_(offset_s), max_interval_s_(max_interval_s) {}

  /// Adds the next row: its item, time (s, non-decreasing) and attitude q_nb
  /// (body → NED, unit; frames.hpp); has_heading: the attitude's heading is a reference.
  void push(const Item& item, Scalar time_s, const Quaternion<Scalar>& q_nb, bool has_heading) {
    pending_.push_back(Pending{item, time_s});
    rows_.push_back(Row{time_s, q_nb, has_heading});
  }
  /// No more rows: items still waiting for an attitude after the last row are dropped by pop().
  void finish() { finished_ = true; }

  /// The next item in order, with its shifted attitude (has_heading: both
  /// bracketing rows had a reference heading). @return false when none is
  /// ready (push more rows, or finish()).
  bool pop(Item& item, Quaternion<Scalar>& q_nb, bool& has_heading) {
    while (!pending_.empty()) {
      const Scalar target = pending_.front().time_s + offset_s_;
      if (target > rows_.back().time_s || !(target >= rows_.front().time_s)) {
        if (!finished_ && target > rows_.back().time_s) return false;
        pending_.pop_front();
        ++dropped_ends_;
        continue;
      }
      // Targets never decrease: rows before the bracket are no longer needed.
      while (rows_.size() >= 3 && rows_[1].time_s <= target) rows_.pop_front();
      const Row& a = rows_[0];
      const Row& b = rows_.size() > 1 ? rows_[1] : rows_[0];
      const Scalar w = b.time_s - a.time_s;
      const bool on_row = target == a.time_s || target == b.time_s;  // no interpolation, no gap
      if (w > max_interval_s_ && !on_row) {
        pending_.pop_front();
        ++dropped_gaps_;
        continue;
      }
      if (!on_row) {
        q_nb = slerp(a.q.normalized(), b.q.normalized(), (target - a.time_s) / w);
        has_heading = a.heading && b.heading;
      } else {
        const Row& r = target == a.time_s ? a : b;
        q_nb = r.q.normalized();
        has_heading = r.heading;
      }
      item = std::move(pending_.front().item);
      pending_.pop_front();
      ++emitted_;
      return true;
    }
    return false;
  }

  Scalar offset_s() const { return offset_s_; }       ///< δ (s)
  long emitted() const { return emitted_; }            ///< items returned by pop()
  long dropped_at_ends() const { return dropped_ends_; }  ///< items whose t + δ lay outside the rows
  long dropped_in_gaps() const { return dropped_gaps_; }  ///< items whose bracket spanned a gap

 private:
  struct Pending {
    Item item;
    Scalar time_s;
  };
  struct Row {
    Scalar time_s;
    Quaternion<Scalar> q;
    bool heading;
  };
  Scalar offset_s_, max_interval_s_;
  std::deque<Pending> pending_;
  std::deque<Row> rows_;
  bool finished_{false};
  long emitted_{0}, dropped_ends_{0}, dropped_gaps_{0};
};

/// Estimates the time offset of a log in 1 + options.iterations passes: a joint
/// fit on the samples as given, then, each time, the samples re-paired with the
/// offset so far (AttitudeShifter) and a pass with the previous pass's affine
/// calibration (the block standard error); the offsets add up.
/// @param for_each_sample callable as for_each_sample(visit): calls
///   visit(const Sample<Scalar>&) for every sample of the log in time order; it is
///   called once per pass
/// @param options see TimeOffsetOptions
/// @return the estimate of the last pass with offset_s the total offset, or the
///   first failing pass's status and reason.
template <class Scalar, class ForEach>
TimeOffsetEstimate<Scalar> estimate_time_offset(ForEach&& for_each_sample,
                                                const TimeOffsetOptions<Scalar>& options = TimeOffsetOptions<Scalar>()) {
  TimeOffsetAccumulator<Scalar> first(options);
  for_each_sample([&first](const Sample<Scalar>& s) { first.add(s); });
  TimeOffsetEstimate<Scalar> e = first.solve();
  Scalar total = e.offset_s;
  for (int it = 0; it < options.iterations && e.ok(); ++it) {
    TimeOffsetAccumulator<Scalar> acc(e.calibration, options);
    AttitudeShifter<Scalar> shift(total, options.max_interval_s);
    Sample<Scalar> out;
    Quaternion<Scalar> q;
    bool heading = true;
    for_each_sample([&](const Sample<Scalar>& s) {
      shift.push(s, s.time_s, s.q_nb, s.has_reference_heading);
      while (shift.pop(out, q, heading)) {
        out.q_nb = q;
        acc.add(out);
      }
    });
    shift.finish();
    while (shift.pop(out, q, heading)) {
      out.q_nb = q;
      acc.add(out);
    }
    const TimeOffsetEstimate<Scalar> next = acc.solve();
    if (!next.ok()) return next;
    total += next.offset_s;
    e = next;
    e.offset_s = total;
  }
  return e;
}

/// An offset too small to be worth correcting: |δ| within 3σ, or below 2 ms (0.1°
/// of heading at 1 rad/s of rotation).
/// @param offset_s δ (s)
/// @param stddev_s its standard error (s)
template <class Scalar> bool negligible_time_offset(Scalar offset_s, Scalar stddev_s) {
  return std::abs(offset_s) <= std::max(Scalar(3) * stddev_s, Scalar(0.002));
}

/// "the magnetometer lags the reference by 27 ms ± 3 ms" (δ < 0) or "leads ... by"
/// (δ > 0), from an estimate (milliseconds: whole ones when σ ≥ 1 ms, else one
/// decimal; the ± part only when stddev_s > 0), into `out` (NUL-terminated,
/// truncated to `size`; no allocation).
template <class Scalar> void describe_time_offset(const TimeOffsetEstimate<Scalar>& e, char* out, std::size_t size) {
  const double ms = double(e.offset_s) * 1000.0, sd = double(e.stddev_s) * 1000.0;
  const char* way = ms < 0 ? "lags" : "leads";
  if (sd >= 1)
    std::snprintf(out, size, "the magnetometer %s the reference by %.0f ms ± %.0f ms", way, std::fabs(ms), sd);
  else if (sd > 0)
    std::snprintf(out, size, "the magnetometer %s the reference by %.1f ms ± %.1f ms", way, std::fabs(ms), sd);
  else
    std::snprintf(out, size, "the magnetometer %s the reference by %.1f ms", way, std::fabs(ms));
}

/// The same as a string.
template <class Scalar> std::string describe_time_offset(const TimeOffsetEstimate<Scalar>& e) {
  char b[128];
  describe_time_offset(e, b, sizeof b);
  return b;
}

/// This header's explicit instances for the scalar S (EXTERN: extern or empty; precompiled.hpp).
#define MAGCAL_TIME_OFFSET_INSTANCES(EXTERN, S) \
  EXTERN template class TimeOffsetAccumulator<S>;
MAGCAL_EXTERN_INSTANCES(MAGCAL_TIME_OFFSET_INSTANCES)

}  // namespace magcal
