#include "lapnav/core/registration/digitisation.hpp"

#include <algorithm>
#include <cmath>

namespace lapnav::core::registration {

std::vector<DigitisedPoint> still_points(const std::vector<calib::TimedPose>& pointer, const Eigen::Vector3d& tip_mm,
                                         const StillWindowOptions& o) {
  std::vector<Eigen::Vector3d> tip;
  for (const auto& p : pointer) tip.push_back(p.pose.apply(tip_mm));
  const auto window_ns = static_cast<std::int64_t>(o.window_s * 1e9),
             gap_ns = static_cast<std::int64_t>(o.max_gap_s * 1e9);
  std::vector<DigitisedPoint> out;
  std::size_t i = 0;
  while (i < tip.size()) {
    // Grow the window from sample i while it stays still. The spread comes from running sums
    // of the offsets from sample i (so field coordinates far from the origin do not cancel):
    // mean squared distance from the mean = sum|q|^2 / n - |sum q / n|^2.
    Eigen::Vector3d sum_q = Eigen::Vector3d::Zero();
    double sum_q2 = 0;
    std::size_t j = i;
    for (; j < tip.size(); ++j) {
      if (!tip[j].allFinite() || (j > i && pointer[j].t_ns - pointer[j - 1].t_ns > gap_ns)) break;
      const double n = static_cast<double>(j - i + 1);
      const Eigen::Vector3d q = tip[j] - tip[i];
      const double spread2 = (sum_q2 + q.squaredNorm()) / n - ((sum_q + q) / n).squaredNorm();
      if (std::sqrt(std::max(0.0, spread2)) > o.still_rms_mm) break;
      sum_q += q, sum_q2 += q.squaredNorm();
    }
    const std::size_t count = j - i;
    if (count >= o.min_samples && pointer[j - 1].t_ns - pointer[i].t_ns >= window_ns) {
      DigitisedPoint p;
      p.tip_mm = tip[i] + sum_q / static_cast<double>(count);
      double d2 = 0;
      for (std::size_t k = i; k < j; ++k) d2 += (tip[k] - p.tip_mm).squaredNorm();
      p.spread_rms_mm = std::sqrt(d2 / static_cast<double>(count));
      p.samples = count;
      p.t_first_ns = pointer[i].t_ns, p.t_last_ns = pointer[j - 1].t_ns;
      out.push_back(p);
      i = j;
    } else {
      ++i;
    }
  }
  return out;
}

}  // namespace lapnav::core::registration
