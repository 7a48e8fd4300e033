#include "lapnav/io/camera_file.hpp"

#include "lapnav/core/calib/opencv_conversions.hpp"
#include "lapnav/core/camera/undistortion.hpp"

#include <opencv2/core.hpp>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace lapnav::io {

const char* lens_model_name(core::calib::LensModel model) {
  switch (model) {
    case core::calib::LensModel::standard: return "standard";
    case core::calib::LensModel::rational: return "rational";
    case core::calib::LensModel::fisheye: return "fisheye";
  }
  return "";
}

core::Status write_camera_calibration(const std::string& path, const core::calib::CameraCalibration& c,
                                      const CameraFileInfo& info) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return core::invalid("cannot write " + path);
    const core::CameraModel& m = c.camera;
    fs << "image_width" << static_cast<int>(m.width) << "image_height" << static_cast<int>(m.height);
    fs << "camera_matrix" << cv::Mat(core::calib::camera_matrix(m));
    std::vector<double> dist = core::calib::distortion_vector(m);
    if (c.model == core::calib::LensModel::standard) dist.resize(5);
    fs << "distortion_coefficients" << cv::Mat(dist).reshape(1, 1);
    fs << "lens_model" << lens_model_name(c.model);
    fs << "rms_px" << c.rms_px;
    // Where the model's inverse is unique (core/camera/undistortion.hpp), in pixels from the
    // principal point; 1.5 times the farthest corner's distance when it inverts beyond that.
    fs << "invertible_radius_px" << core::invertible_radius(m, core::beyond_the_image(m)) * m.fx;
    fs << "pattern" << info.pattern << "calibrated_at" << info.calibrated_at;
    fs << "parameter_sd"
       << "{";
    for (const auto& p : c.parameters) fs << p.name << p.sd;
    fs << "}";
    fs << "views"
       << "[";
    for (std::size_t i = 0; i < c.view_names.size(); ++i)
      fs << "{"
         << "name" << c.view_names[i] << "rms_px" << c.view_rms_px[i] << "tilt_deg" << c.view_tilt_deg[i] << "}";
    fs << "]";
    fs << "coverage" << cv::Mat(c.coverage_rows, c.coverage_cols, CV_32S, const_cast<int*>(c.coverage.data()));
    fs << "warnings"
       << "[";
    for (const auto& w : c.warnings) fs << w;
    fs << "]";
    fs.release();
  } catch (const cv::Exception& e) {
    return core::invalid("cannot write " + path + ": " + e.what());
  }
  return {};
}

core::Result<core::CameraModel> read_camera_model(const std::string& path) {
  try {
    if (!std::filesystem::is_regular_file(path)) return core::invalid(path, "no such file");
    // YAML only, as lapnav writes them: OpenCV 4.6's XML reader dereferences null on some
    // malformed headers (found by tests/fuzz/fuzz_text_inputs), and would choose it by content.
    std::ifstream head(path, std::ios::binary);
    char first = ' ';
    while (head.get(first) && std::isspace(static_cast<unsigned char>(first))) {
    }
    if (first == '<' || first == '{')
      return core::invalid(path, "is XML or JSON; camera files are YAML, as lapnav calibrate writes them");
    cv::FileStorage fs(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return core::invalid(path, "cannot be read as an OpenCV calibration file");
    cv::Mat k, d;
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> d;
    const cv::FileNode w = fs["image_width"], h = fs["image_height"], lens = fs["lens_model"];
    const bool fisheye = lens.isString() && lens.string() == "fisheye";
    if (!lens.empty() && (!lens.isString() || (lens.string() != "standard" && lens.string() != "rational" && !fisheye)))
      return core::invalid(path, "lens_model must be standard, rational or fisheye");
    if (k.empty()) return core::invalid(path, "camera_matrix is missing");
    if (k.rows != 3 || k.cols != 3) return core::invalid(path, "camera_matrix must be 3x3");
    if (d.empty()) return core::invalid(path, "distortion_coefficients is missing");
    if (fisheye && d.total() != 4)
      return core::invalid(path, "distortion_coefficients of a fisheye lens must hold 4 numbers (k1..k4)");
    if (d.total() != 4 && d.total() != 5 && d.total() != 8)
      return core::invalid(path, "distortion_coefficients must hold 4, 5 or 8 numbers");
    if (!w.isInt() || !h.isInt() || static_cast<int>(w) <= 0 || static_cast<int>(h) <= 0)
      return core::invalid(path, "image_width and image_height must be positive integers");
    k.convertTo(k, CV_64F);
    d.convertTo(d, CV_64F);
    if (!cv::checkRange(k) || !cv::checkRange(d))
      return core::invalid(path, "camera_matrix and distortion_coefficients must be finite");
    core::CameraModel m;
    m.width = static_cast<std::uint32_t>(static_cast<int>(w));
    m.height = static_cast<std::uint32_t>(static_cast<int>(h));
    m.fx = k.at<double>(0, 0), m.skew = k.at<double>(0, 1), m.cx = k.at<double>(0, 2);
    m.fy = k.at<double>(1, 1), m.cy = k.at<double>(1, 2);
    if (!(m.fx > 0) || !(m.fy > 0)) return core::invalid(path, "camera_matrix: the focal lengths must be positive");
    if (k.at<double>(1, 0) != 0 || k.at<double>(2, 0) != 0 || k.at<double>(2, 1) != 0 || k.at<double>(2, 2) != 1)
      return core::invalid(path, "camera_matrix must be upper triangular with a 1 in its corner");
    const auto c = [&](int i) { return i < static_cast<int>(d.total()) ? d.at<double>(i) : 0.0; };
    if (fisheye) {
      m.distortion = core::DistortionModel::fisheye;
      m.k1 = c(0), m.k2 = c(1), m.k3 = c(2), m.k4 = c(3);
    } else {
      m.k1 = c(0), m.k2 = c(1), m.p1 = c(2), m.p2 = c(3), m.k3 = c(4), m.k4 = c(5), m.k5 = c(6), m.k6 = c(7);
    }
    return m;
  } catch (const cv::Exception& e) {
    return core::invalid(path, std::string("not an OpenCV calibration file (") + e.err + ")");
  }
}

}  // namespace lapnav::io
