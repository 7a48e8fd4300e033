#include "lapnav/core/calib/view_guide.hpp"

#include <opencv2/calib3d.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace lapnav::core::calib {
namespace {

// The median distance between the features two detections share, or nullopt when they share
// fewer than 4.
std::optional<double> median_motion(const std::vector<int>& ids_a, const std::vector<Eigen::Vector2d>& a,
                                    const std::vector<int>& ids_b, const std::vector<Eigen::Vector2d>& b) {
  std::vector<double> d;
  for (std::size_t i = 0; i < ids_a.size(); ++i)
    for (std::size_t j = 0; j < ids_b.size(); ++j)
      if (ids_a[i] == ids_b[j]) d.push_back((a[i] - b[j]).norm());
  if (d.size() < 4) return std::nullopt;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace

double tilt_deg(const Eigen::Vector3d& normal) {
  return std::acos(std::clamp(normal.z(), -1.0, 1.0)) * 180 / std::numbers::pi;
}

Eigen::Vector3d approximate_normal(const std::vector<Eigen::Vector2d>& image_px,
                                   const std::vector<Eigen::Vector3d>& target_mm, std::uint32_t width,
                                   std::uint32_t height) {
  if (image_px.size() < 4 || image_px.size() != target_mm.size())
    return Eigen::Vector3d::UnitZ();  // no homography: face-on
  std::vector<cv::Point2d> from, to;
  for (std::size_t i = 0; i < image_px.size(); ++i) {
    from.emplace_back(target_mm[i].x(), target_mm[i].y());
    to.emplace_back(image_px[i].x(), image_px[i].y());
  }
  const cv::Mat h = cv::findHomography(from, to);
  if (h.empty()) return Eigen::Vector3d::UnitZ();
  // H ~ K [r1 r2 t] (Zhang): with the guessed K, r1 and r2 are the plane's axes in the camera.
  const double f = std::max(width, height), cx = 0.5 * width, cy = 0.5 * height;
  Eigen::Matrix3d k_inv;
  k_inv << 1 / f, 0, -cx / f, 0, 1 / f, -cy / f, 0, 0, 1;
  Eigen::Matrix3d hm;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) hm(r, c) = h.at<double>(r, c);
  const Eigen::Matrix3d m = k_inv * hm;
  const Eigen::Vector3d normal = m.col(0).normalized().cross(m.col(1).normalized()).normalized();
  return normal.z() < 0 ? Eigen::Vector3d(-normal) : normal;
}

ViewGuide::ViewGuide(const Pattern& pattern, std::uint32_t width, std::uint32_t height, ViewGuideOptions options)
    : pattern_(pattern),
      width_(width),
      height_(height),
      options_(options),
      coverage_(static_cast<std::size_t>(options.coverage_cols * options.coverage_rows), 0) {}

double ViewGuide::coverage_fraction() const {
  return static_cast<double>(std::count_if(coverage_.begin(), coverage_.end(), [](int n) { return n > 0; })) /
         static_cast<double>(coverage_.size());
}

std::string ViewGuide::hint() const {
  if (done()) return "enough views; hold on while the camera is calibrated";
  const bool tilted = std::any_of(taken_.begin(), taken_.end(),
                                  [&](const Taken& t) { return tilt_deg(t.normal) >= options_.min_tilt_deg; });
  if (taken_.size() >= 2 && !tilted) return "tilt the pattern 30 deg or more towards or away from the camera";
  // The image's thirds: the one with the fewest features seen so far.
  static const char* const kRegion[3][3] = {
      {"top left", "top", "top right"}, {"left", "centre", "right"}, {"bottom left", "bottom", "bottom right"}};
  int best_r = 1, best_c = 1, fewest = -1;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      int n = 0;
      for (int y = r * options_.coverage_rows / 3; y < (r + 1) * options_.coverage_rows / 3; ++y)
        for (int x = c * options_.coverage_cols / 3; x < (c + 1) * options_.coverage_cols / 3; ++x)
          n += coverage_[static_cast<std::size_t>(y * options_.coverage_cols + x)];
      if (fewest < 0 || n < fewest) fewest = n, best_r = r, best_c = c;
    }
  return std::string("move the pattern to the ") + kRegion[best_r][best_c] + " of the image";
}

GuideStep ViewGuide::offer(const std::string& name, const std::optional<Detection>& d, const std::string& why) {
  const std::optional<Detection> previous = std::move(previous_);
  previous_ = d;
  if (!d) return {GuideVerdict::no_pattern, "no pattern: " + why};
  const auto motion = previous ? median_motion(d->ids, d->image_px, previous->ids, previous->image_px) : std::nullopt;
  if (!motion || *motion > options_.still_px) {
    char s[128];
    std::snprintf(s, sizeof s, "hold the pattern still (it moved %.1f px since the last frame)",
                  motion.value_or(INFINITY));
    return {GuideVerdict::moving, motion ? s : "hold the pattern still"};
  }
  const Eigen::Vector3d normal = approximate_normal(d->image_px, target_points_mm(pattern_, *d), width_, height_);
  std::vector<int> cells;
  for (const auto& p : d->image_px)
    cells.push_back(
        std::clamp(static_cast<int>(p.y() / height_ * options_.coverage_rows), 0, options_.coverage_rows - 1) *
            options_.coverage_cols +
        std::clamp(static_cast<int>(p.x() / width_ * options_.coverage_cols), 0, options_.coverage_cols - 1));
  const bool new_cells =
      std::any_of(cells.begin(), cells.end(), [&](int c) { return coverage_[static_cast<std::size_t>(c)] == 0; });
  const double diagonal = std::hypot(width_, height_);
  const bool novel = std::all_of(taken_.begin(), taken_.end(), [&](const Taken& t) {
    const auto moved = median_motion(d->ids, d->image_px, t.ids, t.px);
    const double turned = std::acos(std::clamp(normal.dot(t.normal), -1.0, 1.0)) * 180 / std::numbers::pi;
    return !moved || *moved > options_.novel_fraction * diagonal || turned > options_.novel_tilt_deg;
  });
  if (!novel && !new_cells) return {GuideVerdict::too_similar, "a view like this one is taken; " + hint()};
  for (const int c : cells) ++coverage_[static_cast<std::size_t>(c)];
  taken_.push_back({d->ids, d->image_px, normal});
  views_.push_back({name, d->image_px, target_points_mm(pattern_, *d)});
  char s[160];
  std::snprintf(s, sizeof s, "view %zu of %zu taken (tilted about %.0f deg, coverage %.0f %%); ", views_.size(),
                options_.views, tilt_deg(normal), 100 * coverage_fraction());
  return {GuideVerdict::taken, s + hint()};
}

}  // namespace lapnav::core::calib
