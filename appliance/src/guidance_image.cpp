#include "lapnav/appliance/guidance_image.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>

namespace lapnav::appliance {

void draw_guidance(cv::Mat& rgb, const std::optional<core::calib::Detection>& d, const core::calib::GuideStep& step,
                   const core::calib::ViewGuide& guide) {
  const auto& o = guide.options();
  const auto& coverage = guide.coverage();
  cv::Mat tint = rgb.clone();
  for (int r = 0; r < o.coverage_rows; ++r)
    for (int c = 0; c < o.coverage_cols; ++c)
      if (coverage[static_cast<std::size_t>(r * o.coverage_cols + c)] > 0)
        cv::rectangle(tint, cv::Point(c * rgb.cols / o.coverage_cols, r * rgb.rows / o.coverage_rows),
                      cv::Point((c + 1) * rgb.cols / o.coverage_cols - 1, (r + 1) * rgb.rows / o.coverage_rows - 1),
                      cv::Scalar(40, 160, 255), cv::FILLED);
  cv::addWeighted(tint, 0.25, rgb, 0.75, 0, rgb);
  using core::calib::GuideVerdict;
  const cv::Scalar colour = step.verdict == GuideVerdict::taken         ? cv::Scalar(0, 220, 0)
                            : step.verdict == GuideVerdict::too_similar ? cv::Scalar(230, 220, 0)
                                                                        : cv::Scalar(230, 40, 40);
  if (d)
    for (const auto& p : d->image_px) cv::circle(rgb, cv::Point2d(p.x(), p.y()), 4, colour, 2, cv::LINE_AA);
  const int banner = std::max(24, rgb.rows / 14);
  cv::rectangle(rgb, cv::Point(0, rgb.rows - banner), cv::Point(rgb.cols, rgb.rows), cv::Scalar(0, 0, 0), cv::FILLED);
  char head[64];
  std::snprintf(head, sizeof head, "%zu/%zu views, %.0f %% covered: ", guide.views().size(), o.views,
                100 * guide.coverage_fraction());
  const std::string text = head + step.say;
  int baseline = 0;
  const double width_at_1 = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 1.0, 1, &baseline).width;
  const double scale = std::min(banner / 48.0, (rgb.cols - 16) / width_at_1);
  cv::putText(rgb, text, cv::Point(8, rgb.rows - banner / 3), cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

core::Status write_guidance(const std::string& path, const cv::Mat& rgb) {
  const std::string part = path + ".part.png";
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  const core::Error cannot = core::invalid("--preview: cannot write " + path);
  try {
    if (!cv::imwrite(part, bgr)) return cannot;
  } catch (const cv::Exception&) {
    return cannot;
  }
  std::error_code ec;
  std::filesystem::rename(part, path, ec);
  if (ec) return cannot;
  return {};
}

}  // namespace lapnav::appliance
