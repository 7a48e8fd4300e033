#pragma once
// Live camera calibration: which frames of a moving pattern to keep, and what to
// tell the technician holding it. A frame is taken when the pattern is held still (its
// features moved less than `still_px` since the previous frame, so there is no motion blur
// and rolling-shutter skew), and when it adds something: it is far from every view taken
// (median feature displacement above `novel_fraction` of the image diagonal, or the plane
// turned `novel_tilt_deg` from it), or it puts features into cells of the coverage map no view
// has reached. Between frames the guide says what is missing, in words: the emptiest region
// of the image, or more tilt.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lapnav/core/calib/camera_calibration.hpp"
#include "lapnav/core/calib/target_detection.hpp"

namespace lapnav::core::calib {

struct ViewGuideOptions {
  std::size_t views = 15;        // enough views: the guide is done
  double still_px = 1.0;         // the median feature motion between frames that counts as still
  double novel_fraction = 0.08;  // of the image diagonal
  double novel_tilt_deg = 12;
  double min_tilt_deg = 20;  // below this in every view the guide asks for tilt
  int coverage_cols = 8, coverage_rows = 6;
};

enum class GuideVerdict { taken, no_pattern, moving, too_similar };

struct GuideStep {
  GuideVerdict verdict = GuideVerdict::no_pattern;
  std::string say;  // the sentence for the technician
};

class ViewGuide {
 public:
  ViewGuide(const Pattern& pattern, std::uint32_t width, std::uint32_t height, ViewGuideOptions options = {});

  // A frame's detection (nullopt: the pattern was not found; `why` says why).
  GuideStep offer(const std::string& name, const std::optional<Detection>& detection, const std::string& why = {});

  bool done() const { return views_.size() >= options_.views; }
  const std::vector<TargetView>& views() const { return views_; }
  double coverage_fraction() const;
  // Features taken per cell of the coverage map, row-major, and its size.
  const std::vector<int>& coverage() const { return coverage_; }
  const ViewGuideOptions& options() const { return options_; }
  // What to do next: the emptiest region of the image, or more tilt.
  std::string hint() const;

 private:
  struct Taken {
    std::vector<int> ids;
    std::vector<Eigen::Vector2d> px;
    Eigen::Vector3d normal;
  };

  Pattern pattern_;
  std::uint32_t width_, height_;
  ViewGuideOptions options_;
  std::optional<Detection> previous_;
  std::vector<Taken> taken_;
  std::vector<TargetView> views_;
  std::vector<int> coverage_;
};

// The normal of the pattern's plane in the camera frame (pointing away from the camera, z >= 0),
// from the homography of one view and a focal length guessed as the image's larger side (a
// 55-deg lens); for guidance only, before the camera is known. Its tilt from the optical axis
// is acos(z).
Eigen::Vector3d approximate_normal(const std::vector<Eigen::Vector2d>& image_px,
                                   const std::vector<Eigen::Vector3d>& target_mm, std::uint32_t width,
                                   std::uint32_t height);
double tilt_deg(const Eigen::Vector3d& normal);

}  // namespace lapnav::core::calib
