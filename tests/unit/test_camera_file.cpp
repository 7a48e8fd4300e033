// Camera calibration files: what lapnav writes, OpenCV's own FileStorage reads back to the
// last digit, and lapnav's reader refuses broken files by file and key.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <filesystem>
#include <fstream>

#include "lapnav/core/camera/undistortion.hpp"
#include "lapnav/io/camera_file.hpp"

namespace lapnav::io {
namespace {

core::calib::CameraCalibration sample(core::calib::LensModel model) {
  core::calib::CameraCalibration c;
  c.model = model;
  c.camera.width = 720, c.camera.height = 576;
  c.camera.fx = 648.123456789, c.camera.fy = 649.5, c.camera.cx = 362.7, c.camera.cy = 285.4;
  c.camera.k1 = -0.25, c.camera.k2 = 0.08, c.camera.p1 = 0.001, c.camera.p2 = -0.0005, c.camera.k3 = 0.01;
  if (model == core::calib::LensModel::rational) c.camera.k4 = 0.2, c.camera.k5 = 0.03, c.camera.k6 = -0.001;
  if (model == core::calib::LensModel::fisheye) {
    c.camera.distortion = core::DistortionModel::fisheye;
    c.camera.k1 = 0.03, c.camera.k2 = -0.01, c.camera.p1 = c.camera.p2 = 0, c.camera.k3 = 0.002, c.camera.k4 = -0.0004;
  }
  c.rms_px = 0.14;
  c.parameters = {{"fx", c.camera.fx, 0.3}, {"fy", c.camera.fy, 0.3}};
  c.view_names = {"a.png", "b.png"};
  c.view_rms_px = {0.1, 0.2};
  c.view_tilt_deg = {20, 30};
  c.coverage_cols = 2, c.coverage_rows = 1, c.coverage = {3, 0};
  c.warnings = {"poor coverage: features in 50 % of the image's cells"};
  return c;
}

struct TempDir {
  std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("lapnav-camera-file-" + std::to_string(::getpid()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
};

TEST(CameraFile, OpenCVReadsWhatLapnavWrites) {
  TempDir dir;
  for (auto model :
       {core::calib::LensModel::standard, core::calib::LensModel::rational, core::calib::LensModel::fisheye}) {
    const auto c = sample(model);
    const std::string path = (dir.path / "camera.yaml").string();
    ASSERT_TRUE(write_camera_calibration(path, c, {"chessboard:9x6:20", "2026-12-12T00:00:00Z"}).ok());
    cv::FileStorage fs(path, cv::FileStorage::READ);
    ASSERT_TRUE(fs.isOpened());
    cv::Mat k, d;
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> d;
    EXPECT_EQ(k.at<double>(0, 0), c.camera.fx);  // every digit
    EXPECT_EQ(k.at<double>(1, 2), c.camera.cy);
    EXPECT_EQ(d.total(), model == core::calib::LensModel::rational  ? 8u
                         : model == core::calib::LensModel::fisheye ? 4u
                                                                    : 5u);
    EXPECT_EQ(static_cast<std::string>(fs["lens_model"]), lens_model_name(model));
    EXPECT_EQ(static_cast<int>(fs["image_width"]), 720);
    EXPECT_EQ(static_cast<std::string>(fs["pattern"]), "chessboard:9x6:20");
    EXPECT_EQ(static_cast<double>(fs["parameter_sd"]["fx"]), 0.3);
    EXPECT_EQ(static_cast<std::string>(fs["views"][1]["name"]), "b.png");
    EXPECT_DOUBLE_EQ(static_cast<double>(fs["invertible_radius_px"]),
                     core::invertible_radius(c.camera, core::beyond_the_image(c.camera)) * c.camera.fx);
    auto m = read_camera_model(path);
    ASSERT_TRUE(m.ok()) << m.error().message;
    EXPECT_EQ(m.value().fx, c.camera.fx);
    EXPECT_EQ(m.value().k3, c.camera.k3);
    EXPECT_EQ(m.value().k4, c.camera.k4);
    EXPECT_EQ(m.value().k6, c.camera.k6);
    EXPECT_EQ(m.value().distortion, c.camera.distortion);
    EXPECT_EQ(m.value().height, 576u);
  }
}

TEST(CameraFile, BrokenFilesAreRefusedByKey) {
  TempDir dir;
  const auto write = [&](const std::string& text) {
    const auto p = dir.path / "bad.yaml";
    std::ofstream(p) << text;
    return p.string();
  };
  const std::string head = "%YAML:1.0\n---\nimage_width: 720\nimage_height: 576\n";
  const std::string k =
      "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 600., 0., 360., 0., 600., 288., "
      "0., 0., 1. ]\n";
  const std::string d5 =
      "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.2, 0.1, 0., 0., 0. "
      "]\n";
  EXPECT_TRUE(read_camera_model(write(head + k + d5)).ok());
  const std::pair<std::string, std::string> cases[] = {
      {head + d5, "camera_matrix is missing"},
      {head + k, "distortion_coefficients is missing"},
      {"%YAML:1.0\n---\n" + k + d5, "image_width and image_height must be positive integers"},
      {head + "camera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n" + d5,
       "camera_matrix must be 3x3"},
      {head +
           "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ -600., 0., 360., 0., 600., "
           "288., 0., 0., 1. ]\n" +
           d5,
       "camera_matrix: the focal lengths must be positive"},
      {head + k +
           "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [ 0., 0., 0. ]\n",
       "distortion_coefficients must hold 4, 5 or 8 numbers"},
      {head + k +
           "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ .nan, 0., 0., 0., "
           "0. ]\n",
       "camera_matrix and distortion_coefficients must be finite"},
      {head + k + d5 + "lens_model: fisheye\n",
       "distortion_coefficients of a fisheye lens must hold 4 numbers (k1..k4)"},
      {head + k + d5 + "lens_model: spherical\n", "lens_model must be standard, rational or fisheye"},
  };
  for (const auto& [text, why] : cases) {
    const std::string path = write(text);
    auto m = read_camera_model(path);
    ASSERT_FALSE(m.ok()) << why;
    EXPECT_EQ(m.error().message, path + ": " + why);
  }
  auto garbage = read_camera_model(write("{{{ not yaml"));
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.error().message.rfind(dir.path.string() + "/bad.yaml: ", 0), 0u) << garbage.error().message;
  EXPECT_FALSE(read_camera_model((dir.path / "absent.yaml").string()).ok());
  // The input on which OpenCV 4.6's XML reader dereferences null (fuzz_text_inputs found it).
  const std::string xml = write("<?xml   " + std::string(120, 'e') + " = ");
  auto refused = read_camera_model(xml);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, xml + ": is XML or JSON; camera files are YAML, as lapnav calibrate writes them");
}

}  // namespace
}  // namespace lapnav::io
