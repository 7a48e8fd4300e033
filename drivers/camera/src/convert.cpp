#include "lapnav/camera/convert.hpp"

#include <linux/videodev2.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace lapnav::camera {

core::Status convert_to_rgb(const Frame& f, std::span<std::uint8_t> rgb) {
  const auto w = static_cast<int>(f.width), h = static_cast<int>(f.height);
  if (rgb.size() < static_cast<std::size_t>(w) * h * 3) return core::invalid("RGB buffer too small for the frame");
  cv::Mat out(h, w, CV_8UC3, rgb.data());
  auto* src = const_cast<std::uint8_t*>(f.data.data());  // cv::Mat wants non-const; only read
  const auto step = static_cast<std::size_t>(f.bytesperline);
  switch (f.fourcc) {
    case V4L2_PIX_FMT_YUYV: cv::cvtColor(cv::Mat(h, w, CV_8UC2, src, step), out, cv::COLOR_YUV2RGB_YUYV); break;
    case V4L2_PIX_FMT_UYVY: cv::cvtColor(cv::Mat(h, w, CV_8UC2, src, step), out, cv::COLOR_YUV2RGB_UYVY); break;
    case V4L2_PIX_FMT_NV12: cv::cvtColor(cv::Mat(h * 3 / 2, w, CV_8UC1, src, step), out, cv::COLOR_YUV2RGB_NV12); break;
    case V4L2_PIX_FMT_RGB24: cv::Mat(h, w, CV_8UC3, src, step).copyTo(out); break;
    case V4L2_PIX_FMT_BGR24: cv::cvtColor(cv::Mat(h, w, CV_8UC3, src, step), out, cv::COLOR_BGR2RGB); break;
    case V4L2_PIX_FMT_MJPEG: {
      const cv::Mat bgr = cv::imdecode(cv::Mat(1, static_cast<int>(f.data.size()), CV_8UC1, src), cv::IMREAD_COLOR);
      if (bgr.empty())
        return core::Error{core::ErrorKind::protocol, "MJPEG frame " + std::to_string(f.sequence) + " does not decode"};
      if (bgr.cols != w || bgr.rows != h)
        return core::Error{core::ErrorKind::protocol, "MJPEG frame " + std::to_string(f.sequence) + " decodes to " +
                                                          std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                                                          ", not the negotiated " + std::to_string(w) + "x" +
                                                          std::to_string(h)};
      cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
      break;
    }
    default:
      return core::Error{core::ErrorKind::unsupported, "no conversion from " + fourcc_name(f.fourcc) + " to RGB"};
  }
  return {};
}

}  // namespace lapnav::camera
