#include "lapnav/core/filter/measurement_noise.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "lapnav/core/filter/chi_square.hpp"
#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/tool_sample.hpp"

namespace lapnav::core {
namespace {
constexpr int kPerBlock = static_cast<int>(MeasurementNoise::kBlock);
constexpr int kResidualDof = kPerBlock - 3;  // per axis, after the quadratic
constexpr double kOutlierQuantile = 0.999;
// The block the limit is judged against: the lower quartile, which stays a clean block while
// fewer than three in four hold a spike (a spike in 10 % of the samples is in 57 % of the
// blocks of 8).
constexpr double kReferenceQuantile = 0.25;

using BlockValues = Eigen::Matrix<double, kPerBlock, 3>;

// The residuals' sum of squares of each column's least-squares quadratic in t, first `axes`
// columns; times as fractions of the block's span, for a well-conditioned fit.
double quadratic_residual(const std::array<double, kPerBlock>& t, const BlockValues& z, int axes) {
  Eigen::Matrix<double, kPerBlock, 3> a;
  for (int i = 0; i < kPerBlock; ++i) a.row(i) << 1, t[i], t[i] * t[i];
  const Eigen::HouseholderQR<Eigen::Matrix<double, kPerBlock, 3>> qr(a);
  const Eigen::Matrix<double, kPerBlock, kPerBlock> q = qr.householderQ();
  const Eigen::Matrix<double, kPerBlock, 3> fitted = q.leftCols<3>() * (q.leftCols<3>().transpose() * z);
  return (z - fitted).leftCols(axes).squaredNorm();
}
}  // namespace

MeasurementNoise::Window::Window(std::size_t blocks, int axes)
    : axes_(axes), sums_(std::max<std::size_t>(blocks, 2)), scratch_(sums_.size()) {
  const int k = axes * kResidualDof;
  const double limit = chi_square_quantile(kOutlierQuantile, k);
  reference_to_limit_ = limit / chi_square_quantile(kReferenceQuantile, k);
  // E[X; X <= u] = k P(chi2_(k+2) <= u) for X ~ chi2_k: the mean of what the cut keeps, undone.
  correction_ = chi_square_cdf(limit, k) / chi_square_cdf(limit, k + 2);
}

void MeasurementNoise::Window::add(double sum_of_squares) {
  sums_[next_] = sum_of_squares;
  next_ = (next_ + 1) % sums_.size();
  count_ = std::min(count_ + 1, sums_.size());
}

std::optional<double> MeasurementNoise::Window::sigma() const {
  if (!ready()) return std::nullopt;
  std::copy_n(sums_.begin(), count_, scratch_.begin());
  const auto end = scratch_.begin() + static_cast<std::ptrdiff_t>(count_);
  const auto reference =
      scratch_.begin() + static_cast<std::ptrdiff_t>(static_cast<double>(count_ - 1) * kReferenceQuantile);
  std::nth_element(scratch_.begin(), reference, end);
  const double limit = reference_to_limit_ * *reference;
  double sum = 0;
  int kept = 0;
  for (auto it = scratch_.begin(); it != end; ++it)
    if (*it <= limit) sum += *it, ++kept;
  if (kept == 0 || !(sum > 0)) return 0.0;
  return std::sqrt(sum * correction_ / (kept * axes_ * kResidualDof));
}

MeasurementNoise::MeasurementNoise(const MeasurementNoiseConfig& config)
    : config_(config),
      position_(config.window_samples / kBlock, 3),
      rotation_(config.window_samples / kBlock, config.five_dof ? 2 : 3) {}

void MeasurementNoise::add(const ToolSample& s) {
  if (held_ > 0) {
    const std::int64_t dt = s.t_sample_ns - block_[held_ - 1].t_ns;
    if (dt <= 0 || dt > config_.max_spacing_ns) held_ = 0;
  }
  block_[held_++] = {s.t_sample_ns, s.has_position, s.has_orientation, s.position_mm, s.orientation.normalized()};
  if (held_ < kBlock) return;
  add_block();
  held_ = 0;
}

void MeasurementNoise::add_block() {
  std::array<double, kPerBlock> t;
  const double span = static_cast<double>(block_.back().t_ns - block_.front().t_ns);
  for (int i = 0; i < kPerBlock; ++i) t[i] = static_cast<double>(block_[i].t_ns - block_.front().t_ns) / span;
  const auto all = [&](bool Sample::*part) {
    return std::all_of(block_.begin(), block_.end(), [&](const Sample& x) { return x.*part; });
  };
  BlockValues z;
  if (all(&Sample::has_position)) {
    for (int i = 0; i < kPerBlock; ++i) z.row(i) = block_[i].position_mm.transpose();
    // About the block's mean, so that a tool far from the field's origin keeps its digits.
    const Eigen::RowVector3d mean = z.colwise().mean();
    z.rowwise() -= mean;
    position_.add(quadratic_residual(t, z, 3));
    learned_.position_sigma_mm = position_.sigma();
  }
  if (all(&Sample::has_orientation)) {
    const Eigen::Quaterniond to_tangent = block_.front().orientation.conjugate();
    for (int i = 0; i < kPerBlock; ++i) z.row(i) = so3_log(to_tangent * block_[i].orientation).transpose();
    rotation_.add(quadratic_residual(t, z, rotation_.axes()));
    learned_.rotation_sigma_rad = rotation_.sigma();
  }
}

}  // namespace lapnav::core
